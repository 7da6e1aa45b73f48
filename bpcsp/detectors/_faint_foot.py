"""The faint foot below a baseboard's top (issue 13 item 2, walls6).

A baseboard painted like the wall (``wall-samecolour``) or a white one on a light floor
(``wall-darkwall``) shows its *top* as the strongest floor-parallel line of the wall: the
wall's paint above it, the baseboard's lit top face a bright ridge on it.  Its *foot* --
baseboard above, floor below -- may be a step of a few gray levels only, below the
line search's noise threshold at every sample, so the only candidate sensed is the top
and a wall bound on it stands ``rho h / (H - h)`` (30-60 cm) behind the true one.

Seen along its whole run, though, such a step is far above the noise: this module
averages the smoothed intensity along floor lines parallel to a boundary-only candidate
``c`` where its baseboard's foot would be (``rho (H - h) / H`` for h from
``min_baseboard_height`` to ``max_baseboard_height``, every pixel in the image),
in ``n_segments`` pieces of the run, and takes the strongest step across them.  It is
the foot when

0. ``c`` has a baseboard's cap: its lit top face, a bright line brighter than both the
   wall above and the face below by ``min_cap`` (a bare wall's foot is a step);
1. the step is seen in (nearly) every piece, with one sign (``min_agree``), and the
   mean step is ``min_step`` gray levels and ``min_z`` times its standard error;
2. the face between the step and ``c`` is a vertical plane, not floor: the intensity's
   variation *along* the lines there (the floor's receding seams, its mottling) is at
   most ``max_face_texture`` of the floor's just below the step (a floor seam in front
   of a true wall foot has floor on both sides and fails this);
3. the face is uniform across the lines too: no other step between it and ``c`` as
   strong as ``face_step_ratio`` of the foot's (a band of floor with its own seams).

The caller (:func:`bpcsp.detectors.wall._bound_or_fail`) verifies the foot as a
hypothesis with ``c`` as its baseboard top (:func:`._wall_verdicts._as_foot`, at the
threshold this test measured) and binds it instead of ``c``.  One remap per frame
(only for a boundary-only best seen within ``max_oblique_deg`` of square): about 2.8 ms
a call (docs/wall_evidence.md).
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from ..errors import InputError, require_number

__all__ = ["FaintFootParams", "faint_foot", "faint_foot_candidate"]


@dataclass(frozen=True)
class FaintFootParams:
    """Parameters of the faint-foot test (gray levels, pixels, degrees, fractions).

    Attributes
    ----------
    enabled : bool
        Run the test (True).
    max_oblique_deg : float
        Only planes seen within this of square (70; edge-on, :mod:`._edge_foot`).
    n_segments : int
        Pieces of the run the step must be seen in (8).
    min_agree : float
        Fraction of the pieces with the step's sign (0.85).
    min_step : float
        The mean step, gray levels (1.5).
    min_z : float
        The mean step over its standard error across the pieces (4).
    max_face_texture : float
        The face's variation along the lines over the floor's below the step (1.0).
    face_step_ratio : float
        A step on the face as strong as this fraction of the foot's is floor (0.6).
    step_px : float
        Half-width of the step's two sides in the image (2.5 px).
    min_px : float
        The foot at least this far from ``c`` in the image (6 px: c's own edge).
    min_prominence : float
        The step less the step 2 ``step_px`` either side of it (the floor's shading
        ramp), as a fraction of the step (0.5).
    cap_px : float
        The cap's peak is looked for up to half this above ``c`` (the line sensed may
        be its lower flank), and the rows of the wall above it and of the face below it
        that it is compared with reach this far from it (10 px).
    row_px, sample_px : float
        The primed lines' spacing in the image (0.5 px) and their samples' along them
        (6 px, at most 160 per line).
    min_cap : float
        ``c``'s bright cap above both, gray levels (7; 0: not required).  On the
        tuning sets (walls seeds 5, 21, 49) the tops whose faint foot was the true one
        had 8-19 (one 0.6, lost), the true bare-wall feet with a floor step below
        them -14 to 3, one 6.5 (a chroma channel's).
    """

    enabled: bool = True
    max_oblique_deg: float = 70.0
    n_segments: int = 8
    min_agree: float = 0.85
    min_step: float = 1.5
    min_z: float = 4.0
    max_face_texture: float = 1.0
    face_step_ratio: float = 0.6
    step_px: float = 2.5
    min_px: float = 6.0
    min_prominence: float = 0.5
    cap_px: float = 10.0
    row_px: float = 0.5
    sample_px: float = 6.0
    min_cap: float = 7.0

    def __post_init__(self):
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name == "enabled":
                if not isinstance(v, bool):
                    raise InputError(f"expected true or false, got {v!r:.40}", field=f.name)
                continue
            require_number(v, f.name, allow_zero=f.name == "min_cap")
        if int(self.n_segments) != self.n_segments or self.n_segments < 3:
            raise InputError(f"expected an integer >= 3, got {self.n_segments!r:.40}",
                             field="n_segments")
        for name in ("min_agree", "max_face_texture", "face_step_ratio", "min_prominence"):
            if getattr(self, name) > 1:
                raise InputError(f"expected a fraction <= 1, got {getattr(self, name)!r:.40}",
                                 field=name)


def _profile(inten: np.ndarray, n_seg: int):
    """Per-piece mean profiles (K, n_seg) of intensities (K rows, J samples), the
    along-line variation per row (K,)."""
    J = inten.shape[1]
    edges = np.linspace(0, J, n_seg + 1).astype(int)
    seg = np.stack([inten[:, a:b].mean(1) for a, b in zip(edges[:-1], edges[1:])], 1)
    rough = np.abs(np.diff(inten, axis=1)).mean(1)
    return seg, rough


def faint_foot(h_grid: np.ndarray, px: np.ndarray, inten: np.ndarray,
               fp: FaintFootParams, h_lo: float, h_hi: float) -> dict:
    """The faint-foot measurement on sampled intensities.

    ``h_grid`` (K,): the baseboard heights of the primed foot lines, increasing (the
    first few negative: rows above the candidate, for its cap; 0 the candidate itself);
    ``px`` (K,): their image offsets from the candidate (pixels, increasing); ``inten`` (K, J): the smoothed intensity along each, at the
    same J points along the run.  Returns a dict with ``h`` (NaN when no foot),
    ``step``, ``z``, ``agree``, ``face_texture``, ``cap`` (the candidate's bright cap
    over the wall above and the face below, gray levels), ``k`` (the foot's row in
    ``h_grid``), ``prominence`` (the step less its shading ramp) and ``why`` (the failed
    test or "")."""
    out = dict(h=float("nan"), step=0.0, z=0.0, agree=0.0, face_texture=float("nan"),
               why="")
    K, J = inten.shape
    if K < 5 or J < 4 * fp.n_segments:
        out["why"] = "too few samples"
        return out
    seg, rough = _profile(inten, int(fp.n_segments))
    m = seg.mean(1)
    # c's cap: a baseboard's top face, lit from above, is a bright line between the
    # wall above and the face below (a bare wall's foot is a step: wall | floor)
    # (the line sensed may be the cap's lower flank: its peak up to cap_px / 2 above)
    at = np.flatnonzero((px >= -0.5 * fp.cap_px) & (px <= fp.step_px))
    cap = float("nan")
    if at.size:
        kp = int(at[np.argmax(m[at])])
        above = (px <= px[kp] - fp.min_px) & (px >= px[kp] - fp.cap_px)
        below = (px >= px[kp] + fp.min_px) & (px <= px[kp] + fp.cap_px)
        if above.any() and below.any():
            cap = float(min(m[kp] - m[above].mean(), m[kp] - m[below].mean()))
    out["cap"] = cap
    # the step at each row: mean over the w rows (step_px) beyond it minus the mean
    # over the w rows before it (the rows are evenly spaced), from cumulative sums
    w = max(2, int(np.ceil(fp.step_px / max(float(px[1] - px[0]), 1e-9) - 1e-9)))
    D = np.full(K, np.nan)
    Dseg = np.full((K, seg.shape[1]), np.nan)
    if K > 2 * w:
        cs = np.vstack([np.zeros((1, seg.shape[1])), np.cumsum(seg, 0)])
        k = np.arange(w, K - w)
        Dseg[k] = ((cs[k + w + 1] - cs[k + 1]) - (cs[k] - cs[k - w])) / w
        D[k] = Dseg[k].mean(1)
    ok = np.isfinite(D) & (h_grid >= h_lo) & (h_grid <= h_hi) & (px >= fp.min_px)
    if not ok.any():
        out["why"] = "no foot line in view"
        return out
    k = int(np.flatnonzero(ok)[np.argmax(np.abs(D[ok]))])
    step = float(D[k])
    se = float(np.std(Dseg[k], ddof=1) / np.sqrt(Dseg.shape[1])) + 1e-6
    agree = float(np.mean(np.sign(Dseg[k]) == np.sign(step)))
    # a step, not the floor's shading ramp (which gives every row the same small D):
    # the step over the rows 2 step_px either side of it, in its sign
    sg = np.sign(step)
    side = [sg * D[j] for j in (np.argmin(np.abs(px - (px[k] - 2 * fp.step_px))),
                                np.argmin(np.abs(px - (px[k] + 2 * fp.step_px))))
            if np.isfinite(D[j])]
    prom = abs(step) - max(side + [0.0])
    out.update(step=step, z=abs(step) / se, agree=agree, k=k, prominence=float(prom))
    if fp.min_cap > 0 and not cap >= fp.min_cap:
        out["why"] = "no baseboard cap on the line"
        return out
    if abs(step) < fp.min_step or out["z"] < fp.min_z or agree < fp.min_agree or \
            prom < fp.min_prominence * abs(step):
        out["why"] = "no step seen along the run"
        return out
    # the face: rows between c's own edge and the step; the floor: as many px below it
    face = (px >= fp.min_px) & (px <= px[k] - fp.step_px)
    floor = (px >= px[k] + fp.step_px) & (px <= px[k] + fp.step_px + max(px[k] - fp.min_px, 4.0))
    if face.sum() < 2 or floor.sum() < 2:
        out["why"] = "no face seen"
        return out
    ft = float(rough[face].mean() / max(rough[floor].mean(), 1e-6))
    out["face_texture"] = ft
    if ft > fp.max_face_texture:
        out["why"] = "the face has the floor's texture"
        return out
    inner = face & (px >= fp.min_px + fp.step_px) & (px <= px[k] - 2 * fp.step_px) & \
        np.isfinite(D)
    if inner.any() and float(np.abs(D[inner]).max()) >= fp.face_step_ratio * abs(step):
        out["why"] = "another step on the face"
        return out
    out["h"] = float(h_grid[k])
    return out


def sample_foot_lines(view, band, c, p, fp: FaintFootParams, *, cut_rows: bool = False):
    """(h_grid, px, inten) of :func:`faint_foot` for candidate ``c`` (a dict with
    ``phi, rho, bottom``): the floor lines where the foot of a baseboard whose top is
    ``c`` would lie, every ``row_px`` in the image from ``c`` to the highest baseboard
    (+3 cm), sampled every ``sample_px`` along c's run in one remap; None when out of
    view.  Every column with a row out of view is dropped; with ``cut_rows`` (the
    baseboard-face test: a tall baseboard near the camera, its foot below the image's
    bottom) the rows are cut instead at the last one seen over at least
    ``4 n_segments`` columns, None when even the rows down to ``min_baseboard_height``
    + 2 cm are not seen so."""
    from ._wall_view import _image_offsets, _line_points

    H = float(view.C[2])
    h_max = min(p.max_baseboard_height + 0.03, 0.9 * H)
    if not h_max > p.min_baseboard_height:
        return None
    # (from above c: rows of the wall above it, for its cap -- the cap's peak up to
    # cap_px / 2 above c and the wall cap_px above that: 1.5 cap_px)
    hc = np.concatenate([np.linspace(-h_max, 0.0, 32, endpoint=False),
                         np.linspace(0.0, h_max, 64)])
    rc = c["rho"] * (H - hc) / H
    off = _image_offsets(view, c, rc)
    if not np.isfinite(off).all():
        return None
    pxc = (off - off[32]) * np.sign(off[-1] - off[32])
    if not np.all(np.diff(pxc) > 0):
        return None
    px = np.arange(max(-1.5 * fp.cap_px, pxc[0]), pxc[-1], fp.row_px)
    h_grid = np.interp(px, pxc, hc)
    rs = c["rho"] * (H - h_grid) / H
    b = c["bottom"]
    s0, s1 = sorted((b["s0"], b["s1"]))
    ends = view.project(_line_points(view, c["phi"], c["rho"], np.array([s0, s1]), 0.0))
    if not np.isfinite(ends).all():
        return None
    n = int(np.clip(np.hypot(*(ends[1] - ends[0])) / fp.sample_px, 0, 160))
    if n < 4 * fp.n_segments:
        return None
    s = np.linspace(s0, s1, n)
    uv = view.project(_line_points(view, c["phi"], rs[:, None], s[None, :], 0.0))
    cam = view.camera
    inside = np.isfinite(uv).all(2) & (uv[..., 0] >= 1) & (uv[..., 0] <= cam.width - 2) & \
        (uv[..., 1] >= band.y0 + 1) & (uv[..., 1] <= band.y1 - 2)
    need = 4 * fp.n_segments
    if cut_rows:
        seen = np.logical_and.accumulate(inside, axis=0)       # rows 0..k all in view
        ok = np.flatnonzero(seen.sum(1) >= need)
        if not ok.size or h_grid[ok[-1]] < p.min_baseboard_height + 0.02:
            return None
        k = int(ok[-1]) + 1
        cols = seen[k - 1]
    else:
        k = len(h_grid)
        cols = inside.all(0)
        if cols.sum() < need:
            return None
    uv = np.where(np.isfinite(uv), uv, 0.0)[:k, cols]
    return h_grid[:k], px[:k], np.asarray(band.intensity(uv), float)


def faint_foot_candidate(view, band, thr, best, p):
    """The foot below boundary-only candidate ``best`` when ``best`` is its baseboard's
    top and the foot is too faint for the line search (see the module), as a verified
    candidate dict (its ``top`` ``best``'s line, its own sensing threshold ``thr``), or
    None.  ``best["faint_foot"]`` keeps the measurement."""
    from . import _wall_order as _ord
    from ._wall_boundary import _run_holds, _sense_bottoms
    from ._wall_verdicts import _as_foot

    fp = p.faint
    if not fp.enabled or best.get("top") is not None or \
            _ord.oblique_deg(view, best) > fp.max_oblique_deg:
        return None
    smp = sample_foot_lines(view, band, best, p, fp)
    if smp is None:
        return None
    m = faint_foot(*smp, fp, p.min_baseboard_height, p.max_baseboard_height)
    best["faint_foot"] = m
    if not np.isfinite(m["h"]):
        return None
    H = float(view.C[2])
    rho_f = best["rho"] * (H - m["h"]) / H
    thr_f = max(0.5 * p.min_gradient, 0.15 * abs(m["step"]))
    o = _sense_bottoms(view, band, thr_f, [(best["phi"], rho_f, 0.0)], p)[0]
    if o is None or not _run_holds(o, p) or o["n_sup"] < 0.5 * best["bottom"]["n_sup"]:
        m["why"] = "the foot is not supported along the run"
        return None
    foot = dict(phi=best["phi"], rho=float(rho_f), bottom=o, foot=False)
    if not _as_foot(view, band, thr, foot, p):
        m["why"] = "no baseboard top above the foot"
        return None
    foot["thr"] = thr_f
    foot["confidence"] = best["confidence"]
    foot["reason"] = "boundary + baseboard"
    foot["terms"]["faint_foot_step"] = float(m["step"])
    foot["terms"]["faint_foot_h"] = float(m["h"])
    return foot
