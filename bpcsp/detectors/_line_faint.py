"""A faint cover on a bound wall's line: a small step edge along the whole predicted
outline, and both of its sockets (issue 16, items 4-5; docs/plate_checks.md, "Plates5").

A white cover in a table's shadow differs from its wall by 2-4 gray levels: under the
frame's noise (sigma 0.5-0.8 gradient levels) few of its outline's samples pass the
per-sample test (:func:`bpcsp.features.sense_edges`, 3 sigma), so neither the line's
top-down sensor (3 of 4 edges each supported on 60 % of its samples) nor the partial
sensor (a pair of them) measures it -- yet along each predicted edge the matched filter
(``edge_z``, the median profile of the edge's samples: docs/topdown_sensing.md) peaks at
5-8 standard errors, with no reversed third, and its two sockets are plainly there.
The line's sensors use that filter only edge on: square on, over *all* the line's
poses, it let room clutter through (four edges of similar length).  Here it is used
only where the model predicts the whole plate *and* its inner features confirm it:

1. **coarse**: the line's coarse poses with the edge-level decision on; candidates
   where at least ``min_edges`` of the model's edges are measured (per sample or by the
   matched filter, within ``support_px``, no third reversed), ranked by the sum of
   their edges' ``edge_z`` (each clipped at ``z_clip``), at most ``max_candidates``,
   one plate width apart.
2. **inner features**: around each candidate (``window_px`` of image motion either way,
   every ``step_px``) :func:`bpcsp.features.verify_inner_features`; the pose where
   *every* key feature (the sockets: a darker opening each) is seen, the best score
   first.  A blank plate shows none, a decora one no dark pair, a box corner or a leg
   nothing at the sockets' places; a data jack's openings are rejected afterwards by
   the plate check's pitch test (:mod:`._socket_pitch`, in ``Detector._verify``).
   Where not every socket is seen -- a chair's slat over half the plate hides half of
   each -- at the best-scoring pose both openings at the model's extent in the face's
   vertical profile, on its centre line or on the side left in view
   (:func:`._socket_pitch.pitch_confirms_visible`).
3. **verdict** at that pose: the edges re-measured with the fine profiles and the
   coarse scan's tolerance (``coarse_support_px``, 3 px: the plate's band), still
   ``min_edges`` measured; the height from the measured edges with z free (one
   Gauss-Newton step, as the line's sensor: a wall bound too far puts the line's
   height on a cover's upper half), the pose space's check (the validator).

Only when every other sensor of the line accepted nothing (it is called by
:func:`._line_partial.sense_line_partial`); never edge on (the slits' business).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from ..errors import InputError, require_number
from ..geometry import PoseArray
from ._line_partial import line_detection
from ._socket_pitch import (SocketPitchParams, confirming_columns, margins_dark,
                            pitch_confirms_visible)

__all__ = ["FaintParams", "sense_faint"]


@dataclass(frozen=True)
class FaintParams:
    """Parameters of :func:`sense_faint` (see the module docstring).

    Attributes
    ----------
    min_edges : int
        Edges measured (per sample or by the matched filter), of the model's 4 (3).
    z_clip : float
        A candidate's rank: the sum of its edges' ``edge_z``, each clipped here (20: one
        strong line crossing the plate does not outrank four faint edges).
    max_candidates : int
        Candidates examined, the best ranked first (3).
    window_px, step_px : float
        The inner-feature scan around a candidate: this image motion either way
        (4 px: the coarse poses are 4 px apart), poses this far apart (0.5 px).
    window_width : float
        Where no socket shows in that window, the scan again over this share of the
        plate's width either way (0.5; 0: not): a chair leg over half the cover puts
        its own edge in place of the hidden side, and the outline's best pose sits up
        to half a plate width off (an ivory cover half hidden at 2.25 m: 4.4 cm).
        0.35 found nothing more on rooms 96 with the true wall, 0.75 nothing more than 0.5.
    min_inner_score : float
        The inner features' boundary support at the chosen pose (0.45, the partial
        sensor's).
    pitch : SocketPitchParams or None
        Where not every socket is seen: both openings at the model's extent in the
        face's vertical profile, on its centre line or on one side of it
        (:func:`._socket_pitch.pitch_confirms_visible`: an occluder over half the
        plate), at every ``pitch_step_px`` (0.5 px, every pose of the window) of the
        window, the pose nearest the outline's taken whose outline is still measured
        there; None: the verifier alone.  (2 px, with the scan's step measured at the
        line's first pose -- metres away -- hit poses 6 mm from a half-hidden cover by
        chance; measured at the candidate, a 2 px grid left one hit at 9 mm whose
        outline showed 2 edges.)  The plate check's scales (0.9-1.15): up to 1.25,
        a cover seen at 45 degrees on a wall bound 25 cm too far was fitted on its
        upper half (its openings at scale 1.25, correlation 0.78) and held the
        search on that wall (held-out seed 77).
    """

    min_edges: int = 3
    z_clip: float = 20.0
    max_candidates: int = 3
    window_px: float = 4.0
    window_width: float = 0.5
    step_px: float = 0.5
    min_inner_score: float = 0.45
    pitch: "SocketPitchParams | None" = field(default_factory=SocketPitchParams)
    pitch_step_px: float = 0.5

    def __post_init__(self):
        for name in ("z_clip", "window_px", "step_px", "pitch_step_px"):
            require_number(getattr(self, name), name)
        require_number(self.window_width, "window_width", allow_zero=True)
        require_number(self.min_inner_score, "min_inner_score", allow_zero=True)
        for name, lo in (("min_edges", 1), ("max_candidates", 1)):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < lo:
                raise InputError(f"expected an integer of at least {lo}, got {v!r}",
                                 field=name)
        if self.pitch is not None and not isinstance(self.pitch, SocketPitchParams):
            raise InputError(f"expected SocketPitchParams or None, got {self.pitch!r:.40}",
                             field="pitch")


def _all_keys_seen(inner, key) -> np.ndarray:
    """(N,) whether every measurable key feature is seen, and at least two are
    measurable (an outlet's two sockets)."""
    req = inner.required[:, key]
    seen = inner.seen[:, key] & req
    n_req = req.sum(1)
    return (n_req >= 2) & (seen.sum(1) == n_req) & np.isfinite(inner.score)


def _bounded_openings(gray, model, cam, cib, pose, q) -> bool:
    """Both openings at the model's extent on the face's centre line or visible side
    (:func:`._socket_pitch.confirming_columns`) with the face's margins beyond them
    measured and not dark (:func:`._socket_pitch.margins_dark` False).  Undetermined
    margins (None: no margin left inside the plate, openings no darker than the face)
    do not bound anything: the wider scan, which lets the outline's pose move half a
    plate width, then refuses (it used to accept)."""
    return any(margins_dark(gray, model, cam, cib, pose, qc) is False
               for qc in confirming_columns(gray, model, cam, cib, pose, q))


def _sockets_near(grad, gray, model, cam, cib, line, s0, win, step, z_nom, key, q, wide=False):
    """Poses of the line within ``win`` (m) of ``s0`` every ``step``, and the one where
    every socket is seen (the best score) or, failing that, those where both openings
    show at the model's extent on the face's centre line or visible side, nearest
    ``s0`` first: (xs, js, how, inner), ``js`` a list of indices into ``xs``, with
    ``how`` '' where none does (``js`` then the best-scoring pose alone)."""
    from ..features import verify_inner_features

    s = np.arange(s0 - win, s0 + win + 0.5 * step, step)
    xs = line.origin[None] + s[:, None] * line.direction[None]
    xs[:, 2] = z_nom
    poses = PoseArray.from_euler(xs, np.full(len(s), line.yaw))
    inner = verify_inner_features(grad, model, cam, cib, poses)
    good = _all_keys_seen(inner, key) & (inner.score >= q.min_inner_score)
    if good.any():
        j = int(np.argmax(np.where(good, inner.score, -np.inf)))
        return xs, [j], inner.reason[j], inner
    j = int(np.nanargmax(np.where(np.isfinite(inner.score), inner.score, -1)))
    # an occluder over half the plate hides half of each socket: the other side's
    # profile shows both openings at the model's extent (every pitch_step_px of the
    # window)
    if q.pitch is not None:
        every = max(int(round(q.pitch_step_px / q.step_px)), 1)
        order = [j] + [i for i in range(0, len(s), every) if i != j]
        # the wider scan: the openings bounded by the face above and below too
        confirms = _bounded_openings if wide else pitch_confirms_visible
        hits = [i for i in sorted(order) if confirms(
            gray, model, cam, cib, PoseArray.from_euler(xs[i:i + 1], [line.yaw])[0],
            q.pitch)]
        # of the poses that confirm, the one nearest the outline's own pose: the first
        # of the scan lies at the end of the range over which a half-hidden cover's
        # visible side shows both openings (2.4 cm off, a white cover half hidden at
        # 45 degrees and 2.25 m, once the scan's step was right)
        hits = sorted(hits, key=lambda i: abs(s[i] - s0))
        if hits:
            return xs, hits, "both openings at the model's extent on the face's visible side", \
                inner
    return xs, [j], "", inner


def sense_faint(grad, gray, model, camera, camera_in_base, proj, line, s_coarse, z_nom,
                validator, entity, lp, *, params: FaintParams | None = None,
                outline_grad=None):
    """Detections of a faint cover on the bound ``line`` (see the module docstring).
    ``gray`` is the frame (the openings' profile), ``lp`` the line's :class:`~._line_sensing.LineSensingParams` (its profiles),
    ``proj`` projects model points at positions of the line, ``s_coarse`` the coarse
    poses' positions along it.  ``outline_grad``: the gradient the outline's edges are
    measured on (``grad``'s, the gray frame's, by default; a chroma channel's,
    :mod:`._line_chroma`); the sockets are measured on ``grad`` and ``gray`` always.
    Returns (detections, rejected, counts)."""
    from . import _line_sensing as ls
    from ._plate_check import key_features

    q = params or FaintParams()
    counts: dict = {}
    if not getattr(model, "inner_features", ()):
        return [], [], counts
    darker, key = key_features(model)
    if not darker or key.sum() < 2:
        return [], [], counts
    xyz = line.origin[None] + np.asarray(s_coarse, float)[:, None] * line.direction[None]
    xyz[:, 2] = z_nom
    lpe = replace(lp, edge_level=True, min_edges=q.min_edges)
    coarse_sensing = replace(lp.sensing, step_px=lp.coarse_step_px,
                             radius_px=lp.coarse_radius_px, support_px=lp.coarse_support_px)
    # the verdict's profiles: the fine spacing, the coarse scan's tolerance (a plate's
    # band -- bevel, rim, cast shadow -- lies 2-3 px outside its outline)
    final_sensing = replace(lp.sensing, support_px=lp.coarse_support_px)
    # edge_on=True only switches the edge-level decision on (the outline predicted is
    # the model's visible one either way)
    og = grad if outline_grad is None else outline_grad
    coarse = ls.score_poses(og, model, proj, xyz, lpe, coarse_sensing, edge_on=True,
                       sign="owner")
    if coarse.res is None or coarse.res.edge_z is None:
        return [], [], counts
    n_e = len(model.edges)
    ez = np.zeros((len(xyz), n_e))
    ez[coarse.res.owner, coarse.medge] = np.minimum(np.nan_to_num(coarse.res.edge_z), q.z_clip)
    ok = (coarse.n_measured >= q.min_edges) & np.isfinite(coarse.cost)
    counts["top_down_faint_supported"] = int(ok.sum())
    if not ok.any():
        return [], [], counts
    rank = ez.sum(1)
    half_width = float(np.max(np.abs(model.points[:, 1])))

    def scan(k):
        """(step, windows) of the sockets' scan around candidate ``k``, in metres along
        the line: ``step_px`` and ``window_px`` of image motion *at the candidate* (the
        line's first coarse pose may lie metres farther: measured there, a cover at
        1.9 m was scanned every 12 mm instead of 2), and where none show, a share of
        the plate's width (an occluder's edge in place of the hidden side pulls the
        outline)."""
        c0 = proj(model.points, xyz[k:k + 1])[0].mean(0)
        c1 = proj(model.points, xyz[k:k + 1] + 0.01 * line.direction[None])[0].mean(0)
        px_per_m = max(float(np.linalg.norm(c1 - c0)) / 0.01, 1.0)
        wins = [q.window_px / px_per_m]
        if q.window_width * 2 * half_width > wins[0]:
            wins.append(q.window_width * 2 * half_width)
        return q.step_px / px_per_m, wins

    detections, rejected, taken = [], [], []
    cam, cib = camera, camera_in_base
    for k in np.flatnonzero(ok)[np.argsort(-rank[ok])]:
        if len(taken) >= q.max_candidates or detections:
            break
        if any(abs(s_coarse[k] - t) < 2 * half_width for t in taken):
            continue
        taken.append(s_coarse[k])
        step, wins = scan(k)
        for wi, w in enumerate(wins):
            xs, js, how, inner = _sockets_near(grad, gray, model, cam, cib, line,
                                               s_coarse[k], w, step, z_nom, key, q,
                                               wide=wi > 0)
            if how:
                break
        reason = ""
        j = js[0]
        if not how:
            reason = (f"faint outline: {int(coarse.n_measured[k])} of {n_e} edges by "
                      f"the matched filter, but not every socket seen near it "
                      f"({inner.reason[j]}) nor both openings in the face's profile")
        # the poses whose openings confirm, nearest the outline's first: the first
        # whose outline is still measured there
        finals = ls.score_poses(og, model, proj, xs[js], lpe, final_sensing, edge_on=True,
                                sign="owner")
        i_ok = np.flatnonzero(np.asarray(finals.n_measured) >= q.min_edges)
        i_best = int(i_ok[0]) if len(i_ok) else 0
        j = js[i_best]
        x_best = xs[j]
        # the chosen pose alone; with one pose to choose from, that is finals itself
        # (the same pose, the same call: scored once)
        final = finals if len(js) == 1 else ls.score_poses(
            og, model, proj, x_best[None], lpe, final_sensing, edge_on=True, sign="owner")
        if not reason and int(final.n_measured[0]) < q.min_edges:
            reason = (f"faint outline: {int(final.n_measured[0])} of {n_e} edges measured "
                      f"at the sockets' pose (< {q.min_edges})")
        if not reason and validator.height_tol:
            # the height check of the line's sensor: one step free in (s, z) from the
            # measured edges (a wall bound too far puts the line's height on the
            # cover's upper half: its edges pull the plate down)
            lin = ls.linearize(model, proj, final, np.array([line.direction, [0.0, 0, 1]]),
                                lpe)
            dsz = ls.solve_step(*lin) if lin is not None else None
            if dsz is not None and abs(float(dsz[1])) > float(validator.height_tol):
                reason = (f"height: {z_nom + float(dsz[1]):.3f} m from the measured edges "
                          f"(z free), outside {z_nom:.3f} +- "
                          f"{float(validator.height_tol):.3f} m")
        pose_b = PoseArray.from_euler(x_best[None], np.full(1, line.yaw))
        det = line_detection(entity, pose_b, cib, final, validator, reason,
                             score=float(max(final.support[0], np.nan_to_num(inner.score[j]))),
                             strength=float(coarse.support[k]), fitted_px=coarse.uv[k])
        (rejected if det.reason else detections).append(det)
        if not det.reason:
            counts["top_down_faint"] = (f"{int(final.n_measured[0])} of {n_e} edges by the "
                                        f"matched filter + {how}")
    return detections, rejected, counts
