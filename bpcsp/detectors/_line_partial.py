"""A partly hidden cover on a bound wall's line: two opposite edges and the inner
features (issue 13.3(c) and 13.4; docs/topdown_sensing.md, "Taped covers").

The thesis's ``challenge`` cover is white on a white wall with a strip of tape across
its top-right corner: seen at 45 degrees its bottom edge (the cast shadow) and its top
(the tape's lit tent just above it) are measured, its two long edges hardly (the left
one in 15-50 % of its samples, the right one under the tape), so
:func:`._line_sensing.sense_line_top_down` (3 of 4 edges) accepts nothing -- 65 % of
the protocol's 45-degree challenge frames were found.  Two opposite edges leave the
position along them free, but on a bound line the rest of the pose is known, and the
model's inner features (the sockets, :func:`bpcsp.features.verify_inner_features`)
fix that position sharply: their boundary support at the truth is 0.55-0.62 and
falls below 0.3 within 1 cm either way along the line.

:func:`sense_partial`:

1. **pairs**: coarse poses of the line where a pair of the model's opposite edges is
   each supported on ``min_edge_support`` of its samples and the outline on
   ``min_support``; contiguous runs of such poses, the best (cheapest) first, at most
   ``max_runs``.
2. **inner features along the run**: the run (plus a margin) scanned every
   ``step_px`` of image motion with :func:`~bpcsp.features.verify_inner_features`;
   the pose with the highest score among those that pass *with* at least
   ``min_seen`` features seen (not "undetermined"), refined by a parabola.
3. **verdict** at that pose: the pair still measured, the inner score at least
   ``min_inner_score`` and the pose space's own check (the validator).

Seen edge-on (past ``LineSensingParams.edge_on_deg``) no inner feature is measurable
as an outline; a recessed darker one (a socket) shows as a dark slit across the
sliver, 1-2 px wide, the length of the socket.  :func:`slit_scores` measures it along
the front face's centre line against the face beside it and the wall either side:

* :func:`sense_line_partial` on an edge-on line scans every ``slit_step_px`` of image
  motion and accepts the best pose at ``min_slit_sigma`` (the white taped cover at 85
  degrees, whose outline is at the noise level: where its sockets show they reach
  24-47 sigma, the best pose elsewhere on the line below 13);
* :func:`relocate_edge_on` moves an edge-on outline fit that fits badly (its sliver
  is not the predicted silhouette: tape over the near bevel leaves the face's crease
  as its near flank, 2 px inside, and the fit sits 4-6 cm along the wall) to the
  slits' pose within ``relocate_window_m``.

Decoy cards carry a printed outlet (sockets included) but lie at other heights: on
the bound wall's plane no pose of the line puts the model's sockets on a card's print.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from ..engine import Detection
from ..features._order import median_rows
from ..geometry import PoseArray

if TYPE_CHECKING:                      # _line_faint imports this module's sensors
    from ._line_faint import FaintParams

__all__ = ["PartialParams", "sense_line_partial", "sense_partial", "relocate_edge_on",
           "slit_scores", "slit_scores_each", "opposite_pairs", "line_detection"]


def _faint_params():
    from ._line_faint import FaintParams

    return FaintParams()


@dataclass(frozen=True)
class PartialParams:
    """Parameters of :func:`sense_partial` and, seen edge-on, :func:`slit_scores`
    (see the module docstring).

    Attributes
    ----------
    min_edge_support, min_support : float
        A pair of opposite edges each supported on this fraction of its coarse samples,
        the outline on ``min_support``.
    max_runs : int
        Runs of such poses examined, the cheapest first.
    margin_px, step_px : float
        The inner-feature scan: the run widened by this image motion either way,
        poses this image motion apart.
    min_seen, min_inner_score
        The inner features' verdict: at least this many seen, and this boundary
        support.
    slit_step_px, slit_side_px, slit_blur_px : float
        Edge-on: poses this image motion apart; the lateral reference this far either
        side of the slit; the gray image's blur before sampling.
    min_slit_sigma : float
        Edge-on: the darker feature's contrast (against the face above and below it
        and the wall either side), in units of the frame's gradient noise sigma; with
        the noise model (``slit_contrast``, the line's own slit scan and relocation),
        ``min_slit_sigma`` times the contrast over the bar below is the score.
    slit_contrast, slit_z : float
        The slit scan's bar, per pose and per term (gray levels): the larger of
        ``slit_contrast`` times the face's median gray level, or the scanned poses'
        median of it where that is brighter (0.048, a Weber fraction:
        what the clutter of a wall reaches, independent of the sensor's noise; it is
        the old bar of 18 gradient sigmas on the protocol's renders, 9.4 of 196 gray
        levels) and ``slit_z`` (4; one-sided 3e-5 per term under normal noise)
        standard deviations of the term's difference of medians under the frame's noise (:func:`slit_noise`), or ``min_slit_sigma``
        gradient sigmas where that is lower (a blurred frame).  The old bar in units
        of the gradient sigma rose with the sensor's noise as if the medians did not
        average it: at an added noise of 8 gray levels the sigma doubles (0.52 ->
        0.95) while the slits' contrast (8-26 gray levels) and the clutter's (1-7)
        stay.
    slit_margin_m : float
        Edge-on: the profile runs this far beyond the plate's top and bottom.
    relocate_rms_px, relocate_window_m : float
        Edge-on, a detection of the line's top-down sensor whose outline residual
        (``refine_rms_px``) exceeds this -- its sliver is not the silhouette the model
        predicts: tape over the near bevel leaves the front face's crease as its near
        flank, and the fit sits 4-6 cm along the wall (:func:`relocate_edge_on`) --
        is moved to the dark slits' pose within this distance along the line.
    faint : FaintParams or None
        Square on or oblique, when no pair of edges is measured per sample: a faint
        cover's outline by the matched filter and every socket seen
        (:func:`._line_faint.sense_faint`); None: not tried.
    chroma : bool
        Where that accepts nothing in a colour frame: the faint sensor again with the
        outline measured on the chroma distance from the line region's median
        (:mod:`._line_chroma`: an ivory cover on a gray wall), the sockets in gray.
    chroma_pitch : bool
        Whether the chroma pass accepts, as the gray one does, both openings in the
        face's profile where the verifier does not see every socket (a cover half
        hidden by a chair).  False (default): the verifier's every socket.  True: +1
        true positive each on held-out seeds 51 and 89 and +1 with the true wall on
        rooms 96 and seeds 22, 23, but on seed 77 a true cover on a wall bound 39 cm
        too near was held there (its openings' profile passed at the wrong depth):
        one false outlet and one miss.
    """

    min_edge_support: float = 0.6
    min_support: float = 0.3
    max_runs: int = 3
    margin_px: float = 3.0
    step_px: float = 0.5
    min_seen: int = 1
    min_inner_score: float = 0.45
    slit_step_px: float = 0.5
    slit_side_px: float = 3.0
    slit_blur_px: float = 0.7
    min_slit_sigma: float = 18.0
    slit_contrast: float = 0.048
    slit_z: float = 4.0
    slit_margin_m: float = 0.012
    relocate_rms_px: float = 1.15
    relocate_window_m: float = 0.10
    faint: "FaintParams | None" = field(default_factory=lambda: _faint_params())
    chroma: bool = True
    chroma_pitch: bool = False

    def __post_init__(self):
        from ._line_faint import FaintParams
        if self.faint is not None and not isinstance(self.faint, FaintParams):
            from ..errors import InputError
            raise InputError(f"expected FaintParams or None, got {self.faint!r:.40}",
                             field="faint")


def line_detection(entity, pose_b, cib, final, validator, reason: str, *, score: float,
                   strength: float, fitted_px, rms: float | None = None) -> Detection:
    """The detection of a top-down sensor of the line at one pose ``pose_b`` (a
    1-pose :class:`~bpcsp.geometry.PoseArray` in base_link) from its final measurement
    ``final`` (:func:`._line_sensing.score_poses` there): valid unless ``reason`` or the
    validator names one; ``rms`` the outline residual (default: from ``final.cost``)."""
    if not reason:
        chk = validator.check(pose_b, cib)
        if not chk.ok[0]:
            reason = chk.reason(0)
    if rms is None:
        rms = float(np.sqrt(final.cost[0])) if np.isfinite(final.cost[0]) else float("nan")
    pb = pose_b[0]
    n = int(final.n_measured[0])
    return Detection(entity=entity, pose_base=pb, pose_cam=cib.inverse().compose(pb),
                     score=score, strength=strength, corners_px=final.uv[0],
                     fitted_px=fitted_px, support=np.arange(n), backprojection=-1,
                     refine_rms_px=rms, valid=not reason, reason=reason, pose_checked=pb,
                     edges_seen=n)


def opposite_pairs(model) -> list[tuple[int, int]]:
    """Index pairs of the model's edges that are parallel and share no point (the two
    long and the two short sides of a rectangle)."""
    pts = np.asarray(model.points, float)
    e = np.asarray(model.edges, int)
    d = pts[e[:, 1]] - pts[e[:, 0]]
    d = d / np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-12)
    out = []
    for i in range(len(e)):
        for j in range(i + 1, len(e)):
            if set(e[i]) & set(e[j]):
                continue
            if abs(float(d[i] @ d[j])) > 0.98:
                out.append((i, j))
    return out


def _inner_ok(inner, q: PartialParams) -> np.ndarray:
    """(N,) whether the inner features show: the verifier's verdict with at least
    ``min_seen`` seen, or -- tape across a socket's flat -- at least ``min_seen``
    and half the required ones supported (``seen_support``) with at most one weak side
    (``part_support``) whichever it is."""
    from ..features._inner import InnerParams

    ip = InnerParams()
    strict = inner.passed & (inner.n_seen >= q.min_seen)
    side = np.nan_to_num(inner.side_support, nan=1.0)
    weak = (side < ip.part_support).sum(-1)
    loose = inner.required & (inner.support >= ip.seen_support) & (weak <= 1)
    n_req = inner.required.sum(1)
    n_loose = loose.sum(1)
    relaxed = (n_loose >= q.min_seen) & (n_loose >= ip.min_seen_fraction * n_req)
    return (strict | relaxed) & np.isfinite(inner.score)


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """(start, stop) of the contiguous True runs of ``mask``."""
    m = np.r_[False, np.asarray(mask, bool), False].astype(int)
    d = np.diff(m)
    return list(zip(np.flatnonzero(d == 1), np.flatnonzero(d == -1)))


def sense_partial(grad, model, camera, camera_in_base, proj, line, coarse, s_coarse, z_nom,
                  validator, entity, score, *, params: PartialParams | None = None):
    """Detections of a partly hidden cover on the bound ``line`` (see the module
    docstring).  ``coarse`` is the line's coarse scan (a ``_Scored`` of the poses at
    ``s_coarse``), ``proj`` projects model points at positions of the line,
    ``score(xyz)`` measures poses (a ``_Scored``).

    Returns (detections, rejected, counts).
    """
    from ..features import verify_inner_features

    q = params or PartialParams()
    counts = {}
    if not getattr(model, "inner_features", ()) or coarse is None or coarse.res is None:
        return [], [], counts
    pairs = opposite_pairs(model)
    if not pairs:
        return [], [], counts
    es = coarse.edge_support
    pair_ok = np.zeros(len(s_coarse), bool)
    for i, j in pairs:
        pair_ok |= (es[:, i] >= q.min_edge_support) & (es[:, j] >= q.min_edge_support)
    pair_ok &= (coarse.support >= q.min_support) & np.isfinite(coarse.cost)
    runs = _runs(pair_ok)
    counts["top_down_pair_runs"] = len(runs)
    if not runs:
        return [], [], counts
    runs.sort(key=lambda r: float(np.min(coarse.cost[r[0]:r[1]])))
    cam, cib = camera, camera_in_base
    # image motion per metre along the line (the plate's centre), for the scan's step
    c0 = proj(model.points, np.atleast_2d(coarse.xyz[runs[0][0]]))[0].mean(0)
    c1 = proj(model.points, np.atleast_2d(coarse.xyz[runs[0][0]] + 0.01 * line.direction))[0]
    px_per_m = max(float(np.linalg.norm(c1.mean(0) - c0)) / 0.01, 1.0)
    step = q.step_px / px_per_m
    margin = q.margin_px / px_per_m
    detections, rejected = [], []
    for a, b in runs[:q.max_runs]:
        s = np.arange(s_coarse[a] - margin, s_coarse[b - 1] + margin + 0.5 * step, step)
        xyz = line.origin[None] + s[:, None] * line.direction[None]
        xyz[:, 2] = z_nom
        poses = PoseArray.from_euler(xyz, np.full(len(s), line.yaw))
        inner = verify_inner_features(grad, model, cam, cib, poses)
        good = _inner_ok(inner, q)
        if not good.any():
            counts["top_down_partial"] = "no pose of the pair's run shows its inner features"
            continue
        sc_in = np.where(good, inner.score, -np.inf)
        k = int(np.argmax(sc_in))
        s_best = float(s[k])
        if 0 < k < len(s) - 1 and np.isfinite(sc_in[k - 1]) and np.isfinite(sc_in[k + 1]):
            y0, y1, y2 = sc_in[k - 1], sc_in[k], sc_in[k + 1]
            den = y0 - 2 * y1 + y2
            if den < 0:
                s_best += float(np.clip(0.5 * (y0 - y2) / den, -0.5, 0.5)) * step
        x_best = line.origin + s_best * line.direction
        x_best[2] = z_nom
        final = score(x_best[None])
        pose_b = PoseArray.from_euler(x_best[None], np.full(1, line.yaw))
        check_inner = verify_inner_features(grad, model, cam, cib, pose_b)
        reason = ""
        fe = final.edge_support[0]
        if not any(fe[i] >= q.min_edge_support and fe[j] >= q.min_edge_support
                   for i, j in pairs):
            reason = (f"top-down pair: no pair of opposite edges measured at the inner "
                      f"features' pose (edge support {np.round(fe, 2).tolist()})")
        elif not (_inner_ok(check_inner, q)[0] and check_inner.score[0] >= q.min_inner_score):
            reason = (f"top-down pair: {check_inner.reason[0]}, score "
                      f"{check_inner.score[0]:.2f} (< {q.min_inner_score})")
        det = line_detection(entity, pose_b, cib, final, validator, reason,
                             score=float(max(final.support[0], check_inner.score[0])),
                             strength=float(np.max(coarse.support[a:b])),
                             fitted_px=coarse.uv[a])
        (rejected if det.reason else detections).append(det)
        if detections:
            counts["top_down_partial"] = (f"pair of opposite edges + {check_inner.reason[0]}"
                                          f" (score {check_inner.score[0]:.2f})")
            break
    return detections, rejected, counts



def sense_line_partial(gray, primed, validator, entity, params=None, *, frame=None):
    """:func:`sense_partial` on the bound line of ``primed`` (the back-projections of
    a bound wall's line, as :func:`._line_sensing.sense_line_top_down` takes them):
    the line's coarse scan, then the pairs and the inner features.  ``params``: a
    :class:`~._line_sensing.LineSensingParams` (its ``partial``).  Returns a
    :class:`~bpcsp.engine.SenseResult`, or None when nothing was tried (no line, seen
    edge-on, no inner features, no pair of edges measured anywhere).  ``frame``: the
    decoded frame; in colour, where nothing in gray is accepted, the faint sensor
    measures the outline on the chroma distance too (:mod:`._line_chroma`)."""
    import time
    from dataclasses import replace

    from ..engine import SenseResult
    from ..features import FrameGradient, OrientedEdges
    from . import _line_sensing as ls

    p = params or ls.LineSensingParams()
    if p.partial is None:
        return None
    t0 = time.perf_counter()
    line = validator.bound_line() if validator is not None else None
    if primed is None or not len(primed) or line is None:
        return None
    cam, model, cib = primed.camera, primed.model, primed.camera_in_base
    if not getattr(model, "inner_features", ()):
        return None
    xyz0 = np.asarray(primed.poses_base.xyz, float)
    s_c = np.sort((xyz0 - line.origin) @ line.direction)
    z_nom = float(xyz0[0, 2])
    if ls.edge_on(cib, xyz0, line.yaw, p):
        return _sense_slits(gray, primed, validator, entity, p, line, z_nom, t0)
    # the coarse scan's spacing: at most coarse_px of image motion between poses
    uv0 = primed.uv[np.argsort((xyz0 - line.origin) @ line.direction)]
    if len(s_c) > 1:
        move = np.nanmax(np.linalg.norm(np.diff(uv0, axis=0), axis=2), axis=1)
        sub = np.maximum(1, np.ceil(np.nan_to_num(move, nan=1.0) / p.coarse_px)).astype(int)
        s_c = np.concatenate([s_c[i] + (s_c[i + 1] - s_c[i]) * np.arange(sub[i]) / sub[i]
                              for i in range(len(sub))] + [s_c[-1:]])
    xyz = line.origin[None] + s_c[:, None] * line.direction[None]
    xyz[:, 2] = z_nom
    margin = 12.0 + p.sensing.radius_px
    uv_all = primed.uv.reshape(-1, 2)
    lo = np.nanmin(uv_all, 0) - margin
    hi = np.nanmax(uv_all, 0) + margin
    grad = FrameGradient.from_gray(gray, roi=(lo[0], lo[1], hi[0], hi[1]), params=p.sensing)
    proj = ls.LineProjector(cam, cib, line.yaw)
    coarse_sensing = replace(p.sensing, step_px=p.coarse_step_px,
                             radius_px=p.coarse_radius_px, support_px=p.coarse_support_px)
    coarse = ls.score_poses(grad, model, proj, xyz, p, coarse_sensing, edge_on=False, sign="owner")
    dets, rej, counts = sense_partial(
        grad, model, cam, cib, proj, line, coarse, s_c, z_nom, validator, entity,
        lambda x: ls.score_poses(grad, model, proj, x, p, edge_on=False), params=p.partial)
    if not dets and p.partial.faint is not None:
        # no pair of edges per sample: a faint cover's outline by the matched filter,
        # and every socket seen (_line_faint)
        from ._line_faint import sense_faint

        fd, fr, fc = sense_faint(grad, gray, model, cam, cib, proj, line, s_c, z_nom, validator,
                                 entity, p, params=p.partial.faint)
        dets, rej = fd, rej + fr
        counts.update(fc)
        if not dets and frame is not None and p.partial.chroma:
            # a cover of another colour than its wall: the outline in chroma, the
            # sockets in gray (_line_chroma)
            from ._line_chroma import chroma_distance

            pad = int(np.ceil(3 * p.sensing.blur_sigma + p.sensing.radius_px + 2))
            ch = chroma_distance(frame, (lo[0], lo[1], hi[0], hi[1]), pad=pad)
            if ch is not None:
                cgrad = FrameGradient.from_gray(ch, roi=(lo[0], lo[1], hi[0], hi[1]),
                                                params=p.sensing)
                # every socket seen by the verifier (the openings' profile alone
                # held a true cover on a wall bound 39 cm too near: chroma_pitch)
                fq = p.partial.faint if p.partial.chroma_pitch else \
                    replace(p.partial.faint, pitch=None)
                fd, fr, fc = sense_faint(grad, gray, model, cam, cib, proj, line, s_c, z_nom,
                                         validator, entity, p, params=fq,
                                         outline_grad=cgrad)
                for d in fr:
                    d.reason = "chroma " + d.reason
                dets, rej = fd, rej + fr
                counts.update({k + "_chroma": v for k, v in fc.items()})
    if not dets and not rej:
        return None
    counts.update({"backprojections": len(primed), "accepted": len(dets),
                   "rejected": len(rej), "image_features": 0})
    return SenseResult(dets, rej, counts, {"top_down_partial": (time.perf_counter() - t0) * 1e3},
                       OrientedEdges.empty(cam.width))


def _blurred_rows(gray, sigma: float, uv: np.ndarray) -> np.ndarray:
    """The frame as float32, Gaussian-blurred (``sigma`` px; none at 0), at least in
    the rows a bilinear, border-replicated remap at ``uv`` (..., 2) reads (and at the
    lateral references beside it, on the same rows): the slits lie on a sliver of a few dozen rows, and a strip
    blurred with a margin wider than the kernel (full width) is the whole frame's blur
    bit for bit (tests/test_evidence_kernels.py).  Other rows are left unset; the
    whole frame is blurred when a coordinate is not finite or the rows span most of it."""
    import cv2

    if sigma <= 0:
        return np.asarray(gray, np.float32)
    h = gray.shape[0]
    y = uv[..., 1]
    x = uv[..., 0]
    if y.size and np.isfinite(y).all() and np.isfinite(x).all():
        # remap rounds to 1/32 px and reads the pixel below too: one row of slack
        y0 = int(np.clip(np.floor(y.min()) - 1, 0, h - 1))
        y1 = int(np.clip(np.floor(y.max()) + 3, 1, h))
        if y1 - y0 < 0.6 * h:
            m = int(np.ceil(4 * sigma)) + 2           # beyond the float kernel's 4 sigma
            a, b = max(0, y0 - m), min(h, y1 + m)
            out = np.empty(np.shape(gray), np.float32)
            out[y0:y1] = cv2.GaussianBlur(np.asarray(gray[a:b], np.float32), (0, 0),
                                          sigma)[y0 - a:y1 - a]
            return out
    return cv2.GaussianBlur(np.asarray(gray, np.float32), (0, 0), sigma)


#: the gradient noise of FrameGradient (Gaussian blur 1.0 px, 3x3 Sobel / 8) per gray
#: level of white pixel noise, and the noise of a Gaussian blur of 0.7 px (slit_blur_px)
#: per gray level (measured on 10^6 normal pixels: 0.1427, 0.4095)
_GRAD_GAIN = 0.1427
_BLUR07_GAIN = 0.4095


def slit_noise(grad_sigma: float, blur_px: float) -> float:
    """Noise of one pixel of the slit scan's blurred gray image (gray levels) from the
    frame's gradient noise sigma (:class:`bpcsp.features.FrameGradient`): the sigma as
    white pixel noise through the two filters' gains (an upper bound: the gradient's
    MAD also holds the wall's texture).  The gain of a Gaussian blur of ``blur_px``
    is ``1 / (2 sqrt(pi) blur_px)`` for white noise (0.4095 measured at 0.7 px)."""
    gain = _BLUR07_GAIN if abs(blur_px - 0.7) < 1e-9 else \
        (1.0 if blur_px <= 0 else min(1.0, 1.0 / (2.0 * np.sqrt(np.pi) * blur_px)))
    return float(grad_sigma) / _GRAD_GAIN * gain


def _median_se(pix_sigma: float, n_px) -> np.ndarray:
    """Standard error of the median of ``n_px`` independent normal samples (1.2533
    sigma / sqrt(n)); ``n_px`` at least 1."""
    return 1.2533 * pix_sigma / np.sqrt(np.maximum(np.asarray(n_px, float), 1.0))


def slit_scores(gray, model, proj, xyz, params: PartialParams, noise: float, *,
                bands: bool = True, dark_wall_sigma: float | None = None,
                noise_model: bool = False):
    """Seen edge-on, a darker recessed inner feature (a socket) is a dark slit across
    the sliver: per pose (N,) the best such feature's contrast in units of ``noise``
    -- the smallest of (the median gray level on the front face's centre line outside
    every darker feature, top and bottom margins included, minus the median inside
    it), with ``bands`` (the same for the face 2-8 mm just above and just below it)
    and (the darker of the two lateral references ``slit_side_px`` either side, minus
    the same inside).  A dark line or a leg's shadow that runs on past the socket,
    or a wide dark object, has no contrast by one of them.  ``bands=False`` where an
    outline fit already stands there (the relocation): a green face is nearly as dark
    beside its sockets as they are.  ``dark_wall_sigma``: where the wall either side
    is darker than the face by more than this many ``noise`` (a white cover on a dark
    wall, whose sockets are lighter than the wall), the lateral term says nothing and is
    left out for that pose (None: always kept).

    ``noise_model``: each term (gray levels) is judged against its own bar, the larger
    of ``slit_contrast`` times the face's median gray level and ``slit_z`` standard
    errors of its difference of medians (pixel noise :func:`slit_noise` of ``noise``,
    one independent sample per pixel of image length the median spans), and the score
    is ``min_slit_sigma`` times the smallest term over its bar (so that the same
    ``min_slit_sigma`` accepts).  False: the terms over ``noise`` (the gradient sigma).

    Returns (score (N,), contrast (N, F), lateral (N, F)).
    """
    return slit_scores_each(gray, model, proj, xyz, params, noise, bands=(bands,),
                            dark_wall_sigma=dark_wall_sigma, noise_model=noise_model)[0]


def slit_scores_each(gray, model, proj, xyz, params: PartialParams, noise: float, *,
                     bands=(True, False), dark_wall_sigma: float | None = None,
                     noise_model: bool = False) -> list:
    """:func:`slit_scores` once per value in ``bands``, the frame sampled once (the
    blurred rows and the three remaps are the same for each): a list of its
    (score, contrast, lateral), the same values as a call per value."""
    import cv2

    feats = [f for f in model.inner_features if f.polarity < 0]
    n = len(np.atleast_2d(xyz))
    if not feats:
        z = np.zeros((n, 0))
        return [(np.full(n, -np.inf), z, z) for _ in bands]
    hh = float(np.max(np.abs(model.points[:, 2])))
    z = np.linspace(-hh - params.slit_margin_m, hh + params.slit_margin_m, 121)
    pts = np.stack([np.zeros_like(z), np.zeros_like(z), z], 1)
    uv = proj(pts, xyz)                                                   # (N, Z, 2)
    side = np.array([params.slit_side_px, 0.0])
    g = _blurred_rows(gray, params.slit_blur_px, uv)

    def sample(u):
        return cv2.remap(g, np.ascontiguousarray(u[..., 0], np.float32),
                         np.ascontiguousarray(u[..., 1], np.float32), cv2.INTER_LINEAR,
                         borderMode=cv2.BORDER_REPLICATE)

    inside = sample(uv)
    left, right = sample(uv - side), sample(uv + side)
    near = np.zeros(len(z), bool)
    for f in feats:
        near |= np.abs(z - f.centre[1]) < 0.5 * f.size[1] + 0.003
    ref = median_rows(inside[:, ~near])
    if noise_model:
        # image length (px) per z sample, per pose: the medians' independent samples
        dz_px = np.linalg.norm(np.diff(uv, axis=1), axis=2)
        dz_px = np.concatenate([dz_px, dz_px[:, -1:]], 1)                # (N, Z)
        pix = slit_noise(noise, params.slit_blur_px)
        # Weber against the brighter of the face and the line's typical gray level
        # (the exposure): a dark stretch of the line (a shadow, a corner) keeps the
        # clutter of the lit wall -- 5-6 gray levels of "slit" on a 44-93 face there
        # (rooms) -- while the bar of its own face would fall to 2-4
        lit = np.nanmedian(ref) if np.isfinite(ref).any() else 0.0
        floor = params.slit_contrast * np.maximum(np.maximum(ref, lit), 0.0)

        def bar(*masks):
            se = np.sqrt(sum(_median_se(pix, np.nansum(np.where(mk[None], dz_px, 0.0), 1))
                             ** 2 for mk in masks))
            # ... or the old bar, 18 gradient sigmas, where that is lower: under blur
            # a 1-2 px slit loses depth and the clutter with it, and the gradient
            # sigma follows the blur (the Weber floor does not)
            return np.minimum(params.min_slit_sigma * float(noise),
                              np.maximum(floor, params.slit_z *
                                         np.nan_to_num(se, nan=np.inf)))

    def scored(bands):
        con, lat = [], []
        for f in feats:
            m = np.abs(z - f.centre[1]) < 0.35 * f.size[1]
            dark = median_rows(inside[:, m])
            # the face just above and just below the feature, outside every other one:
            # a slit ends where the feature does (a leg's shadow, a cable run on)
            top, bot = f.centre[1] + 0.5 * f.size[1], f.centre[1] - 0.5 * f.size[1]
            c = ref - dark
            if noise_model:
                c = c / bar(~near, m)
            for band in ((z > top + 0.002) & (z < top + 0.008),
                         (z < bot - 0.002) & (z > bot - 0.008)) if bands else ():
                band &= ~np.any([np.abs(z - g.centre[1]) < 0.5 * g.size[1]
                                 for g in feats if g is not f], axis=0)
                if band.any():
                    cb = median_rows(inside[:, band]) - dark
                    c = np.minimum(c, cb / bar(band, m) if noise_model else cb)
            con.append(c)
            cl = np.minimum(median_rows(left[:, m]), median_rows(right[:, m])) - dark
            lat.append(cl / bar(m, m) if noise_model else cl)
        con, lat = np.stack(con, 1), np.stack(lat, 1)
        if dark_wall_sigma is not None:
            wall_side = np.minimum(median_rows(left[:, ~near]), median_rows(right[:, ~near]))
            dark_wall = wall_side < ref - dark_wall_sigma * float(noise)
            lat = np.where(dark_wall[:, None], np.inf, lat)
        score = np.max(np.minimum(con, lat), 1) * params.min_slit_sigma if noise_model else \
            np.max(np.minimum(con, lat), 1) / max(float(noise), 1e-6)
        ok = np.all(np.isfinite(uv.reshape(n, -1)), 1)
        return np.where(ok, score, -np.inf), con, lat

    return [scored(b) for b in bands]


def _sense_slits(gray, primed, validator, entity, p, line, z_nom, t0):
    """Edge-on: the line scanned for the dark slits of the model's darker inner
    features (:func:`slit_scores`); the best pose when its contrast reaches
    ``min_slit_sigma`` and the pose space accepts it."""
    import time

    from ..engine import SenseResult
    from ..features import FrameGradient, OrientedEdges
    from . import _line_sensing as ls

    q = p.partial
    cam, model, cib = primed.camera, primed.model, primed.camera_in_base
    if not any(f.polarity < 0 for f in model.inner_features):
        return None
    xyz0 = np.asarray(primed.poses_base.xyz, float)
    order = np.argsort((xyz0 - line.origin) @ line.direction)
    s0 = ((xyz0 - line.origin) @ line.direction)[order]
    uv0 = primed.uv[order]
    if len(s0) < 2:
        return None
    move = np.nanmax(np.linalg.norm(np.diff(uv0, axis=0), axis=2), axis=1)
    sub = np.maximum(1, np.ceil(np.nan_to_num(move, nan=1.0) / q.slit_step_px)).astype(int)
    s = np.concatenate([s0[i] + (s0[i + 1] - s0[i]) * np.arange(sub[i]) / sub[i]
                        for i in range(len(sub))] + [s0[-1:]])
    xyz = line.origin[None] + s[:, None] * line.direction[None]
    xyz[:, 2] = z_nom
    uv_all = primed.uv.reshape(-1, 2)
    margin = 12.0 + p.sensing.radius_px
    lo = np.nanmin(uv_all, 0) - margin
    hi = np.nanmax(uv_all, 0) + margin
    grad = FrameGradient.from_gray(gray, roi=(lo[0], lo[1], hi[0], hi[1]), params=p.sensing)
    proj = ls.LineProjector(cam, cib, line.yaw)
    score, con, lat = slit_scores(gray, model, proj, xyz, q, grad.sigma,
                                  noise_model=True)
    k = int(np.argmax(score))
    counts = {"backprojections": len(primed), "top_down_slit_sigma": round(float(score[k]), 2),
              "image_features": 0}
    if not np.isfinite(score[k]) or score[k] < q.min_slit_sigma:
        return None
    s_best = float(s[k])
    if 0 < k < len(s) - 1 and np.all(np.isfinite(score[k - 1:k + 2])):
        y0, y1, y2 = score[k - 1:k + 2]
        den = y0 - 2 * y1 + y2
        if den < 0:
            s_best += float(np.clip(0.5 * (y0 - y2) / den, -0.5, 0.5)) * \
                float(s[k + 1] - s[k - 1]) / 2
    x_best = line.origin + s_best * line.direction
    x_best[2] = z_nom
    pose_b = PoseArray.from_euler(x_best[None], np.full(1, line.yaw))
    final = ls.score_poses(grad, model, proj, x_best[None], p, edge_on=True)
    f = int(np.argmax(np.minimum(con[k], lat[k])))
    det = line_detection(entity, pose_b, cib, final, validator, "",
                         score=float(min(1.0, score[k] / (2 * q.min_slit_sigma))),
                         strength=float(score[k]), fitted_px=final.uv[0], rms=float("nan"))
    name = [x for x in model.inner_features if x.polarity < 0][f].name
    counts["top_down_partial"] = f"edge-on: {name} a dark slit, {score[k]:.1f} sigma"
    dets, rej = ([], [det]) if det.reason else ([det], [])
    counts.update({"accepted": len(dets), "rejected": len(rej)})
    return SenseResult(dets, rej, counts, {"top_down_partial": (time.perf_counter() - t0) * 1e3},
                       OrientedEdges.empty(cam.width))


def relocate_edge_on(gray, primed, validator, result, params=None):
    """Edge-on detections of the line's top-down sensor (in ``result``, in place)
    whose outline fits badly (``refine_rms_px > relocate_rms_px``: the sliver is not
    the predicted silhouette -- the near bevel taped over, its crease taken for the
    flank) moved along the line to where the model's darker inner features show as
    dark slits (:func:`slit_scores`), within ``relocate_window_m``, when their
    contrast reaches ``min_slit_sigma`` and the pose space accepts the new pose.
    Returns the number moved."""
    from ..features import FrameGradient
    from . import _line_sensing as ls

    p = params or ls.LineSensingParams()
    q = p.partial
    line = validator.bound_line() if validator is not None else None
    if q is None or line is None or primed is None or not len(primed) or \
            not result.detections:
        return 0
    cam, model, cib = primed.camera, primed.model, primed.camera_in_base
    if not any(f.polarity < 0 for f in model.inner_features):
        return 0
    xyz0 = np.asarray(primed.poses_base.xyz, float)
    if not ls.edge_on(cib, xyz0, line.yaw, p):
        return 0
    z_nom = float(xyz0[0, 2])
    proj = ls.LineProjector(cam, cib, line.yaw)
    moved = 0
    grad = None
    for i, d in enumerate(result.detections):
        if not (d.refine_rms_px > q.relocate_rms_px):          # NaN: not moved
            continue
        if grad is None:
            uv_all = primed.uv.reshape(-1, 2)
            margin = 12.0 + p.sensing.radius_px
            lo = np.nanmin(uv_all, 0) - margin
            hi = np.nanmax(uv_all, 0) + margin
            grad = FrameGradient.from_gray(gray, roi=(lo[0], lo[1], hi[0], hi[1]),
                                           params=p.sensing)
        s_d = float((np.asarray(d.pose_base.xyz, float) - line.origin) @ line.direction)
        x1 = line.origin + s_d * line.direction
        x2 = x1 + 0.01 * line.direction
        uv = proj(model.points, np.stack([x1, x2]))
        px_per_m = max(float(np.linalg.norm(uv[1].mean(0) - uv[0].mean(0))) / 0.01, 1.0)
        step = q.slit_step_px / px_per_m
        s = np.arange(s_d - q.relocate_window_m, s_d + q.relocate_window_m + 0.5 * step, step)
        xyz = line.origin[None] + s[:, None] * line.direction[None]
        xyz[:, 2] = z_nom
        score, _, _ = slit_scores(gray, model, proj, xyz, q, grad.sigma, bands=False,
                                  noise_model=True)
        k = int(np.argmax(score))
        if not (score[k] >= q.min_slit_sigma) or k in (0, len(s) - 1):
            continue
        x_best = xyz[k]
        pose_b = PoseArray.from_euler(x_best[None], np.full(1, line.yaw))
        if not validator.check(pose_b, cib).ok[0]:
            continue
        pb = pose_b[0]
        d.pose_base, d.pose_cam = pb, cib.inverse().compose(pb)
        d.pose_checked = pb
        d.corners_px = proj(model.points, x_best[None])[0]
        moved += 1
    if moved:
        result.counts["top_down_relocated"] = (
            f"{moved} edge-on detection(s) moved to the dark slits of the inner features")
    return moved
