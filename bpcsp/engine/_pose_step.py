"""Step 6 of sense(): a 3-D pose per fit, then post-validation (thesis 4.3.7, DESIGN.md 8.3).

Three strategies, one per pose space:

- :func:`poses_on_line` -- a bound wall: (s, z) on the wall's plane, yaw the wall's;
- :func:`poses_upright` -- the unbound plane: (x, y, z, yaw) of an upright model fitted
  to the outline on the constraint manifold, z then held at the nominal height;
- :func:`poses_pnp` -- the thesis literally: free solvePnP on the fitted points.

Each returns a :class:`FitPoses`; :func:`validate` judges them against the live
constraints.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..geometry import Pose, PoseArray
from ._fits import Fits, line_offsets
from ._manifold import (params_from_poses, params_from_similarity, poses_from_params,
                        slide_to_height, solve_upright)
from ._params import SenseParams
from ._prime import BackProjections
from ._validator import BoundLine, CheckResult

__all__ = ["FitPoses", "fit_poses", "poses_on_line", "poses_upright", "poses_pnp", "validate"]


@dataclass(frozen=True, eq=False)
class FitPoses:
    """Poses of F fits as (F, 4) parameters (x, y, z, yaw) in base_link.

    ``theta`` is the estimate with z free (what the height check judges), ``theta_held``
    the output pose (z held at the nominal height where there is one), ``poses_base``
    their PoseArray, ``shape_ok`` whether an upright pose reproduces the outline, and
    ``wall_basis`` (4, 1) the along-wall direction in parameter space on a bound wall.
    """

    theta: np.ndarray
    theta_held: np.ndarray
    poses_base: PoseArray
    shape_ok: np.ndarray
    wall_basis: np.ndarray | None = None


def fit_poses(primed: BackProjections, fits: Fits, fitted_px: np.ndarray, p: SenseParams,
              line: BoundLine | None, nominal: float | None, height_tol) -> FitPoses:
    """The pose of each fit by the strategy the pose space calls for (module notes)."""
    if p.pose_method == "manifold" and line is not None:
        return poses_on_line(primed, fits, fitted_px, line, nominal)
    if p.pose_method == "manifold":
        return poses_upright(primed, fits, fitted_px, p, nominal, height_tol)
    return poses_pnp(primed, fitted_px)


def poses_on_line(primed: BackProjections, fits: Fits, fitted_px, line: BoundLine,
                  nominal: float | None) -> FitPoses:
    """On a bound wall the pose space is a line: every fit starts from its
    back-projection (on the line, with the wall's yaw), moved by the fit's own (s, z)
    offset where the image tells s from z, and (s, z) is solved there -- depth is
    known on the wall plane, so the fitted outline gives the height well."""
    cam, model = primed.camera, primed.model
    init = _initial(primed, fits)
    a, d = line.origin, line.direction
    basis = np.array([[d[0]], [d[1]], [0.0], [0.0]])
    theta_held = init.copy()
    s_par = (theta_held[:, :2] - a[:2]) @ d[:2] / (d[:2] @ d[:2])
    theta_held[:, :2] = a[:2] + s_par[:, None] * d[:2]
    theta_held[:, 3] = line.yaw
    if nominal is not None:
        theta_held[:, 2] = nominal
    start = theta_held.copy()
    if len(fits):
        # two or three iterations instead of five from the fit's own (s, z) offset
        if fits.line_sz is None:
            sz, sin_sz = line_offsets(primed, d, fits.owner, fits.scale, fits.tx, fits.ty,
                                      float(cam.width))
        else:                                   # from the height band, step 4
            sz, sin_sz = fits.line_sz[:, :2], fits.line_sz[:, 2]
        use = np.all(np.isfinite(sz), axis=1) & (sin_sz >= np.sin(np.radians(30)))
        start[:, :2] += np.where(use, sz[:, 0], 0.0)[:, None] * d[:2]
        start[:, 2] += np.where(use, sz[:, 1], 0.0)
    theta, _ = solve_upright(cam, primed.camera_in_base, model.points, fitted_px, start,
                             basis=np.c_[basis, [0, 0, 1, 0]])
    theta_held[:, :2] = theta[:, :2]
    if nominal is None:
        theta_held = theta.copy()
    poses = poses_from_params(theta) if len(theta) else PoseArray.empty()
    # the outline of a back-projection sampled elsewhere on the line, moved in 2-D, need
    # not be an exact upright projection; on the wall the pose is held on the plane
    # anyway, and refinement plus coverage judge the fit
    return FitPoses(theta, theta_held, poses, np.ones(len(theta), bool), basis)


def poses_upright(primed: BackProjections, fits: Fits, fitted_px, p: SenseParams,
                  nominal: float | None, height_tol) -> FitPoses:
    """On the unbound plane: each 2-D fit turned into a 3-D start (its scale a depth,
    its shift a direction), (x, y, z, yaw) of an upright model solved from it; then z
    held where the constraint puts it, for the fits that can pass the height check."""
    cam, model = primed.camera, primed.model
    width = float(cam.width)
    init = params_from_similarity(cam, primed.camera_in_base, model.points,
                                  _initial(primed, fits), fits.scale,
                                  np.stack([fits.tx, fits.ty], 1) * width)
    theta, rms = solve_upright(cam, primed.camera_in_base, model.points, fitted_px, init)
    poses = poses_from_params(theta) if len(theta) else PoseArray.empty()
    size_px = np.linalg.norm(fitted_px.max(1) - fitted_px.min(1), axis=1)
    shape_ok = rms <= np.maximum(p.max_fit_rms_px, 0.04 * size_px)
    theta_held = theta
    if nominal is not None and len(theta):
        # the output pose holds z; the z-free estimate is what the height check judges.
        # The z-held solve starts from the z-free pose slid along its viewing ray to
        # the nominal height and runs only for fits that can pass that check and the
        # shape test: a fit far off the height converges slowly to a pose nothing uses
        theta_held = slide_to_height(primed.camera_in_base, model.points, theta, nominal)
        relax_z = p.height_relax if p.refine else 1.0
        held = shape_ok & (np.abs(theta[:, 2] - nominal) <= relax_z * height_tol + 1e-6) \
            if height_tol else shape_ok
        if held.any():
            theta_held[held], _ = solve_upright(
                cam, primed.camera_in_base, model.points, fitted_px[held], theta_held[held],
                free=(True, True, False, True))
    return FitPoses(theta, theta_held, poses, shape_ok)


def poses_pnp(primed: BackProjections, fitted_px) -> FitPoses:
    """The thesis's step 7 input: free solvePnP on each fit's points, in base_link."""
    cam = primed.camera
    poses, rms = [], []
    for uv in fitted_px:
        res = cam.solve_pnp(primed.model.points, uv, method="iterative")
        if res:
            poses.append(primed.camera_in_base.compose(res.pose))
            rms.append(res.reprojection_error_px)
        else:
            poses.append(Pose.identity())
            rms.append(np.inf)
    poses = PoseArray.from_poses(poses) if poses else PoseArray.empty()
    theta = params_from_poses(poses) if len(poses) else np.zeros((0, 4))
    return FitPoses(theta, theta, poses, np.isfinite(np.array(rms)))


def validate(primed: BackProjections, fp: FitPoses, p: SenseParams, validator
             ) -> tuple[FitPoses, CheckResult, np.ndarray]:
    """Post-validation of the fits' poses (DESIGN.md 8.4: before clustering).

    On the manifold the z-held pose (on the wall line when one is bound) is judged at
    the z the fitted outline implies, with the height tolerance widened by
    ``height_relax`` when refinement will judge it strictly later.  Returns the poses
    judged, the verdict and ``valid`` (verdict and shape test).
    """
    manifold = p.pose_method == "manifold"
    relax = p.height_relax if (p.refine and manifold) else 1.0
    if manifold and len(fp.theta):
        th_c = fp.theta_held.copy()
        th_c[:, 2] = fp.theta[:, 2]
        fp = FitPoses(fp.theta, fp.theta_held, poses_from_params(th_c), fp.shape_ok,
                      fp.wall_basis)
    chk = validator.check(fp.poses_base, primed.camera_in_base, relax=relax)
    return fp, chk, chk.ok & fp.shape_ok


def _initial(primed: BackProjections, fits: Fits) -> np.ndarray:
    """(F, 4) the pose parameters of each fit's back-projection."""
    if not len(fits):
        return np.zeros((0, 4))
    return params_from_poses(primed.poses_base[fits.owner])
