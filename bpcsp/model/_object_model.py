"""3-D object models (named points and edges) loaded from ``models/*.yaml``.

Model frame (DESIGN.md section 2): origin at the centre of the front face, X the
outward normal (into the room), Z up, Y = Z x X.  A viewer in the room looks along
-X, so +Y points to the viewer's right.  Named corners (``top_left`` ...) are as seen
from the room.

A model YAML file::

    name: outlet_cover
    units: in                         # unit of bare numbers (optional)
    rectangle: {width: 3 in, height: 4.75 in, at: back}   # at: front (default) | back
    thickness: 6 mm                   # how far the front face stands out of the wall
    bevel: 4 mm                       # optional: the rim from the outline to the flat face
    outline_band: {top: -2 mm, bottom: 4 mm, sides: 1 mm}   # optional, rectangles only
    # or explicit points and edges:
    # points: {top_left: [0, -1.5, 2.375], ...}
    # edges: [[top_left, top_right], ...]   # names or 0-based indices
    appearance: {...}                 # free-form, used by the renderer only
    inner_features:                   # optional: verification after the outline fit
      - {name: socket_top, kind: duplex, centre: [0 in, 0.78 in],
         size: [1.35 in, 1.15 in], polarity: darker}

Inner features lie on the front face (model x = 0); ``centre`` is (y, z) and ``size``
(width along Y, height along Z) or a diameter for ``circle``; ``kind`` is one of
``rectangle, circle, duplex`` (a circle of diameter ``size[0]`` with flats at
``+-size[1]/2``, a duplex receptacle's face) or ``segment`` (from ``centre - size/2`` to
``centre + size/2``); ``polarity`` says whether the feature's inside (a segment: its
side towards the plate centre) is ``darker``, ``brighter`` or ``either``.

What the camera sees of the outline (all optional; without them the refinement fits
the model's edges as they are, exactly as before these fields existed):

``bevel``
    Width of the bevelled rim between the outline at the wall and the flat front face
    (the front face is the outline inset by ``bevel``, ``thickness`` out of the wall).
    With ``thickness`` it gives the plate's silhouette seen obliquely: past
    ``atan(bevel / thickness)`` from square on, the front face's far edge projects
    outside the outline at the wall, and the camera sees that edge instead
    (:func:`bpcsp.engine.visible_outline`).  Needs ``at: back`` (or points on the wall).
``outline_band``
    Where the camera sees each side of a ``rectangle``'s outline, as a length in the
    plate's plane, outward positive: ``top``, ``bottom``, ``left``, ``right`` (as seen
    from the room) or ``sides`` for both left and right; missing sides are 0.  It
    describes light and shade, not shape: under room light from above, a plate's top rim
    faces the light and shines, so its top edge is seen on the rim (inside the outline,
    about ``-bevel / 2``); its bottom rim is in shade and it casts a shadow on the wall
    below it that reaches about ``thickness * tan(a) - bevel`` past the outline (``a``
    the light's angle from the wall normal, 50-60 degrees for a ceiling fixture 2 m
    above an outlet and 1.2-1.7 m out), so the bottom edge is seen at the shadow's
    lower edge; lights to the sides give small side shadows.  The refinement fits the
    outline moved by the band; the pose stays that of the model frame.  Each value is
    within +-``MAX_OUTLINE_BAND`` and leaves a positive width and height.

References: thesis sections 3.3 and 4.1.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..units import LENGTH_UNITS, parse_length

__all__ = ["ObjectModel", "InnerFeature", "model_path", "bundled_dir", "list_models",
           "MAX_OUTLINE_BAND"]

_PACKAGE = Path(__file__).resolve().parent.parent
_KNOWN_KEYS = {"name", "description", "units", "rectangle", "points", "edges", "appearance",
               "thickness", "bevel", "outline_band", "inner_features"}
_BAND_SIDES = ("top", "bottom", "left", "right", "sides")
_FEATURE_KINDS = ("rectangle", "circle", "duplex", "segment")
_POLARITIES = {"darker": -1, "brighter": 1, "either": 0}


#: Largest model coordinate or thickness, metres (a model is a wall fixture).
MAX_MODEL_EXTENT = 10.0

#: Largest |outline_band| value, metres: a rim or a shadow, not a second object.
MAX_OUTLINE_BAND = 0.05

#: ObjectModel.load cache: (resolved path, mtime, size) -> model
_LOADED: dict = {}
#: ObjectModel.load's name resolution: (name or path, working directory) -> (path,
#: resolved path); a file that no longer stats is resolved again
_RESOLVED: dict = {}


def bundled_dir(kind: str) -> Path:
    """Folder of bundled ``models`` or ``ontology`` files (installed or source tree)."""
    for candidate in (_PACKAGE / "_bundled" / kind, _PACKAGE.parent / kind):
        if candidate.is_dir():
            return candidate
    raise InputError(f"bundled folder {kind!r} not found next to the bpcsp package",
                     field="bundled")


def list_bundled(kind: str) -> list[str]:
    """Names of the bundled ``models`` or ``ontology`` files."""
    return sorted(p.stem for p in bundled_dir(kind).glob("*.yaml"))


def list_models() -> list[str]:
    return list_bundled("models")


def resolve_bundled(kind: str, name_or_path) -> Path:
    """A path to a YAML file, or the bundled file of that name in ``kind``."""
    p = Path(name_or_path)
    if p.suffix in (".yaml", ".yml") or p.exists():
        return p
    candidate = bundled_dir(kind) / f"{name_or_path}.yaml"
    if candidate.exists():
        return candidate
    what = "model" if kind == "models" else kind
    raise InputError(f"unknown {what} {str(name_or_path)!r}; bundled {kind}: "
                     f"{', '.join(list_bundled(kind))}", field=what)


def model_path(name_or_path) -> Path:
    """Resolve a bundled model name (``outlet_cover``) or a path to a YAML file."""
    return resolve_bundled("models", name_or_path)


@dataclass(frozen=True)
class InnerFeature:
    """A feature inside a model's outline (a socket, a screw, a toggle opening).

    Attributes
    ----------
    name : str
    kind : str
        ``rectangle``, ``circle``, ``duplex`` or ``segment``.
    centre : (float, float)
        (y, z) on the front face (model x = 0), metres.
    size : (float, float)
        (width along Y, height along Z), metres; a circle's diameter twice.
    polarity : int
        -1 the inside is darker than its surround, +1 brighter, 0 either.
    """

    name: str
    kind: str
    centre: tuple
    size: tuple
    polarity: int


def _inner_features(raw, unit, source) -> tuple:
    if raw is None:
        return ()
    if not isinstance(raw, list):
        raise InputError("expected a list of {name, kind, centre, size, polarity}",
                         source=source, field="inner_features")
    out = []
    for i, f in enumerate(raw):
        where = f"inner_features[{i}]"
        if not isinstance(f, dict):
            raise InputError(f"expected a mapping, got {f!r}", source=source, field=where)
        bad = set(f) - {"name", "kind", "centre", "size", "polarity"}
        if bad:
            raise InputError(f"unknown key(s) {', '.join(sorted(bad))}; expected name, kind, "
                             "centre, size, polarity", source=source,
                             field=f"{where}.{sorted(bad)[0]}")
        kind = f.get("kind")
        if kind not in _FEATURE_KINDS:
            raise InputError(f"expected one of {', '.join(_FEATURE_KINDS)}, got {kind!r}",
                             source=source, field=f"{where}.kind")
        pol = f.get("polarity", "either")
        if pol not in _POLARITIES:
            raise InputError(f"expected one of {', '.join(_POLARITIES)}, got {pol!r}",
                             source=source, field=f"{where}.polarity")
        vals = {}
        for key in ("centre", "size"):
            v = f.get(key)
            if key == "size" and kind == "circle" and not isinstance(v, (list, tuple)):
                v = [v, v]
            if not isinstance(v, (list, tuple)) or len(v) != 2:
                raise InputError(f"expected [y, z], got {v!r}", source=source,
                                 field=f"{where}.{key}")
            vals[key] = tuple(parse_length(c, default_unit=unit, source=source,
                                           field=f"{where}.{key}") for c in v)
        if kind != "segment" and min(vals["size"]) <= 0:
            raise InputError(f"expected a positive size, got {vals['size']}", source=source,
                             field=f"{where}.size")
        if kind == "segment" and max(abs(c) for c in vals["size"]) <= 0:
            raise InputError("a segment needs a non-zero size (its extent)", source=source,
                             field=f"{where}.size")
        if kind == "duplex" and vals["size"][1] > vals["size"][0]:
            raise InputError("a duplex face's flats (size[1]) must not exceed its diameter "
                             "(size[0])", source=source, field=f"{where}.size")
        out.append(InnerFeature(name=str(f.get("name", f"feature_{i}")), kind=kind,
                                centre=vals["centre"], size=vals["size"],
                                polarity=_POLARITIES[pol]))
    return tuple(out)


def _outline_band(raw, has_rect, unit, source):
    """The ``outline_band`` mapping as per-edge offsets (top, right, bottom, left: the
    rectangle's edge order), or None."""
    if raw is None:
        return None
    if not has_rect:
        raise InputError("outline_band is declared per side of a 'rectangle' model",
                         source=source, field="outline_band")
    if not isinstance(raw, dict) or not raw:
        raise InputError(f"expected a mapping of {', '.join(_BAND_SIDES)} to lengths, got "
                         f"{raw!r}", source=source, field="outline_band")
    bad = sorted(set(map(str, raw)) - set(_BAND_SIDES))
    if bad:
        raise InputError(f"unknown side(s) {', '.join(bad)}; expected "
                         f"{', '.join(_BAND_SIDES)}", source=source,
                         field=f"outline_band.{bad[0]}")
    if "sides" in raw and ({"left", "right"} & set(raw)):
        raise InputError("give 'sides' or 'left'/'right', not both", source=source,
                         field="outline_band.sides")
    val = {k: parse_length(v, default_unit=unit or "m", source=source,
                           field=f"outline_band.{k}") for k, v in raw.items()}
    for k, v in val.items():
        if abs(v) > MAX_OUTLINE_BAND:
            raise InputError(f"expected an offset within +-{MAX_OUTLINE_BAND * 1000:g} mm, "
                             f"got {v * 1000:g} mm", source=source, field=f"outline_band.{k}")
    side = val.get("sides", 0.0)
    return np.array([val.get("top", 0.0), val.get("right", side), val.get("bottom", 0.0),
                     val.get("left", side)])


def _offset_outline(pts, edges, band, source) -> np.ndarray:
    """Points of a rectangle-like outline moved so that each edge moves ``band[e]``
    outward in the model's (y, z) plane: each point moves by the offsets of the edges
    that meet there (edges along Y move it in Z and vice versa)."""
    out = pts.copy()
    centre = pts.mean(0)
    for e, (i, j) in enumerate(edges):
        d = pts[j, 1:] - pts[i, 1:]
        n = np.array([-d[1], d[0]]) / np.linalg.norm(d)
        if np.dot(0.5 * (pts[i, 1:] + pts[j, 1:]) - centre[1:], n) < 0:
            n = -n
        out[[i, j], 1:] += band[e] * n
    if np.ptp(out[:, 1]) <= 0 or np.ptp(out[:, 2]) <= 0 or \
            np.any(np.sign(out[:, 1:] - centre[1:]) != np.sign(pts[:, 1:] - centre[1:])):
        raise InputError("outline_band leaves no outline (inward offsets of half the "
                         "width or height)", source=source, field="outline_band")
    return out


@dataclass(frozen=True, eq=False)
class ObjectModel:
    """A rigid object: named 3-D points (metres, model frame) and edges between them.

    Attributes
    ----------
    name : str
    points : (P, 3) ndarray
        Model points in the model frame, metres.
    point_names : tuple of str
    edges : (E, 2) ndarray of int
        Point index pairs.
    thickness : float
        How far the front face stands out of its wall, metres (0 if flat).
    bevel : float
        Width of the rim between the outline at the wall and the flat front face,
        metres (0: none declared).
    outline_band : (E,) ndarray or None
        Per edge, how far outside it (in the model's plane, metres) the camera sees it;
        None when not declared.
    outline_points : (P, 3) ndarray
        The points moved by ``outline_band`` (``points`` itself when there is none):
        the outline the refinement fits.
    appearance : dict
        Free-form rendering hints (colours, sockets); the engine never reads it.
    inner_features : tuple of InnerFeature
        Features inside the outline, for verification after the fit (may be empty).
    """

    name: str
    points: np.ndarray
    point_names: tuple[str, ...]
    edges: np.ndarray
    thickness: float = 0.0
    appearance: dict = field(default_factory=dict)
    source: str | None = None
    description: str = ""
    inner_features: tuple = ()
    bevel: float = 0.0
    outline_band: np.ndarray | None = None
    outline_points: np.ndarray = field(init=False, repr=False)

    def __post_init__(self):
        pts = np.array(self.points, dtype=float)
        edges = np.array(self.edges, dtype=int).reshape(-1, 2)
        src = self.source
        if pts.ndim != 2 or pts.shape[1] != 3 or len(pts) < 2:
            raise InputError(f"expected at least 2 points of 3 coordinates, got {pts.shape}",
                             source=src, field="points")
        if not np.all(np.isfinite(pts)) or np.abs(pts).max() > MAX_MODEL_EXTENT:
            raise InputError(f"absurd size: a point {np.abs(pts).max():g} m from the origin (the "
                             f"limit is {MAX_MODEL_EXTENT:g} m)", source=src, field="points")
        if not 0.0 <= self.thickness <= MAX_MODEL_EXTENT:
            raise InputError(f"expected a thickness from 0 to {MAX_MODEL_EXTENT:g} m, got "
                             f"{self.thickness:g} m", source=src, field="thickness")
        if len(edges) == 0:
            raise InputError("a model needs at least one edge", source=src, field="edges")
        if edges.min() < 0 or edges.max() >= len(pts):
            raise InputError(f"edge point index out of range 0..{len(pts) - 1}: "
                             f"{edges[(edges < 0) | (edges >= len(pts))][0]}",
                             source=src, field="edges")
        if np.any(edges[:, 0] == edges[:, 1]):
            raise InputError("an edge joins a point to itself", source=src, field="edges")
        lengths = np.linalg.norm(pts[edges[:, 1]] - pts[edges[:, 0]], axis=1)
        if np.any(lengths < 1e-6):
            raise InputError("an edge has zero length (two points coincide)", source=src,
                             field="edges")
        centred = pts - pts.mean(0)
        if np.linalg.matrix_rank(centred, tol=1e-6) < 2:
            raise InputError("degenerate shape: all points lie on one line (zero area)",
                             source=src, field="points")
        if not 0.0 <= self.bevel <= MAX_MODEL_EXTENT:
            raise InputError(f"expected a bevel from 0 to {MAX_MODEL_EXTENT:g} m, got "
                             f"{self.bevel:g} m", source=src, field="bevel")
        if self.bevel > 0 and (self.thickness <= 0 or
                               not np.allclose(pts[:, 0], -self.thickness, atol=1e-9)):
            raise InputError("a bevel needs a thickness and the outline at the wall "
                             "(rectangle at: back, or points at x = -thickness)",
                             source=src, field="bevel")
        if self.bevel > 0 and 2 * self.bevel >= min(np.ptp(pts[:, 1]), np.ptp(pts[:, 2])):
            raise InputError(f"a bevel of {self.bevel:g} m leaves no flat front face "
                             f"({np.ptp(pts[:, 1]):g} m x {np.ptp(pts[:, 2]):g} m)",
                             source=src, field="bevel")
        for name, val in (("points", pts), ("edges", edges)):
            val.setflags(write=False)
            object.__setattr__(self, name, val)
        object.__setattr__(self, "point_names", tuple(self.point_names))
        band, outline = self.outline_band, pts
        if band is not None:
            band = np.array(band, dtype=float).reshape(-1)
            if len(band) != len(edges) or not np.all(np.isfinite(band)) or \
                    np.abs(band).max() > MAX_OUTLINE_BAND:
                raise InputError(f"expected {len(edges)} offsets within "
                                 f"+-{MAX_OUTLINE_BAND:g} m, got {band}", source=src,
                                 field="outline_band")
            outline = _offset_outline(pts, edges, band, src)
            band.setflags(write=False)
            outline.setflags(write=False)
            object.__setattr__(self, "outline_band", band)
        object.__setattr__(self, "outline_points", outline)

    # loading ------------------------------------------------------------------
    @classmethod
    def load(cls, name_or_path) -> "ObjectModel":
        """Load a bundled model by name or a model YAML file by path."""
        # a name's file and its resolved path, once per name and working directory (a
        # frame loads its model twice: resolving it took 3 stats and a resolve, ~0.1 ms);
        # its version (mtime, size) is still read on every call
        where = (str(name_or_path), os.getcwd()) if isinstance(name_or_path, (str, Path)) \
            else None
        found = _RESOLVED.get(where) if where else None
        if found is None:
            path = model_path(name_or_path)
            found = (path, None)
        path, real = found
        try:
            st = path.stat()
            if real is None:
                real = str(path.resolve())
                if where:
                    if len(_RESOLVED) > 256:
                        _RESOLVED.clear()
                    _RESOLVED[where] = (path, real)
            key = (real, st.st_mtime_ns, st.st_size)
        except OSError:
            key = None
            _RESOLVED.pop(where, None)
        hit = _LOADED.get(key) if key else None
        if hit is not None and isinstance(hit, cls):
            return hit                   # models are immutable: one parse per file version
        from ..io import load_yaml

        model = cls.from_dict(load_yaml(path, "model"), source=str(path))
        if key:
            if len(_LOADED) > 256:
                _LOADED.clear()
            _LOADED[key] = model
        return model

    @classmethod
    def from_dict(cls, data: dict, *, source: str | None = None) -> "ObjectModel":
        unknown = {str(k) for k in data} - _KNOWN_KEYS
        if unknown:
            raise InputError(f"unknown key(s) {', '.join(sorted(unknown))}; expected "
                             f"{', '.join(sorted(_KNOWN_KEYS))}", source=source,
                             field=sorted(unknown)[0])
        name = data.get("name") or (Path(source).stem if source else None)
        if not isinstance(name, str) or not name:
            raise InputError("expected a non-empty string", source=source, field="name")
        unit = data.get("units")
        if unit is not None and (not isinstance(unit, str) or unit not in LENGTH_UNITS):
            raise InputError(f"unknown unit {unit!r}; expected one of {', '.join(LENGTH_UNITS)}",
                             source=source, field="units")
        has_rect, has_pts = "rectangle" in data, "points" in data
        if has_rect == has_pts:
            raise InputError("give exactly one of 'rectangle' or 'points'", source=source,
                             field="rectangle" if has_rect else "points")
        if has_rect:
            rect = data["rectangle"]
            if not isinstance(rect, dict) or not {"width", "height"} <= set(rect) or \
                    set(rect) - {"width", "height", "at"}:
                raise InputError("expected {width: <length>, height: <length>, at: front|back}",
                                 source=source, field="rectangle")
            at = rect.get("at", "front")
            if at not in ("front", "back"):
                raise InputError(f"expected 'front' or 'back', got {at!r}", source=source,
                                 field="rectangle.at")
            w = parse_length(rect["width"], default_unit=unit, source=source,
                             field="rectangle.width")
            h = parse_length(rect["height"], default_unit=unit, source=source,
                             field="rectangle.height")
            if w <= 0 or h <= 0:
                raise InputError(f"degenerate shape: width and height must be positive, got "
                                 f"{w:g} m x {h:g} m (zero area)", source=source,
                                 field="rectangle")
            names = ("top_left", "top_right", "bottom_right", "bottom_left")
            # seen from the room (looking along -X), the viewer's right is +Y
            # "back": the outline where the object meets its wall, `thickness` behind
            # the front face (what a plate's nominal size measures)
            x0 = -parse_length(data.get("thickness", 0.0), default_unit=unit or "m",
                               source=source, field="thickness") if at == "back" else 0.0
            pts = np.array([[x0, -w / 2, h / 2], [x0, w / 2, h / 2],
                            [x0, w / 2, -h / 2], [x0, -w / 2, -h / 2]])
            edges = np.array([[0, 1], [1, 2], [2, 3], [3, 0]])
            if "edges" in data:
                raise InputError("'edges' is implied by 'rectangle'", source=source,
                                 field="edges")
        else:
            raw = data["points"]
            if isinstance(raw, dict):
                names = tuple(str(k) for k in raw)
                values = list(raw.values())
            elif isinstance(raw, list):
                names = tuple(f"p{i}" for i in range(len(raw)))
                values = raw
            else:
                raise InputError("expected a mapping name: [x, y, z] or a list",
                                 source=source, field="points")
            pts = []
            for n, v in zip(names, values):
                if not isinstance(v, (list, tuple)) or len(v) != 3:
                    raise InputError(f"expected [x, y, z], got {v!r}", source=source,
                                     field=f"points.{n}")
                pts.append([parse_length(c, default_unit=unit, source=source,
                                         field=f"points.{n}") for c in v])
            pts = np.array(pts)
            if "edges" not in data:
                raise InputError("missing key", source=source, field="edges")
            edges = []
            if not isinstance(data["edges"] or [], list):
                raise InputError("expected a list of point pairs", source=source, field="edges")
            for i, e in enumerate(data["edges"] or []):
                if not isinstance(e, (list, tuple)) or len(e) != 2:
                    raise InputError(f"expected a pair of points, got {e!r}", source=source,
                                     field=f"edges[{i}]")
                pair = []
                for end in e:
                    if isinstance(end, str):
                        if end not in names:
                            raise InputError(f"unknown point {end!r}; points: "
                                             f"{', '.join(names)}", source=source,
                                             field=f"edges[{i}]")
                        pair.append(names.index(end))
                    elif isinstance(end, int) and not isinstance(end, bool):
                        if not 0 <= end < len(pts):
                            raise InputError(f"point index {end} out of range 0..{len(pts) - 1}",
                                             source=source, field=f"edges[{i}]")
                        pair.append(end)
                    else:
                        raise InputError(f"expected a point name or index, got {end!r}",
                                         source=source, field=f"edges[{i}]")
                edges.append(pair)
            edges = np.array(edges, dtype=int).reshape(-1, 2)
        thickness = parse_length(data.get("thickness", 0.0), default_unit=unit or "m",
                                 source=source, field="thickness")
        bevel = parse_length(data.get("bevel", 0.0), default_unit=unit or "m",
                             source=source, field="bevel")
        band = _outline_band(data.get("outline_band"), has_rect, unit, source)
        appearance = data.get("appearance") or {}
        if not isinstance(appearance, dict):
            raise InputError("expected a mapping", source=source, field="appearance")
        return cls(name=name, points=pts, point_names=names, edges=edges, thickness=thickness,
                   appearance=appearance, source=source,
                   description=str(data.get("description", "")),
                   inner_features=_inner_features(data.get("inner_features"), unit, source),
                   bevel=bevel, outline_band=band)

    # derived ------------------------------------------------------------------
    @property
    def edge_lengths(self) -> np.ndarray:
        return np.linalg.norm(self.points[self.edges[:, 1]] - self.points[self.edges[:, 0]],
                              axis=1)

    @property
    def size(self) -> np.ndarray:
        """Extent (dx, dy, dz) of the points, metres."""
        return self.points.max(0) - self.points.min(0)

    @property
    def radius(self) -> float:
        return float(np.linalg.norm(self.points, axis=1).max())

    def __repr__(self) -> str:
        dy, dz = self.size[1:] / 0.0254
        return (f"ObjectModel({self.name!r}, {len(self.points)} points, {len(self.edges)} edges, "
                f"{dy:.2f} in x {dz:.2f} in)")
