"""Floor on both sides of a line: what a floor seam or a card's edge lacks that a
wall's foot has (issue 13 item 2, "no wall reported on scenes without one").

A wall is a vertical plane standing on the floor; above its foot the camera sees that
plane, lit and coloured as a wall.  A receding grout line or plank seam (seen at 85°,
running nearly along the view direction) and a floor card's far edge have floor on
*both* sides: what the camera sees just above the line is the floor beyond it, with
the floor's colour and brightness.  Tests 1-3 are made on each candidate's seen run,
test 4 on the bound foot:

1. **The plane above is in view** (``min_plane_seen``).  The points ``plane_h`` up
   the candidate's plane over its run must be inside the frame over at least this
   fraction of the run; a line at the top of the frame (a seam near ``max_range``)
   shows nothing of a plane above it, so nothing tells it from the floor's next seam.
2. **The surface above is not the floor's** (``max_dchroma``, ``max_dlum``).  The
   median rg chromaticity and smoothed intensity ``near_m``-``far_m`` up the plane are
   compared with those of the floor ``near_m``-``far_m`` in front of the line and of
   the floor at the bottom of the frame (the robot's own floor).  A wall's paint
   differs from the floor in colour, and a vertical surface under ceiling light in
   brightness; when the strip above matches one floor reference within both
   tolerances the line has floor on both sides.  The chromaticity decides only where
   the floor reference is coloured (``min_floor_sat`` from gray): over a gray floor a
   gray wall differs in brightness only, and the test then needs ``max_dlum_gray``.
   Made only beyond ``min_oblique_deg`` off square -- off by default (90), see there.
3. **A card's sides** (``min_side_frac``): both ends of the seen run inside the frame,
   at no vertical edge, turning into floor edges toward the camera.
4. **A light line between like surfaces** (``min_light_ridge``, ``max_ridge_step``).  A
   wall's foot is a *concave* corner: the floor and the wall each shade it (ambient
   occlusion, the contact shadow), so across the foot the image is a step from one
   surface's brightness to the other's, or a dark line -- never a line brighter than
   both sides.  A grout line between two tiles, a plank's bevel or a card's lip is a
   thin line, often lighter than the floor, with the *same* floor on both sides; so is
   a baseboard's top lip where the baseboard is painted like the wall (a convex edge
   catching the light).  Made on the *bound* foot after its refinement (sub-pixel
   ridge points place it within a pixel), when no baseboard top was found above it
   (:func:`light_seam`, called by :func:`bpcsp.detectors.wall.detect_wall`): across its
   image the smoothed intensity is sampled ``ridge_near_px``-``ridge_far_px`` out on
   each side of the line, found within ``ridge_centre_px``; when the line is brighter
   than the brighter side by ``min_light_ridge`` of the level (median over the run) and
   the two sides differ by at most ``max_ridge_step``, the frame gets no wall.  The
   sides' step, not a colour, is what keeps a wall painted like the floor (its foot is
   a step or a dark line).  A candidate is not turned down by it: where a baseboard's
   lip ranks first, rejecting it early loses the foot the faint search finds below it.

:func:`measure` returns the numbers (``TERMS``), :func:`verdict` the reason to reject
(None to keep); :func:`bpcsp.detectors._wall_verdicts._wall_verdict` calls both
(``WallParams.floor_only``, ``WallParams.floor_only_evidence``).
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import cv2
import numpy as np

from ..errors import InputError, require_number

__all__ = ["FloorOnlyParams", "measure", "verdict", "light_seam", "ridge_profile", "TERMS"]

#: the measurements a rejection's record carries
TERMS = ("plane_seen", "above_dlum", "above_dchroma", "above_dlum_bottom",
         "above_dchroma_bottom", "sides")


@dataclass(frozen=True)
class FloorOnlyParams:
    """Parameters of the floor-on-both-sides evidence (metres, fractions, rg units).

    Attributes
    ----------
    near_m, far_m : float
        The strips compared: 0.03-0.25 m up the candidate's plane and in front of it
        on the floor.
    plane_h : float
        Height on the plane whose image must be in view (0.10 m: above most
        baseboards' tops, below the 0.2 m a boundary-only wall is judged on).
    min_plane_seen : float
        Fraction of the run where that height is in view below which the candidate is
        rejected (0.25; on held walls seed 97 every true wall had at least 0.96).
    max_dchroma : float
        rg distance up to which the strip above has the floor's colour (0.003; true
        walls on held walls seed 97 differed by at least 0.005, the floor on both
        sides of a seam or a card's edge by at most 0.002).
    max_dlum : float
        Relative intensity difference up to which it has the floor's brightness
        (0.12; the floor beyond a receding seam or a card differed by 0.005-0.10).
    min_floor_sat : float
        rg distance from gray of the floor reference for the colour to decide (0.01).
    max_dlum_gray : float
        Over a gray floor, the intensity difference that alone shows the same surface
        (0.03).
    min_oblique_deg : float
        The surface test is made only where the candidate's plane is seen more than
        this far off square (the middle of its seen run).  **90: off by default**:
        at 60° it removed every bare floor's wall on held walls 21, 46, 61, 98 but
        lost a samecolour wall at 45° on seed 21 (62° off square, rg 0.001 and 2-8 %
        from the floor) and two room walls at 85° on rooms 96 (the frame's bottom rows
        are the wall itself there; a wood-toned wall 0.003 from the floor). nearer square the
        floor's texture behind the line is read by the occlusion, family and crossing
        tests, and walls painted the floor's colour were seen there (held walls seed
        98, samecolour: at 0° rg 0.0008 and brightness 5 % from the floor, at 45°
        -- 57° off square -- rg 0.000 and 7 %; the receding grout line it rejects on
        the same seed is 62° off square: the margin is thin).
    side_near_m, side_far_m : float
        A card's side: the floor line along the candidate's normal through an end of
        its seen run, read from this far to this far in front of it (0.02-0.15 m).
    side_search_px, side_alignment_deg, side_noise_k : float
        ... supported where the gradient across its image, within ±3 px, is at least
        3 × the frame's sensor noise (and the detector's threshold) and within 20° of
        its image normal.
    min_side_frac : float
        Both ends inside the frame, at no vertical edge, with a side supported over at
        least this fraction (0.6) reject the candidate: a flat bounded thing on the
        floor (a card, a board, a mat) whose edge turns toward the camera at both
        ends; a wall's foot runs on to the frame's border, a corner (a vertical edge)
        or its vanishing point.  Above 1: the test off (the fraction never reaches
        it).
    min_light_ridge : float
        The line brighter than the brighter of its two sides by at least this fraction
        of their mean (0.02, median over the run) ...
    max_ridge_step : float
        ... while the sides differ by at most this fraction (0.04) leaves the frame
        without a wall: its bound foot is a light seam between like surfaces (test 4).
        On the walls bound on held walls seeds 21, 46, 49, 61, 97, 98, 131 (615 images)
        the true feet were a step or a dark contact line; the receding grout line (seed
        21) and grout beside a card (seed 98) bound as walls at 85° were 0.04 and 0.03
        brighter than their sides, which were 0.02 apart, and a samecolour baseboard's
        lip bound as a foot 33 cm off (seed 98, 45°) 0.16.  Above 1: the test off.
    ridge_centre_px, ridge_near_px, ridge_far_px : float
        The line is looked for within ``ridge_centre_px`` (3.0) of the foot's image;
        its sides are read ``ridge_near_px``-``ridge_far_px`` (4-8 px) out from it,
        past a thin line's blur.
    """
    near_m: float = 0.03
    far_m: float = 0.25
    plane_h: float = 0.10
    min_plane_seen: float = 0.25
    max_dchroma: float = 0.003
    max_dlum: float = 0.12
    min_floor_sat: float = 0.01
    max_dlum_gray: float = 0.03
    min_oblique_deg: float = 90.0
    side_near_m: float = 0.02
    side_far_m: float = 0.15
    side_search_px: float = 3.0
    side_alignment_deg: float = 20.0
    side_noise_k: float = 3.0
    min_side_frac: float = 0.6
    min_light_ridge: float = 0.02
    max_ridge_step: float = 0.04
    ridge_centre_px: float = 3.0
    ridge_near_px: float = 4.0
    ridge_far_px: float = 8.0

    def __post_init__(self):
        for f in fields(self):
            require_number(getattr(self, f.name), f"FloorOnlyParams.{f.name}",
                           allow_zero=True)
        if not self.ridge_centre_px < self.ridge_near_px < self.ridge_far_px:
            raise InputError(f"FloorOnlyParams: ridge_centre_px < ridge_near_px < "
                             f"ridge_far_px is required, got {self.ridge_centre_px}, "
                             f"{self.ridge_near_px}, {self.ridge_far_px}")
        if self.far_m <= self.near_m:
            raise InputError(f"FloorOnlyParams: far_m ({self.far_m}) must exceed "
                             f"near_m ({self.near_m})")
        if self.side_far_m <= self.side_near_m:
            raise InputError(f"FloorOnlyParams: side_far_m ({self.side_far_m}) must "
                             f"exceed side_near_m ({self.side_near_m})")
        for name in ("min_plane_seen",):
            if getattr(self, name) > 1:
                raise InputError(f"FloorOnlyParams.{name} is a fraction in [0, 1], "
                                 f"got {getattr(self, name)}")


def _inside(view, uv, margin=1.0):
    cam = view.camera
    with np.errstate(invalid="ignore"):
        return np.isfinite(uv).all(-1) & (uv[..., 0] >= margin) & \
            (uv[..., 0] <= cam.width - 1 - margin) & (uv[..., 1] >= margin) & \
            (uv[..., 1] <= cam.height - 1 - margin)


def _strip(fg, chroma, uv):
    """(median smoothed intensity, median rg or None) of the pixels uv (N, 2)."""
    q = np.ascontiguousarray(uv, np.float32).reshape(1, -1, 2)
    sm = fg.smooth_at(q)
    lum = cv2.remap(sm, q[..., 0], q[..., 1], cv2.INTER_LINEAR).ravel()
    return float(np.median(lum)), chroma.median(uv)


def _diff(a, b):
    (la, ca), (lb, cb) = a, b
    dl = abs(la - lb) / max(la, lb, 1e-6)
    dc = float(np.hypot(*(ca - cb))) if ca is not None and cb is not None else float("nan")
    sat = float(np.hypot(*(cb - 1.0 / 3.0))) if cb is not None else 0.0
    return dl, dc, sat


def _side(view, fg, phi, rho, s_end, thr, fp) -> float:
    """Supported fraction of the floor line along the normal through the run's end
    s_end, ``side_near_m``-``side_far_m`` in front of the candidate (NaN when the end
    or the side is out of view)."""
    from ._wall_view import _line_points

    t = np.linspace(fp.side_near_m, fp.side_far_m, 16)
    uv = view.project(_line_points(view, phi, rho - t, s_end, 0.0))
    end = view.project(_line_points(view, phi, rho, s_end, 0.0))
    if not _inside(view, end, 6.0) or not _inside(view, uv, 4.0).all():
        return float("nan")
    d = np.gradient(uv, axis=0)
    d /= np.maximum(np.hypot(d[:, 0], d[:, 1]), 1e-9)[:, None]
    nrm = np.stack([-d[:, 1], d[:, 0]], 1)
    offs = np.arange(-fp.side_search_px, fp.side_search_px + 0.5, 1.0)
    q = uv[:, None, :] + offs[None, :, None] * nrm[:, None, :]
    g = fg.sample(q).astype(float)                                   # (T, K, 2)
    a = np.abs(g[..., 0] * nrm[:, None, 0] + g[..., 1] * nrm[:, None, 1])
    aligned = a >= np.cos(np.radians(fp.side_alignment_deg)) * np.hypot(g[..., 0], g[..., 1])
    sup = ((a >= thr) & aligned).any(1)
    return float(sup.mean())


def ridge_profile(sample, uv: np.ndarray, fp: "FloorOnlyParams | None" = None) -> tuple:
    """(light_ridge, ridge_step) across the image line through the points ``uv`` (N, 2,
    in order along it; ``sample(q)`` gives the smoothed intensity at pixels q (N, K, 2)).

    Each profile runs along the line's image normal; the line is its brightest sample
    within ``ridge_centre_px``, its sides the medians ``ridge_near_px``-``ridge_far_px``
    from there.  Returned: the medians over the line of (line less the brighter side)
    and of the sides' difference, both over the sides' mean (NaN when fewer than 8
    profiles are usable).  A step's brightest sample lies at the window's bright end,
    level with its bright side (about 0); a dark line's is below both sides."""
    fp = fp or FloorOnlyParams()
    nan = (float("nan"), float("nan"))
    uv = np.asarray(uv, float)
    if len(uv) < 8:
        return nan
    d = np.gradient(uv, axis=0)
    d /= np.maximum(np.hypot(d[:, 0], d[:, 1]), 1e-9)[:, None]
    nrm = np.stack([-d[:, 1], d[:, 0]], 1)
    step = 0.5
    # whole steps: the centre window's +-nc and the sides' nf beyond it stay inside t
    nc = int(np.floor(fp.ridge_centre_px / step + 1e-9))
    near = max(1, int(round(fp.ridge_near_px / step)))
    nf = max(near, int(round(fp.ridge_far_px / step)))
    t = step * np.arange(-(nc + nf), nc + nf + 1)
    q = uv[:, None, :] + t[None, :, None] * nrm[:, None, :]
    ok = np.isfinite(q).all((1, 2))
    if ok.sum() < 8:
        return nan
    v = np.asarray(sample(np.ascontiguousarray(q[ok], np.float32)), float)
    ok = np.isfinite(v).all(1)
    if ok.sum() < 8:
        return nan
    v = v[ok]
    centre = np.arange(nf, nf + 2 * nc + 1)                         # |t| <= nc steps
    k = centre[np.argmax(v[:, centre], axis=1)]                        # the line's sample
    o = np.arange(near, nf + 1)
    rows = np.arange(len(v))[:, None]
    lo = np.median(v[rows, k[:, None] - o[None, :]], axis=1)
    hi = np.median(v[rows, k[:, None] + o[None, :]], axis=1)
    level = np.maximum(0.5 * (lo + hi), 1e-6)
    line = v[np.arange(len(v)), k]
    light = np.median((line - np.maximum(lo, hi)) / level)
    diff = np.median(np.abs(lo - hi) / level)
    return float(light), float(diff)


def light_seam(view, band, phi: float, rho: float, s0: float, s1: float,
               fp: "FloorOnlyParams | None" = None, n_s: int = 48):
    """Test 4 on a bound foot (phi, rho) over its run [s0, s1]: ``(light_ridge,
    ridge_step, reason)``, the reason None unless the foot is a light line between
    like surfaces.  ``band`` is the wall band (its smoothed intensity is sampled;
    profiles reaching outside its rows are not used).  Made on a chroma channel's band
    too (the colour retry's): a thin line unlike both its sides, which are alike, is a
    seam or a lip there as well -- the samecolour lip of held walls 49 was bound on the
    chroma band, and turned down there."""
    from ._wall_view import _line_points

    fp = fp or FloorOnlyParams()
    if fp.max_ridge_step > 1:
        return float("nan"), float("nan"), None
    s = np.linspace(min(s0, s1), max(s0, s1), n_s)
    uv = view.project(_line_points(view, phi, rho, s, 0.0))
    w = band.gray.shape[1]

    def sample(q):
        # the band's smoothed intensity; profiles reaching outside its rows: not used
        x, y = q[..., 0], q[..., 1]
        inside = (x >= 1) & (x <= w - 2) & (y >= band.y0 + 1) & (y <= band.y1 - 2)
        return np.where(inside, band.intensity(q), np.nan)

    light, diff = ridge_profile(sample, uv, fp)
    if light >= fp.min_light_ridge and diff <= fp.max_ridge_step:
        return light, diff, (
            f"its foot is a line {100 * light:.0f} % brighter than both its sides, which "
            f"differ by {100 * diff:.0f} %: a light seam between like surfaces (a grout "
            f"line, a card's or a baseboard's lip), not a wall's concave foot")
    return light, diff, None


def measure(view, fg, chroma, phi: float, rho: float, s0: float, s1: float,
            fp: "FloorOnlyParams | None" = None, oblique_deg: float = 90.0,
            corners: int = 0, min_gradient: float = 0.0, n_s: int = 48,
            n_t: int = 12) -> dict:
    """The numbers of both tests for candidate (phi, rho) over its run [s0, s1]:
    ``plane_seen`` and, where both strips are in view, ``above_dlum, above_dchroma``
    (against the floor in front) and ``above_dlum_bottom, above_dchroma_bottom``
    (against the frame's bottom rows), with the references' saturations ``_sat``."""
    from ._wall_view import _line_points      # (here: _wall_view imports WallParams)

    fp = fp or FloorOnlyParams()
    nan = float("nan")
    out = dict(plane_seen=nan, above_dlum=nan, above_dchroma=nan, above_dlum_bottom=nan,
               above_dchroma_bottom=nan, sides=nan, _sat=0.0, _sat_bottom=0.0,
               _oblique=float(oblique_deg))
    if not corners:
        thr = max(float(min_gradient), fp.side_noise_k * float(fg.sensor))
        fr = [_side(view, fg, phi, rho, e, thr, fp) for e in (s0, s1)]
        out["sides"] = float(min(fr)) if all(np.isfinite(fr)) else nan
    s = np.linspace(min(s0, s1), max(s0, s1), n_s)
    top = view.project(_line_points(view, phi, rho, s, fp.plane_h))
    out["plane_seen"] = float(_inside(view, top).mean())
    if not out["_oblique"] > fp.min_oblique_deg:
        return out                     # the surface test does not apply: not sampled
    t = np.linspace(fp.near_m, fp.far_m, n_t)
    strips = {}
    for name, pts in (("front", _line_points(view, phi, rho - t[None, :], s[:, None], 0.0)),
                      ("above", _line_points(view, phi, rho, s[:, None], t[None, :]))):
        uv = view.project(pts).reshape(-1, 2)
        uv = uv[_inside(view, uv, 2.0)]
        if len(uv) >= 16:
            strips[name] = _strip(fg, chroma, uv)
    if "above" not in strips:
        return out
    cam = view.camera
    yy, xx = np.mgrid[cam.height - 40:cam.height - 4:4, 4:cam.width - 4:8]
    strips["bottom"] = _strip(fg, chroma, np.stack([xx.ravel(), yy.ravel()], 1).astype(float))
    if "front" in strips:
        out["above_dlum"], out["above_dchroma"], out["_sat"] = _diff(strips["above"],
                                                                      strips["front"])
    out["above_dlum_bottom"], out["above_dchroma_bottom"], out["_sat_bottom"] = _diff(
        strips["above"], strips["bottom"])
    return out


def verdict(m: dict, fp: "FloorOnlyParams | None" = None):
    """None when the measurement ``m`` of :func:`measure` is a wall's, else the reason."""
    fp = fp or FloorOnlyParams()
    if m["plane_seen"] < fp.min_plane_seen:
        return (f"its plane above is out of view ({100 * m['plane_seen']:.0f} % of its "
                f"run shows {100 * fp.plane_h:.0f} cm up it): a floor line, nothing "
                f"shows a wall")
    if m["sides"] >= fp.min_side_frac:
        return (f"its seen run ends inside the frame at both ends, at no vertical edge, "
                f"in floor edges turning toward the camera (supported over "
                f"{100 * m['sides']:.0f} %): a card's or a board's edge")
    if m["_oblique"] <= fp.min_oblique_deg:
        return None
    for key, ref in (("", "in front of it"), ("_bottom", "at the frame's bottom")):
        dl, dc = m[f"above_dlum{key}"], m[f"above_dchroma{key}"]
        if not np.isfinite(dl):
            continue
        if m[f"_sat{key}"] >= fp.min_floor_sat and np.isfinite(dc):
            same = dc <= fp.max_dchroma and dl <= fp.max_dlum
        else:
            same = dl <= fp.max_dlum_gray
        if same:
            return (f"the surface above it is the floor's ({ref}: rg distance "
                    f"{dc:.3f}, brightness {100 * dl:.0f} % apart): floor on both sides, "
                    f"a seam or a card's edge")
    return None
