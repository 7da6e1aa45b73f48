"""Evidence that a floor line is a wall's foot and not a seam, a card's or a box's edge.

The wall detector (:mod:`.wall`) finds long straight step edges on the floor and scores
them.  A plank's end seam, a grout line, a card's far edge or a box's front edge all
pass those tests, and a parallel seam passes for a baseboard's top edge.  What they
lack is what a wall *is*: a vertical plane standing on the floor that hides the floor
behind it.  :func:`assess` measures that occlusion where the candidate predicts it
(top-down), with or without a top edge above the line, in three ways:

The floor's lines go on across it (:func:`continuation`)
    The floor in front of the line is read as an intensity profile along the line,
    each value the mean over 3-35 cm of floor toward the camera, along the direction
    (within ``max_turn_deg`` of the line's normal) where the profile is sharpest: the
    floor's own receding lines, seams, grout, plank tone steps.  The same floor lines
    are read *behind* the line, at the pixels where the floor would be seen were there
    no wall (3-35 cm and 35-120 cm behind).  Behind a wall's foot those pixels show the
    wall and the two profiles are unrelated; behind a seam, a card's or a box's edge
    the floor's lines continue at the same places along the line, and the profiles
    correlate (``min_continue_corr``).
Receding texture behind it (:func:`anisotropy`)
    Lines on the floor across the candidate point, in the image, at their vanishing
    point; lines on a wall are horizontal or vertical.  Where the floor would be seen
    behind the line, the edge energy along the images of the receding floor lines is
    compared with that along directions turned ±45° from them (isotropic paint and
    sensor noise give about 1, in any perspective).  Samples where a vertical line's
    image, or that of a line along the candidate, is within 20° of the receding line's
    are skipped (a wall's casings and legs, its baseboard top seen obliquely near the
    horizon).  Receding texture just behind the line is floor seen past it
    (``max_aniso_near``).
Extent
    A card's or a board's edge ends inside the floor; a wall's foot runs to the frame's
    border, a corner (:func:`._wall_verdicts._corner_ends`) or fades toward its vanishing point.
    An extent with neither end explained is rejected (``min_ends_explained``).

The profiles and the anisotropy need floor texture: over a plain floor, or where the
floor in front or behind is out of view, they abstain (NaN) and the detector's other
tests decide.  What the evidence does not catch on the synthesized sets (see
docs/wall_evidence.md): plank seams whose floor's lines all run *along* the candidate
(planks parallel to it; their end seams are few), with a parallel seam as the
"baseboard top"; and a box's front edge, whose box face above hides the floor as a wall
would.

:func:`assess` returns the measurements and a verdict (``None`` or the reason the
candidate is not a wall); :func:`.wall._hypotheses` drops a rejected candidate and
records it (``details["rejected"]``, the record's ``rejected``).
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import cv2
import numpy as np

from ..errors import InputError, require_number

__all__ = ["EvidenceParams", "FloorGradient", "assess", "continuation", "anisotropy",
           "floor_anisotropy", "TERMS"]

#: the measurements :func:`assess` adds to a hypothesis's terms and a rejection's record
TERMS = ("corr_near", "corr_far", "aniso_near", "aniso_far", "ends_explained")


@dataclass(frozen=True)
class EvidenceParams:
    """Parameters of :func:`assess` (metres, degrees); ratios, not fits to one renderer.

    Attributes
    ----------
    min_continue_corr : float
        The floor's profile in front of the line and the one read behind it correlate
        at least this much (0.65): the floor's lines go on across the line, no wall
        stands on it.  Profiles of unrelated texture correlate near 0; a wall's true
        foot gave at most 0.6 on the synthesized sets (95 % below 0.4).
    max_aniso_near : float
        :func:`anisotropy` of what is seen where the floor would continue 3-35 cm
        behind the line (1.5): receding texture there is floor seen past the candidate
        (isotropic paint gives about 1).  The band 35-120 cm behind is measured and
        recorded (``aniso_far``) but does not decide: it reaches up a wall's plane to
        its trim and fixtures, and on the protocol's prop wall at 45° it gave 3-4 on
        true walls.
    min_ends_explained : int
        Ends of the seen extent that must stand at the frame's border, a corner or a
        fading, foreshortened stretch: an extent ending inside the frame at both ends,
        at no corner, is a bounded object's edge (a card, a board, a rug).  0 (off):
        a free-standing wall panel -- the thesis's prop wall through a wide lens shows
        both its ends, and its end edges are not found as corners there -- is bounded
        too; with 1, 120 wide-lens protocol images lost two true walls (and TP 90.8
        -> 90.0 %, an FP more) for two of 48 bare floors less given a wall.
    min_px_per_m : float
        The visible rest of the line beyond an end counts as faded toward its
        vanishing point when it has fewer image pixels than this per metre (100).
    max_oblique_deg : float
        The anisotropy is measured only where the candidate's plane is seen within this
        angle of square on (55°): seen more obliquely, paint is foreshortened along the
        line and its image texture is no longer isotropic.
    max_turn_deg : float
        The floor's receding lines are searched up to this angle from the candidate's
        normal (6°): a floor laid square to a wall within a few degrees, a seam's own
        floor square to it.
    soft_corr, soft_aniso : (float, float)
        The bands (below, above) around ``min_continue_corr`` ((0, 0.07): a wall's
        true foot gave up to 0.63, so none below it) and ``max_aniso_near`` ((0.15,
        0.15)) in which the verdict is soft: inside a band the candidate is not
        rejected but its confidence ``soft`` falls linearly from 1 at the band's low end
        to 0 at its high end, and the caller multiplies its evidence (its rank) by it
        (the two combined as a product) and its quality (its confidence) by
        ``soft_quality``, the same fall over the band's part above the threshold only
        (a true wall's anisotropy of 1.45 kept its confidence 0.69 and stays bound).  A hard cut there decided between walls on a
        pose change of 0.05 mm (anisotropy 1.49 against 1.51).  (0, 0): the hard cut.
    doubt_binds_none : bool
        A hypothesis ranked below the best wall only by its discount (its evidence
        before it above the best's) leaves the ranking in doubt: no wall is bound, the
        hypotheses are kept for the target's vote (:mod:`._wall_doubt`).
    """

    min_continue_corr: float = 0.65
    max_aniso_near: float = 1.5
    soft_corr: tuple = (0.0, 0.07)
    soft_aniso: tuple = (0.15, 0.15)
    doubt_binds_none: bool = True
    min_ends_explained: int = 0
    min_px_per_m: float = 100.0
    max_turn_deg: float = 6.0
    max_oblique_deg: float = 55.0

    def __post_init__(self):
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name == "doubt_binds_none":
                if not isinstance(v, bool):
                    raise InputError(f"expected true or false, got {v!r:.40}", field=f.name)
                continue
            for x in (v if isinstance(v, tuple) else (v,)):
                require_number(x, f.name, allow_zero=True)
            if isinstance(v, tuple) and f.name.startswith("soft_"):
                if len(v) != 2:
                    raise InputError(f"expected (below, above), got {v!r}", field=f.name)
            elif isinstance(v, tuple) and (len(v) != 2 or v[0] >= v[1]):
                raise InputError(f"expected (low, high) with low < high, got {v!r}",
                                 field=f.name)


class FloorGradient:
    """The whole frame smoothed (``smooth``, float32, Gaussian ``sigma``) and its Sobel
    gradient (gray levels per pixel), sampled bilinearly by ``cv2.remap``: the int16
    gradient the floor evidence reads, with the wall band's sensor noise (not
    :class:`bpcsp.features.FrameGradient`, the float one of top-down sensing, whose
    noise is its own median).

    Computed once per frame, only when a candidate needs it (the wall band covers only
    the floor and a baseboard's height; the floor behind a candidate is seen higher),
    and then only in the rows the evidence samples: an 8-bit frame with its ``sensor``
    given is smoothed and differentiated in strips of ``STRIP`` rows on demand
    (:meth:`ensure_rows`; on the bench's frames 60-300 of 480 rows are read).  A strip
    is computed from the frame's rows around it with a margin wider than the blur's and
    the Sobel's reach, so its values are the whole frame's to the bit (the 8-bit blur is
    OpenCV's fixed-point one; tests/test_evidence_kernels.py).  Given the wall's
    ``band`` (its ``smoothed`` rows: the same blur and Sobel of the same frame rows),
    the rows farther than that margin from the band's edges are copied from it instead.
    ``smooth``, ``gx`` and ``gy`` read as attributes give the whole frame."""

    #: rows per lazily computed strip (0: the whole frame at once)
    STRIP = 32

    def __init__(self, gray: np.ndarray, sigma: float = 1.0, sensor: float | None = None,
                 band=None):
        self.h, self.w = gray.shape[:2]
        self._gray = None
        self._band = None
        if self.STRIP and gray.dtype == np.uint8 and gray.ndim == 2 and sigma > 0 and \
                sensor is not None:
            # lazy: buffers now, values per strip when sampled
            self._gray, self._sigma = gray, float(sigma)
            # beyond the 8-bit blur's 3 sigma and the Sobel's one row
            self._margin = int(np.ceil(4 * sigma)) + 4
            self._smooth = np.empty((self.h, self.w), np.float32)
            # gx and gy interleaved (one remap samples both: the same values as one
            # remap each, in about 0.6 of the time); _gx, _gy are views of it
            self._gxy = np.empty((self.h, self.w, 2), np.int16)
            self._gx, self._gy = self._gxy[..., 0], self._gxy[..., 1]
            self._done = np.zeros(-(-self.h // self.STRIP), bool)
            self.sensor = float(sensor)
            sm = getattr(band, "smoothed", None)
            if sm is not None and sm[0].shape == (band.y1 - band.y0, self.w):
                # the wall band's rows (the same blur and Sobel of the same rows) where
                # its own border does not reach: they are the whole frame's
                b0 = band.y0 if band.y0 == 0 else band.y0 + self._margin
                b1 = band.y1 if band.y1 == self.h else band.y1 - self._margin
                if b1 > b0:
                    self._band = (b0, b1, band.y0, sm)
            return
        g = gray if gray.dtype in (np.uint8, np.float32) else gray.astype(np.float32)
        if sigma > 0:
            g = cv2.GaussianBlur(g, (0, 0), sigma)
        self._smooth = g if g.dtype == np.float32 else g.astype(np.float32)
        if g.dtype == np.uint8:
            # one int16 pass for both 3x3 Sobel derivatives (8x gray levels per pixel)
            self._gx, self._gy = cv2.spatialGradient(g)
        else:
            self._gx = cv2.Sobel(g, cv2.CV_32F, 1, 0, ksize=3)
            self._gy = cv2.Sobel(g, cv2.CV_32F, 0, 1, ksize=3)
        self._gxy = cv2.merge([self._gx, self._gy])
        self._gx, self._gy = self._gxy[..., 0], self._gxy[..., 1]
        if sensor is None:
            # sensor noise: the 10th percentile of a Rayleigh magnitude is 0.46 sigma,
            # its median 1.18 sigma (as the wall band's sensor estimate)
            mag = cv2.magnitude(self._gx[::4, ::4].astype(np.float32),
                                self._gy[::4, ::4].astype(np.float32)) * 0.125
            sensor = 2.5 * float(np.percentile(mag, 10))
        self.sensor = float(sensor)

    def ensure_rows(self, y0: int, y1: int) -> None:
        """Compute the strips that hold rows ``y0 .. y1 - 1`` (clipped to the frame) and
        are not computed yet, in one pass over their span."""
        if self._gray is None:
            return
        st = self.STRIP
        # (the last strip may be partial: a frame height not a multiple of STRIP)
        i0, i1 = max(0, int(y0)) // st, -(-min(self.h, int(y1)) // st)
        todo = np.flatnonzero(~self._done[i0:i1])
        if not todo.size:
            return
        r0, r1 = (i0 + int(todo[0])) * st, min(self.h, (i0 + int(todo[-1]) + 1) * st)
        if self._band is not None:
            b0, b1, off, (g, gx, gy) = self._band
            c0, c1 = max(r0, b0), min(r1, b1)
            if c1 > c0:                          # copied from the band
                self._smooth[c0:c1] = g[c0 - off:c1 - off]
                # (one interleaving pass into the rows of _gxy: 3-4x a copy per view)
                cv2.merge([gx[c0 - off:c1 - off], gy[c0 - off:c1 - off]],
                          dst=self._gxy[c0:c1])
                for a, b in ((r0, c0), (c1, r1)):   # the rest above and below it
                    if b > a:
                        self._compute(a, b)
            else:
                self._compute(r0, r1)
        else:
            self._compute(r0, r1)
        self._done[r0 // st:-(-r1 // st)] = True

    def _compute(self, r0: int, r1: int) -> None:
        """Rows r0 .. r1 - 1 smoothed and differentiated from the frame's rows around
        them (a margin beyond the blur's and the Sobel's reach: the whole frame's values)."""
        m = self._margin
        a, b = max(0, r0 - m), min(self.h, r1 + m)
        g = cv2.GaussianBlur(self._gray[a:b], (0, 0), self._sigma)
        gx, gy = cv2.spatialGradient(g)
        self._smooth[r0:r1] = g[r0 - a:r1 - a]
        cv2.merge([gx[r0 - a:r1 - a], gy[r0 - a:r1 - a]], dst=self._gxy[r0:r1])

    def _ensure_at(self, y: np.ndarray) -> None:
        """The rows bilinear samples at image rows ``y`` read (NaN and points outside
        the frame read none)."""
        if self._gray is None:
            return
        y = np.asarray(y)
        if not y.size:
            return
        lo, hi = y.min(), y.max()
        if not (lo > -1 and hi < self.h):
            # NaN or rows outside the frame among them: only the others count (the
            # mask and its copy only then: the maps hold 10-60 thousand points)
            y = y[(y > -1) & (y < self.h)]
            if not y.size:
                return
            lo, hi = y.min(), y.max()
        self.ensure_rows(int(np.floor(lo)), int(np.floor(hi)) + 2)

    @property
    def smooth(self) -> np.ndarray:
        self.ensure_rows(0, self.h)
        return self._smooth

    @property
    def gx(self) -> np.ndarray:
        self.ensure_rows(0, self.h)
        return self._gx

    @property
    def gy(self) -> np.ndarray:
        self.ensure_rows(0, self.h)
        return self._gy

    def smooth_at(self, q: np.ndarray) -> np.ndarray:
        """``smooth`` with (at least) the rows a remap at the map ``q`` (..., 2) reads
        computed."""
        self._ensure_at(q[..., 1])
        return self._smooth

    def sample(self, xy: np.ndarray) -> np.ndarray:
        """(..., 2) gradient at pixels ``xy`` (..., 2); 0 outside the frame."""
        shape = np.shape(xy)[:-1]
        q = np.ascontiguousarray(np.reshape(xy, (1, -1, 2)), np.float32)
        self._ensure_at(q[..., 1])
        out = np.empty((q.shape[1], 2), np.float32)
        step = 30000                                   # remap's map width limit
        for i in range(0, q.shape[1], step):
            # both components in one remap of the interleaved image (per channel the
            # same interpolation as a remap of each)
            out[i:i + step] = cv2.remap(self._gxy, q[:, i:i + step], None,
                                        cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT,
                                        borderValue=0).reshape(-1, 2)
        out *= 0.125                                   # Sobel's 8x to gray levels / px
        return out.reshape(shape + (2,))


def _inside(view, uv: np.ndarray, margin: float = 2.0) -> np.ndarray:
    cam = view.camera
    with np.errstate(invalid="ignore"):
        return np.isfinite(uv).all(-1) & (uv[..., 0] >= margin) & \
            (uv[..., 0] <= cam.width - 1 - margin) & (uv[..., 1] >= margin) & \
            (uv[..., 1] <= cam.height - 1 - margin)


#: profile samples nearer than this (px) to the candidate line's image are skipped
_MIN_SEP_PX = 4.0
#: points nearer than this (m) in front of the camera are behind it (_wall_view._MIN_DEPTH)
_MIN_DEPTH = 1e-3
#: the profiles' map through the compiled kernel (bpcsp.detectors._evidence_kernels);
#: False: the numpy reference (tests)
USE_KERNELS = True


def _profile(view, img: "np.ndarray | FloorGradient", foot0, u, r, s, d, max_range: float):
    """Mean intensity over ``d`` of the floor points ``foot0 + s u + d r`` for each
    direction ``r`` (A, 2): profiles (A, S), NaN where fewer than a third of the points
    are in view, high-passed along s (minus their Gaussian smoothing over 6 samples),
    or None where fewer than 32 values are; and the counts (A, S).  One projection and
    one remap for all directions."""
    r = np.atleast_2d(r)
    pin = getattr(view, "_pinhole", None)
    if USE_KERNELS and pin is not None:
        # the map and the masks below in one compiled pass (bpcsp.detectors.
        # _evidence_kernels; equal to rounding)
        from ._evidence_kernels import profile_map

        cam = view.camera
        q, ok = profile_map(np.asarray(foot0, float), np.asarray(u, float),
                            np.ascontiguousarray(r, dtype=float), np.asarray(s, float),
                            np.asarray(d, float), np.asarray(view.C, float),
                            np.ascontiguousarray(view.R, dtype=float), *pin,
                            float(cam.width), float(cam.height), float(max_range),
                            _MIN_SEP_PX, _MIN_DEPTH)
    else:
        q, ok = _profile_map(view, foot0, u, r, s, d, max_range)
    if isinstance(img, FloorGradient):      # only the rows the map reads are computed
        img = img.smooth_at(q)
    v = cv2.remap(img, q, None, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT,
                  borderValue=0).reshape(ok.shape)
    cnt = ok.sum(1)                                              # (A, S)
    with np.errstate(invalid="ignore", divide="ignore"):
        prof = np.where(cnt >= max(2, len(d) // 3), (v * ok).sum(1) / cnt, np.nan)
    out = [None] * len(prof)
    goods = np.isfinite(prof)
    rows = np.flatnonzero(goods.sum(1) >= 32)
    if not rows.size:
        return out, cnt
    # high-pass over the valid stretch (the lighting's slow change removed): each row
    # filled, then all rows smoothed along s in one GaussianBlur (a 37 x 1 kernel
    # touches no other row: the same values as one call per row)
    x = np.arange(len(s))
    filled = np.empty((len(rows), len(s)))
    for i, j in enumerate(rows):
        good = goods[j]
        filled[i] = np.interp(x, np.flatnonzero(good), prof[j][good])
    smooth = cv2.GaussianBlur(filled.astype(np.float32), (37, 1), 6.0,
                              borderType=cv2.BORDER_REFLECT)
    for i, j in enumerate(rows):
        out[j] = np.where(goods[j], filled[i] - smooth[i], np.nan)
    return out, cnt


def _profile_map(view, foot0, u, r, s, d, max_range: float):
    """:func:`_profile`'s remap map (A*D, S, 2) float32 (-10 where masked) and mask
    (A, D, S) in numpy (the reference of :func:`._evidence_kernels.profile_map`, and
    the path of a camera with distortion)."""
    pts = np.zeros((len(r), len(d), len(s), 3))
    pts[..., :2] = foot0 + s[None, None, :, None] * u + \
        d[None, :, None, None] * r[:, None, None, :]
    uv = view.project(pts)
    dx, dy = pts[..., 0] - view.c2[0], pts[..., 1] - view.c2[1]
    ok = _inside(view, uv) & (dx * dx + dy * dy <= max_range * max_range)
    # only samples clear of the line's own image (its blurred edge): seen at a grazing
    # angle, a few centimetres in front of and behind the line are the same pixels
    line = np.zeros((len(s), 3))
    line[:, :2] = foot0 + s[:, None] * u
    uv_line = view.project(line)
    with np.errstate(invalid="ignore"):
        ok &= np.hypot(*(uv - uv_line).transpose(3, 0, 1, 2)) >= _MIN_SEP_PX
    q = np.ascontiguousarray(np.where(ok[..., None], uv, -10.0), np.float32)
    # the map as (directions x depths) rows of len(s) columns: remap's maps stay below
    # SHRT_MAX on each side
    return q.reshape(-1, len(s), 2), ok


def _ncc(a: np.ndarray, b: np.ndarray) -> float:
    """Normalised cross-correlation of two profiles (NaN when either is flat)."""
    a, b = a - a.mean(), b - b.mean()
    den = float(np.sqrt((a * a).sum() * (b * b).sum()))
    return float((a * b).sum() / den) if den > 0 else float("nan")


def continuation(view, img: "np.ndarray | FloorGradient", sensor: float, phi: float, rho: float, s0: float,
                 s1: float, max_range: float, ep: "EvidenceParams | None" = None) -> dict:
    """Whether the floor's lines *across* the candidate continue behind it.

    The floor in front of the line is read as an intensity profile along the line
    (each value the mean over 3–35 cm of the floor straight toward the camera, the
    direction turned by up to ±``max_turn_deg`` to where the profile is sharpest:
    the floor's own receding lines, seams, grout, plank tone steps), and the same
    floor lines are read *behind* the line as if the floor continued there (3–35 cm
    and 35–120 cm behind, where the floor would be seen were there no wall).  Behind
    a wall's foot those pixels show the wall's paint, and the two profiles are
    unrelated; behind a seam, a card's or a box's edge the floor's lines go on at the
    same places along the line, and the profiles correlate.

    Returns ``corr_near``, ``corr_far`` (normalised cross-correlation, NaN where the
    band is out of view), ``snr`` (the front profile's RMS over the RMS that sensor
    noise would give) and ``turn_deg``."""
    ep = ep or EvidenceParams()
    n = np.array([np.cos(phi), np.sin(phi)])
    u = np.array([-n[1], n[0]])
    foot0 = view.c2 - rho * n
    lo, hi = min(s0, s1), max(s0, s1)
    ends = view.project(np.array([[*(foot0 + lo * u), 0.0], [*(foot0 + hi * u), 0.0]]))
    run_px = float(np.hypot(*(ends[1] - ends[0]))) if np.isfinite(ends).all() else 200.0
    s = np.linspace(lo, hi, int(np.clip(run_px / 2.0, 64, 320)))
    out = dict(corr_near=float("nan"), corr_far=float("nan"), snr=float("nan"),
               turn_deg=float("nan"))
    # the floor in front, short of the camera's foot (a line 15 cm away, seen along)
    d_front = np.linspace(0.03, max(0.06, min(0.35, 0.8 * rho)), 8)
    best = None
    turns = np.radians(np.arange(-ep.max_turn_deg, ep.max_turn_deg + 1e-9, 3.0))
    dirs = np.cos(turns)[:, None] * n + np.sin(turns)[:, None] * u   # toward the camera
    profs, cnts = _profile(view, img, foot0, u, dirs, s, d_front, max_range)
    for a, prof, cnt in zip(turns, profs, cnts):
        if prof is None:
            continue
        # np.nanmean's value (the NaNs as zeros in the same pairwise sum, over the
        # count) without its overhead: 11-15 us a direction instead of 30-45
        p2 = prof ** 2
        nan = np.isnan(p2)
        e = float(np.sqrt(np.where(nan, 0.0, p2).sum() / (p2.size - np.count_nonzero(nan))))
        if best is None or e > best[0]:
            best = (e, a, prof, cnt)
    if best is None:
        return out
    e, a, front, cnt = best
    sigma = max(sensor / 1.18, 1e-3) * 0.5      # the 1-px blur's noise, gray levels
    # the median count where there is one (np.nanmedian's value, without its masked
    # arrays: 0.1-0.2 ms; a profile that is not None has counts)
    n_eff = max(float(np.median(cnt[cnt > 0])), 1.0)
    out["snr"] = e / (sigma / np.sqrt(n_eff))
    out["turn_deg"] = float(np.degrees(a))
    r_back = -(np.cos(a) * n + np.sin(a) * u)          # the same lines, behind the line
    for key, d in (("corr_near", np.linspace(0.03, 0.35, 8)),
                   ("corr_far", np.linspace(0.35, 1.2, 8))):
        back = _profile(view, img, foot0, u, r_back, s, d, max_range)[0][0]
        if back is None:
            continue
        both = np.isfinite(front) & np.isfinite(back)
        if both.sum() < 32:
            continue
        out[key] = max(_ncc(front[both], back[both]),
                       # where the lines are (|slope| of the profile): seams line up
                       # across the line even where the planks' tones on the two
                       # sides differ (staggered planks)
                       _ncc(np.abs(np.diff(front))[both[1:] & both[:-1]],
                            np.abs(np.diff(back))[both[1:] & both[:-1]]))
    return out


def anisotropy(view, fg: FloorGradient, fxy: np.ndarray, n: np.ndarray,
               min_vertical_deg: float = 20.0, bin_deg: float = 10.0):
    """How much edge energy seen at the floor points ``fxy`` (..., 2) lies along the
    images of the floor lines along ``n`` through them (the receding lines), over that
    along image directions turned ±45° from them: (ratio, samples used).

    At each sample the image direction of the floor line along ``n`` is the image of
    the point and of the point 1 mm along ``n``; the gradient's magnitude counts for
    the receding line when the gradient is within ``bin_deg`` of that line's image
    normal, and for the reference when within ``bin_deg`` of the normal turned by ±45°
    (half of the two).  Isotropic texture (paint, noise) gives about 1 whatever the
    perspective, a floor's receding seams and grain several.  Samples where the image
    of a vertical line through the pixel, or that of a floor line along the candidate
    (``u``), lies within ``min_vertical_deg`` of the receding line's are skipped: a
    wall's vertical edges (casings, legs) and its horizontal ones (a baseboard's top,
    seen obliquely near the horizon) are seen there along nearly the same image line.
    NaN with fewer than 48 samples in view."""
    apart = np.sin(np.radians(min_vertical_deg))
    pin = getattr(view, "_pinhole", None)
    if USE_KERNELS and pin is not None:
        # the geometry below in one compiled pass (equal to rounding)
        from ._evidence_kernels import anisotropy_dirs

        cam = view.camera
        uv, dn, ok = anisotropy_dirs(np.ascontiguousarray(np.reshape(fxy, (-1, 2)),
                                                          dtype=float),
                                     np.asarray(n, float), np.asarray(view.C, float),
                                     np.ascontiguousarray(view.R, dtype=float), *pin,
                                     float(cam.width), float(cam.height), float(apart),
                                     _MIN_DEPTH)
    else:
        uv, dn, ok = _anisotropy_dirs(view, fxy, n, apart)
    if ok.sum() < 48:
        return float("nan"), int(ok.sum())
    g = fg.sample(uv[ok]).astype(float)
    dn = dn[ok]
    mag = np.hypot(g[:, 0], g[:, 1])
    # the gradient's angle from the receding line's image normal, folded to [0, 90]
    c = np.abs(g[:, 0] * -dn[:, 1] + g[:, 1] * dn[:, 0]) / np.maximum(mag, 1e-9)
    ang = np.degrees(np.arccos(np.clip(c, 0.0, 1.0)))
    e_n = float(mag[ang <= bin_deg].sum())
    e_ref = float(mag[np.abs(ang - 45.0) <= bin_deg].sum()) / 2.0
    return e_n / max(e_ref, 1e-9), int(ok.sum())


def _anisotropy_dirs(view, fxy: np.ndarray, n: np.ndarray, apart: float):
    """:func:`anisotropy`'s pixels, receding-line directions and mask in numpy (the
    reference of :func:`._evidence_kernels.anisotropy_dirs`; cameras with
    distortion)."""
    u = np.array([-n[1], n[0]])
    pts = np.zeros(fxy.shape[:-1] + (4, 3)).reshape(-1, 4, 3)
    pts[:, :, :2] = fxy.reshape(-1, 1, 2)
    pts[:, 1, :2] += 1e-3 * n
    pts[:, 2, 2] = 1e-3
    pts[:, 3, :2] += 1e-3 * u
    uv4 = view.project(pts)
    uv = uv4[:, 0]
    dn, dz, du = uv4[:, 1] - uv, uv4[:, 2] - uv, uv4[:, 3] - uv
    for d in (dn, dz, du):
        d /= np.maximum(np.hypot(d[:, 0], d[:, 1]), 1e-12)[:, None]
    ok = _inside(view, uv) & np.isfinite(dn).all(1) & np.isfinite(dz).all(1) & \
        np.isfinite(du).all(1)
    # the receding line's image told from a vertical's and from a line along the
    # candidate's (near the horizon every floor line's image is nearly horizontal)
    ok &= np.abs(dn[:, 0] * dz[:, 1] - dn[:, 1] * dz[:, 0]) >= apart
    ok &= np.abs(dn[:, 0] * du[:, 1] - dn[:, 1] * du[:, 0]) >= apart
    return uv, dn, ok


def floor_anisotropy(view, fg: FloorGradient, phi: float, rho: float, s0: float,
                     s1: float) -> dict:
    """:func:`anisotropy` along the candidate's normal of the floor in front of the line
    (3–35 cm), and of what is seen where the floor would continue behind it (3–35 cm
    and 35–120 cm behind): ``aniso_front, aniso_near, aniso_far``."""
    n = np.array([np.cos(phi), np.sin(phi)])
    u = np.array([-n[1], n[0]])
    foot0 = view.c2 - rho * n
    lo, hi = min(s0, s1), max(s0, s1)
    s = np.linspace(lo, hi, 48)
    out = {}
    for key, d in (("aniso_front", np.linspace(0.03, max(0.06, min(0.35, 0.8 * rho)), 10)),
                   ("aniso_near", -np.linspace(0.03, 0.35, 10)),
                   ("aniso_far", -np.linspace(0.35, 1.2, 10))):
        fxy = foot0 + s[None, :, None] * u + d[:, None, None] * n
        out[key] = anisotropy(view, fg, fxy, n)[0]
    return out


def _soft(x: float, threshold: float, band: tuple) -> float:
    """1 up to ``threshold - band[0]``, 0 from ``threshold + band[1]``, linear between (a
    hard step at ``threshold`` when the band is (0, 0))."""
    lo, hi = threshold - band[0], threshold + band[1]
    if hi <= lo:
        return 0.0 if x >= threshold else 1.0
    return float(np.clip((hi - x) / (hi - lo), 0.0, 1.0))


def assess(view, fg: FloorGradient, smooth: "np.ndarray | FloorGradient", phi: float, rho: float,
           s0: float, s1: float, visible, corners: int, gap_px: float,
           max_range: float, ep: "EvidenceParams | None" = None) -> dict:
    """The occlusion and extent evidence of one candidate floor line (phi, rho) seen
    over [s0, s1]: :func:`continuation`, :func:`floor_anisotropy` and the ends.

    ``smooth`` is the smoothed frame the profiles read: an array, or ``fg`` itself
    (its rows computed as they are read, :class:`FloorGradient`).
    ``visible`` is the (s_min, s_max) of the line's visible stretch in the image,
    ``corners`` how many ends of the extent stand at a vertical edge on its plane
    (:func:`._wall_verdicts._corner_ends`); an end is *explained* at a corner or within
    ``gap_px`` of the visible stretch's end (the frame's border, ``max_range``).

    Returns the measurements (``corr_near, corr_far, snr, turn_deg, aniso_front,
    aniso_near, aniso_far, ends_explained``) and ``verdict``: None, or why the
    candidate is not a wall."""
    ep = ep or EvidenceParams()
    out = continuation(view, smooth, fg.sensor, phi, rho, s0, s1, max_range, ep)
    n = np.array([np.cos(phi), np.sin(phi)])
    u = np.array([-n[1], n[0]])
    foot0 = view.c2 - rho * n
    lo, hi = min(s0, s1), max(s0, s1)
    # how obliquely the plane is seen: the angle between its normal and the horizontal
    # ray to the middle of the seen extent
    ray = foot0 + 0.5 * (lo + hi) * u - view.c2
    out["oblique_deg"] = float(np.degrees(np.arccos(np.clip(
        abs(float(ray @ n)) / max(float(np.hypot(*ray)), 1e-9), 0.0, 1.0))))
    if out["oblique_deg"] <= ep.max_oblique_deg:
        out.update(floor_anisotropy(view, fg, phi, rho, s0, s1))
    else:
        # seen obliquely, the plane's own texture is foreshortened along the line and
        # no longer isotropic in the image: the anisotropy cannot tell
        out.update(aniso_front=float("nan"), aniso_near=float("nan"),
                   aniso_far=float("nan"))

    def px(a, b):
        q = np.zeros((2, 3))
        q[:, :2] = foot0 + np.array([a, b])[:, None] * u
        uv = view.project(q)
        return float(np.hypot(*(uv[1] - uv[0]))) if np.isfinite(uv).all() else 0.0

    def explained(a, b):
        # the rest of the visible line beyond the end: at the frame's border (within a
        # bridged gap), or so foreshortened toward its vanishing point that the foot's
        # support fades with distance
        rest = px(a, b)
        return rest <= gap_px or rest < ep.min_px_per_m * abs(b - a)

    at_border = int(explained(min(visible), lo)) + int(explained(hi, max(visible)))
    out["ends_explained"] = int(min(2, at_border + int(corners)))
    verdict = None
    corr = max(np.nan_to_num(out["corr_near"], nan=-1.0),
               np.nan_to_num(out["corr_far"], nan=-1.0))
    aniso = float(np.nan_to_num(out["aniso_near"], nan=0.0))
    s_corr = _soft(corr, ep.min_continue_corr, ep.soft_corr)
    s_aniso = _soft(aniso, ep.max_aniso_near, ep.soft_aniso)
    # in the bands around the thresholds the candidate is in doubt: kept, its evidence
    # and quality discounted by the caller (``soft``), not rejected
    out["soft"] = s_corr * s_aniso
    # the quality (the confidence) is discounted only past the threshold: below it a
    # candidate in the band ranks as one in doubt but binds as confidently as before
    out["soft_quality"] = _soft(corr, ep.min_continue_corr, (0.0, ep.soft_corr[1])) * \
        _soft(aniso, ep.max_aniso_near, (0.0, ep.soft_aniso[1]))
    if s_corr <= 0.0:
        verdict = (f"the floor's lines continue behind it (profile correlation "
                   f"{corr:.2f} across the line)")
    elif s_aniso <= 0.0:
        verdict = (f"receding floor texture just behind it (anisotropy "
                   f"{out['aniso_near']:.2f})")
    elif out["ends_explained"] < ep.min_ends_explained:
        verdict = ("its seen extent ends inside the frame at both ends, at no corner "
                   "(a bounded object's edge)")
    out["verdict"] = verdict
    return out
