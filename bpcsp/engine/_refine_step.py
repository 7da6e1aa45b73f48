"""Step 7 of sense(): constrained refinement of each cluster's candidates against the
image edges, the final verdicts, and the detections (DESIGN.md 8.2-8.3).

Refinement moves only the free components of the pose space (x, y, yaw unbound; s on a
bound wall; z held at the nominal height), so the output stays on the constraint
manifold; the height itself is judged on a z-free refinement, far better determined
than the z of a fitted outline.
"""

from __future__ import annotations

import numpy as np

from ..features import OrientedEdges, verify_inner_features
from ..geometry import PoseArray
from ._coverage import outline_coverage, outline_coverages
from ._fits import Fits
from ._manifold import poses_from_params, project_params, refine_on_edges_batch
from ._params import SenseParams
from ._pose_step import FitPoses
from ._prime import BackProjections
from ._results import Detection
from ._visible import visible_outline

__all__ = ["refine_groups", "final_verdicts", "rejected_fits", "make_detection", "nms"]

_COMPONENTS = ("x", "y", "z", "yaw")


def _refined_params(primed, imf, th0, fp: FitPoses, p: SenseParams, free):
    """(refined (C, 4), the poses the height check judges (C, 4), rms px (C,))."""
    cam, model = primed.camera, primed.model
    cib = primed.camera_in_base
    basis = fp.wall_basis
    th_ref, rms = th0.copy(), np.full(len(th0), np.nan)
    if not (p.refine and p.pose_method == "manifold" and len(th0)):
        return th_ref, th_ref.copy(), rms
    # the outline the camera sees of the model at the start poses (the model's own
    # points and edges when it declares no bevel or outline band)
    on_wall = basis is not None
    pts, edges = visible_outline(model, cam, cib, th0, silhouette=on_wall)
    if basis is not None and not free[2]:
        # on a bound wall the along-wall offset and the height are nearly independent in
        # the image: one refinement in (s, z) gives the output's s (z held at the
        # nominal height) and the height check's z
        th_sz, infos = refine_on_edges_batch(
            cam, cib, pts, edges, th0, imf.p1, imf.p2,
            basis=np.c_[basis, [0, 0, 1, 0]], prior_sigma=(0.05, 0.15))
        th_ref = th_sz.copy()
        th_ref[:, 2] = th0[:, 2]
        th_check = th_ref.copy()
        th_check[:, 2] = th_sz[:, 2]
        return th_ref, th_check, np.array([inf["rms_px"] for inf in infos])
    if basis is not None:
        th_ref, infos = refine_on_edges_batch(cam, cib, pts, edges, th0,
                                              imf.p1, imf.p2, basis=basis, prior_sigma=(0.05,))
        rms = np.array([inf["rms_px"] for inf in infos])
    else:
        th_ref, rms = refine_with_mirror(cam, cib, model, th0, imf, free)
    th_check = th_ref.copy()
    if not free[2]:
        # the height is judged on a z-free refinement against the image edges; only its
        # z is used
        pts, edges = visible_outline(model, cam, cib, th_ref, silhouette=on_wall)
        th_free, _ = refine_on_edges_batch(
            cam, cib, pts, edges, th_ref, imf.p1, imf.p2,
            free=(True, True, True, True), rounds=3, max_dist_px=4.0,
            basis=None if basis is None else np.c_[basis, [0, 0, 1, 0]],
            prior_sigma=(0.05, 0.05, 0.15, np.radians(10.0)) if basis is None
            else (0.05, 0.15))
        th_check[:, 2] = th_free[:, 2]
        if basis is None and p.max_height_leverage is not None:
            # the nominal height fixes the range only as well as the view ray's
            # elevation allows: range / |camera height - target height| metres of range
            # per metre of height (2.5 for an outlet at 12 in seen from 0.9 m; 16 for a
            # switch at 48 in from a camera raised to 1.1 m, where the plate's true
            # height, 44-52 in, would move it by a metre).  Beyond max_height_leverage
            # the image's own z (the scale of the outline) gives the range.
            c = np.asarray(cib.xyz, float)
            rng = np.linalg.norm(th_ref[:, :2] - c[:2], axis=1)
            lever = rng / np.maximum(np.abs(th_ref[:, 2] - c[2]), 1e-6)
            loose = lever > p.max_height_leverage
            th_ref[loose] = th_free[loose]
    return th_ref, th_check, rms


def refine_groups(primed: BackProjections, imf: OrientedEdges, fits: Fits, fp: FitPoses,
                  fitted_px, groups: list, p: SenseParams, validator, entity: str):
    """Refine every candidate of every group (a cluster's winner and its yaw
    alternatives) in one batch; per group the alternative that passes the constraints
    with the best score.  Returns (one Detection per group, refinement records)."""
    nominal = validator.nominal_height
    free = tuple(c in p.refine_free or (c == "z" and nominal is None) for c in _COMPONENTS)
    manifold = p.pose_method == "manifold"
    flat = [i for g in groups for i in g]
    th0 = fp.theta_held[flat].copy() if flat else np.zeros((0, 4))
    th_ref, th_check, rms_ref = _refined_params(primed, imf, th0, fp, p, free)
    cands, refinements = [], []
    if manifold and flat:
        # poses, corners and outline coverage of every candidate in one batch
        befores, afters = poses_from_params(th0), poses_from_params(th_ref)
        checks = poses_from_params(th_check)
        cams = primed.camera_in_base.inverse().compose(afters)
        corners_all = project_params(primed.camera, primed.camera_in_base,
                                     primed.model.points, th_ref)
        # scored on the model's own outline: the band (light and shade) and the rim's
        # silhouette move what the refinement fits, not what counts as support (scored
        # on the seen outline, or the better of the two, 96 room images gained false
        # outlets on furniture: FP 14.6% -> 16.7% / 17.7%, for no true one)
        sc_all, sup_all, cov_all = outline_coverages(corners_all, primed.model.edges, imf,
                                                     max_dist_px=p.score_dist_px)
        # the seen outline's area judges the size (edge on, the rectangle alone is a
        # sliver under min_area_px)
        vis, _ = visible_outline(primed.model, primed.camera, primed.camera_in_base,
                                 th_ref, silhouette=fp.wall_basis is not None)
        vis_uv = corners_all if vis is primed.model.points else project_params(
            primed.camera, primed.camera_in_base, vis, th_ref)
    for n, i in enumerate(flat):
        if manifold:
            det = make_detection(entity, afters[n], primed, i, fits, fitted_px, imf, p,
                                 pose_c=cams[n], corners=corners_all[n],
                                 scored=(sc_all[n], sup_all[n], cov_all[n]))
            det.pose_checked = checks[n]
            if vis is not primed.model.points:
                det.outline_px = vis_uv[n]
            det.refine_rms_px = float(rms_ref[n])
            if p.refine:
                refinements.append({"before": befores[n].to_dict(),
                                    "after": afters[n].to_dict(),
                                    "rms_px": round(float(rms_ref[n]), 4)})
        else:
            det = make_detection(entity, fp.poses_base[i], primed, i, fits, fitted_px, imf, p)
            det.pose_checked = det.pose_base
        cands.append(det)
    out, pos = [], 0
    for g in groups:
        out.append(_best_of(cands[pos:pos + len(g)], validator, primed.camera_in_base))
        pos += len(g)
    return out, refinements


def final_verdicts(detections: list, primed: BackProjections, p: SenseParams, validator,
                   on_wall: bool, gray=None) -> tuple[list, list]:
    """Re-validate the refined poses and apply the final tests (inside the image, large
    enough, score, model edges seen) and, with ``gray`` and ``p.inner_features``, the
    model's inner features measured top-down where the pose puts them (a rectangle of
    the right size is not yet a plate); returns (kept, rejected with their reason)."""
    if not detections:
        return [], []
    chk = validator.check(PoseArray.from_poses([d.pose_checked for d in detections]),
                          primed.camera_in_base)
    w, h = primed.camera.width, primed.camera.height
    need_edges = p.min_edges_seen_on_wall if on_wall else p.min_edges_seen
    kept, rejected = [], []
    for k, (d, ok) in enumerate(zip(detections, chk.ok)):
        c = d.corners_px
        inside = bool(np.all(np.isfinite(c)) and c[:, 0].min() >= p.border_px
                      and c[:, 1].min() >= p.border_px
                      and c[:, 0].max() <= w - 1 - p.border_px
                      and c[:, 1].max() <= h - 1 - p.border_px)
        o = c if d.outline_px is None else d.outline_px      # the outline seen
        area = 0.5 * abs(np.dot(o[:, 0], np.roll(o[:, 1], 1))
                         - np.dot(o[:, 1], np.roll(o[:, 0], 1))) if inside else 0.0
        if not ok:
            reason = chk.reason(k)
        elif not inside:
            reason = "in_view(camera): the outline leaves the image"
        elif area < p.min_area_px:
            reason = f"size: outline of {area:.0f} px² < {p.min_area_px:.0f} px²"
        elif d.score < p.min_score:
            reason = f"score {d.score:.3f} < {p.min_score}"
        elif d.edges_seen < need_edges:
            reason = (f"support: {d.edges_seen} model edge(s) seen at the final pose, "
                      f"need {need_edges}")
        else:
            kept.append(d)
            continue
        d.valid, d.reason = False, reason
        rejected.append(d)
    if kept and gray is not None and p.inner_features and primed.model.inner_features:
        inner = verify_inner_features(gray, primed.model, primed.camera,
                                      primed.camera_in_base, [d.pose_base for d in kept])
        # structure inside the outline that is not the model's (a decora opening, a
        # data jack, a box corner's texture) rejects; a featureless face -- a plate
        # under tape, a blank plate -- is undetermined and the outline decides
        structure = np.nanmax(np.where(inner.required, inner.support, 0.0), axis=1,
                              initial=0.0) >= p.inner_structure_support
        for d, ok, contradicted, why in zip(list(kept), inner.passed, structure, inner.reason):
            if not ok and contradicted:
                kept.remove(d)
                d.valid, d.reason = False, why
                rejected.append(d)
    return kept, rejected


def rejected_fits(primed: BackProjections, imf: OrientedEdges, fits: Fits, fp: FitPoses,
                  fitted_px, indices: list, reason_of, p: SenseParams, entity: str) -> list:
    """Detections (valid=False, with the reason) for the rejected clusters' winners;
    camera-frame poses and corners in one batch."""
    if not indices:
        return []
    cam = primed.camera
    rej_poses = fp.poses_base[np.asarray(indices)]
    rej_cam = primed.camera_in_base.inverse().compose(rej_poses)
    rej_corners = cam.project_points(rej_cam.apply(primed.model.points))
    out = []
    for k, i in enumerate(indices):
        d = make_detection(entity, rej_poses[k], primed, i, fits, fitted_px, imf, p,
                           rescore=False, pose_c=rej_cam[k], corners=rej_corners[k])
        d.valid, d.reason = False, reason_of(i)
        out.append(d)
    return out


def make_detection(entity, pose_b, primed: BackProjections, i: int, fits: Fits, fitted_px,
                   imf: OrientedEdges, p: SenseParams, *, rescore=True, pose_c=None,
                   corners=None, scored=None) -> Detection:
    """A Detection of fit ``i`` at ``pose_b``; ``pose_c``, ``corners`` and ``scored``
    (score, support, coverage from :func:`outline_coverages`) may come precomputed."""
    cam = primed.camera
    if pose_c is None:
        pose_c = primed.camera_in_base.inverse().compose(pose_b)
    if corners is None:
        corners = cam.project(primed.model.points, pose_c)
    score = float(fits.strength[i])
    support = fits.best[i][fits.best[i] >= 0]
    edges_seen = 0
    if rescore and np.all(np.isfinite(corners)):
        if scored is None:
            scored = outline_coverage(corners, primed.model.edges, imf,
                                      max_dist_px=p.score_dist_px)
        score, sup, cover = scored
        score = float(score)
        support = np.union1d(support, sup)
        edges_seen = int((cover >= p.min_edge_coverage).sum())
    return Detection(entity=entity, pose_base=pose_b, pose_cam=pose_c, score=score,
                     strength=float(fits.strength[i]), corners_px=corners,
                     fitted_px=fitted_px[i], support=np.asarray(support, int),
                     backprojection=int(fits.owner[i]), edges_seen=edges_seen,
                     backprojection_px=primed.uv[int(fits.owner[i])])


def refine_with_mirror(cam, camera_in_base, model, th, imf, free):
    """Refine (C, 4) poses from the fit's yaw and from its mirror image about the line
    of sight, all in one batch.

    A small planar object seen from one side projects almost the same at relative yaw
    +a and -a; only perspective tells them apart, and a local refinement cannot cross
    from one to the other.  Both starts are refined; the one whose projected edges
    match the image best (outline coverage, then edge RMS) wins; the unrefined pose
    competes too, with a small handicap.

    Returns (theta (C, 4), rms_px (C,)).
    """
    th = np.asarray(th, float).reshape(-1, 4)
    n = len(th)
    los = np.arctan2(camera_in_base.xyz[1] - th[:, 1], camera_in_base.xyz[0] - th[:, 0])
    mirrored = th.copy()
    mirrored[:, 3] = 2 * los - th[:, 3]
    starts = np.concatenate([th, mirrored])
    # unbound (yaw free): the outline band, not the oblique silhouette
    pts, edges = visible_outline(model, cam, camera_in_base, starts, silhouette=False)
    refined, infos = refine_on_edges_batch(cam, camera_in_base, pts, edges, starts,
                                           imf.p1, imf.p2, free=free)
    cands = np.stack([refined[:n], refined[n:], th], 1)                # (C, 3, 4)
    rms = np.stack([[inf["rms_px"] for inf in infos[:n]], [inf["rms_px"] for inf in infos[n:]],
                    np.full(n, np.nan)], 1)
    pts, edges = visible_outline(model, cam, camera_in_base, cands.reshape(-1, 4),
                                 silhouette=False)
    uv = project_params(cam, camera_in_base, pts, cands.reshape(-1, 4))
    scores = outline_coverages(uv, edges, imf)[0].reshape(n, 3)
    finite = np.all(np.isfinite(uv), axis=(1, 2)).reshape(n, 3)
    out_t, out_r = th.copy(), np.full(n, np.nan)
    for c in range(n):
        best = None
        for j in range(3):
            if not finite[c, j]:
                continue
            sc = float(scores[c, j])
            # the unrefined pose competes with a small handicap
            key = (round(sc, 3) - 0.0125, -np.inf) if j == 2 else (round(sc, 3), -rms[c, j])
            if best is None or key > best[0]:
                best = (key, j)
        if best is not None:
            out_t[c], out_r[c] = cands[c, best[1]], rms[c, best[1]]
    return out_t, out_r


def _best_of(group, validator, camera_in_base):
    """The alternative that passes the constraints with the highest score."""
    if len(group) == 1:
        return group[0]
    chk = validator.check(PoseArray.from_poses([d.pose_checked or d.pose_base for d in group]),
                          camera_in_base)
    return max(zip(group, chk.ok), key=lambda t: (bool(t[1]), t[0].score))[0]


def nms(dets, distance, max_iou: float = 0.3):
    """One detection per object: the higher score wins over one that is closer than
    ``distance`` in 3-D or whose image outline overlaps it (bounding-box IoU above
    ``max_iou``) -- two plates on an opaque wall cannot cover each other."""
    def iou(a, b):
        lo = np.maximum(a.min(0), b.min(0))
        hi = np.minimum(a.max(0), b.max(0))
        inter = np.prod(np.clip(hi - lo, 0, None))
        area = lambda c: np.prod(c.max(0) - c.min(0))  # noqa: E731
        return inter / max(area(a) + area(b) - inter, 1e-9)

    def apart(a, b):
        # also at the held height's range (pose_checked keeps the held x, y): a z-free
        # output (SenseParams.max_height_leverage) moves along the line of sight
        ca, cb = a.pose_checked or a.pose_base, b.pose_checked or b.pose_base
        return min(a.pose_base.distance_to(b.pose_base), ca.distance_to(cb)) >= distance

    out = []
    for d in sorted(dets, key=lambda d: -d.score):
        if all(apart(d, o) and iou(d.corners_px, o.corners_px) <= max_iou for o in out):
            out.append(d)
    return out
