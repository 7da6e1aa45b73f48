"""The foot's sub-pixel position in linear light (issue 13.4: strict at 85 degrees).

A camera blurs the scene in *linear* light (defocus, the lens, motion), and only then
encodes it with its tone curve (gamma ~2.2, sRGB).  The encoded step's gradient is the
linear one times the curve's slope, ``(1/gamma) L^(1/gamma - 1)``, which is largest
on the dark side: the gradient peak of a blurred step lies off the true edge toward the
darker surface, by about ``0.2 sigma`` for a 3:1 step (a few tenths of a pixel).  The
wall detector's refinement fits the foot to those peaks, so its plane sits in front of
the true one over a dark floor and behind it under a dark wall.

Seen square on that is a millimetre of distance and harmless.  Seen along the wall (the
protocol's 85 degrees, the camera 15-20 cm from the plane) a plane error ``e`` moves
where the camera's ray to a plate meets the plane by ``e / tan(grazing)``, 10-20 times
``e``: on the held-out wall sets, walls 0.8-1.2 mm off put the outlet 2.1 cm along the
wall, just outside strict (seeds 131, 98: dark floors in front, dark walls behind).

:func:`relocate` moves each ridge point the refinement found (the same points: which
samples support the foot is decided in gray levels, as before) to the gradient peak of
the *linearised* frame, ``255 (I / 255)^gamma``, blurred as the band is, within
``window_px`` of it; where that peak is not interior to the window the point stays.  It
acts only on walls the camera looks at more obliquely than ``min_oblique_deg`` (its
optical axis against the wall's normal, :func:`view_oblique_deg`: where the error is
magnified; records elsewhere stay as they were) and on the gray band (a chroma channel
has no tone curve to undo).

Measured against main 58dce74 (default method, strict = 2 cm / 2 degrees): held walls
seed 131 strict 91.7 -> 94.8 %, seed 98 92.7 -> 93.8 % (only 85-degree records
changed); the plane below the outlet at 85 degrees went from +0.5..+1.2 mm (dark floors)
and -0.6..-1.6 mm (dark walls) to within +-0.5 mm.  Over a light floor under a light
wall the planes sit 0.5-1 mm behind the truth before and after (a bias this does not
explain; left as it is).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, fields

import numpy as np

from ..errors import InputError, require_number

__all__ = ["FootGammaParams", "applies", "relocate", "view_oblique_deg"]


@dataclass(frozen=True)
class FootGammaParams:
    """The linear-light relocation of the foot's ridge points (:func:`relocate`).

    Attributes
    ----------
    gamma : float
        The camera's encoding exponent undone before the peak is taken (2.2, sRGB's
        average slope; the synthesizer encodes with 2.2).  0 turns the relocation off.
    min_oblique_deg : float
        Only walls the camera's viewing direction meets at least this far off square
        (60 degrees; at 85 the along-wall leverage ``tan`` is 11x, at 45 it is 1x).
    window_px : float
        How far (px, along the line's normal) the linear peak is looked for around the
        gray one (1.5; the expected shift is 0.1-0.5 px).
    """

    gamma: float = 2.2
    min_oblique_deg: float = 60.0
    window_px: float = 1.5

    def __post_init__(self):
        for f in fields(self):
            require_number(getattr(self, f.name), f.name,
                           allow_zero=f.name in ("gamma", "min_oblique_deg"))
        if self.gamma and not 1.0 <= self.gamma <= 4.0:
            raise InputError(f"expected an exponent in [1, 4] (or 0: off), got "
                             f"{self.gamma!r:.40}", field="gamma")
        if self.min_oblique_deg > 90:
            raise InputError(f"expected an angle <= 90, got {self.min_oblique_deg!r:.40}",
                             field="min_oblique_deg")


def view_oblique_deg(view, phi: float) -> float:
    """The angle (degrees) between the floor line ``phi``'s normal and the camera's
    horizontal viewing direction (its optical axis on the floor): 0 facing the wall,
    90 looking along it.  What a plate near the image's middle is seen at; a plane error
    ``e`` moves it ``e tan(angle)`` along the wall."""
    axis = np.asarray(view.R[:2, 2], float)
    norm = float(np.hypot(*axis))
    if norm < 1e-9:
        return 0.0          # (looking straight down: no along-wall leverage)
    c = abs(float(axis @ np.array([np.cos(phi), np.sin(phi)]))) / norm
    return float(np.degrees(np.arccos(np.clip(c, 0.0, 1.0))))


def applies(q: FootGammaParams, oblique_deg: float, band) -> bool:
    """Whether :func:`relocate` runs on a wall seen ``oblique_deg`` off square
    (:func:`view_oblique_deg`) whose band is ``band`` (the gray frame's, 8-bit)."""
    return bool(q.gamma) and oblique_deg >= q.min_oblique_deg and \
        not getattr(band, "chroma", False) and band.gray.dtype == np.uint8


@functools.lru_cache(maxsize=8)
def _lut(gamma: float) -> np.ndarray:
    """The 8-bit code -> linear light table (0-255 scale) of ``gamma`` (read-only)."""
    lut = (255.0 * (np.arange(256) / 255.0) ** gamma).astype(np.float32)
    lut.setflags(write=False)
    return lut


def _linear_band(band, y0: int, y1: int, gamma: float, sigma: float):
    """A float band of the linearised rows [y0, y1) of ``band``'s gray frame."""
    from ._wall_view import _Band
    lut = _lut(float(gamma))
    rows = band.gray[y0 - band.y0:y1 - band.y0]
    full = np.zeros((y1, rows.shape[1]), np.float32)
    full[y0:y1] = lut[rows]
    return _Band(full, y0, y1, sigma)


def relocate(band, pts: np.ndarray, nrm: np.ndarray, sign: float, q: FootGammaParams,
             sigma: float, step: float = 0.25) -> np.ndarray:
    """The ridge points ``pts`` (N, 2; their line normals ``nrm``, the foot's polarity
    ``sign``) moved to the signed gradient's peak of the linearised frame within
    ``q.window_px`` along ``nrm`` (parabolic sub-sample); points whose linear peak is
    not interior (or not positive) stay."""
    pts = np.asarray(pts, float)
    if len(pts) == 0:
        return pts
    margin = int(np.ceil(q.window_px + 3 * max(sigma, 0.5) + 3))
    y0 = max(band.y0, int(np.floor(pts[:, 1].min())) - margin)
    y1 = min(band.y1, int(np.ceil(pts[:, 1].max())) + margin + 1)
    if y1 - y0 < 3:
        return pts
    lin = _linear_band(band, y0, y1, float(q.gamma), sigma)
    offs = np.arange(-q.window_px, q.window_px + 1e-9, step)
    if len(offs) < 3:
        return pts                     # a window under one step: no interior peak
    grid = pts[:, None, :] + offs[None, :, None] * nrm[:, None, :]
    a, _ = lin.aligned(grid, np.broadcast_to(nrm[:, None, :], grid.shape))
    v = sign * a
    k = np.argmax(v, 1)
    rows = np.arange(len(v))
    ok = (k > 0) & (k < len(offs) - 1) & (v[rows, k] > 0)
    kk = np.clip(k, 1, len(offs) - 2)
    va, vb, vc = v[rows, kk - 1], v[rows, kk], v[rows, kk + 1]
    den = va - 2 * vb + vc
    frac = np.where(np.abs(den) > 1e-12, 0.5 * (va - vc) / np.where(den == 0, 1.0, den), 0.0)
    d = offs[kk] + np.clip(frac, -0.5, 0.5) * step
    return pts + np.where(ok, d, 0.0)[:, None] * nrm
