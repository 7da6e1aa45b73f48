"""Top-down primed edge sensing (thesis chapter 7, the Kanizsa argument; DESIGN.md 10).

Bottom-up, an edge exists only if Canny with fixed thresholds reported it.  Top-down, a
back-projection says where an edge should be, and the sensor measures there: short
profiles of the image gradient across each predicted model edge ("correspondence
lines", as in sparse contour trackers such as SRT3D), with a lower threshold than
Canny's because the prediction is the prior.  Cost scales with the predicted outline
length, not with the image area.

>>> grad = FrameGradient.from_gray(gray)                          # doctest: +SKIP
>>> res = sense_edges(grad, p1, p2, owner=owner, polarity=pol)   # doctest: +SKIP
>>> res.outline_support                                          # doctest: +SKIP

References: thesis chapter 7 and appendix A; DESIGN.md section 10.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from ..errors import InputError, require_number
from ._gray import to_gray
from ._order import median

__all__ = ["SensingParams", "FrameGradient", "SensingResult", "sense_edges",
           "polarity_towards", "segments_from_projection", "silhouette_segments"]

#: ``1 / Phi^-1(3/4)``: the median absolute deviation of a zero-mean normal variable
#: times this is its standard deviation.
MAD_TO_SIGMA = 1.4826
_INTERP = cv2.INTER_LINEAR
#: sense_edges in numpy instead of its compiled kernels (tests only)
_REFERENCE = False


@dataclass(frozen=True)
class SensingParams:
    """Parameters of :func:`sense_edges` and :meth:`FrameGradient.from_gray`.

    Attributes
    ----------
    blur_sigma : float
        Gaussian pre-blur of the frame, pixels, before the one 3x3 Sobel pass
        (``FrameGradient``).  1.0: JPEG blocks and sensor noise are averaged while a
        2-px sliver (a plate seen edge-on) still shows two separate flanks.
    step_px : float
        Spacing of the samples along a predicted edge, pixels (2.0).  Samples sit at
        the centres of equal bins, so the first one is ``step_px / 2`` from a corner.
    radius_px : float
        Half length of each profile across the edge, pixels (4.0): the sensor looks
        for the edge within +-4 px of the prediction.  Offsets of a 3-px error are
        still measured (for refinement); larger ones are not seen.
    profile_step_px : float
        Spacing of the taps of a profile, pixels (1.0); the strongest tap is refined
        by a parabola through it and its two neighbours.  Taps are read bilinearly,
        which makes a profile piecewise linear with its kinks on pixel centres: with
        taps one pixel apart the parabola's bias is at most 0.05 px (measured on exact
        step edges at all orientations), with half-pixel taps it would be 0.25 px
        (bicubic taps remove that too, at 4x the cost of the remap).
    k_sigma : float
        A tap counts as an edge when its projected gradient exceeds ``k_sigma`` times
        the frame's gradient noise sigma (3.0).  Canny's fixed ``high`` threshold of
        36 (L2 Sobel magnitude of the blurred 8-bit image) is about 4.5 gray levels
        per pixel, i.e. 6-9 sigma on the protocol's images; with the prediction as the
        prior a lower bar is enough.  False alarms: one tap exceeds 3 sigma with
        probability 0.13 % (one-sided); a profile of 9 taps holds about 3 independent
        values after the blur, so a sample on pure noise finds an "edge" in about 0.4 %
        of the profiles with a known polarity (measured: 0.43 %, and 0.25 % support;
        with ``either`` 0.72 % and 0.39 %).
    support_px : float
        A sample *supports* its edge when its peak is found and lies within
        ``support_px`` of the prediction (2.0 px).  Support is the verification
        measure (is the edge where the fit says?); offsets up to ``radius_px`` are
        reported for refinement.  2 px and not less: what the camera sees of a plate
        is a band (bevel, rim, cast shadow), and on the protocol's renders the
        strongest response at a plate's bottom edge is its shadow's border, 1.2-1.6 px
        below the model's outline at the wall.
    min_sigma : float
        Floor of the noise sigma, gray levels per pixel (0.05), for noise-free
        synthetic frames.
    edge_z : float
        The edge-level decision (``SensingResult.edge_z``, the matched filter along
        each predicted edge): an edge whose mean profile peaks at this many standard
        errors of that mean is *seen* (5.0).  Its false-alarm rate on pure noise: a
        profile of 9 taps holds about 3 independent values, so one edge of known
        polarity exceeds 5 in about 3 x 2.9e-7 = 1e-6 (2e-6 with the sign free).
    edge_contra_z : float
        ... and no third of it (in order along the edge) contradicts it: the third's
        median at the peak's tap is not below ``-edge_contra_z`` (3.0) of its standard
        errors (the opposite polarity: a dark ball over the predicted flank).  A
        third may be weak (tape, a fading sliver: the taped covers at 85 degrees show
        thirds at 2-10 and -0.7-0 sigma per sample), not reversed; on noise a third
        is below -3 in 0.13 % of cases.
    """

    blur_sigma: float = 1.0
    step_px: float = 2.0
    radius_px: float = 4.0
    profile_step_px: float = 1.0
    k_sigma: float = 3.0
    support_px: float = 2.0
    min_sigma: float = 0.05
    edge_z: float = 5.0
    edge_contra_z: float = 3.0

    def __post_init__(self):
        for name in ("step_px", "radius_px", "profile_step_px", "k_sigma", "support_px",
                     "min_sigma", "edge_z", "edge_contra_z"):
            require_number(getattr(self, name), name)
        require_number(self.blur_sigma, "blur_sigma", allow_zero=True)
        if self.profile_step_px > self.radius_px:
            raise InputError("profile_step_px must not exceed radius_px",
                             field="profile_step_px")


#: FrameGradient's two Sobels and their interleaving in one compiled pass
#: (:mod:`._gradient_kernels`, the same bits); False: cv2.Sobel twice and cv2.merge
USE_GRADIENT_KERNEL = True


@dataclass(frozen=True, eq=False)
class FrameGradient:
    """The gradient of one frame and its noise, computed once per frame.

    Attributes
    ----------
    g : (H', W', 2) float32 ndarray
        (gx, gy) in gray levels per pixel (8-bit scale) of the blurred frame, over the
        region ``origin`` .. ``origin + (W', H')`` (the whole frame unless a roi was
        given).  Image axes: x right, y down.
    origin : (2,) ndarray
        Pixel (x, y) of ``g[0, 0]`` in the full frame.
    shape : (int, int)
        (height, width) of the full frame.
    sigma : float
        Noise of one gradient component, gray levels per pixel.

    Notes
    -----
    Noise model: in a frame most pixels lie on flat surfaces, where the gradient is
    sensor noise (plus JPEG and texture); its components are about zero-mean normal.
    ``sigma = 1.4826 * median(|gx|, |gy|)`` over the region (a grid of at least 10 000
    pixels: every fifth in each direction on a full frame) is their standard
    deviation, robust to the minority of pixels on real
    edges (the median absolute deviation).  The gradient projected on any unit normal
    has the same sigma when the noise is isotropic, so a sample's strength is its
    projected gradient over ``sigma``.  Measured once per frame (or roi).
    """

    g: np.ndarray
    origin: np.ndarray
    shape: tuple
    sigma: float
    params: SensingParams

    @classmethod
    def from_gray(cls, gray, roi=None, params: SensingParams | None = None
                  ) -> "FrameGradient":
        """Blur once, Sobel once, measure the noise once.

        Parameters
        ----------
        gray : ndarray
            Gray frame: uint8 (0..255), or float (taken as 0..1, as :func:`bpcsp.io.to_gray`
            does, and scaled to 0..255 without rounding); BGR is converted.
        roi : (x0, y0, x1, y1), optional
            Only this pixel rectangle (plus a margin of the blur and the profile radius)
            is differentiated; sampling elsewhere reads zero gradient and marks the
            samples invalid.
        params : SensingParams, optional
        """
        params = params or SensingParams()
        if not isinstance(gray, np.ndarray):
            gray = to_gray(gray)                   # its error names what is wrong
        if gray.ndim == 3:
            gray = to_gray(gray)
        if gray.ndim != 2 or gray.size == 0:
            raise InputError(f"expected a 2-D gray image, got shape {gray.shape}", field="gray")
        if np.issubdtype(gray.dtype, np.floating):
            if not np.all(np.isfinite(gray)):
                raise InputError("float image contains NaN or infinity", field="gray")
        elif gray.dtype != np.uint8:
            gray = to_gray(gray)
        h, w = gray.shape
        x0 = y0 = 0
        if roi is not None:
            pad = int(np.ceil(3 * params.blur_sigma + params.radius_px + 2))
            x0 = max(0, int(np.floor(roi[0])) - pad)
            y0 = max(0, int(np.floor(roi[1])) - pad)
            x1 = min(w, int(np.ceil(roi[2])) + pad)
            y1 = min(h, int(np.ceil(roi[3])) + pad)
            if x1 - x0 < 3 or y1 - y0 < 3:
                x1, y1 = x0 + 3, y0 + 3        # empty roi: a dummy region, all invalid
                gray = np.zeros((3, 3), np.uint8)
            else:
                gray = gray[y0:y1, x0:x1]
        # the roi only is converted (elementwise: the same values as converting the frame)
        if np.issubdtype(gray.dtype, np.floating):
            img = gray.astype(np.float32) * np.float32(255.0)
        else:
            img = gray.astype(np.float32)
        if params.blur_sigma > 0:
            img = cv2.GaussianBlur(img, (0, 0), params.blur_sigma)
        # 3x3 Sobel has a gain of 8 on a ramp: / 8 gives gray levels per pixel
        if USE_GRADIENT_KERNEL and min(img.shape) >= 2:
            # both Sobels interleaved in one compiled pass (cv2's values, bit for bit:
            # ._gradient_kernels); views of it for the noise grid
            from ._gradient_kernels import sobel_pair
            g = sobel_pair(img)
            gx, gy = g[..., 0], g[..., 1]
        else:
            gx = cv2.Sobel(img, cv2.CV_32F, 1, 0, ksize=3, scale=0.125)
            gy = cv2.Sobel(img, cv2.CV_32F, 0, 1, ksize=3, scale=0.125)
            g = None
        # a grid of about 10 000 pixels or more (every 5th pixel each way on a 640 x 480
        # frame: 24 000 values, the sigma's relative standard error about 1 %); every
        # pixel in small rois.  The median (a partition) of every pixel of a 640 x 100
        # band cost more than the blur and the Sobel together.
        st = max(1, int(np.sqrt(gx.size / 10_000)))
        sub = np.abs(np.concatenate([gx[1:-1:st, 1:-1:st].ravel(),
                                     gy[1:-1:st, 1:-1:st].ravel()]))
        # (np.median's value by one single-kth partition: ._order)
        sigma = MAD_TO_SIGMA * float(median(sub)) if sub.size else 0.0
        sigma = max(sigma, params.min_sigma)
        if g is None:
            g = cv2.merge([gx, gy])
        g.setflags(write=False)
        origin = np.array([x0, y0], float)
        origin.setflags(write=False)
        return cls(g=g, origin=origin, shape=(h, w), sigma=sigma, params=params)


@dataclass(frozen=True, eq=False)
class SensingResult:
    """What :func:`sense_edges` measured, per sample, per edge and per owner.

    Per sample (S,), grouped by edge in edge order:
        ``sample_edge`` (edge index), ``base`` (S, 2) the predicted point, pixels;
        ``normal`` (S, 2) the unit normal of its edge; ``valid`` (its whole profile lies
        in the image / roi); ``strength`` (peak projected gradient / sigma);
        ``found`` (valid, peak >= k_sigma, a true local peak inside the window);
        ``offset`` (signed distance of the peak along the normal, pixels; NaN unless
        found); ``supported`` (found and ``|offset| <= support_px``); ``points`` (S, 2)
        the measured edge points ``base + offset * normal`` (NaN unless found), for
        point-to-line refinement.
    Per edge (M,):
        ``support`` (supported / valid samples; 0 with no valid sample), ``offset``
        (mean offset of the found samples; NaN if none), ``n_samples``, ``n_valid``,
        ``visible`` (valid / all samples).
    Per owner (B,) (B = owner.max() + 1):
        ``outline_support`` (supported / valid samples over all its edges, i.e. the
        supported fraction of its visible predicted outline, by length),
        ``outline_valid`` (number of valid samples), ``owner_sign`` (+1, or -1 where
        ``choose_sign`` flipped the given polarity).
    ``sigma``: the frame's gradient noise (gray levels per pixel).
    Per edge, with ``sense_edges(..., edge_level=True)`` (None otherwise), the
    edge-level decision (a matched filter along the predicted edge,
    :func:`edge_matched`): ``edge_z`` (M,) the peak of the edge's mean profile (its
    valid samples' projected gradients averaged tap by tap, each sample with the sign
    it was judged with) over the standard error of that mean, and ``edge_z_offset``
    (M,) where the peak lies (pixels along the normal; NaN where no interior peak),
    ``edge_z_thirds`` (M,) the smallest z-score of its thirds at that tap (0 with
    fewer than 6 valid samples).
    Where each sample alone is below ``k_sigma`` (sensor noise, a faint sliver) the
    edge's integrated evidence still grows as sqrt(n).
    """

    sample_edge: np.ndarray
    base: np.ndarray
    normal: np.ndarray
    valid: np.ndarray
    strength: np.ndarray
    found: np.ndarray
    offset: np.ndarray
    supported: np.ndarray
    points: np.ndarray
    support: np.ndarray
    edge_offset: np.ndarray
    n_samples: np.ndarray
    n_valid: np.ndarray
    owner: np.ndarray
    outline_support: np.ndarray
    outline_valid: np.ndarray
    owner_sign: np.ndarray
    sigma: float
    edge_z: "np.ndarray | None" = None
    edge_z_offset: "np.ndarray | None" = None
    edge_z_thirds: "np.ndarray | None" = None

    @property
    def visible(self) -> np.ndarray:
        return self.n_valid / np.maximum(self.n_samples, 1)

    def translation(self, max_offset_px: float | None = None):
        """Per owner, the image translation that best moves its predicted edges onto
        the measured points: least squares of ``normal . t = offset`` over its found
        samples (the point-to-line residuals of a rigid 2-D shift).

        Parameters
        ----------
        max_offset_px : float, optional
            Use only samples with ``|offset|`` up to this (default: all found).

        Returns
        -------
        t : (B, 2) ndarray
            Pixels; NaN where the normals do not span two directions (fewer than two
            non-parallel edges found): ``t_along`` below still holds.
        t_along : (B, 2) ndarray
            The minimum-norm solution (for an owner whose found edges are all parallel,
            e.g. the two long edges of a plate seen edge-on: the shift across them).
        n_points : (B,) int
        """
        nb = len(self.outline_support)
        ok = self.found if max_offset_px is None else \
            self.found & (np.abs(np.nan_to_num(self.offset)) <= max_offset_px)
        o = self.owner[self.sample_edge[ok]]
        nx, ny, off = self.normal[ok, 0], self.normal[ok, 1], self.offset[ok]
        a = np.stack([np.bincount(o, nx * nx, nb), np.bincount(o, nx * ny, nb),
                      np.bincount(o, ny * ny, nb)], 1)
        b = np.stack([np.bincount(o, nx * off, nb), np.bincount(o, ny * off, nb)], 1)
        mat = np.stack([np.stack([a[:, 0], a[:, 1]], 1), np.stack([a[:, 1], a[:, 2]], 1)], 1)
        pinv = np.linalg.pinv(mat, rcond=1e-3)
        t_along = np.einsum("bij,bj->bi", pinv, b)
        det = a[:, 0] * a[:, 2] - a[:, 1] ** 2
        tr = a[:, 0] + a[:, 2]
        full = det > 0.05 * np.maximum(tr, 1e-12) ** 2
        t = np.where(full[:, None], t_along, np.nan)
        return t, t_along, np.bincount(o, minlength=nb).astype(int)

    def edge_lines(self, min_points: int = 3):
        """Total-least-squares line through each edge's measured points.

        Returns
        -------
        centre : (M, 2) ndarray, direction : (M, 2) ndarray (unit), n_points : (M,) int
            NaN rows for edges with fewer than ``min_points`` found samples.
        """
        m = len(self.support)
        ok = self.found
        e = self.sample_edge[ok]
        p = self.points[ok]
        cnt = np.bincount(e, minlength=m).astype(float)
        mean = np.stack([np.bincount(e, p[:, 0], m), np.bincount(e, p[:, 1], m)], 1) / \
            np.maximum(cnt, 1)[:, None]
        q = p - mean[e]
        sxx = np.bincount(e, q[:, 0] ** 2, m)
        syy = np.bincount(e, q[:, 1] ** 2, m)
        sxy = np.bincount(e, q[:, 0] * q[:, 1], m)
        ang = 0.5 * np.arctan2(2 * sxy, sxx - syy)
        direction = np.stack([np.cos(ang), np.sin(ang)], 1)
        bad = cnt < min_points
        mean[bad] = np.nan
        direction[bad] = np.nan
        return mean, direction, cnt.astype(int)


def segments_from_projection(uv: np.ndarray, edges: np.ndarray):
    """Predicted segments of N projected models: ``p1, p2`` (N*E, 2), ``owner`` (N*E,),
    ``model_edge`` (N*E,), back-projection-major; segments with a NaN end are dropped.

    ``uv`` is ``(N, P, 2)`` (or ``(P, 2)``) as :meth:`bpcsp.geometry.Camera.project`
    returns, ``edges`` the model's ``(E, 2)`` point index pairs.
    """
    uv = np.asarray(uv, float)
    if uv.ndim == 2:
        uv = uv[None]
    edges = np.asarray(edges, int).reshape(-1, 2)
    n, e = len(uv), len(edges)
    p1 = uv[:, edges[:, 0]].reshape(-1, 2)
    p2 = uv[:, edges[:, 1]].reshape(-1, 2)
    owner = np.repeat(np.arange(n), e)
    model_edge = np.tile(np.arange(e), n)
    ok = np.all(np.isfinite(p1), 1) & np.all(np.isfinite(p2), 1)
    return p1[ok], p2[ok], owner[ok], model_edge[ok]


def polarity_towards(p1, p2, inside, sign) -> np.ndarray:
    """Polarity of each segment for :func:`sense_edges` from "the side of ``inside``
    is brighter (``sign`` = +1) / darker (-1) / unknown (0)".

    ``inside`` is (M, 2) or (2,) pixels (e.g. each back-projection's projected
    centre, indexed by owner); ``sign`` a scalar or (M,).  Returns (M,) in {-1, 0, +1}
    relative to the segment's normal ``(-dy, dx) / |d|`` (d = p2 - p1).
    """
    p1 = np.asarray(p1, float).reshape(-1, 2)
    p2 = np.asarray(p2, float).reshape(-1, 2)
    d = p2 - p1
    nrm = np.stack([-d[:, 1], d[:, 0]], 1)
    side = np.nan_to_num(np.sign(np.einsum("ij,ij->i", np.asarray(inside, float)
                                           - 0.5 * (p1 + p2), nrm)))
    return (side * np.broadcast_to(np.sign(sign), side.shape)).astype(np.int8)


def _remap(g: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Bilinear samples of the 2-channel ``g`` at pixel coordinates (any shape), in one
    ``cv2.remap`` call (maps are reshaped to respect its 32767-per-side limit)."""
    shape = x.shape
    n = x.size
    if n == 0:
        return np.zeros(shape + (2,), np.float32)
    cols = shape[-1] if (len(shape) == 2 and shape[0] < 32767 and shape[1] < 32767) \
        else 4096
    rows = -(-n // cols)
    mx = np.zeros(rows * cols, np.float32)
    my = np.zeros(rows * cols, np.float32)
    mx[:n] = x.ravel()
    my[:n] = y.ravel()
    out = cv2.remap(g, mx.reshape(rows, cols), my.reshape(rows, cols), _INTERP,
                    borderMode=cv2.BORDER_CONSTANT, borderValue=0)
    return out.reshape(-1, 2)[:n].reshape(shape + (2,))


def sense_edges(grad: FrameGradient, p1, p2, *, owner=None, polarity=None,
                choose_sign: "bool | str" = False,
                params: SensingParams | None = None,
                edge_level: bool = False) -> SensingResult:
    """Measure the frame's gradient across predicted edges.

    Parameters
    ----------
    grad : FrameGradient
        The frame's gradient and noise (:meth:`FrameGradient.from_gray`).
    p1, p2 : (M, 2) array_like
        Predicted edge endpoints, pixels (full-frame coordinates).
    owner : (M,) array_like of int, optional
        The back-projection each edge belongs to (default: all 0).
    polarity : scalar or (M,) array_like, optional
        Expected sign of the intensity change along the edge normal ``(-dy, dx)/|d|``:
        +1 brighter on the normal's side, -1 darker, 0 either (default).  See
        :func:`polarity_towards`.
    choose_sign : bool
        ``polarity`` is known up to one sign per owner (a plate brighter *or* darker
        than its wall, the same all round): both signs are measured (from the same
        samples) and each owner keeps the one with the higher outline support
        (``SensingResult.owner_sign``).  Stricter than ``polarity=0``, which lets every
        sample pick its own sign: seen edge-on, a plate is a 2-px sliver and with a
        free sign each flank's profile grabs the other, stronger flank.
        ``"edge"``: the sign is chosen per edge instead (each edge keeps the sign with
        more supported samples): a white plate on a white wall is seen by its rim's
        shading and its cast shadow, brighter than the wall on one side and darker on
        the other; for plates seen obliquely or square on, not edge-on.
        ``owner_sign`` is then the sign most of the owner's samples took.
    params : SensingParams, optional
        Default: the gradient's own parameters.
    edge_level : bool
        Also the edge-level decision (``edge_z``, ``edge_z_offset``, ``edge_z_thirds``;
        None otherwise): 3-6x the cost of the per-sample pass (a sort of each edge's
        taps), so only where it is used.

    Returns
    -------
    SensingResult

    Notes
    -----
    1. Samples every ``step_px`` along each edge (bin centres; at least one per edge).
    2. At each sample a profile of taps ``-radius_px .. +radius_px`` every
       ``profile_step_px`` along the edge normal; gx, gy at all taps of all samples of
       all edges come from one bilinear ``cv2.remap`` of the 2-channel gradient.
    3. The response is the gradient projected on the normal (times the polarity, or
       its absolute value when the polarity is unknown); the strongest tap, refined by
       a parabola through its neighbours, gives the sub-pixel offset; strength is the
       response over ``sigma``.  A peak on the window's border is not a peak.
    4. Per edge and per owner, counts by ``np.bincount``: no Python loop over edges or
       back-projections.
    """
    params = params or grad.params
    p1 = np.asarray(p1, float).reshape(-1, 2)
    p2 = np.asarray(p2, float).reshape(-1, 2)
    m = len(p1)
    if p2.shape != p1.shape:
        raise InputError(f"p1 and p2 differ in shape: {p1.shape} vs {p2.shape}", field="p2")
    owner = np.zeros(m, np.int64) if owner is None else np.asarray(owner, np.int64).reshape(m)
    pol = np.zeros(m) if polarity is None else \
        np.broadcast_to(np.sign(np.asarray(polarity, float)), (m,)).astype(float)
    if choose_sign not in (False, True, "owner", "edge"):
        raise InputError(f"expected False, True, 'owner' or 'edge', got {choose_sign!r}",
                         field="choose_sign")
    k = int(round(params.radius_px / params.profile_step_px))
    if m and not _REFERENCE and type(grad.sigma) is float and \
            type(params.k_sigma) in (float, int):
        out = _sense_compiled(grad, p1, p2, owner, pol, k, choose_sign, params, edge_level)
    else:
        out = _sense_reference(grad, p1, p2, owner, pol, k, choose_sign, params, edge_level)
    for v in out.values():
        v.setflags(write=False)
    return SensingResult(**out, sigma=grad.sigma)


#: gradient-noise correlation along an edge: FrameGradient's Gaussian blur (sigma_b)
#: and the Sobel's [1 2 1] / 4 across its derivative (variance 0.5 px^2) make the
#: projected gradient's noise correlated over 2 sqrt(pi) sqrt(sigma_b^2 + 0.5) px
#: (4.34 px at sigma_b = 1; measured on white noise 4.38), so samples ``step_px``
#: apart count as ``min(1, step_px / that)`` independent ones (0.46 at 2 px).
def _independent_per_sample(params) -> float:
    corr = 2.0 * np.sqrt(np.pi) * np.sqrt(params.blur_sigma ** 2 + 0.5)
    return float(min(1.0, params.step_px / corr))


def _median_profiles(v, seg, m):
    """Per group (m, T) the median, tap by tap, of the rows of ``v`` (S, T) in each
    group ``seg`` (S,) (grouped, in order; invalid rows +inf), and the valid counts:
    one sort of the groups padded to one (m, n_max, T) array."""
    s_total, t = v.shape
    cnt = np.bincount(seg, minlength=m)
    nv = np.bincount(seg, np.isfinite(v[:, 0]), m).astype(int)
    prof = np.zeros((m, t))
    if s_total == 0:
        return prof, nv.astype(float)
    start = np.cumsum(cnt) - cnt
    rank = np.arange(s_total) - start[seg]
    pad = np.full((m, max(int(cnt.max()), 1), t), np.inf, np.float32)
    pad[seg, rank] = v
    pad.sort(axis=1)
    ok_e = nv > 0
    rows = np.arange(m)
    lo = pad[rows, np.maximum(nv - 1, 0) // 2]
    hi = pad[rows, nv // 2 * ok_e]
    prof = np.where(ok_e[:, None], 0.5 * (lo + hi), 0.0)
    return prof, nv.astype(float)


def edge_matched(vals, nr, sign, seg, valid, m, k, sigma, params, either):
    """The edge-level decision of :func:`sense_edges`: per edge (M,) the z-score and
    offset of the peak of its median profile (a robust matched filter along the
    edge), and the smallest z-score of its thirds at that tap.

    ``vals`` (S, T, 2) the taps' gradients, ``nr`` (S, 2) the normals, ``sign`` (S,)
    the polarity each sample was judged with (0: either), ``either`` (M,) edges whose
    sign is free (the better of both is kept: twice the false alarms).  The profile is
    the median, tap by tap, of the edge's valid samples (an edge along less than half
    of the prediction -- a longer line crossing it -- does not count), its standard
    error ``1.2533 sigma / sqrt(n f)``, ``f`` the independent fraction per sample
    (:func:`_independent_per_sample`).  The thirds (samples in order along the edge):
    a third of the opposite polarity (a dark ball over a flank) contradicts the edge;
    0 where an edge has fewer than 6 valid samples.
    """
    s_total = len(seg)
    t = 2 * k + 1
    z = np.zeros(m)
    off = np.full(m, np.nan)
    if s_total == 0 or m == 0:
        return z, off, np.zeros(m)
    nr32 = nr.astype(np.float32)
    proj = vals[..., 0] * nr32[:, 0:1] + vals[..., 1] * nr32[:, 1:2]
    sg = np.where(sign == 0, 1.0, sign).astype(np.float64)
    v = np.where(valid[:, None], proj * sg[:, None], np.inf)
    prof, nv = _median_profiles(v, seg, m)
    flip = np.asarray(either, bool) & (np.max(-prof, 1) > np.max(prof, 1))
    prof = np.where(flip[:, None], -prof, prof)
    j = np.argmax(prof, 1)
    rows = np.arange(m)
    inner = (j > 0) & (j < 2 * k)
    jj = np.clip(j, 1, max(2 * k - 1, 1))
    a, b, c = prof[rows, jj - 1], prof[rows, jj], prof[rows, np.minimum(jj + 1, t - 1)]
    den = a - 2 * b + c
    frac = np.where(inner & (den < 0), 0.5 * (a - c) / np.where(den < 0, den, -1.0), 0.0)
    f = _independent_per_sample(params)
    # the median of n normal samples: 1.2533 sigma / sqrt(n) (n the independent ones)
    se = 1.2533 * float(sigma) / np.sqrt(np.maximum(nv * f, 1e-9))
    z = np.where(inner & (nv > 0), prof[rows, j] / se, 0.0)
    off = np.where(inner & (nv > 0), (j + np.clip(frac, -0.5, 0.5) - k) *
                   params.profile_step_px, np.nan)
    # thirds: each sample's rank along its edge
    n_all = np.bincount(seg, minlength=m)
    start = np.cumsum(n_all) - n_all
    part = np.minimum(3 * (np.arange(s_total) - start[seg]) // np.maximum(n_all[seg], 1), 2)
    pp, npv = _median_profiles(v, seg * 3 + part, 3 * m)
    pp = pp.reshape(m, 3, t)[rows, :, j] * np.where(flip, -1.0, 1.0)[:, None]
    se_p = 1.2533 * float(sigma) / np.sqrt(np.maximum(npv.reshape(m, 3) * f, 1e-9))
    z_part = np.where((nv >= 6)[:, None] & (npv.reshape(m, 3) > 0), pp / se_p, 0.0).min(1)
    return z, off, z_part


def _with_edge_z(out, vals, pol, k, grad, params, choose_sign):
    """``out`` (the fields of a SensingResult) with ``edge_z`` and ``edge_z_offset``
    from the same taps, each sample with the sign it was judged with."""
    seg, owner = out["sample_edge"], out["owner"]
    m = len(out["support"])
    sign = pol[seg].astype(float)
    either = pol == 0
    if choose_sign == "edge":
        either = np.ones(m, bool)
    elif choose_sign:
        sign = sign * out["owner_sign"][owner[seg]]
    z, off, zp = edge_matched(vals, out["normal"], sign, seg, out["valid"], m, k,
                              grad.sigma, params, either)
    out["edge_z"], out["edge_z_offset"], out["edge_z_thirds"] = z, off, zp
    return out


def _sense_reference(grad, p1, p2, owner, pol, k, choose_sign, params,
                     edge_level=False) -> dict:
    """sense_edges' numpy path (the oracle of its compiled one, and the path for
    inputs outside it): the fields of the SensingResult."""
    m = len(p1)
    d = p2 - p1
    length = np.hypot(d[:, 0], d[:, 1])
    ok_seg = np.isfinite(length) & (length > 1e-6)
    u = np.where(ok_seg[:, None], d / np.where(ok_seg, length, 1.0)[:, None], 0.0)
    nrm = np.stack([-u[:, 1], u[:, 0]], 1)
    n_per = np.where(ok_seg, np.maximum(1, np.round(np.nan_to_num(length) /
                                                    params.step_px)), 0).astype(np.int64)
    s_total = int(n_per.sum())
    seg = np.repeat(np.arange(m), n_per)
    start = np.cumsum(n_per) - n_per
    t = (np.arange(s_total) - start[seg] + 0.5) / np.maximum(n_per[seg], 1)
    base = p1[seg] + t[:, None] * d[seg]
    nr = nrm[seg]
    taps = np.arange(-k, k + 1) * params.profile_step_px                  # (T,)
    loc = base - grad.origin                                               # roi coordinates
    tx = (loc[:, 0:1] + taps[None, :] * nr[:, 0:1]).astype(np.float32)     # (S, T)
    ty = (loc[:, 1:2] + taps[None, :] * nr[:, 1:2]).astype(np.float32)
    gh, gw = grad.g.shape[:2]
    # valid: the whole profile lies inside the differentiated region (1 px of margin)
    valid = (np.minimum(tx[:, 0], tx[:, -1]) >= 1) & (np.maximum(tx[:, 0], tx[:, -1]) <= gw - 2) \
        & (np.minimum(ty[:, 0], ty[:, -1]) >= 1) & (np.maximum(ty[:, 0], ty[:, -1]) <= gh - 2)
    vals = _remap(grad.g, tx, ty)                                          # (S, T, 2)
    nr32 = nr.astype(np.float32)
    nb = int(owner.max()) + 1 if m else 0

    def peaks(sign):
        # the numpy reference of _sensing_kernels.profile_peaks
        proj = vals[..., 0] * nr32[:, 0:1] + vals[..., 1] * nr32[:, 1:2]
        sp0 = pol[seg][:, None].astype(np.float32)
        signed = proj * sp0
        if np.any(sp0 == 0):
            signed = np.where(sp0 == 0, np.abs(proj), signed)
        resp = signed if sign > 0 else np.where(sp0 == 0, signed, -signed)
        j = np.argmax(resp, axis=1) if s_total else np.zeros(0, int)
        rows = np.arange(s_total)
        peak = resp[rows, j] if s_total else np.zeros(0)
        inner = (j > 0) & (j < 2 * k)
        jj = np.clip(j, 1, 2 * k - 1)
        a, b, c = resp[rows, jj - 1], resp[rows, jj], resp[rows, jj + 1]
        den = a - 2 * b + c
        frac = np.where(inner & (den < 0), 0.5 * (a - c) / np.where(den < 0, den, -1.0), 0.0)
        off = (j + np.clip(frac, -0.5, 0.5) - k) * params.profile_step_px
        strength = peak / grad.sigma
        found = valid & inner & (strength >= params.k_sigma)
        return off, strength, found, found & (np.abs(off) <= params.support_px)

    both = bool(choose_sign) and s_total > 0
    off_all, strength, found, supported = peaks(1.0)
    if both:
        off_n, str_n, found_n, sup_n = peaks(-1.0)
    owner_sign = np.ones(nb, np.int8)
    if both:
        so = owner[seg]
        if choose_sign == "edge":
            flip_e = np.bincount(seg, sup_n, m) > np.bincount(seg, supported, m)
            flip = flip_e[seg]
            better = np.bincount(so, flip, nb) > 0.5 * np.bincount(so, minlength=nb)
        else:
            better = np.bincount(so, sup_n, nb) > np.bincount(so, supported, nb)
            flip = better[so]
        owner_sign[better] = -1
        off_all = np.where(flip, off_n, off_all)
        strength = np.where(flip, str_n, strength)
        found = np.where(flip, found_n, found)
        supported = np.where(flip, sup_n, supported)
    offset = np.where(found, off_all, np.nan)
    points = np.where(found[:, None], base + off_all[:, None] * nr, np.nan)

    n_valid = np.bincount(seg, valid, m)
    n_sup = np.bincount(seg, supported, m)
    n_found = np.bincount(seg, found, m)
    support = n_sup / np.maximum(n_valid, 1)
    edge_offset = np.bincount(seg, np.where(found, off_all, 0.0), m) / np.maximum(n_found, 1)
    edge_offset = np.where(n_found > 0, edge_offset, np.nan)
    o_valid = np.bincount(owner, n_valid, nb)
    o_sup = np.bincount(owner, n_sup, nb)
    outline = o_sup / np.maximum(o_valid, 1)
    out = _result(seg, base, nr, valid, strength, found, offset, supported, points,
                  support, edge_offset, n_per, n_valid, owner, outline, o_valid, owner_sign)
    return _with_edge_z(out, vals, pol, k, grad, params, choose_sign) if edge_level else out


def _result(seg, base, nr, valid, strength, found, offset, supported, points, support,
            edge_offset, n_per, n_valid, owner, outline, o_valid, owner_sign) -> dict:
    """The result dict of :func:`sense_edges` (both of its passes build it)."""
    return dict(sample_edge=seg, base=base, normal=nr, valid=valid, strength=strength,
                found=found, offset=offset, supported=supported, points=points,
                support=support, edge_offset=edge_offset, n_samples=n_per,
                n_valid=n_valid.astype(np.int64), owner=owner, outline_support=outline,
                outline_valid=o_valid.astype(np.int64), owner_sign=owner_sign)


def _sense_compiled(grad, p1, p2, owner, pol, k, choose_sign, params,
                    edge_level=False) -> dict:
    """:func:`_sense_reference` in compiled passes before and after its one remap
    (:mod:`._sensing_kernels`; the same bits)."""
    from ._sensing_kernels import peaks_and_tally, sample_grid

    m = len(p1)
    gh, gw = grad.g.shape[:2]
    seg, base, nr, tx, ty, valid, n_per = sample_grid(
        p1, p2, float(params.step_px), k, float(params.profile_step_px),
        float(grad.origin[0]), float(grad.origin[1]), gh, gw)
    s_total = len(seg)
    both = bool(choose_sign) and s_total > 0
    nb = int(owner.max()) + 1
    vals = _remap(grad.g, tx, ty)                                          # (S, T, 2)
    mode = 0 if not both else 2 if choose_sign == "edge" else 1
    (offset, strength, found, supported, points, n_valid, n_sup, support, edge_offset,
     outline, o_valid, owner_sign) = peaks_and_tally(
        vals, nr.astype(np.float32), pol[seg].astype(np.float32), valid, k,
        float(params.profile_step_px), grad.sigma, float(params.k_sigma),
        float(params.support_px), both, seg, owner, m, nb, base, nr, mode)
    out = _result(seg, base, nr, valid, strength, found, offset, supported, points,
                  support, edge_offset, n_per, n_valid, owner, outline, o_valid, owner_sign)
    return _with_edge_z(out, vals, pol, k, grad, params, choose_sign) if edge_level else out


def silhouette_segments(points: np.ndarray, edges: np.ndarray, thickness: float,
                        uv_of) -> tuple:
    """Predicted edges of a plate's silhouette: for each outline edge of the model (at
    the wall), the outer one of it and its copy on the front face (``thickness`` out
    along the model's +X), seen from the camera.

    Seen square on, the two coincide within a fraction of a pixel; seen edge-on (85
    degrees) the plate is a sliver about as wide as its thickness, and the back
    outline's far edge lies *inside* it (no edge there): the silhouette edge is the
    front face's.

    Parameters
    ----------
    points : (P, 3) ndarray
        Model points (the outline at the wall, model frame).
    edges : (E, 2) ndarray of int
    thickness : float
        Metres the front face stands out of the wall.
    uv_of : callable
        ``uv_of(points (Q, 3)) -> (N, Q, 2)`` pixels (e.g. ``lambda q:
        camera.project(q, poses_in_camera)``).

    Returns
    -------
    p1, p2 : (N*E, 2), owner : (N*E,), model_edge : (N*E,), as
    :func:`segments_from_projection`.
    """
    pts = np.asarray(points, float)
    front = pts.copy()
    front[:, 0] = pts[:, 0] + float(thickness)
    uv = np.asarray(uv_of(np.concatenate([pts, front])), float)
    if uv.ndim == 2:
        uv = uv[None]
    p = len(pts)
    back_uv, front_uv = uv[:, :p], uv[:, p:]
    centre = np.nanmean(uv, axis=1)                                    # (N, 2)
    e = np.asarray(edges, int)
    mb = 0.5 * (back_uv[:, e[:, 0]] + back_uv[:, e[:, 1]])             # (N, E, 2)
    mf = 0.5 * (front_uv[:, e[:, 0]] + front_uv[:, e[:, 1]])
    d = back_uv[:, e[:, 1]] - back_uv[:, e[:, 0]]
    nrm = np.stack([-d[..., 1], d[..., 0]], -1)
    out = np.sign(np.einsum("nek,nek->ne", mb - centre[:, None], nrm))[..., None] * nrm
    use_front = np.einsum("nek,nek->ne", mf - mb, out) > 0
    q1 = np.where(use_front[..., None], front_uv[:, e[:, 0]], back_uv[:, e[:, 0]])
    q2 = np.where(use_front[..., None], front_uv[:, e[:, 1]], back_uv[:, e[:, 1]])
    n = len(uv)
    p1, p2 = q1.reshape(-1, 2), q2.reshape(-1, 2)
    owner = np.repeat(np.arange(n), len(e))
    model_edge = np.tile(np.arange(len(e)), n)
    ok = np.all(np.isfinite(p1), 1) & np.all(np.isfinite(p2), 1)
    return p1[ok], p2[ok], owner[ok], model_edge[ok]
