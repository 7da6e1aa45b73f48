"""The baseboard's top edge (step 4 of :mod:`bpcsp.detectors.wall`, supporting
evidence): horizontal lines on a candidate's vertical plane primed at every allowed
height and sensed, the flat face a real top stands above, and the floor-texture ratio
above a candidate."""

from __future__ import annotations

import math

import numpy as np

from ._wall_params import WallParams
from ._wall_view import _MIN_DEPTH, _REMAP_COLS, _image_of, _kernels, _line_points, _undistort
from ._wall_boundary import _fit_bottom, _ridge_points

def _sense_top(view, band, thr, phi, rho, s0, s1, p: "WallParams"):
    """:func:`_sense_top_on` on the candidate's line; where that finds no top edge, on
    the line the boundary's own ridge points support (:func:`_refined_bottom`; see
    ``WallParams.top_refine``), when that one's vote is better (its dict then
    carries that line's ``phi``, ``rho``)."""
    best = _flat_face(view, band, thr, phi, rho, s0, s1,
                      _sense_top_on(view, band, thr, phi, rho, s0, s1, p), p)
    if best is None or best["ok"] or not p.top_refine:
        return best
    line = _refined_bottom(view, band, thr, phi, rho, s0, s1, p)
    if line is not None:
        t = _flat_face(view, band, thr, line[0], line[1], s0, s1,
                       _sense_top_on(view, band, thr, line[0], line[1], s0, s1, p), p)
        if t is not None and (t["frac"] > best["frac"] or (t["ok"] and not best["ok"])):
            best = dict(t, phi=line[0], rho=line[1])
    return best


def _flat_face(view, band, thr, phi, rho, s0, s1, t, p: "WallParams"):
    """``t`` (a top-edge vote) with ``ok`` cleared when the face below it is not flat
    (``WallParams.min_top_prominence``); adds ``prominence`` (NaN: not measured)."""
    if t is None or not t["ok"] or p.min_top_prominence <= 0:
        return t
    prom = _face_prominence(view, band, phi, rho, t["h"], t["sign"], s0, s1) / thr
    t = dict(t, prominence=float(prom))
    if np.isfinite(prom) and prom < p.min_top_prominence:
        t["ok"] = False
    return t


def _face_prominence(view, band, phi, rho, h, sign, s0, s1, n: int = 40) -> float:
    """Median along [s0, s1] of the top edge's peak (the signed gradient across the
    line at height ``h``, the largest within ±1 px) less the mean signed gradient
    2-5 px below it on the face (toward the foot, gray levels per pixel).

    A baseboard's face is flat, so a true top stands above it by nearly its whole
    contrast; a ridge found in a smooth shading ramp (a bare wall seen edge-on) has as
    much gradient just below it as at it.  Samples whose face is narrower than 5 px
    (the 2-5 px would reach the foot's edge) are skipped; NaN when fewer than 8
    remain."""
    s = np.linspace(s0, s1, n)
    uvt, nt = _image_of(view, phi, rho, s, h)
    uvb, _ = _image_of(view, phi, rho, s, 0.0)
    down = np.sum((uvb - uvt) * nt, 1)             # px from the top to the foot, signed
    ok = np.isfinite(uvt).all(1) & np.isfinite(nt).all(1) & np.isfinite(down) & \
        (np.abs(down) >= 5.0)
    if ok.sum() < 8:
        return float("nan")
    uvt, nt, dn = uvt[ok], nt[ok], np.sign(down[ok])
    offs = np.array([-1.0, -0.5, 0.0, 0.5, 1.0, 2.0, 3.0, 4.0, 5.0])
    pts = uvt[:, None, :] + (offs[None, :] * dn[:, None])[..., None] * nt[:, None, :]
    a, _ = band.aligned(pts, np.broadcast_to(nt[:, None, :], pts.shape))
    a = sign * a
    peak = a[:, :5].max(1)
    face = a[:, 5:].mean(1)
    return float(np.median(peak - face))


def _refined_bottom(view, band, thr, phi, rho, s0, s1, p: "WallParams"):
    """(phi, rho) of the floor line fitted to the candidate's sub-pixel ridge points
    (the refinement's first round: :func:`_ridge_points` nearest the floor within
    ``search_px``, twice that to the floor side, every 2 px; :func:`_fit_bottom`), for
    the sign with more points; None with fewer than 10 or a fit that moves it by more
    than ``search_px`` at either end of [s0, s1]."""
    f = 0.5 * (view.camera.fx + view.camera.fy)
    best = None
    # both signs from one grid and one remap (the same values as one call each)
    for px in _ridge_points(view, band, thr, phi, rho, 0.0, s0, s1, (1.0, -1.0), p,
                            p.search_px, floor_most=True, floor_half=2 * p.search_px,
                            spacing=2.0, step=0.5):
        if len(px) >= 10 and (best is None or len(px) > len(best)):
            best = px
    if best is None:
        return None
    phi2, rho2, _, _, _ = _fit_bottom(view, _undistort(view.camera, best), f,
                                      p.loss_scale_px, phi, rho, s0, s1, sigmas=False)
    if not (np.isfinite(phi2) and np.isfinite(rho2) and rho2 > 0):
        return None
    ends = np.array([s0, s1], float)
    uv0 = view.project(_line_points(view, phi, rho, ends, 0.0))
    uv1 = view.project(_line_points(view, phi2, rho2, ends, 0.0))
    if not np.all(np.isfinite(uv0)) or not np.all(np.isfinite(uv1)) or \
            np.max(np.linalg.norm(uv1 - uv0, axis=1)) > p.search_px:
        return None
    return float(phi2), float(rho2)


def _sense_top_on(view, band, thr, phi, rho, s0, s1, p: "WallParams"):
    """Vote over baseboard heights on the extent [s0, s1] of the floor line (phi, rho).

    Each of up to 24 samples along the extent votes for the heights h at which the
    image has a ridge of the gradient across the hypothesised top line (within 1 px, one
    sign): a local maximum along h, not the flank of the bottom edge or of another
    blurred edge.  Heights whose line lies closer than ``min_separation_px`` to the
    bottom line in the image cannot be told from it and get no vote.  The height with
    the largest fraction of votes wins; ``ok`` when it reaches ``min_top_fraction``.
    Returns a dict (``h, ok, frac, sign, eligible``) or None if the line cannot be
    primed."""
    n_s = int(np.clip(abs(s1 - s0) / 0.01, 16, 24))
    s = np.linspace(s0, s1, n_s)
    h_hi = p.max_baseboard_height
    if band.kern is not None and view._pinhole is not None:
        return _sense_top_compiled(view, band, thr, phi, rho, s, p)
    # the line at height h is the floor line's points moved up: in the camera frame
    # q(h) = q(0) + h * (base z in the camera frame); one projection for all heights
    q0 = view.to_cam(_line_points(view, phi, rho, s, 0.0))                      # (S, 3)
    ez = view.R[2]                                                             # base z
    probe = view.project_cam(np.stack([q0 + 0.5 * h_hi * ez, q0 + (0.5 * h_hi + 1e-3) * ez]))
    _, nrm0 = _image_of(view, phi, rho, s, 0.0)
    rate = np.abs(np.sum((probe[1] - probe[0]) * nrm0, -1)) / 1e-3            # px per metre
    if not np.all(np.isfinite(rate)) or rate.max() <= 0:
        return None
    dh = float(np.clip(1.0 / rate.max(), 5e-4, p.height_step))
    hs = np.arange(0.0, h_hi + 0.5 * dh, dh)
    uv = view.project_cam(q0[None, :, :] + hs[:, None, None] * ez)            # (H, S, 2)
    # the top line runs nearly parallel to the bottom one in the image: its normals,
    # one per sample (S, 2), broadcast over the heights; where a pixel is not finite
    # it is moved outside the band, so that its gradient samples are 0
    n_ok = np.isfinite(nrm0).all(-1)
    finite = np.isfinite(uv).all(-1) & n_ok
    uv = np.where(finite[..., None], uv, -10.0)
    nrm = np.where(n_ok[:, None], nrm0, 0.0)
    a, m = band.aligned_grid(uv, nrm)
    w, hgt = view.camera.width, view.camera.height
    u_, v_ = uv[..., 0], uv[..., 1]
    inside = finite & (u_ >= 1) & (u_ <= w - 2) & (v_ >= 1) & (v_ <= hgt - 2)
    sep = np.abs((u_ - u_[:1]) * nrm[:, 0] + (v_ - v_[:1]) * nrm[:, 1])
    eligible = inside & (sep >= p.min_separation_px)
    cos_al = np.cos(np.radians(p.alignment_deg))
    k = np.maximum(np.floor(1.0 / np.maximum(rate * dh, 1e-9)), 1).astype(int)   # (S,)
    j = np.arange(len(hs))[:, None]
    lo = np.clip(j - k[None, :], 0, len(hs) - 1)
    hi = np.clip(j + k[None, :], 0, len(hs) - 1)
    cols = np.arange(n_s)[None, :]
    sel = np.flatnonzero(hs >= p.min_baseboard_height - 1e-12)
    kern = _kernels()
    if kern is not None:
        # the votes below in one compiled pass (the same values)
        fracs = kern.top_votes(np.ascontiguousarray(a), np.ascontiguousarray(m), eligible,
                               np.ascontiguousarray(lo), np.ascontiguousarray(hi),
                               float(thr), float(cos_al))
    else:
        strong = (np.abs(a) >= thr) & (np.abs(a) >= cos_al * m) & eligible
    best = None
    for si, sign in enumerate((1.0, -1.0)):
        if kern is not None:
            frac = fracs[si]
        else:
            v = sign * a
            # a ridge across the line (a local maximum along h), not the flank of the
            # bottom edge or of any other blurred edge
            ridge = strong & (v > 0)
            ridge[1:] &= v[1:] >= v[:-1]
            ridge[:-1] &= v[:-1] >= v[1:]
            c = np.concatenate([np.zeros((1, n_s)), np.cumsum(ridge, 0)], 0)
            tol = ((c[hi + 1, cols] - c[lo, cols]) > 0) & eligible
            frac = tol.mean(1)
        cand = _top_candidate(hs, frac, sel, sign, eligible, h_hi, dh, p)
        if best is None or cand["frac"] > best["frac"]:
            best = cand
    return best


def _top_candidate(hs, frac, sel, sign, eligible, h_hi, dh, p: "WallParams") -> dict:
    """The best-voted height of one sign's top-edge votes ``frac`` over heights ``hs``
    (among ``sel``), as :func:`_sense_top` returns it."""
    jj = int(sel[np.argmax(frac[sel])])
    # a vote peaking at the top of the range is a ridge running on past it (a shadow's
    # edge, a casing), not a baseboard's top
    at_limit = hs[jj] >= h_hi - 2.5 * dh
    return dict(h=float(hs[jj]), frac=float(frac[jj]), sign=sign,
                ok=bool(frac[jj] >= p.min_top_fraction and not at_limit),
                eligible=float(eligible[jj].mean()))


def _sense_top_compiled(view, band, thr, phi, rho, s, p: "WallParams"):
    """:func:`_sense_top` through the compiled kernels (a pinhole camera, an 8-bit
    band): the grid, the remap and the votes in three calls."""
    kern = band.kern
    cam = view.camera
    h_hi = p.max_baseboard_height
    hs, mp, nrm, eligible, lo, hi = kern.top_grid(
        view.C, np.ascontiguousarray(view.R), np.array(view._pinhole), _MIN_DEPTH,
        float(cam.width), float(cam.height), math.cos(phi), math.sin(phi), float(rho), s,
        float(h_hi), float(p.height_step), float(p.min_separation_px), band.y0, _REMAP_COLS)
    if hs.size == 0:
        return None
    dh = float(hs[1] - hs[0]) if hs.size > 1 else float(p.height_step)
    cos_al = float(np.cos(np.radians(p.alignment_deg)))
    fracs = kern.top_votes_from(band._remap_int(mp), nrm, len(hs), band.scale[0], eligible,
                                lo, hi, float(thr), cos_al)
    sel = np.flatnonzero(hs >= p.min_baseboard_height - 1e-12)
    best = None
    for si, sign in enumerate((1.0, -1.0)):
        cand = _top_candidate(hs, fracs[si], sel, sign, eligible, h_hi, dh, p)
        if best is None or cand["frac"] > best["frac"]:
            best = cand
    return best


def _texture_ratio(view, band, phi, rho, s0, s1, h_top, p: "WallParams",
                   min_texture: float = 0.0, heights=None):
    """(ratio, textured): median gradient magnitude on the candidate's vertical plane
    above the line (above the baseboard, 0.25–0.55 m) over that on the floor 0.1–0.4 m
    in front of it, and whether that floor is textured at all (its median at least
    twice the band's sensor noise, :attr:`_Band.sensor`).  The ratio is about 1 when
    the floor continues past the line (a seam, a card's edge, a shadow) and well below
    1 for a plain wall over a textured floor; over a floor as plain as the wall it
    tells nothing (``textured`` False)."""
    s = np.linspace(s0, s1, 24)
    base = max(0.25, (h_top if np.isfinite(h_top) else 0.0) + 0.05)
    hs = base + np.array([0.0, 0.1, 0.2, 0.3]) if heights is None else np.asarray(heights)
    wall = _line_points(view, phi, rho, s[None, :], hs[:, None])
    floor = _line_points(view, phi, rho - np.array([0.1, 0.2, 0.3, 0.4])[:, None], s[None, :],
                         0.0)
    uv = view.project(np.stack([wall, floor]))
    cam = view.camera
    ok = np.isfinite(uv).all(-1) & (uv[..., 0] >= 1) & (uv[..., 0] <= cam.width - 2) & \
        (uv[..., 1] >= max(1, band.y0)) & (uv[..., 1] <= min(cam.height - 2, band.y1 - 1))
    g = band.sample(np.where(ok[..., None], uv, -10.0))
    mag = np.hypot(g[..., 0], g[..., 1])
    if ok[0].sum() < 8 or ok[1].sum() < 8:
        return float("nan"), False
    above, below = float(np.median(mag[0][ok[0]])), float(np.median(mag[1][ok[1]]))
    return above / max(below, 1e-9), bool(below >= max(2.0 * band.sensor, min_texture))
