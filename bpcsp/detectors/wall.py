"""Wall detection from one image and the known floor (DESIGN.md §5, "Search").

The floor is base_link's z = 0 plane and the camera pose in base_link is known, so
every image point below the horizon back-projects to one floor point, and an image
line below the horizon maps to a line on the floor.  A wall standing on the floor
meets it in such a line (the floor–wall boundary, or the foot of the baseboard's face);
a baseboard adds a second line, its top edge, a horizontal line at an unknown height h
on the same vertical plane.  The boundary alone is enough to find the wall; the top
edge, when there is one, is supporting evidence.  The detector is prime/sense applied
to lines, top-down wherever it can be:

1. **Band.**  The camera pose fixes where the floor within ``max_range`` can appear in
   the image: rows outside that band (plus the height of a baseboard above its far
   end) are never looked at.  The gradient (Gaussian pre-blur, Sobel, gray levels per
   pixel) and the smoothed intensity are computed on the band only, the gradient as
   one 2-channel image so that one ``cv2.remap`` samples both components.
2. **Candidates.**  Long straight edges of the band downscaled by ``candidate_scale``
   (:func:`~bpcsp.features.extract_oriented_edges` without refinement, Canny thresholds
   set from the band's own gradient noise), grouped into collinear image lines whose
   endpoints lie on the floor; each group back-projects to a candidate floor line
   (normal toward the camera; lines through the camera's foot, i.e. vertical edges,
   dropped).
3. **Primed line search (bottom), all candidates in one batch.**  Every candidate floor
   line is projected into the image at 2 px steps over its visible length, and the
   gradient across it (±``search_px``, one sign) is sampled for all candidates in one
   remap.  A sample supports the line when the across-line gradient is above the
   noise threshold and aligned with the line's normal; supported samples separated
   by gaps of at most ``gap_px`` form runs, the longest is the seen extent of the
   wall's foot.  It must be a step edge, not a thin seam.
4. **Hypotheses.**  The best-supported candidates are scored by evidence a floor seam,
   a shadow or a box's edge lacks (see :class:`WallHypothesis`): support along the
   line, continuity across the frame, a plane above it free of floor texture, and the
   baseboard's top edge where there is one (horizontal lines on the candidate's
   vertical plane at every height in [``min_baseboard_height``,
   ``max_baseboard_height``] are primed and sensed; a sample votes for h where the
   gradient across that line is a ridge).  They are ranked; the best one is refined
   and returned, the rest are its ``alternatives``.  :func:`detect_walls` returns them
   all as a list.  A candidate that would rank first must also hide the floor behind
   it (``occlusion_evidence``, :mod:`bpcsp.detectors._wall_evidence`: the floor's lines
   do not continue across it, no receding floor texture just behind it, its extent
   not ending inside the frame at both ends); the ones that fail are in
   ``details["rejected"]`` with the reason, and when all fail there is no wall.
   With ``order_evidence`` (:mod:`bpcsp.detectors._wall_order`) the floor's parallel
   seams must not go on behind it as a regular family, a nearer candidate that would
   hide a farther one seen beyond its own ends is demoted below it (objects stand in
   front of walls), a line whose front has its wall's colour is a line on a wall, and
   a candidate where another's baseboard top lies is that top; below
   ``min_confidence`` no wall is reported.
5. **Refinement.**  Sub-pixel ridge points (parabolic peak of the aligned gradient
   along the line normal) along the whole bottom line, taking at each sample the peak
   nearest the floor among those of one blurred edge structure (the floor–baseboard
   boundary, not the brighter chamfer above it), and the wall's floor line is fitted
   to them by a robust (soft-L1, iteratively reweighted) total-least-squares line on
   the undistorted image plane, whose plane through the camera centre meets the
   floor in the wall's foot (closed form).  The baseboard height is fitted to the top
   edge's ridge points.  Two rounds.

Which edge is measured
    The floor–baseboard boundary, i.e. the bottom of the baseboard's *front face*, or
    the floor–wall boundary where there is no baseboard.  The wall plane lies
    ``baseboard_depth`` behind a found baseboard's face (default 15 mm; real
    baseboards protrude 10–20 mm, so the default costs at most ±5 mm of distance on an
    unknown one); a wall accepted on its boundary alone is not moved back.

Wall frame (DESIGN.md §2)
    X is the wall normal pointing into the room (toward the camera), Z up, Y = Z × X;
    the origin lies on the wall's front plane at floor height.  Its position *along* the
    wall is a convention, not a measurement: it is the point of the floor–wall line
    below where the camera's optical axis meets the wall plane, clamped to the seen
    extent of the boundary (the middle of the extent when the axis does not meet the
    plane in front of the camera).  Compare walls by their plane only (yaw and the
    distance of the plane from the camera), e.g. with
    :func:`bpcsp.evaluate._wall_measure.wall_errors`.

API (for the hierarchical search)
    ``detect_wall(image, camera, camera_in_base, *, params=None) -> WallResult``: the
    best hypothesis, refined, truthy with ``pose`` (the wall frame in base_link),
    ``confidence`` in [0, 1], ``reason`` / ``accepted_because`` ("boundary only",
    "boundary + baseboard"), ``alternatives`` (the other :class:`WallHypothesis`, best
    first; ``hypotheses`` = the result's own + the alternatives), ``distance``,
    ``baseboard_height`` (NaN without a top edge), sigmas and the measured lines; falsy
    with the ``reason`` when there is no wall.
    ``detect_walls(...) -> list[WallHypothesis]``: the same ranking without the
    refinement ([] when there is no wall).  Each hypothesis has ``pose``,
    ``distance``, ``confidence``, ``quality``, ``evidence`` (the ranking key),
    ``reason`` and the evidence ``terms``.
    A search binds ``result.pose`` when ``result.confidence`` is high (on the
    protocol, walls with a found baseboard score 0.8–1.0, walls from the boundary
    alone 0.3–0.75, and two comparable walls in view halve it), tries the
    alternatives next, and falls back to the unbound pose space when no hypothesis is
    clearly best.

Cost and caching
    The band rows (step 1) depend only on the camera, the params and the camera pose:
    a frame whose camera and params are the previous cold frame's and whose pose is
    within 1e-4 m / 1e-5 (quaternion components) of it reuses them (a one-entry cache;
    ``details["band_rows_cached"]`` says whether a frame hit it).  Nothing else is
    reused across frames.  The hot paths avoid numpy's per-call overhead where it
    costs without changing a value (tests/test_wall_fast.py compares each against the
    computation it replaced): the pinhole projection inline, one (N, N) membership
    array for the candidate grouping, the band image shifted in place, percentiles and
    medians from one partition / sort.

``bpcsp measure-wall DIR`` (implemented in
:mod:`bpcsp.evaluate._wall_measure`) runs the detector on a data set written by
:func:`bpcsp.synth.write_dataset` and prints the fraction of images (with the boundary
in view) whose wall plane is within 2 cm and 1°.
"""

from __future__ import annotations

import time
from dataclasses import replace

import numpy as np

from ..errors import InputError
from ..features import to_gray
from ..geometry import Camera, Pose
from . import _colour_boundary as _colour
from . import _faint_foot as _faint
from . import _floor_only as _fo
from . import _foot_gamma as _fg
from . import _baseboard_face as _face
from . import _wall_evidence as _ev
from . import _wall_order as _ord
from . import _wall_doubt as _doubt
from . import _wall_pyramid as _pyr
from ._wall_params import WallParams
from ._wall_result import WallHypothesis, WallResult
from ._wall_view import (_Band, _View, _band_rows, _band_rows_cached, _image_of, _line_points,
                         _plane_floor_line, _undistort, _wall_pose)
from ._wall_boundary import (_candidate_edges, _candidates, _fit_bottom, _fit_height,
                             _foot_candidates, _near_candidates, _ridge_points, _run_holds,
                             _sense_bottoms)
from ._wall_top import _sense_top, _texture_ratio
from ._wall_verdicts import (_continuity, _crossing_verdict, _edge_foot, _family_verdict,
                             _farther_verdict, _floor_gradient, _foot_hidden, _occlusion,
                             _order_hypotheses, _rejected, _same_wall, _score, _surface_verdict,
                             _top_of, _two_edges)

__all__ = ["WallParams", "WallResult", "WallHypothesis", "detect_wall", "detect_walls",
           "floor_past"]


# --- the detector ----------------------------------------------------------------------
def _fail(reason: str, t0: float, n_candidates: int = 0, alternatives=(),
          **details) -> WallResult:
    return WallResult(None, reason=reason, n_candidates=n_candidates,
                      alternatives=tuple(alternatives),
                      timing_ms=(time.perf_counter() - t0) * 1e3, details=details)


def floor_past(image, camera: Camera, camera_in_base: Pose, plane: Pose, *,
               params: "WallParams | None" = None, half_length: float = 0.4):
    """Whether the floor visibly continues past the foot of a vertical plane.

    ``plane`` is a pose in base_link whose X axis is the plane's horizontal normal (a
    plate's pose).  Around the plate (``±half_length`` along the plane) the median
    gradient on the plane 3–15 cm above the floor (right behind the foot: where the
    floor would be seen continuing, a wall's baseboard stands) is compared with that on
    the floor 0.1–0.4 m in front of the foot, as the wall detector's texture test does
    (``WallParams.max_texture_ratio``); the floor counts as textured when that median
    is at least twice the sensor noise and twice ``min_gradient`` (a quantised plain
    floor has no measurable sensor noise).

    Returns
    -------
    bool or None
        True: the floor's texture continues above the foot -- no wall stands there (a
        plate "standing in the air" over floor texture); False: a plain surface stands
        on a textured floor; None: undetermined (the foot or the plane above it out of
        view, or a floor as plain as a wall).
    """
    p = params or WallParams()
    view = _View(camera, camera_in_base)
    rows = _band_rows(view, p)
    if rows is None:
        return None
    line = _plane_floor_line(view, plane)
    if line is None:
        return None
    phi, rho, n = line
    band = _Band(to_gray(image), rows[0], rows[1], p.blur_sigma)
    u = np.array([-n[1], n[0]])
    s_c = float((np.asarray(plane.xyz[:2], float) - (view.c2 - rho * n)) @ u)
    ratio, textured = _texture_ratio(view, band, phi, rho,
                                     s_c - half_length, s_c + half_length, float("nan"), p,
                                     min_texture=2.0 * p.min_gradient,
                                     heights=(0.03, 0.07, 0.11, 0.15))
    if not textured or not np.isfinite(ratio):
        return None
    return bool(ratio >= p.max_texture_ratio)


def _hypotheses(image, camera, camera_in_base, p: "WallParams", t0: float, near=None,
                gray=None):
    """Sensed, scored, ranked wall candidates (dicts) and the state of the search, or a
    failure WallResult.  With ``near`` (a pose), the candidates are the floor lines of
    planes around it instead of the band's long edges."""
    if not isinstance(p, WallParams):
        raise InputError(f"expected WallParams, got {type(p).__name__}", field="params")
    if not isinstance(camera, Camera):
        raise InputError(f"expected a Camera, got {type(camera).__name__}", field="camera")
    if not isinstance(camera_in_base, Pose):
        raise InputError(f"expected a Pose, got {type(camera_in_base).__name__}",
                         field="camera_in_base")
    # (gray: the intensity channel sensed, by default the frame's gray level)
    gray = to_gray(image) if gray is None else gray
    if gray.shape != (camera.height, camera.width):
        raise InputError(f"image is {gray.shape[1]}x{gray.shape[0]} but the camera is "
                         f"{camera.width}x{camera.height}", field="image")
    view = _View(camera, camera_in_base)
    if view.C[2] <= 0:
        return _fail(f"the camera is not above the floor (z = {view.C[2]:.3f} m)", t0)
    rows, rows_cached = _band_rows_cached(view, camera_in_base, p)
    if rows is None:
        return _fail("the floor is not in view (the image lies above the horizon or "
                     "beyond max_range)", t0)
    band = _Band(gray, rows[0], rows[1], p.blur_sigma)
    thr = max(p.min_gradient, p.noise_factor * band.noise)
    cands = _near_candidates(view, near, p) if near is not None else \
        _candidates(*_candidate_edges(band, p), view, p)
    feet, peaks = _foot_candidates(view, band, thr, cands, p, with_peaks=True) \
        if cands and near is None and p.foot_search else ([], [])
    band.foot = dict(peaks=len(peaks), added=len(feet)) if p.foot_search and near is None \
        else None
    if not cands:
        return _fail("no floor–wall boundary below the horizon (no long edge on the floor)",
                     t0)
    bottoms = []
    sensed = list(zip(cands, _sense_bottoms(view, band, thr, cands, p), [False] * len(cands)))
    if feet:
        # the foot search's lines: their pieces between the furniture in front of them
        # are one run (foot.gap_px bridged)
        pf = replace(p, gap_px=p.foot.sense_gap_px) if p.foot.sense_gap_px > 0 else p
        sensed += zip(feet, _sense_bottoms(view, band, thr, feet, pf), [True] * len(feet))
        cands = cands + feet
    for (phi, rho, _support), b, foot in sensed:
        if not _run_holds(b, p) or abs(b["s1"] - b["s0"]) < p.min_run_m:
            continue
        bottoms.append(dict(phi=phi, rho=rho, bottom=b, foot=foot))
    if not bottoms:
        return _fail("no floor–wall boundary below the horizon (no candidate line is "
                     "supported along its length)", t0, len(cands))
    bottoms.sort(key=lambda x: -x["bottom"]["n_sup"])
    seen_lines = list(bottoms)  # every line whose run passed: floor seen there (order tests)
    if near is not None and len(bottoms) > 1:
        # the grid's neighbours of the boundary are supported too (±search_px): of the
        # best-supported, keep the one a ±1 px search supports most -- the line on it
        top = [c for c in bottoms if c["bottom"]["n_sup"] >= 0.9 * bottoms[0]["bottom"]["n_sup"]]
        narrow = _sense_bottoms(view, band, thr, [(c["phi"], c["rho"], 0.0) for c in top],
                                replace(p, search_px=1.0))
        bottoms = [top[int(np.argmax([b["n_sup"] if b else 0.0 for b in narrow]))]]
    bottoms = _one_per_line(view, band, thr, bottoms, p)

    scored = []
    rejected = []           # (bottom-up candidates the occlusion evidence turned down)
    fgrad = chroma = None
    ordered = p.order_evidence and near is None
    n_ambiguous = 0
    for c in bottoms[:p.max_verify]:
        b = c["bottom"]
        if not ordered:
            _continuity(view, band, thr, c, p)
            done = [x["evidence"] for x in scored]
            if done and 3 * b["n_sup"] * c["continuity"] <= max(done):
                # cannot beat the best even with a perfect top edge (with the order
                # evidence every verified candidate is kept: a weaker farther one may
                # show the best to stand in front of the wall, and the alternatives are
                # ranked)
                break
        t = None
        if p.use_top_edge:
            t = _sense_top(view, band, thr, c["phi"], c["rho"], b["s0"], b["s1"], p)
            t = t if (t is not None and t["ok"]) else None
        # primed by a plate's plane (near=), a line in its window is that plate's wall
        # unless it is not supported: the ambiguity and texture tests, made for lines
        # found bottom-up, do not apply (the plate is re-found on the line after)
        relaxed = near is not None and p.near_relaxed
        if t is None and not relaxed and (p.require_top_edge or _foot_hidden(view, c, p)):
            # without a top edge above it, a line whose foot (were it a baseboard's
            # top) would lie below the image is as likely the top of a baseboard
            n_ambiguous += t is None and not p.require_top_edge
            continue
        c["top"] = t
        # the floor's texture above the line decides only where no top edge was seen
        # (and abstains on a plane seen far off square: p.texture_max_oblique_deg)
        c["texture_ratio"], c["textured_floor"] = (float("nan"), False) \
            if t is not None or _ord.oblique_deg(view, c) > p.texture_max_oblique_deg \
            else _texture_ratio(view, band, c["phi"], c["rho"], b["s0"], b["s1"],
                                float("nan"), p)
        floor_above = c["textured_floor"] and c["texture_ratio"] >= p.max_texture_ratio
        if t is None and not relaxed and \
                (floor_above or abs(b["s1"] - b["s0"]) < p.min_run_boundary_only_m):
            # floor texture on both sides (a seam, a card's edge, a shadow), or too short
            # a run to tell a wall's foot from a card's or a plank's edge on the floor
            continue
        if ordered:
            # (only the score reads it: not measured on the candidates dropped above)
            _continuity(view, band, thr, c, p)
        _score(c, p)
        if p.occlusion_evidence and not relaxed and \
                c["evidence"] > max((x["evidence"] for x in scored), default=-1.0):
            # occlusion: the floor's lines must not continue behind a wall's foot
            # (bpcsp.detectors._wall_evidence), with or without a top edge; made on a
            # candidate that would rank first (it costs a few ms), so the wall returned
            # has passed it and the alternatives ranked below it are not tested
            if fgrad is None:
                fgrad = _floor_gradient(gray, band, p)
            ev = _occlusion(view, fgrad, c, p)
            if ev["verdict"] is None and ordered:
                ev["verdict"] = _family_verdict(view, band, thr, c, p)
            if ev["verdict"] is None and ordered:
                ev["verdict"] = _crossing_verdict(view, fgrad, c, p)
            if ev["verdict"] is None and p.surface_evidence:
                if chroma is None:
                    chroma = _ord.Chroma(image)
                ev["verdict"] = _surface_verdict(view, chroma, c, band)
            if ev["verdict"] is not None:
                rejected.append(_rejected(view, c, ev["verdict"], p))
                continue
            _doubt.discount(c, ev)      # in doubt near a threshold: less evidence
        if "occlusion" in c:
            c["terms"].update({k: c["occlusion"][k] for k in _ev.TERMS})
        scored.append(c)
    scored.sort(key=lambda c: -c["evidence"])
    if ordered and scored:
        if fgrad is None:
            fgrad = _floor_gradient(gray, band, p)
        scored = _order_hypotheses(view, band, thr, fgrad, scored, rejected, p, image,
                                   sensed=seen_lines)
    del scored[p.max_hypotheses:]
    if not scored and rejected:
        return _fail("no floor–wall boundary candidate is a wall: " + rejected[0]["reason"],
                     t0, len(cands), rejected=rejected)
    if not scored:
        return _fail(_none_scored(p, n_ambiguous), t0, len(cands))
    _confidences(view, scored, p)
    band.rows_cached = rows_cached
    band.rejected = rejected
    return view, band, thr, cands, scored


def _one_per_line(view, band, thr, bottoms, p: "WallParams") -> list:
    """One candidate per line sensed from several (two contours of one edge, edges split
    by a ball): the best supported -- unless they are two edges (a wall looked along:
    its baseboard's foot and the lines on its face are 2-3 cm apart on the floor but
    distinct in the image, and the better-supported may be the top), then the nearer."""
    kept = []
    for c in bottoms:
        dup = next((i for i, o in enumerate(kept)
                    if abs(np.angle(np.exp(1j * (c["phi"] - o["phi"])))) < np.radians(1.5)
                    and abs(c["rho"] - o["rho"]) < 0.03), None)
        if dup is None:
            kept.append(c)
        elif c["rho"] < kept[dup]["rho"] and _two_edges(view, band, thr, kept[dup], c, p):
            # two edges of one polarity: nothing of a wall lies nearer than its foot,
            # the nearer is the foot (the farther a line on its baseboard)
            kept[dup] = c
    return kept


def _none_scored(p: "WallParams", n_ambiguous: int) -> str:
    """Why no candidate was scored (none rejected by the evidence)."""
    if p.require_top_edge:
        return "no baseboard top edge above any floor–wall boundary candidate"
    if n_ambiguous:
        return ("no floor–wall boundary candidate is unambiguous (without a top edge "
                "above it, a line near the image's bottom may be a baseboard's top "
                "whose foot is out of view)")
    return ("no floor–wall boundary candidate has a wall above it (floor "
            "texture on both sides)")


def _confidences(view, scored, p: "WallParams") -> None:
    """Each scored candidate's ``confidence`` (its quality times its separation from the
    strongest other wall) and ``reason``, in place."""
    for i, c in enumerate(scored):
        others = [o["evidence"] for j, o in enumerate(scored) if j != i
                  and not _same_wall(c, o, view, p) and not _same_wall(o, c, view, p)]
        e2 = max(others) if others else 0.0
        c["confidence"] = float(c["quality"] * (1.0 - 0.5 * min(1.0, e2 / c["evidence"])))
        c["reason"] = "boundary + baseboard" if c["top"] is not None else "boundary only"


def _abstention(view, best, p: "WallParams"):
    """(why no wall is bound, whether the hypotheses are kept) for the best candidate
    ``best``, or (None, False) when it is bound.  No wall: its foot seen over less floor
    than a piece of furniture is wide (``min_bound_run_m``: a box's front edge; its
    hypotheses are not kept -- what was seen may be furniture, and on held-out rooms
    they held a false outlet and no cover); boundary only, seen from the front, below
    ``min_confidence_boundary_only``; any best below ``min_confidence``."""
    run_m = abs(best["bottom"]["s1"] - best["bottom"]["s0"])
    head = "no floor–wall boundary candidate is clearly a wall (the best, "
    if run_m < p.min_bound_run_m:
        return (head + f"{best['reason']}, is seen over {run_m:.2f} m of floor < "
                f"{p.min_bound_run_m:g} m: a piece of furniture's edge is as long)", False)
    if best["top"] is None and best["confidence"] < p.min_confidence_boundary_only and \
            _ord.oblique_deg(view, best) <= p.order.max_oblique_deg:
        return (head + f"boundary only and seen from the front, has confidence "
                f"{best['confidence']:.2f} < {p.min_confidence_boundary_only:g})", True)
    if best["confidence"] < p.min_confidence:
        d_best = _wall_pose(view, best["phi"], best["rho"], 0.0,
                            *sorted((best["bottom"]["s0"], best["bottom"]["s1"])))[1]
        return (head + f"{best['reason']} at {d_best:.2f} m, has confidence "
                f"{best['confidence']:.2f} < {p.min_confidence:g})", True)
    return None, False


def _bound_or_fail(out, p: "WallParams", t0: float, near, image=None):
    """None when the search's output ``out`` binds its best hypothesis, else the failure
    WallResult: no wall rather than a doubtful one (the search falls back to the
    unbound space, and where the doubt is the ranking's, all hypotheses -- best first,
    the best included -- stay for the target's own evidence to vote on)."""
    if isinstance(out, WallResult):
        return out
    view, band, thr, cands, scored = out
    best = scored[0]
    why, keep = _abstention(view, best, p) if near is None else (None, False)
    band.edge_foot = None
    if why is None and near is None and p.evidence.doubt_binds_none:
        why, keep = _doubt.ranking_in_doubt(scored), True
    if why is None and near is None and p.farther_evidence:
        why, keep = _farther_verdict(view, band, thr, best, p, image), True
    if why is None and near is None and p.edge_foot:
        foot = _edge_foot(view, band, thr, best, p)
        if foot is False:
            why, keep = ("no floor–wall boundary candidate is clearly a wall (the best, seen "
                         "edge-on, has a parallel line where its baseboard's foot would be, "
                         "not verified as a foot)"), True
        elif foot is not None:
            band.edge_foot = foot
    if why is None and near is None and band.edge_foot is None:
        # a faint foot below a boundary-only best: the best is its baseboard's top
        band.edge_foot = _faint.faint_foot_candidate(view, band, thr, best, p)
    if why is None and near is None and band.edge_foot is None:
        # no cap, but a baseboard's face below a boundary-only best: its top (rooms7)
        band.edge_foot, why = _face.face_below(view, band, thr, best, p)
        keep = True
    if why is None:
        return None
    return _fail(why, t0, len(cands), rejected=list(getattr(band, "rejected", ())),
                 alternatives=[_as_hypothesis(view, c, p) for c in scored] if keep else ())


def _colour_hypotheses(image, camera, camera_in_base, p: "WallParams", t0: float) -> list:
    """The search's outputs on the frame's two chroma channels
    (:func:`._colour_boundary.chroma_channels`; none for a gray frame or a band of one
    colour): a foot whose luminance step vanishes is seen there."""
    view = _View(camera, camera_in_base)
    if view.C[2] <= 0:
        return []
    rows, _ = _band_rows_cached(view, camera_in_base, p)
    if rows is None:
        return []
    outs = []
    for k, ch in enumerate(_colour.chroma_channels(image, rows[0], rows[1], p.colour_gain,
                                                   p.colour_min_eta, p.colour_min_layered)):
        o = _hypotheses(image, camera, camera_in_base, p, t0, gray=ch)
        if not isinstance(o, WallResult):
            o[1].chroma = True      # (gray-level tests, _baseboard_face, abstain here)
            o[1].channel = (k, rows)     # (which: the refinement on the full frame reads it)
            outs.append(o)
    return outs


def _as_hypothesis(view, c, p: "WallParams") -> WallHypothesis:
    b = c["bottom"]
    depth = p.baseboard_depth if c["top"] is not None else 0.0
    s0, s1 = sorted((b["s0"], b["s1"]))
    pose, dist = _wall_pose(view, c["phi"], c["rho"], depth, s0, s1)
    return WallHypothesis(pose=pose, distance=dist, confidence=c["confidence"],
                          quality=c["quality"], evidence=c["evidence"], reason=c["reason"],
                          terms=dict(c["terms"]))


_DEFAULT_PARAMS: list = []


def _default_params() -> "WallParams":
    """One ``WallParams()`` per process (frozen; its checks cost ~0.2 ms per frame)."""
    if not _DEFAULT_PARAMS:
        # (BPCSP_WALL_SEARCH_SCALE=0.5: the coarse-to-fine search, _wall_pyramid, for
        # experiments with detect --batch; unset, the default)
        _DEFAULT_PARAMS.append(_pyr.default_params())
    return _DEFAULT_PARAMS[0]


def _colour_retry(out, fail, image, camera, camera_in_base, p: "WallParams", t0: float,
                  near):
    """The search's outputs after the colour retry: where the gray frame binds no wall, or
    one without a baseboard top, the foot may be seen in colour only
    (:mod:`bpcsp.detectors._colour_boundary`; a baseboard's top seen in gray is then
    taken for the foot).  Without a wall, the most confident wall bound on the chroma
    channels; with a boundary-only one, a wall of the chroma channels whose verified
    baseboard top is that line.  ``(out, fail)`` unchanged when the retry does not run
    (a primed search, ``colour_retry`` off, a wall with its top)."""
    if not (near is None and p.colour_retry and (fail is not None or out[4][0]["top"] is None)):
        return out, fail
    gray_best = None if fail is not None else out[4][0]
    for alt in _colour_hypotheses(image, camera, camera_in_base, p, t0):
        a = alt[4][0]
        if gray_best is not None and not _top_of(out[0], a, gray_best):
            continue        # (taken only on the gray line: its own tests need not run)
        if _bound_or_fail(alt, p, t0, near, image) is not None:
            continue
        if gray_best is None:
            if fail is not None or a["confidence"] > out[4][0]["confidence"]:
                out, fail = alt, None
        elif _top_of(out[0], a, gray_best) and (out[4][0] is gray_best or
                                               a["confidence"] > out[4][0]["confidence"]):
            out = alt
    return out, fail


def detect_walls(image, camera: Camera, camera_in_base: Pose, *,
                 params: "WallParams | None" = None) -> list:
    """All wall hypotheses in ``image``, best first (empty when there is none).

    The first is the wall :func:`detect_wall` refines and returns; the others have the
    pose of their candidate line (see :class:`WallHypothesis`).  Same arguments as
    :func:`detect_wall`.  With ``params.search_scale`` 0.5 (opt-in) these are the half
    frame's hypotheses, unrefined and without :func:`detect_wall`'s fall-back to the
    full frame, so at 85° the two may differ.
    """
    t0 = time.perf_counter()
    p = params or _default_params()
    image, camera, p = _pyr.search_frame(image, camera, p)
    out = _hypotheses(image, camera, camera_in_base, p, t0)
    fail = _bound_or_fail(out, p, t0, None, image)
    out, fail = _colour_retry(out, fail, image, camera, camera_in_base, p, t0, None)
    if isinstance(out, WallResult):
        return []
    view, band, _, _, scored = out
    foot = getattr(band, "edge_foot", None)
    if foot is not None:       # the foot below the best's baseboard top, as detect_wall binds
        scored = [foot] + [c for c in scored[1:] if c is not foot]
    return [_as_hypothesis(view, c, p) for c in scored]


def detect_wall(image, camera: Camera, camera_in_base: Pose, *,
                params: "WallParams | None" = None, near: Pose | None = None) -> WallResult:
    """Detect the wall whose floor–wall boundary is seen in ``image``.

    Parameters
    ----------
    image : ndarray
        Gray or BGR image (8/16-bit or float in [0, 1]) of ``camera``'s size.
    camera : Camera
        Intrinsics (distortion is handled: lines are fitted on the undistorted plane).
    camera_in_base : Pose
        Pose of camera_optical_frame in base_link; the floor is base_link's z = 0.
    params : WallParams, optional
    near : Pose, optional
        Prime the search with a plane: a pose (in base_link) whose X axis is the
        plane's horizontal normal, e.g. a plate found on the unbound pose space.  Only
        floor lines within ``params.near_rho_m`` and ``params.near_yaw_deg`` of its foot
        are sensed (top-down, in one batch), instead of the band's long edges; the
        evidence, scoring and refinement are the same.  This is how a target votes for
        the wall it lies on when the bottom-up candidates missed it (issue 16).

    Returns
    -------
    WallResult
        Truthy with the best wall hypothesis's pose in base_link (refined), its
        ``confidence``, ``reason`` ("boundary only" / "boundary + baseboard") and the
        other hypotheses as ``alternatives``; falsy with a ``reason`` when the floor is
        not in view or no floor line below the horizon qualifies.  Never raises for an
        image without a wall; raises :class:`~bpcsp.errors.InputError` for malformed
        input.
    """
    t0 = time.perf_counter()
    p = params or _default_params()
    # (the frame halved first with search_scale 0.5, the frame itself where it binds none)
    for im_s, cam_s, p_s in _pyr.search_frames(image, camera, p, near):
        out = _hypotheses(im_s, cam_s, camera_in_base, p_s, t0, near=near)
        fail = _bound_or_fail(out, p_s, t0, near, im_s)
        out, fail = _colour_retry(out, fail, im_s, cam_s, camera_in_base, p_s, t0, near)
        if fail is None and cam_s is not camera:
            out = _pyr.lift(out, image, im_s, camera, camera_in_base, p)
            if out is None:
                continue        # (the half frame's wall not taken: the frame itself)
        if fail is None:
            break
    if fail is not None:
        return fail
    view, band, thr, cands, scored = out
    best = scored[0]
    foot = getattr(band, "edge_foot", None)
    if foot is not None:
        best = foot          # seen edge-on: the foot below its baseboard's top (_edge_foot)
        thr = best.get("thr", thr)     # (a faint foot: its own threshold, _faint_foot)

    # refinement: sub-pixel ridge points, robust line fits
    phi, rho = best["phi"], best["rho"]
    b, t = best["bottom"], best["top"]
    s0, s1 = sorted((b["s0"], b["s1"]))
    h = t["h"] if t is not None else float("nan")
    f = 0.5 * (camera.fx + camera.fy)
    half, floor_half = p.search_px, 2 * p.search_px
    sig = np.full(2, np.nan)
    rms, n_in = float("nan"), 0
    bot_px = top_px = np.zeros((0, 2))
    n_rounds = max(1, p.refine_iterations)
    # seen along the wall, the last round's points in linear light (_foot_gamma)
    linear = _fg.applies(p.foot_gamma, _fg.view_oblique_deg(view, phi), band)
    for it in range(n_rounds):
        last = it == n_rounds - 1
        # earlier rounds only move the line: sparser samples, coarser steps
        bot_px = _ridge_points(view, band, thr, phi, rho, 0.0, s0, s1, b["sign"], p, half,
                               floor_most=True, floor_half=floor_half,
                               spacing=1.0 if last else 2.0, step=0.25 if last else 0.5,
                               with_normals=last and linear)
        if last and linear:
            bot_px = _fg.relocate(band, bot_px[0], bot_px[1], float(b["sign"]),
                                  p.foot_gamma, p.blur_sigma)
        if len(bot_px) < 10:
            break
        phi2, rho2, sig, rms, n_in = _fit_bottom(view, _undistort(camera, bot_px), f,
                                                 p.loss_scale_px, phi, rho, s0, s1)
        if not np.isfinite(phi2) or not np.isfinite(rho2) or rho2 <= 0:
            return _fail("the line fit did not converge", t0, len(cands))
        phi, rho = phi2, rho2
        half = floor_half = p.refine_search_px
    if len(bot_px) < 10:
        return _fail("too few ridge points on the floor–wall boundary", t0, len(cands))
    if t is None and p.floor_only_evidence:
        # a boundary-only foot, refined: a light line between like surfaces is a seam,
        # a card's or a baseboard's lip, not a wall's concave foot (_floor_only test 4;
        # on a plate-primed search too: a foot found near a plate must be a foot)
        _, _, seam = _fo.light_seam(view, band, phi, rho, s0, s1, p.floor_only)
        if seam is not None:
            return _fail(f"the best floor line is no wall's foot: {seam}", t0, len(cands),
                         rejected=list(getattr(band, "rejected", ())))
    h_sig = float("nan")
    if t is not None:
        # the top edge's height on the refined plane (the plane from the bottom alone)
        for _ in range(1):
            top_px = _ridge_points(view, band, thr, phi, rho, h, s0, s1, t["sign"], p,
                                   p.refine_search_px, spacing=2.0)
            if len(top_px) < 5:
                break
            h, h_sig = _fit_height(view, top_px, phi, rho, h, p.loss_scale_px, p)

    depth = p.baseboard_depth if t is not None else 0.0
    pose, dist = _wall_pose(view, phi, rho, depth, s0, s1)
    n = np.array([np.cos(phi), np.sin(phi)])
    ends = _line_points(view, phi, rho, np.array([s0, s1]), 0.0)
    ends_wall = ends - np.append(depth * n, 0.0)
    top_line = view.project(_line_points(view, phi, rho, np.array([s0, s1]), h)) \
        if t is not None else None
    # resolution limit: where the baseboard's face is only a few pixels wide in the
    # image (a high camera looking along the wall) the floor-side edge blurs into the
    # top edge and the line found may sit anywhere between them; mistaking one for
    # the other moves the floor line by rho * h / (H - h).  Report it in the sigma.
    face_px = float("nan")
    merged = False
    dist_sigma = float(sig[1])
    if t is not None:
        ss = np.linspace(s0, s1, 16)
        ub, nb = _image_of(view, phi, rho, ss, 0.0)
        ut = view.project(_line_points(view, phi, rho, ss, h))
        face_px = float(np.nanmedian(np.abs(np.sum((ut - ub) * nb, 1))))
        if face_px < p.merge_px:
            merged = True
            ambiguity = rho * h / max(view.C[2] - h, 1e-6)
            dist_sigma = float(np.hypot(dist_sigma, 0.5 * ambiguity))
    own = WallHypothesis(pose=pose, distance=dist, confidence=best["confidence"],
                         quality=best["quality"], evidence=best["evidence"],
                         reason=best["reason"], terms=dict(best["terms"]))
    alts = tuple(_as_hypothesis(view, c, p) for c in scored[1:])
    return WallResult(
        pose=pose, score=float(best["score"]), reason=best["reason"],
        confidence=float(best["confidence"]), alternatives=alts, distance=float(dist),
        baseboard_height=float(h) if t is not None else float("nan"),
        bottom_line_px=view.project(ends), top_line_px=top_line, extent_base=ends_wall,
        yaw_sigma=float(sig[0]), distance_sigma=dist_sigma, rms_px=rms,
        n_points=int(len(bot_px) + len(top_px)), n_candidates=len(cands),
        timing_ms=(time.perf_counter() - t0) * 1e3,
        details=dict(n_verified=len(scored), threshold=thr, n_inliers=n_in,
                     bottom_fraction=b["frac"], top_fraction=t["frac"] if t else 0.0,
                     top_eligible=t["eligible"] if t else 0.0, face_px=face_px,
                     merged=merged, height_sigma=h_sig, band_rows=(band.y0, band.y1),
                     band_rows_cached=band.rows_cached,
                     rejected=list(getattr(band, "rejected", ())),
                     hypothesis=own,
                     **({"foot_search": band.foot} if getattr(band, "foot", None) else {})))
