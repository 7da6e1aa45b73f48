"""Evidence that a floor line is a wall's foot and not a seam, a card's or a box's edge.

The wall detector (:mod:`.wall`) finds long straight step edges on the floor and scores
them.  A plank's end seam, a grout line, a card's far edge or a box's front edge all
pass those tests; what they lack is what a wall *is*: a vertical plane standing on the
floor that hides the floor behind it.  The test here is that occlusion, measured where
the candidate predicts it (top-down), with or without a baseboard top edge above it
(a parallel seam passes for one):

Receding floor lines continue (``verdict``)
    The floor's texture recedes: plank seams, grout lines and wood grain are lines on
    the floor plane, and in the image they point at the floor's vanishing points.  A
    floor is rectilinear, and a candidate that is itself floor texture (a seam) runs
    along one of its two directions; the floor lines *across* the candidate (along its
    normal ``n``) are the ones a vertical plane cannot show: lines on a wall are
    horizontal (they share the candidate's own vanishing point, so lines along the
    candidate are not used) or vertical.  At each sample pixel the image direction of
    the floor line along ``n`` through the floor point seen there is computed (the
    images of that point and of the point 1 mm along ``n``); samples where that
    direction lies within 2 ``align_deg`` of the image of a vertical line through the
    same pixel are skipped (below the vertical vanishing point the two coincide, and a
    casing or a table leg would pass for a receding seam).  The gradient counts as
    *receding-line energy* where it is perpendicular to that direction (within
    ``align_deg``).  Its mean is measured on the floor in front of the line (0.08–0.40
    m) and, read as the floor continuing behind the line, on the candidate's vertical
    plane in two bands: just above (above a baseboard top when one was seen) and high
    (0.3–1.0 m, where a box or a card ends and floor is seen again behind it).  Above a
    wall's foot the plane is paint: its gradients are sensor noise and paint texture,
    isotropic, and few align with the floor's receding lines; above a seam the floor's
    lines go on.  A candidate is rejected when either band's energy is at least
    ``max_continue_ratio`` of the floor's.  The floor must be textured across the line
    (its energy at least ``min_texture_factor`` times that of the frame's sensor noise
    measured the same way), otherwise the test says nothing and the detector's other
    tests decide.

The parameters are physical ratios, not fits to one renderer: isotropic noise puts
2 ``align_deg`` / 180° (1/6 at 15°) of its mean magnitude into the receding-line
energy, a floor's receding lines all of theirs.

What it does not catch (measured on the synthesized sets, see docs/wall_evidence.md):
floors whose lines run along the candidate (planks parallel to it) or whose texture
is below the sensor noise at the detector's blur -- most of the synthesized wood and
mottled floors -- give the test nothing to measure, and then it abstains.

:func:`assess` returns the measurements and a verdict (``None`` or the reason the
candidate is not a wall) for :func:`.wall._hypotheses`; the rejected candidates and
the reasons go into the result's ``details["rejected"]`` and its record.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import cv2
import numpy as np

from ..errors import InputError

__all__ = ["EvidenceParams", "FrameGradient", "assess"]


@dataclass(frozen=True)
class EvidenceParams:
    """Parameters of :func:`assess` (metres, degrees).

    Attributes
    ----------
    align_deg : float
        A gradient counts as floor-line energy when within this angle of the normal of
        a floor line's image (15°).
    max_continue_ratio : float
        Floor-line energy above the candidate (either band) at least this fraction of
        the floor's in front of it: the floor continues, not a wall (0.6).
    min_texture_factor : float
        The floor in front must have floor-line energy at least this many times the
        frame's noise energy measured the same way on isotropic noise (2.0); a floor
        as plain as a wall tells nothing.
    near_band_m, high_band_m : (float, float)
        Heights on the candidate's plane of the two bands above it (0.03–0.20 m above
        the baseboard top or the foot; 0.30–1.00 m).
    floor_band_m : (float, float)
        Distances in front of the line of the floor band (0.08–0.40 m).
    """

    align_deg: float = 15.0
    max_continue_ratio: float = 0.6
    min_texture_factor: float = 2.0
    near_band_m: tuple = (0.03, 0.20)
    high_band_m: tuple = (0.30, 1.00)
    floor_band_m: tuple = (0.08, 0.40)

    def __post_init__(self):
        for f in fields(self):
            v = getattr(self, f.name)
            vals = v if isinstance(v, tuple) else (v,)
            if not all(isinstance(x, (int, float)) and not isinstance(x, bool)
                       and np.isfinite(x) and x >= 0 for x in vals):
                raise InputError(f"expected non-negative numbers, got {v!r}", field=f.name)
            if isinstance(v, tuple) and (len(v) != 2 or v[0] >= v[1]):
                raise InputError(f"expected (low, high) with low < high, got {v!r}",
                                 field=f.name)


class FrameGradient:
    """The whole frame's Sobel gradient of the smoothed gray image (gray levels per
    pixel), as one 2-channel float32 image sampled bilinearly by ``cv2.remap``.

    Computed once per frame, only when a candidate needs it (the wall band covers only
    the floor and a baseboard's height; a wall's plane reaches higher)."""

    def __init__(self, gray: np.ndarray, sigma: float = 1.0):
        g = gray if gray.dtype == np.float32 else gray.astype(np.float32)
        if sigma > 0:
            g = cv2.GaussianBlur(g, (0, 0), sigma)
        gx = cv2.Sobel(g, cv2.CV_32F, 1, 0, ksize=3, scale=0.125)
        gy = cv2.Sobel(g, cv2.CV_32F, 0, 1, ksize=3, scale=0.125)
        self.img = cv2.merge([gx, gy])
        self.h, self.w = gray.shape[:2]
        mag = cv2.magnitude(gx[::4, ::4], gy[::4, ::4])
        # sensor noise: the 10th percentile of a Rayleigh magnitude is 0.46 sigma,
        # its median 1.18 sigma (as the wall band's sensor estimate)
        self.sensor = 2.5 * float(np.percentile(mag, 10))

    def sample(self, xy: np.ndarray) -> np.ndarray:
        """(..., 2) gradient at pixels ``xy`` (..., 2); 0 outside the frame."""
        shape = np.shape(xy)[:-1]
        q = np.ascontiguousarray(np.reshape(xy, (1, -1, 2)), np.float32)
        n = q.shape[1]
        out = np.empty((n, 2), np.float32)
        step = 30000                                   # remap's map width limit
        for i in range(0, n, step):
            out[i:i + step] = cv2.remap(self.img, q[:, i:i + step], None, cv2.INTER_LINEAR,
                                        borderMode=cv2.BORDER_CONSTANT,
                                        borderValue=0).reshape(-1, 2)
        return out.reshape(shape + (2,))


def _floor_dirs(view, fxy: np.ndarray, n: np.ndarray):
    """Pixels (..., 2) of the floor points ``fxy`` (..., 2), the unit image direction
    (..., 2) of the floor line along ``n`` through each, and whether that direction can
    be told from the image of a vertical line through the same pixel (more than twice
    ``align`` apart: near the column below the vertical vanishing point the two
    coincide, and a wall's vertical edges would pass for receding floor lines)."""
    eps = 1e-3
    pts = np.zeros(fxy.shape[:-1] + (3, 3))
    pts[..., :, :2] = fxy[..., None, :]
    pts[..., 1, :2] += eps * n
    pts[..., 2, 2] = eps
    uv = view.project(pts)
    dn, dz = uv[..., 1, :] - uv[..., 0, :], uv[..., 2, :] - uv[..., 0, :]
    dn /= np.maximum(np.hypot(dn[..., 0], dn[..., 1]), 1e-12)[..., None]
    dz /= np.maximum(np.hypot(dz[..., 0], dz[..., 1]), 1e-12)[..., None]
    return uv[..., 0, :], dn, np.abs(dn[..., 0] * dz[..., 1] - dn[..., 1] * dz[..., 0])


def _line_energy(g: np.ndarray, dn: np.ndarray, cos_al: float):
    """Per sample, the gradient magnitude where the gradient is perpendicular (within
    the alignment) to the receding floor line's direction ``dn``, else 0."""
    mag = np.hypot(g[..., 0], g[..., 1])
    sin_al = np.sqrt(max(0.0, 1.0 - cos_al * cos_al))
    on_n = np.abs(g[..., 0] * dn[..., 0] + g[..., 1] * dn[..., 1]) <= \
        sin_al * np.maximum(mag, 1e-9)
    return np.where(on_n, mag, 0.0)


def _inside(view, uv: np.ndarray, margin: float = 2.0) -> np.ndarray:
    cam = view.camera
    with np.errstate(invalid="ignore"):
        return np.isfinite(uv).all(-1) & (uv[..., 0] >= margin) & \
            (uv[..., 0] <= cam.width - 1 - margin) & (uv[..., 1] >= margin) & \
            (uv[..., 1] <= cam.height - 1 - margin)


def assess(view, fg: FrameGradient, phi: float, rho: float, s0: float, s1: float,
           h_top: float, ep: EvidenceParams | None = None) -> dict:
    """Occlusion evidence of the candidate floor line (phi, rho) seen over
    [s0, s1], with a baseboard top at ``h_top`` (NaN without one).

    Returns a dict: ``floor_energy`` (floor-line energy in front), ``noise_energy``
    (the same of isotropic sensor noise), ``textured`` (the test can tell),
    ``continue_near``, ``continue_high`` (the ratios above / floor, NaN where the band
    is out of view) and ``verdict``: None, or the reason the candidate is not a wall."""
    ep = ep or EvidenceParams()
    cos_al = float(np.cos(np.radians(ep.align_deg)))
    sep = float(np.sin(np.radians(2.0 * ep.align_deg)))
    n = np.array([np.cos(phi), np.sin(phi)])          # toward the camera
    u = np.array([-n[1], n[0]])
    foot0 = view.c2 - rho * n                          # the line's point at s = 0
    lo, hi = min(s0, s1), max(s0, s1)
    s = np.linspace(lo, hi, 32)
    C = view.C
    H = float(C[2])

    def mean_energy(uv, fxy, min_n):
        """Mean receding-line energy at pixels uv (..., 2) reading them as the floor
        points fxy (..., 2); NaN with fewer than ``min_n`` usable samples."""
        _, dn, apart = _floor_dirs(view, fxy, n)
        ok = _inside(view, uv) & np.isfinite(dn).all(-1) & (apart >= sep)
        if ok.sum() < min_n:
            return float("nan")
        g = fg.sample(np.where(ok[..., None], uv, -10.0))
        return float(_line_energy(g, dn, cos_al)[ok].mean())

    out = dict(floor_energy=float("nan"), noise_energy=float("nan"), textured=False,
               continue_near=float("nan"), continue_high=float("nan"),
               verdict=None)
    # the floor in front of the line
    d = np.linspace(ep.floor_band_m[0], ep.floor_band_m[1], 8)
    f_pts = foot0[None, None, :] + (s[None, :, None] * u) - (d[:, None, None] * n)
    uv_f = _floor_dirs(view, f_pts, n)[0]
    e_f = mean_energy(uv_f, f_pts, 24)
    if not np.isfinite(e_f):
        return out
    # isotropic noise of level sigma: E|g| = 1.25 sigma (Rayleigh), and 2 align / 180
    # of the directions count (sensor = 2.5 x p10 = 1.18 sigma, the median)
    noise = 1.25 * (fg.sensor / 1.18) * min(1.0, 2.0 * ep.align_deg / 180.0)
    out.update(floor_energy=e_f, noise_energy=noise,
               textured=bool(e_f >= ep.min_texture_factor * max(noise, 1e-6)))

    def above(h_lo, h_hi):
        """Ratio of the receding-line energy on the candidate's plane at heights
        [h_lo, h_hi] (read as the floor beyond the line) to the floor's, or NaN."""
        h_hi = min(h_hi, H - 0.02)                     # above the camera: no floor behind
        if h_hi <= h_lo:
            return float("nan")
        hs = np.linspace(h_lo, h_hi, 8)
        w_pts = np.empty((len(hs), len(s), 3))
        w_pts[..., :2] = foot0 + s[None, :, None] * u
        w_pts[..., 2] = hs[:, None]
        uv = view.project(w_pts)
        # the floor point behind the plane seen through that pixel
        t = H / (H - hs)
        fxy = C[:2] + t[:, None, None] * (w_pts[..., :2] - C[:2])
        return mean_energy(uv, fxy, 24) / max(e_f, 1e-9)

    base = float(h_top) if np.isfinite(h_top) else 0.0
    out["continue_near"] = above(base + ep.near_band_m[0], base + ep.near_band_m[1])
    out["continue_high"] = above(max(base + ep.near_band_m[1], ep.high_band_m[0]),
                                 ep.high_band_m[1])

    if out["textured"]:
        cont = [v for v in (out["continue_near"], out["continue_high"]) if np.isfinite(v)]
        if cont and max(cont) >= ep.max_continue_ratio:
            which = "just above it" if np.isfinite(out["continue_near"]) and \
                out["continue_near"] >= ep.max_continue_ratio else "higher up its plane"
            out["verdict"] = (f"floor texture continues {which} "
                              f"({max(cont):.2f} of the floor's receding-line energy)")
    return out

