"""Top-down search for a wall's foot (issue 16; thesis ch. 7: measure where the model
predicts).

The bottom-up candidates of :mod:`bpcsp.detectors.wall` are the band's longest Canny
edges: in a room they are a table's or a box's front edge, a rug's, a power strip's,
plank seams, and the true foot -- cut into pieces by the furniture standing in front of
it, or faint -- is often not among them.  A wall's foot is a floor line at the floor's
own yaw (the yaw its other lines, its corners and casings share), farther than the
objects standing in front of it, and its pieces seen between them are collinear in the
floor plane.  So the foot is hypothesised, not waited for:

1. **Yaws.**  The yaws the frame's long floor lines suggest: the candidates' normal
   angles clustered within ``yaw_cluster_deg``, each cluster's support-weighted mean,
   the ``max_yaws`` best supported (a room shows one or two walls' yaws and the
   furniture aligned with them).
2. **Sweep.**  At each yaw, floor lines every ``step_m`` over the floor band (thinned to
   ``min_px`` apart in the image), sensed top-down in one batch with the detector's
   primed line search (gradient across the projected line, one remap for all), with
   gaps up to ``gap_px`` bridged: a foot continues behind the chair legs and table
   legs in front of it, its visible pieces on one line.
3. **Peaks.**  The supported lines that are local maxima of the support over the sweep
   and are not already candidates become candidates, strongest first; the
   detector's own sensing, evidence and order tests then decide on them as on any
   other.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["FootParams", "foot_lines", "candidate_yaws", "floor_hough"]


@dataclass(frozen=True)
class FootParams:
    """Parameters of the top-down foot search (SI units, angles in degrees).

    Attributes
    ----------
    max_yaws : int
        Room axes swept (1: the best supported cluster of line directions mod 90°).
    yaw_offsets_deg : tuple
        Offsets swept around each axis ((0°,): the axis only; (-0.6, 0, 0.6) triples
        the cost for no gain on the rooms).
    yaw_cluster_deg : float
        Candidates within this angle are one yaw (2°).
    step_m : float
        Finest spacing of the swept lines on the floor (0.01 m) ...
    coarse_m : float
        ... within each interval of this coarse grid (0.05 m) ...
    min_px : float
        ... as many as make them this far apart in the image (4 px: with the line search's
        ±3 px every edge is within reach of one swept line).
    min_rho_m : float
        Nearest swept line (0.3 m).
    gap_px : float
        Gaps in the support bridged along a swept line (120 px: furniture in front).
    min_visible_frac : float
        A swept line is a peak when supported over this fraction of its visible length
        (0.3).
    max_new : int
        New candidates added, strongest first (4).
    step_px : float
        Samples along a swept line this far apart in the image (8 px).
    behind_only, behind_deg : bool, float
        Keep only peaks farther than every candidate within ``behind_deg`` of their yaw
        (off; 3°).
    witness : bool
        A swept line may witness against a nearer candidate in the order evidence (a
        farther line seen beyond its ends; default True).
    sense_gap_px : float
        Gaps bridged when the detector senses the new candidates as it does its own
        (0: the detector's ``gap_px``).
    """

    max_yaws: int = 1
    yaw_offsets_deg: tuple = (0.0,)
    yaw_cluster_deg: float = 2.0
    step_m: float = 0.01
    coarse_m: float = 0.05
    min_px: float = 4.0
    min_rho_m: float = 0.3
    gap_px: float = 120.0
    min_visible_frac: float = 0.3
    max_new: int = 4
    sense_gap_px: float = 0.0
    step_px: float = 8.0
    behind_only: bool = False
    witness: bool = True
    behind_deg: float = 3.0


def candidate_yaws(cands, fp: FootParams) -> list:
    """Yaws to sweep: the rooms's axes.  The candidates' normal angles modulo 90° (walls
    meet at right angles, furniture and floor boards are set along them) clustered
    within ``yaw_cluster_deg``; the best supported clusters' support-weighted means
    (at most ``max_yaws``), each with its three quarter turns, each of those with the
    offsets ``yaw_offsets_deg``."""
    tol = math.radians(fp.yaw_cluster_deg)
    clusters = []                    # [sum of w*exp(4i phi), total w, seed phi]
    for phi, _rho, sup in sorted(cands, key=lambda c: -c[2]):
        w = max(float(sup), 1e-6)
        z = w * complex(math.cos(4 * phi), math.sin(4 * phi))
        for cl in clusters:
            if abs(math.remainder(phi - cl[2], 0.5 * math.pi)) <= tol:
                cl[0] += z
                cl[1] += w
                break
        else:
            clusters.append([z, w, phi])
    clusters.sort(key=lambda cl: -cl[1])
    out = []
    for cl in clusters[:fp.max_yaws]:
        base = 0.25 * math.atan2(cl[0].imag, cl[0].real)
        for k in range(4):
            for d in fp.yaw_offsets_deg:
                out.append(math.remainder(base + k * 0.5 * math.pi + math.radians(d),
                                          2 * math.pi))
    return out


def foot_lines(cands, sense, image_offsets, max_rho: float, fp: "FootParams | None" = None,
               dup_deg: float = 3.0, dup_m: float = 0.06):
    """New candidate floor lines [(phi, rho, support px)] from the top-down sweep.

    ``cands``: the bottom-up candidates [(phi, rho, support)]; ``sense(lines)``: the
    detector's primed line search (one dict or None per line: ``n_sup``,
    ``visible_px``, ...) with gaps up to ``gap_px`` bridged; ``image_offsets(phi,
    rhos)``: pixels (R, S, 2) of the lines at ``rhos`` at S common points along them
    (NaN where not in the frame); ``max_rho``: the
    farthest line swept.  Peaks within ``dup_deg`` / ``dup_m`` of a candidate are not
    returned (it is sensed already)."""
    fp = fp or FootParams()
    yaws = candidate_yaws(cands, fp)
    if not yaws:
        return [], []
    lines = []
    grids = []
    coarse = np.arange(fp.min_rho_m, max_rho, fp.coarse_m)
    for phi in yaws:
        if len(coarse) < 2:
            break
        # where the lines at this yaw are seen, and how far apart, on a coarse grid;
        # the swept lines fill each coarse interval at min_px in the image
        uv = image_offsets(phi, coarse)
        seen = np.isfinite(uv[..., 0])
        if not seen.any():
            continue
        with np.errstate(invalid="ignore"):
            d = np.hypot(*(uv[1:] - uv[:-1]).transpose(2, 0, 1))
        both = seen[1:] & seen[:-1]
        d = np.where(both, d, 0.0).max(1)
        rs = []
        for k in np.flatnonzero(both.any(1)).tolist():
            m = max(1, int(math.ceil(d[k] / fp.min_px)))
            m = min(m, int(round(fp.coarse_m / fp.step_m)))
            rs.extend((coarse[k] + fp.coarse_m * np.arange(m) / m).tolist())
        if len(rs) < 3:
            continue
        rs = np.array(rs)
        grids.append((phi, rs, len(lines)))
        lines += [(float(phi), float(r), 0.0) for r in rs]
    if not lines:
        return [], []
    got = sense(lines)
    peaks = []
    for phi, rs, i0 in grids:
        sup = np.array([b["n_sup"] if b is not None else 0.0 for b in got[i0:i0 + len(rs)]])
        vis = np.array([b["visible_px"] if b is not None else 0.0
                        for b in got[i0:i0 + len(rs)]])
        for j in range(len(rs)):
            lo, hi = max(0, j - 2), min(len(rs), j + 3)
            if sup[j] <= 0 or sup[j] < sup[lo:hi].max() or \
                    sup[j] < fp.min_visible_frac * vis[j]:
                continue
            if j > lo and sup[j - 1] == sup[j]:
                continue                     # a plateau: its first line
            peaks.append((phi, float(rs[j]), float(sup[j]), float(vis[j])))
    tol = math.radians(dup_deg)

    def dup(a, b):
        return abs(math.remainder(a[0] - b[0], 2 * math.pi)) < tol and abs(a[1] - b[1]) < dup_m

    # the swept yaw offsets see one line several times: the best supported of each
    peaks.sort(key=lambda pk: -pk[2])
    kept = []
    for pk in peaks:
        if not any(dup(pk, o) for o in kept):
            kept.append(pk)
    new = [pk for pk in kept if not any(dup(pk, c) for c in cands)]
    if fp.behind_only:
        # a wall's foot is the farthest floor boundary at its yaw: only lines behind
        # every candidate at that yaw (within behind_deg) are new hypotheses
        tb = math.radians(fp.behind_deg)
        new = [pk for pk in new if all(
            c[1] < pk[1] for c in cands
            if abs(math.remainder(pk[0] - c[0], 2 * math.pi)) < tb)]
    return [(phi, r, s) for phi, r, s, _ in new[:fp.max_new]], kept


def floor_hough(pix: np.ndarray, ends: tuple, c2: np.ndarray, yaw_bin: float, rho_bin: float,
                max_rho: float, blur: float = 1.0):
    """Votes of edge pixels for floor lines (phi, rho): each pixel's edge (the image line
    through it across its gradient) back-projected to the floor is one line, one vote.

    ``ends``: (floor points of the pixels (N, 2), of a point 1 px along their edge
    (N, 2)); ``c2`` the camera's foot.  Returns the accumulator (yaw bins over 2 pi x rho
    bins up to ``max_rho``), Gaussian-smoothed by ``blur`` bins."""
    import cv2
    a, b = ends
    t = b - a
    ln = np.hypot(t[:, 0], t[:, 1])
    ok = ln > 1e-9
    a, t, ln = a[ok], t[ok], ln[ok]
    nx, ny = -t[:, 1] / ln, t[:, 0] / ln
    rho = nx * (c2[0] - a[:, 0]) + ny * (c2[1] - a[:, 1])
    flip = rho < 0
    nx, ny, rho = np.where(flip, -nx, nx), np.where(flip, -ny, ny), np.abs(rho)
    phi = np.arctan2(ny, nx)
    n_yaw = int(round(2 * math.pi / yaw_bin))
    n_rho = int(math.ceil(max_rho / rho_bin))
    iy = np.floor((phi + math.pi) / yaw_bin).astype(np.int64) % n_yaw
    ir = np.floor(rho / rho_bin).astype(np.int64)
    keep = ir < n_rho
    acc = np.bincount(iy[keep] * n_rho + ir[keep], minlength=n_yaw * n_rho)
    acc = acc.reshape(n_yaw, n_rho).astype(np.float32)
    if blur > 0:
        # wrap the yaw axis for the blur
        pad = 4
        big = np.concatenate([acc[-pad:], acc, acc[:pad]], 0)
        big = cv2.GaussianBlur(big, (0, 0), blur)
        acc = big[pad:-pad]
    return acc


def hough_peaks(acc: np.ndarray, yaw_bin: float, rho_bin: float, n: int, min_votes: float,
                nms: tuple = (2, 3)):
    """The ``n`` strongest local maxima of the accumulator: [(phi, rho, votes)]."""
    import cv2
    ky, kr = nms
    pad = ky
    big = np.concatenate([acc[-pad:], acc, acc[:pad]], 0)
    mx = cv2.dilate(big, np.ones((2 * ky + 1, 2 * kr + 1), np.uint8))[pad:-pad]
    cand = np.flatnonzero(((acc >= mx) & (acc >= min_votes)).ravel())
    if cand.size == 0:
        return []
    vals = acc.ravel()[cand]
    order = np.argsort(-vals, kind="stable")[:n]
    n_rho = acc.shape[1]
    out = []
    for i in cand[order].tolist():
        iy, ir = divmod(i, n_rho)
        out.append(((iy + 0.5) * yaw_bin - math.pi, (ir + 0.5) * rho_bin, float(acc.flat[i])))
    return out
