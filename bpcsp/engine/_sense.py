"""sense(image): fit primed back-projections to image features (thesis 4.3, steps 1-7).

:func:`sense` is a short driver over one function per step; each step lives in its own
module:

1. image features -- :func:`bpcsp.features.extract_oriented_edges`, where the primed
   model can be (:func:`primed_roi`) and in the directions it has
   (:func:`primed_orientations`);
2. wave-1 matching -- :func:`bpcsp.features._matching.match_wave1`;
3. + 4. match pairs and fits -- :func:`._fits.make_fits`;
5. wave 2 -- :func:`._fits.wave2`;
6. poses and post-validation -- :func:`._pose_step.fit_poses`, :func:`._pose_step.validate`;
   fit clusters -- :func:`._clustering.cluster_step`;
7. refinement and the final verdicts -- :func:`._refine_step.refine_groups`,
   :func:`._refine_step.final_verdicts`.
"""

from __future__ import annotations

import time

import numpy as np

from ..features import OrientedEdges, extract_oriented_edges, to_gray
from ..features._matching import match_wave1
from ._clustering import cluster_step, yaw_alternatives
from ._fits import make_fits, wave2
from ._params import SenseParams
from ._pose_step import fit_poses, validate
from ._prime import BackProjections
from ._refine_step import final_verdicts, nms, refine_groups, rejected_fits
from ._results import SenseResult
from ._validator import NoValidator

__all__ = ["sense", "primed_roi", "primed_orientations"]

_STEP_COUNTS = ("matches", "pairs_examined", "pairs", "fits", "fits_wave2", "valid",
                "clusters", "accepted", "rejected")


class _Timer:
    def __init__(self):
        self.times = {}
        self._t = time.perf_counter()

    def lap(self, name):
        now = time.perf_counter()
        self.times[name] = self.times.get(name, 0.0) + (now - self._t) * 1e3
        self._t = now


def sense(image, primed: BackProjections, *, params: SenseParams | None = None,
          validator=None, entity: str = "object", image_features: OrientedEdges | None = None
          ) -> SenseResult:
    """Find the primed model in ``image``.

    Parameters
    ----------
    image : ndarray
        Gray or BGR image of the primed camera.
    primed : BackProjections
        Output of :func:`prime`.
    params : SenseParams, optional
    validator : object with ``check(poses_base, camera_in_base)``, optional
        The post-validator (``PoseSpace.check`` / a ConstraintSet); its optional
        attribute ``nominal_height`` is where refinement holds z.
    entity : str
        Name given to the detections.
    image_features : OrientedEdges, optional
        Precomputed step 1.

    Returns
    -------
    SenseResult

    Notes
    -----
    1. image features: oriented edges.
    2. wave-1 matching (lax tolerances, k best per bp_feature).
    3. match pairs per back-projection by second-order similarity, then the angle-
       and scale-similarity filters.
    4. a fit (2-D scale + translation of the back-projection) per surviving pair.
    5. wave-2 matching of each fit (tight tolerances); >= 2 features; strength.
    6. pose of each fit and post-validation, then fit clustering among valid fits.
    7. constrained refinement of each cluster's winner against the image edges.

    References: thesis 4.3; DESIGN.md 4 and 8.
    """
    p = params or SenseParams()
    validator = NoValidator() if validator is None else validator
    timer = _Timer()
    cam = primed.camera
    counts = {"backprojections": len(primed), "bp_features": len(primed.bp_features)}
    if image is not None:
        cam.check_image_size(image)

    # 1. image features
    imf = image_features if image_features is not None else extract_oriented_edges(
        image, p.edges, roi=primed_roi(primed, p), orientations=primed_orientations(primed, p))
    counts["image_features"] = len(imf)
    timer.lap("features")
    if len(imf) == 0 or len(primed) == 0:
        counts.update(dict.fromkeys(_STEP_COUNTS, 0))
        return SenseResult([], [], counts, timer.times, imf)

    # 2. wave-1 matching
    m = match_wave1(primed.bp_features, imf, p.wave1, max_per_feature=p.max_matches_per_feature)
    counts["matches"] = len(m)
    timer.lap("wave1")

    # 3.-4. match pairs and fits (on a bound wall: single matches too, the height band)
    line = validator.bound_line() if p.pose_method == "manifold" else None
    fits = make_fits(primed, imf, m, p, line, validator.height_tol, counts, timer)

    # 5. wave 2
    fits = wave2(primed, imf, fits, p)
    counts["fits_wave2"] = int(len(fits))
    timer.lap("wave2")

    # 6. pose of each fit and validation, then clustering among the valid fits
    fitted_px = fits.outlines_px(primed)
    fp = fit_poses(primed, fits, fitted_px, p, line, validator.nominal_height,
                   validator.height_tol)
    fp, chk, valid = validate(primed, fp, p, validator)
    counts["valid"] = int(valid.sum())
    timer.lap("pose")
    winners, rejected_idx, members = cluster_step(
        fits.best, fits.strength, valid, validate_first=p.validate_before_clustering)
    counts["clusters"] = len(winners) + len(rejected_idx)
    timer.lap("clustering")

    # 7. refinement of each cluster's winner and its yaw alternatives, final verdicts
    yaw = fp.theta_held[:, 3] if len(fp.theta_held) else np.zeros(0)
    groups = yaw_alternatives(winners, members, fits.strength, yaw, p.refine_alternatives)
    detections, refinements = refine_groups(primed, imf, fits, fp, fitted_px, groups, p,
                                            validator, entity)
    detections, late = final_verdicts(detections, primed, p, validator,
                                      on_wall=fp.wall_basis is not None,
                                      gray=to_gray(image) if image is not None and
                                      p.inner_features else None)
    detections = nms(detections, p.nms_distance)
    timer.lap("refinement")

    def reason_of(i):
        """Why fit i was rejected (written only for the fits reported)."""
        return chk.reason(i) or ("" if fp.shape_ok[i] else
                                 "shape: fitted outline is not the projection of an upright model")
    rejected = rejected_fits(primed, imf, fits, fp, fitted_px, rejected_idx, reason_of, p,
                             entity) + late
    counts["accepted"] = len(detections)
    counts["rejected"] = len(rejected)
    return SenseResult(detections, rejected, counts, timer.times, imf, refinements)


def primed_orientations(primed: BackProjections, p: SenseParams):
    """(180,) bool: the 1-degree direction bins image edges need to match a
    bp_feature -- within the wave tolerances, plus the 8 degrees the sub-pixel
    refinement may turn an edge and ``orientation_margin_deg`` for the pose refinement
    -- or None for all (``feature_roi`` off, or every direction wanted anyway)."""
    if not p.feature_roi or len(primed) == 0:
        return None
    # angles lie in [0, pi): degrees in [0, 180], where 180 (a rounding) is bin 0 as
    # "% 180" makes it -- without the float modulo over every bp_feature
    deg = np.degrees(np.asarray(primed.bp_features.angle)).astype(int)
    deg[deg >= 180] = 0
    hist = np.bincount(deg, minlength=180) > 0
    reach = int(np.ceil(max(p.wave1.angle_deg, p.wave2.angle_deg) + 8.0
                        + p.orientation_margin_deg))
    if reach >= 90:
        return None
    want = np.zeros(180, bool)
    want[(np.flatnonzero(hist)[:, None] + np.arange(-reach, reach + 1)[None, :]) % 180] = True
    return None if want.all() else want


def primed_roi(primed: BackProjections, p: SenseParams):
    """(x0, y0, x1, y1) where the primed model can appear, or None for the whole image."""
    if not p.feature_roi or len(primed) == 0:
        return None
    uv = primed.uv.reshape(-1, len(primed.model.points), 2)
    if not np.isfinite(uv).all():                     # prime keeps visible ones only
        uv = uv[np.all(np.isfinite(uv), axis=(1, 2))]
        if len(uv) == 0:
            return None
    # 1-D reductions per coordinate and point: numpy's reductions over a short inner
    # axis ((N, 2) along 0, (N, 4) along 1) cost ~20x more
    x, y = uv[..., 0], uv[..., 1]
    lo, hi = np.array([x.min(), y.min()]), np.array([x.max(), y.max()])
    extent = 0.0
    for c in (x, y):
        cols = [c[:, k] for k in range(c.shape[1])]
        extent = max(extent, float((np.maximum.reduce(cols) - np.minimum.reduce(cols)).max()))
    margin = p.roi_margin_px + 0.5 * extent
    return (lo[0] - margin, lo[1] - margin, hi[0] + margin + 1, hi[1] + margin + 1)
