"""3-D object models (named points and edges) loaded from ``models/*.yaml``.

Model frame (DESIGN.md section 2): origin at the centre of the front face, X the
outward normal (into the room), Z up, Y = Z x X.  A viewer in the room looks along
-X, so +Y points to the viewer's right.  Named corners (``top_left`` ...) are as seen
from the room.

A model YAML file::

    name: outlet_cover
    units: in                         # unit of bare numbers (optional)
    rectangle: {width: 3 in, height: 4.75 in, at: back}   # at: front (default) | back
    # or explicit points and edges:
    # points: {top_left: [0, -1.5, 2.375], ...}
    # edges: [[top_left, top_right], ...]   # names or 0-based indices
    appearance: {...}                 # free-form, used by the renderer only

References: thesis sections 3.3 and 4.1.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..units import LENGTH_UNITS, parse_length

__all__ = ["ObjectModel", "model_path", "bundled_dir", "list_models"]

_PACKAGE = Path(__file__).resolve().parent.parent
_KNOWN_KEYS = {"name", "description", "units", "rectangle", "points", "edges", "appearance",
               "thickness"}


#: ObjectModel.load cache: (resolved path, mtime, size) -> model
_LOADED: dict = {}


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
    appearance : dict
        Free-form rendering hints (colours, sockets); the engine never reads it.
    """

    name: str
    points: np.ndarray
    point_names: tuple[str, ...]
    edges: np.ndarray
    thickness: float = 0.0
    appearance: dict = field(default_factory=dict)
    source: str | None = None
    description: str = ""

    def __post_init__(self):
        pts = np.array(self.points, dtype=float)
        edges = np.array(self.edges, dtype=int).reshape(-1, 2)
        src = self.source
        if pts.ndim != 2 or pts.shape[1] != 3 or len(pts) < 2:
            raise InputError(f"expected at least 2 points of 3 coordinates, got {pts.shape}",
                             source=src, field="points")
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
        for name, val in (("points", pts), ("edges", edges)):
            val.setflags(write=False)
            object.__setattr__(self, name, val)
        object.__setattr__(self, "point_names", tuple(self.point_names))

    # loading ------------------------------------------------------------------
    @classmethod
    def load(cls, name_or_path) -> "ObjectModel":
        """Load a bundled model by name or a model YAML file by path."""
        path = model_path(name_or_path)
        try:
            st = path.stat()
            key = (str(path.resolve()), st.st_mtime_ns, st.st_size)
        except OSError:
            key = None
        hit = _LOADED.get(key) if key else None
        if hit is not None and isinstance(hit, cls):
            return hit                   # models are immutable: one parse per file version
        from ..io import load_yaml

        model = cls.from_dict(load_yaml(path), source=str(path))
        if key:
            if len(_LOADED) > 256:
                _LOADED.clear()
            _LOADED[key] = model
        return model

    @classmethod
    def from_dict(cls, data: dict, *, source: str | None = None) -> "ObjectModel":
        unknown = set(data) - _KNOWN_KEYS
        if unknown:
            raise InputError(f"unknown key(s) {', '.join(sorted(unknown))}; expected "
                             f"{', '.join(sorted(_KNOWN_KEYS))}", source=source,
                             field=sorted(unknown)[0])
        name = data.get("name") or (Path(source).stem if source else None)
        if not isinstance(name, str) or not name:
            raise InputError("expected a non-empty string", source=source, field="name")
        unit = data.get("units")
        if unit is not None and unit not in LENGTH_UNITS:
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
        appearance = data.get("appearance") or {}
        if not isinstance(appearance, dict):
            raise InputError("expected a mapping", source=source, field="appearance")
        return cls(name=name, points=pts, point_names=names, edges=edges, thickness=thickness,
                   appearance=appearance, source=source,
                   description=str(data.get("description", "")))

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
