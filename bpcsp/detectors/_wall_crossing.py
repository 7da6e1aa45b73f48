"""The floor's crossing lines behind a candidate: a wall hides them, a seam does not.

A wall standing on a floor line hides every floor point behind it.  Lines drawn on the
floor *across* the candidate (along its normal: a plank's end seam, a grout line, a
tile row's edge) are straight segments there, and their images run toward the vanishing
point of the candidate's normal.  On a wall's vertical plane the only straight lines
are horizontal (along the candidate) or vertical; a segment running toward the
normal's vanishing point would be an oblique line drawn on the wall.  So straight,
supported segments seen 3-35 cm *behind* the line, along the images of the floor's
crossing lines, are floor seen past the candidate: the candidate is a seam, a card's
or a board's edge, not a wall's foot.

This complements :func:`._wall_evidence.anisotropy`, which compares *gradient energy*
along those directions with that along directions 45° away and abstains where the
plane is seen more than 55° off square (paint, foreshortened along a wall seen
obliquely, is not isotropic in the image).  Here what counts is not energy but a
*segment*: ``min_run_m`` of floor (and ``min_run_px``) supported along one crossing
line's image, the gradient across it above the detector's noise threshold and within
``alignment_deg`` of its normal.  Foreshortened paint, sensor noise and a wood grain
running along the candidate give no such runs; the plank ends of a floor running to the
top of the frame, lined up across rows or staggered, do.  Samples where a vertical
line's image lies within ``min_vertical_deg`` of the crossing line's (a casing, a
plate's side) or the candidate's own direction within ``min_along_deg`` (its baseboard
top, a trim) are not read, and neither are samples within ``min_sep_px`` of the
candidate's own image (its blurred edge).

:func:`crossing_behind` returns the measurement (``cross_behind``: separate crossing
segments found, ``cross_cols``: the crossing lines that could be read) and
:func:`verdict` the reason to reject (``min_segments``).  Parameters:
:class:`CrossingParams`; :func:`bpcsp.detectors._wall_verdicts._crossing_verdict` calls them
(``WallParams.crossing_evidence``).
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import math

import numpy as np

from ..errors import InputError, require_number

__all__ = ["CrossingParams", "crossing_behind", "verdict", "TERMS"]

#: the measurements added to a hypothesis's terms and a rejection's record
TERMS = ("cross_behind", "cross_cols")


@dataclass(frozen=True)
class CrossingParams:
    """Parameters of the crossing-line evidence (metres, pixels, degrees).

    Attributes
    ----------
    near_m, far_m : float
        The floor behind the candidate that is read (0.03-0.35 m, as the occlusion
        evidence's near band: beyond it a wall's plane reaches up to its trim).
    step_px : float
        Crossing lines are primed this far apart in the image (1.5 px: a thin seam's
        blurred gradient is read by the nearest one within 0.75 px).
    min_run_px, min_run_m : float
        A crossing segment is supported over at least this many pixels (12) and this
        length of floor (0.05 m) along one crossing line.
    min_frac : float
        ... in a run whose samples are supported over this fraction (0.8).
    alignment_deg : float
        A sample supports the crossing line when its gradient is within this angle of
        the line's image normal (20°).
    min_vertical_deg, min_along_deg : float
        Samples where the crossing line's image is within these angles of a vertical
        line's (20°) or of a line along the candidate's (35°) are not read.
    min_sep_px : float
        Samples nearer than this to the candidate's own image are not read (4 px).
    merge_m : float
        Crossing lines nearer than this along the candidate are one segment (0.02 m).
    min_segments : int
        Separate crossing segments behind the candidate that reject it (1: a wall's
        plane has no straight line toward the vanishing point of its normal).
    min_cols : int
        Readable crossing lines below which the test abstains (16).
    noise_k : float
        A sample is supported when its gradient across the crossing line is at least
        this many times the frame's sensor noise (``fg.sensor``, the median gradient
        magnitude of Gaussian noise, about 1.18 sigma of one component), and at least
        the detector's ``min_gradient`` (3.0): primed where the floor's lines are
        predicted, a faint seam is read that a full-frame threshold set by the floor's
        texture (the detector's 5x median magnitude) misses; noise gives no
        ``min_run_px`` runs of it along one line.
    end_margin_m : float
        Crossing lines this near the ends of the candidate's seen run are not read
        (0.1 m): a bounded wall's end face stands on a floor line along its normal,
        and a corner's other wall on one as well.
    line_px : float
        The gradient is read up to this far either side of each sample along the
        crossing line's image normal (3 px).
    thin_line : bool
        A sample supports only when the gradient both rises and falls there (a thin
        line: a seam, grout, a plank's end; True).  A shadow's edge cast across a
        wall's baseboard is a one-sided step along the same image directions.
    """

    near_m: float = 0.03
    far_m: float = 0.35
    step_px: float = 1.5
    min_run_px: float = 12.0
    min_run_m: float = 0.05
    min_frac: float = 0.8
    alignment_deg: float = 20.0
    min_vertical_deg: float = 20.0
    min_along_deg: float = 35.0
    min_sep_px: float = 4.0
    merge_m: float = 0.02
    min_segments: int = 1
    min_cols: int = 16
    noise_k: float = 3.0
    end_margin_m: float = 0.1
    line_px: float = 3.0
    thin_line: bool = True

    def __post_init__(self):
        for f in fields(self):
            if f.name == "thin_line":
                if not isinstance(self.thin_line, bool):
                    raise InputError(f"expected true or false, got {self.thin_line!r}",
                                     field=f.name)
                continue
            require_number(getattr(self, f.name), f.name)


#: points nearer than this (m) in front of the camera are behind it (_wall_view._MIN_DEPTH)
_MIN_DEPTH = 1e-3
#: the grid, its masks and the thin-line test through the compiled kernels of
#: :mod:`._crossing_kernels` (pinhole cameras); False: the numpy reference (tests)
USE_KERNELS = True


class _Kernels:
    """The compiled kernels bound to one pinhole (numba imported on first use)."""

    def __init__(self, mod, view):
        self.thin_lines, self.crossing_grid = mod.thin_lines, mod.crossing_grid
        self.thin_support = mod.thin_support
        self.pin = np.array(view._pinhole, float)
        self.R = np.ascontiguousarray(view.R, dtype=float)


def _kernels(view):
    pin = getattr(view, "_pinhole", None)
    if not USE_KERNELS or pin is None:
        return None
    from . import _crossing_kernels
    return _Kernels(_crossing_kernels, view)


def _unit(d: np.ndarray) -> np.ndarray:
    with np.errstate(invalid="ignore", divide="ignore"):
        return d / np.hypot(d[..., 0], d[..., 1])[..., None]


def _cross2(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.abs(a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0])


def _thinned(uv: np.ndarray, step_px: float) -> list:
    """Indices of the image points ``uv`` (N, 2) kept walking along them: the first,
    then each at least ``step_px`` from the last kept (or where either is not finite).
    A sequential rule, so a loop -- on Python floats (``math.hypot``): with numpy
    calls per point it was half the wall detector's time on a long run."""
    xs, ys = uv[:, 0].tolist(), uv[:, 1].tolist()
    fin = np.isfinite(uv).all(1).tolist()
    keep = [0]
    ax, ay, af = xs[0], ys[0], fin[0]
    for i in range(1, len(xs)):
        bx, by, bf = xs[i], ys[i], fin[i]
        if not (af and bf) or math.hypot(bx - ax, by - ay) >= step_px:
            keep.append(i)
            ax, ay, af = bx, by, bf
    return keep


def crossing_behind(view, fg, phi: float, rho: float, s0: float, s1: float,
                    min_gradient: float, cp: "CrossingParams | None" = None) -> dict:
    """Straight segments along the floor's crossing lines seen 3-35 cm behind the
    candidate floor line (phi, rho) over its seen run [s0, s1].

    ``view`` is the detector's camera view (``c2``, ``project``), ``fg`` a gradient
    sampler (``sample(xy) -> (..., 2)`` in gray levels per pixel,
    :class:`._wall_evidence.FloorGradient`, with its ``sensor`` noise),
    ``min_gradient`` the detector's lowest gradient threshold.

    Returns ``cross_behind`` (separate supported crossing segments), ``cross_cols``
    (crossing lines with enough readable samples; NaN-free counts) and
    ``cross_s`` (their positions along the candidate, m)."""
    cp = cp or CrossingParams()
    out = dict(cross_behind=0, cross_cols=0, cross_s=[])
    n = np.array([np.cos(phi), np.sin(phi)])          # toward the camera
    u = np.array([-n[1], n[0]])
    foot0 = view.c2 - rho * n
    lo, hi = min(s0, s1), max(s0, s1)
    if hi - lo < 2 * cp.merge_m:
        return out
    cam = view.camera

    def proj(xy, z=0.0):
        q = np.zeros(xy.shape[:-1] + (3,))
        q[..., :2] = xy
        q[..., 2] = z
        return view.project(q)

    # crossing lines every 2 mm along the run, thinned to step_px apart in the image
    # (measured halfway into the band read)
    lo, hi = lo + cp.end_margin_m, hi - cp.end_margin_m
    if hi - lo < 2 * cp.merge_m:
        return out
    s = np.arange(lo, hi, 0.002)
    kern = _kernels(view)
    if kern is not None:
        # the thinning walk and the lines' image lengths compiled (_crossing_kernels)
        keep, longest = kern.thin_lines(view.C, kern.R, kern.pin, _MIN_DEPTH, foot0, u, n,
                                        s, 0.5 * (cp.near_m + cp.far_m), cp.near_m,
                                        cp.far_m, float(cp.step_px))
        s = s[keep]
        if not np.isfinite(longest):
            return out
        nt = int(np.clip(longest / 2.0, 8, 60))
        t = np.linspace(cp.near_m, cp.far_m, nt)
        return _measure(kern, view, fg, foot0, u, n, s, t, nt, min_gradient, cp, out)
    mid = foot0 + s[:, None] * u - 0.5 * (cp.near_m + cp.far_m) * n
    s = s[_thinned(proj(mid), cp.step_px)]
    # samples along each crossing line about every 2 px of its longest image (every
    # pixel cost 4 ms a frame and decided the same: measure-wall on six sets equal or
    # better -- one false wall fewer on bare floors seed 5 and seed 21)
    ends = proj(np.stack([foot0 + s[:, None] * u - cp.near_m * n,
                          foot0 + s[:, None] * u - cp.far_m * n]))
    seg = np.hypot(*(ends[1] - ends[0]).T)
    seg = seg[np.isfinite(seg)]
    if not seg.size:
        return out
    nt = int(np.clip(np.max(seg) / 2.0, 8, 60))
    t = np.linspace(cp.near_m, cp.far_m, nt)
    pts = foot0 + s[:, None, None] * u - t[None, :, None] * n         # (S, T, 2)
    uv = proj(pts)
    d_cross = _unit(proj(pts - 1e-3 * n) - uv)
    d_vert = _unit(proj(pts, 1e-3) - uv)
    d_along = _unit(proj(pts + 1e-3 * u) - uv)
    line_uv = proj(foot0 + s[:, None] * u)                               # (S, 2)
    with np.errstate(invalid="ignore"):
        ok = np.isfinite(uv).all(-1) & np.isfinite(d_cross).all(-1) & \
            (uv[..., 0] >= 2) & (uv[..., 0] <= cam.width - 3) & \
            (uv[..., 1] >= 2) & (uv[..., 1] <= cam.height - 3)
        ok &= np.nan_to_num(_cross2(d_cross, d_vert)) >= np.sin(np.radians(cp.min_vertical_deg))
        ok &= np.nan_to_num(_cross2(d_cross, d_along)) >= np.sin(np.radians(cp.min_along_deg))
        ok &= np.hypot(*(uv - line_uv[:, None, :]).transpose(2, 0, 1)) >= cp.min_sep_px
    if not ok.any():
        return out
    nrm = np.stack([-d_cross[..., 1], d_cross[..., 0]], -1)
    thr = max(float(min_gradient), cp.noise_k * float(fg.sensor))
    cos_al = np.cos(np.radians(cp.alignment_deg))
    # the gradient across the crossing line at offsets along its image normal: a
    # seam, a grout line, a plank's end is a thin line -- a rise and a fall within
    # line_px of each other, each aligned with the normal; a shadow's edge on the wall
    # (a leg's, a table's, cast across a baseboard) is a one-sided soft step
    offs = np.arange(-cp.line_px, cp.line_px + 0.5, 1.0)
    q = uv[ok][:, None, :] + offs[None, :, None] * nrm[ok][:, None, :]
    g = fg.sample(q).astype(float)                                 # (N, K, 2)
    nn = nrm[ok][:, None, :]
    a = g[..., 0] * nn[..., 0] + g[..., 1] * nn[..., 1]
    aligned = np.abs(a) >= cos_al * np.hypot(g[..., 0], g[..., 1])
    rise = ((a >= thr) & aligned).any(1)
    fall = ((-a >= thr) & aligned).any(1)
    sup = np.zeros(ok.shape, bool)
    sup[ok] = rise & fall if cp.thin_line else rise | fall
    return _segments(uv, ok, sup, s, t, nt, cp, out)


def _measure(kern, view, fg, foot0, u, n, s, t, nt, min_gradient, cp, out) -> dict:
    """The sample grid, its gradient reads and their thin-line test compiled
    (:mod:`._crossing_kernels`, the numpy code of :func:`crossing_behind` their
    reference), around the one ``fg.sample``."""
    cam = view.camera
    offs = np.arange(-cp.line_px, cp.line_px + 0.5, 1.0)
    uv, ok, nrm, q = kern.crossing_grid(
        view.C, kern.R, kern.pin, _MIN_DEPTH, float(cam.width), float(cam.height), foot0,
        u, n, s, t, offs, float(np.sin(np.radians(cp.min_vertical_deg))),
        float(np.sin(np.radians(cp.min_along_deg))), float(cp.min_sep_px))
    if not len(nrm):
        return out
    thr = max(float(min_gradient), cp.noise_k * float(fg.sensor))
    cos_al = float(np.cos(np.radians(cp.alignment_deg)))
    g = fg.sample(q).reshape(len(nrm), len(offs), 2)
    sup = np.zeros(ok.shape, bool)
    sup[ok] = kern.thin_support(g, nrm, thr, cos_al, bool(cp.thin_line))
    return _segments(uv, ok, sup, s, t, nt, cp, out)


def _segments(uv, ok, sup, s, t, nt, cp, out) -> dict:
    """The crossing lines' supported segments from the samples read ``ok`` and
    supported ``sup`` (S, T) at image points ``uv``: ``out`` filled in."""
    # per crossing line: the longest run of supported samples (one-sample gaps
    # bridged), its length in the image and on the floor
    readable = ok.sum(1) >= 0.5 * nt
    out["cross_cols"] = int(readable.sum())
    if out["cross_cols"] < cp.min_cols:
        return out
    found = []
    for j in np.flatnonzero(readable & sup.any(1)):
        idx = np.flatnonzero(sup[j])
        runs = np.split(idx, np.flatnonzero(np.diff(idx) > 2) + 1)
        best = max(runs, key=lambda r: r[-1] - r[0])
        i0, i1 = int(best[0]), int(best[-1])
        if len(best) < cp.min_frac * (i1 - i0 + 1):
            continue
        run_px = float(np.hypot(*(uv[j, i1] - uv[j, i0])))
        if run_px >= cp.min_run_px and t[i1] - t[i0] >= cp.min_run_m:
            found.append(float(s[j]))
    if not found:
        return out
    found = np.sort(found)
    groups = np.split(found, np.flatnonzero(np.diff(found) > cp.merge_m) + 1)
    out["cross_behind"] = len(groups)
    out["cross_s"] = [float(np.mean(gr)) for gr in groups]
    return out


def verdict(m: dict, cp: "CrossingParams | None" = None):
    """None, or why the candidate measured ``m`` (:func:`crossing_behind`) is no wall."""
    cp = cp or CrossingParams()
    if m["cross_cols"] >= cp.min_cols and m["cross_behind"] >= cp.min_segments:
        k = m["cross_behind"]
        return (f"the floor's crossing lines are seen behind it ({k} straight "
                f"segment{'s' if k != 1 else ''} along them {100 * cp.near_m:.0f}–"
                f"{100 * cp.far_m:.0f} cm behind, where a wall would hide the floor)")
    return None
