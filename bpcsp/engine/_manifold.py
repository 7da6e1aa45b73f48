"""Pose estimation on the constraint manifold of an upright object (DESIGN.md 8.3).

An object on a wall that stands on a level floor has roll = pitch = 0 in base_link;
its pose has four components, (x, y, z, yaw), of which the constraints may hold some
(z at the building-code height).  Estimating only the free components from image
evidence is far better conditioned than a free 6-DoF PnP followed by a ±5° check on
a 20-30 px rectangle.

``solve_upright`` fits model points to target pixels for many candidates at once;
``refine_on_edges_batch`` fits projected model edges to image edge segments for many
candidates at once (``refine_on_edges``: one).  Both are batched Levenberg-Marquardt
with the exact Jacobian of the upright projection (``project_params_jac``).
"""

from __future__ import annotations

import numpy as np

from ..geometry import Camera, Pose, PoseArray
from ..geometry._camera import MIN_DEPTH
from . import _kernels

#: True: the numpy expressions below instead of the compiled kernels of
#: :mod:`._kernels` (the tests' reference).
_REFERENCE = False

__all__ = ["UPRIGHT_COMPONENTS", "params_from_poses", "poses_from_params", "project_params",
           "project_params_jac", "params_from_similarity", "slide_to_height",
           "solve_upright", "associate_edges", "refine_on_edges", "refine_on_edges_batch"]

#: Names of the components of an upright pose, in parameter order.
UPRIGHT_COMPONENTS = ("x", "y", "z", "yaw")


def params_from_poses(poses: PoseArray) -> np.ndarray:
    """(N, 4) of (x, y, z, yaw) in base_link (roll and pitch are dropped)."""
    return np.c_[poses.xyz, poses.euler[:, 0]]


def poses_from_params(theta: np.ndarray) -> PoseArray:
    """Upright poses from (N, 4) (x, y, z, yaw); the quaternion of a rotation about Z
    is written directly (no Euler conversion: this runs for every candidate)."""
    theta = np.atleast_2d(np.asarray(theta, float))
    half = 0.5 * theta[:, 3]
    q = np.zeros((len(theta), 4))
    q[:, 2], q[:, 3] = np.sin(half), np.cos(half)
    return PoseArray(theta[:, :3], q)


def _camera_coords(camera_in_base: Pose, points: np.ndarray, theta: np.ndarray):
    """Model points in camera_optical_frame for upright poses: R^T (Rz(yaw) p + xyz - t).
    Returns pc (F, P, 3), cos and sin of the yaws (F, 1) and R."""
    r, t = _camera_frame(camera_in_base)
    c, s = np.cos(theta[:, 3:4]), np.sin(theta[:, 3:4])
    # points (P, 3) shared by all poses, or (F, P, 3) one set per pose
    px, py = points[..., 0], points[..., 1]
    w = np.empty((len(theta), points.shape[-2], 3))
    w[..., 0] = c * px - s * py + (theta[:, 0:1] - t[0])
    w[..., 1] = s * px + c * py + (theta[:, 1:2] - t[1])
    w[..., 2] = points[..., 2] + (theta[:, 2:3] - t[2])
    return w @ r, c, s, r


def project_params(camera: Camera, camera_in_base: Pose, points: np.ndarray,
                   theta: np.ndarray) -> np.ndarray:
    """Project model ``points`` (P, 3), or one set (F, P, 3) per pose, for upright poses
    ``theta`` (F, 4): (F, P, 2)."""
    theta = np.atleast_2d(theta)
    if not (_REFERENCE or camera.has_distortion):
        r, t = _camera_frame(camera_in_base)
        return _kernels.project_upright(camera.K, r, t, points, theta, MIN_DEPTH, False)[0]
    pc = _camera_coords(camera_in_base, points, theta)[0]
    if camera.has_distortion:
        return camera.project_points(pc)
    return camera.pinhole(pc)[0]


def project_params_jac(camera: Camera, camera_in_base: Pose, points: np.ndarray,
                       theta: np.ndarray, *, differences: float | None = None):
    """:func:`project_params` and its exact Jacobian with respect to (x, y, z, yaw).

    Returns uv (F, P, 2) and jac (F, P, 2, 4); when the camera has lens distortion, jac
    is None (callers then difference numerically) or, given ``differences`` (a step in
    metres and radians), forward differences of each component by that step.
    """
    theta = np.atleast_2d(theta)
    if camera.has_distortion:
        uv = project_params(camera, camera_in_base, points, theta)
        if differences is None:
            return uv, None
        jac = np.empty(uv.shape + (4,))
        for j in range(4):
            th = np.array(theta, float)
            th[:, j] += differences
            jac[..., j] = (project_params(camera, camera_in_base, points, th) - uv) / \
                differences
        return uv, jac
    if not _REFERENCE:
        r, t = _camera_frame(camera_in_base)
        return _kernels.project_upright(camera.K, r, t, points, theta, MIN_DEPTH, True)
    pc, c, s, r = _camera_coords(camera_in_base, points, theta)
    uv, inv = camera.pinhole(pc)
    k = camera.K
    fx, skew, fy = k[0, 0], k[0, 1], k[1, 1]
    u0 = (uv[..., 0] - k[0, 2])[..., None]                    # (F, P, 1): (fx X + skew Y) / Z
    v0 = (uv[..., 1] - k[1, 2])[..., None]
    iz = inv[..., None]
    # d pc / d(x, y, z) is row j of R; d pc / d yaw = R^T d(Rz(yaw) p)/d yaw
    px, py = points[..., 0], points[..., 1]
    dyaw = (-s * px - c * py)[..., None] * r[0] + (c * px - s * py)[..., None] * r[1]
    # d u / d pc = (fx, skew, -u0) / Z, d v / d pc = (0, fy, -v0) / Z
    jac = np.empty(pc.shape[:2] + (2, 4))
    jac[..., 0, :3] = iz * (fx * r[:, 0] + skew * r[:, 1] - u0 * r[:, 2])
    jac[..., 1, :3] = iz * (fy * r[:, 1] - v0 * r[:, 2])
    jac[..., 0, 3] = inv * (fx * dyaw[..., 0] + skew * dyaw[..., 1] - u0[..., 0] * dyaw[..., 2])
    jac[..., 1, 3] = inv * (fy * dyaw[..., 1] - v0[..., 0] * dyaw[..., 2])
    return uv, jac


def params_from_similarity(camera: Camera, camera_in_base: Pose, points: np.ndarray,
                           theta: np.ndarray, scale: np.ndarray, shift_px: np.ndarray
                           ) -> np.ndarray:
    """Upright poses whose projection is, to first order, the projection of ``theta``
    (F, 4) scaled by ``scale`` (F,) about the image origin and shifted by ``shift_px``
    (F, 2): a 2-D fit of a back-projection turned back into 3-D.

    The model's centroid moves to the depth ``z / scale`` on the ray of its fitted pixel
    (a scale is a change of depth, a shift a change of direction), and the yaw turns
    with the ray's azimuth in base_link so the object is seen from the same side as in
    the back-projection.  A starting point for :func:`solve_upright`, which then needs
    a few iterations instead of a dozen.
    """
    theta = np.atleast_2d(np.asarray(theta, float))
    if len(theta) == 0:
        return theta.copy()
    r, t = _camera_frame(camera_in_base)
    centroid = np.asarray(points, float).mean(0)[None]
    pc = _camera_coords(camera_in_base, centroid, theta)[0][:, 0]          # (F, 3)
    uv = camera.project_points(pc)
    uv_new = np.asarray(scale, float)[:, None] * uv + shift_px
    ok = np.all(np.isfinite(uv_new), axis=1) & (pc[:, 2] > 1e-3) & (np.asarray(scale) > 0)
    out = theta.copy()
    if not ok.any():
        return out
    ray = camera.rays(uv_new[ok])                                          # unit, camera
    depth = pc[ok, 2] / np.asarray(scale, float)[ok]
    pc_new = ray * (depth / ray[:, 2])[:, None]
    # azimuths of the centroid's viewing direction (from the camera) in base_link
    before, after = pc[ok] @ r.T, pc_new @ r.T
    turn = np.arctan2(after[:, 1], after[:, 0]) - np.arctan2(before[:, 1], before[:, 0])
    yaw = theta[ok, 3] + np.angle(np.exp(1j * turn))
    # the model turns about its centroid, which lands at t + R pc'
    c, s = np.cos(yaw), np.sin(yaw)
    m = centroid[0]
    out[ok, 0] = t[0] + after[:, 0] - (c * m[0] - s * m[1])
    out[ok, 1] = t[1] + after[:, 1] - (s * m[0] + c * m[1])
    out[ok, 2] = t[2] + after[:, 2] - m[2]
    out[ok, 3] = yaw
    return out


def slide_to_height(camera_in_base: Pose, points: np.ndarray, theta: np.ndarray,
                    z: float, *, max_depth_ratio: float = 2.0) -> np.ndarray:
    """Upright poses (F, 4) moved along the viewing ray of the model's centroid until
    their z is ``z``: the outline keeps its place in the image and changes only in
    size, a starting point for a z-held :func:`solve_upright`.  Where the ray is too
    flat for that (the depth would change by more than ``max_depth_ratio``), z is
    set directly instead."""
    theta = np.atleast_2d(np.asarray(theta, float))
    out = theta.copy()
    out[:, 2] = z
    if len(theta) == 0:
        return out
    _, t = _camera_frame(camera_in_base)
    m = np.asarray(points, float).mean(0)
    c, s = np.cos(theta[:, 3]), np.sin(theta[:, 3])
    rm = np.stack([c * m[0] - s * m[1], s * m[0] + c * m[1], np.full(len(c), m[2])], 1)
    d = theta[:, :3] + rm - t                     # camera to the centroid, base_link
    with np.errstate(divide="ignore", invalid="ignore"):
        lam = (z + m[2] - t[2]) / d[:, 2]         # camera-to-centroid scale along the ray
    ok = np.isfinite(lam) & (lam > 1.0 / max_depth_ratio) & (lam < max_depth_ratio)
    out[ok, :3] = t + lam[ok, None] * d[ok] - rm[ok]
    return out


_FRAME_CACHE: dict = {}


def _camera_frame(camera_in_base: Pose):
    """(R, t) of a camera pose, cached: refinement projects thousands of times."""
    key = id(camera_in_base)
    hit = _FRAME_CACHE.get(key)
    if hit is not None and hit[0] is camera_in_base:
        return hit[1], hit[2]
    if len(_FRAME_CACHE) > 64:
        _FRAME_CACHE.clear()
    r = camera_in_base.rotation.as_matrix()
    t = np.array(camera_in_base.xyz)
    _FRAME_CACHE[key] = (camera_in_base, r, t)
    return r, t


def solve_upright(camera: Camera, camera_in_base: Pose, points: np.ndarray,
                  targets: np.ndarray, init: np.ndarray, *, free=(True, True, True, True),
                  iterations: int = 12, eps: np.ndarray | None = None,
                  basis: np.ndarray | None = None):
    """Batched Levenberg-Marquardt fit of upright poses to target pixels.

    Parameters
    ----------
    points : (P, 3)
        Model points.
    targets : (F, P, 2)
        Target pixels for each candidate.
    init : (F, 4)
        Initial (x, y, z, yaw).
    free : 4 bools
        Which of (x, y, z, yaw) are estimated; the others stay at ``init``.
    basis : (4, k), optional
        Instead of ``free``: directions in (x, y, z, yaw) along which theta moves
        (e.g. along a bound wall and up it).

    Returns
    -------
    theta : (F, 4)
    rms : (F,) root-mean-square pixel residual.
    """
    theta = np.array(init, float).reshape(-1, 4)
    f = len(theta)
    if basis is None:
        basis = np.eye(4)[:, np.flatnonzero(np.asarray(free, bool))]
    basis = np.asarray(basis, float).reshape(4, -1)
    k = basis.shape[1]
    if f == 0:
        return theta, np.zeros(0)
    targets = np.asarray(targets, float).reshape(f, -1)
    if not (_REFERENCE or camera.has_distortion) and np.ndim(points) == 2:
        r_mat, t_vec = _camera_frame(camera_in_base)
        theta, cost = _kernels.lm_points(np.ascontiguousarray(camera.K, float), r_mat, t_vec,
                                         np.ascontiguousarray(points, float),
                                         np.ascontiguousarray(targets), theta,
                                         np.ascontiguousarray(basis), MIN_DEPTH, int(iterations))
        return theta, np.sqrt(cost / (targets.shape[1] / 2))
    step_eps = 1e-4
    lam = np.full(f, 1e-3)

    def resid(th, tg):
        r = project_params(camera, camera_in_base, points, th).reshape(len(th), -1) - tg
        return np.where(np.isfinite(r), r, 1e3)

    r = resid(theta, targets)
    cost = np.sum(r * r, 1)
    done = np.zeros(f, bool)
    eye = np.eye(k)
    for _ in range(iterations):
        # only the candidates still moving are evaluated (the active set shrinks fast)
        act = np.flatnonzero(~done)
        th_a, tg_a, r_a = theta[act], targets[act], r[act]
        n_a = len(act)
        uv_a, jac4 = project_params_jac(camera, camera_in_base, points, th_a)
        if jac4 is not None:
            # exact Jacobian; residuals of points behind the camera are a constant
            jac = jac4.reshape(n_a, -1, 4) @ basis                         # (n, R, k)
            jac = np.where(np.isfinite(jac), jac, 0.0)
        else:
            shifted = th_a[None] + step_eps * basis.T[:, None, :]         # (k, n, 4)
            rj = resid(shifted.reshape(-1, 4), np.tile(tg_a, (k, 1))).reshape(k, n_a, -1)
            jac = np.moveaxis((rj - r_a[None]) / step_eps, 0, -1)          # (n, R, k)
        jtj = np.einsum("fri,frj->fij", jac, jac)
        jtr = np.einsum("fri,fr->fi", jac, r_a)
        diag = np.einsum("fii->fi", jtj)
        a = jtj + (lam[act, None] * (diag + 1e-9))[:, :, None] * eye[None]
        try:
            step = -np.linalg.solve(a, jtr[..., None])[..., 0]
        except np.linalg.LinAlgError:
            step = -np.stack([np.linalg.lstsq(a_, g_, rcond=None)[0] for a_, g_ in zip(a, jtr)])
        delta = step @ basis.T
        # a trust region: steps are shortened to at most 0.25 m and 0.35 rad, so a
        # far-off candidate cannot jump to a spurious minimum behind the camera
        shrink = np.minimum(1.0, np.minimum(0.25 / np.maximum(np.abs(delta[:, :3]).max(1), 1e-12),
                                            0.35 / np.maximum(np.abs(delta[:, 3]), 1e-12)))
        trial = th_a + delta * shrink[:, None]
        r_new = resid(trial, tg_a)
        cost_new = np.sum(r_new * r_new, 1)
        better = cost_new < cost[act]
        gain = np.where(better, cost[act] - cost_new, 0.0)
        theta[act] = np.where(better[:, None], trial, th_a)
        r[act] = np.where(better[:, None], r_new, r_a)
        cost[act] = np.where(better, cost_new, cost[act])
        lam[act] = np.where(better, lam[act] * 0.3, lam[act] * 10.0)
        # a candidate has converged when an accepted step gained < 1e-4 px² per
        # residual (it moved the outline by ~0.01 px) or 0.1% of its cost, or when
        # steps keep failing (damping grown to >= 1)
        done[act] = (better & ((gain < 1e-4 * r.shape[1]) | (gain < 1e-3 * cost[act]))) | \
            (~better & (lam[act] >= 1.0))
        if done.all():
            break
    rms = np.sqrt(cost / (r.shape[1] / 2))
    return theta, rms


def refine_on_edges(camera: Camera, camera_in_base: Pose, points: np.ndarray,
                    edges: np.ndarray, theta0: np.ndarray, p1: np.ndarray, p2: np.ndarray,
                    **options):
    """Refine one upright pose (4,) by least squares of model edges to image edge
    segments; see :func:`refine_on_edges_batch` for the options.

    Returns
    -------
    theta : (4,) refined (x, y, z, yaw)
    info : dict with ``rms_px``, ``n_segments``, ``edges_supported`` (per model edge
        total supporting length in px) and ``segments`` (indices).
    """
    theta, infos = refine_on_edges_batch(camera, camera_in_base, points, edges,
                                         np.reshape(theta0, (1, 4)), p1, p2, **options)
    return theta[0], infos[0]


def associate_edges(uv: np.ndarray, edges: np.ndarray, p1: np.ndarray, p2: np.ndarray,
                     *, max_dist_px: float, max_angle: float, min_overlap: float = 0.3):
    """Image segments lying on the projected model edges of C outlines (C, P, 2):
    within ``max_angle`` of an edge's direction, both ends within ``max_dist_px`` of its
    line, and overlapping it by ``min_overlap`` of the shorter of the two.

    Returns (cand, seg, edge) index arrays, sorted by candidate.
    """
    if not _REFERENCE:
        return _kernels.associate(uv, edges, p1, p2, max_dist_px, max_angle, min_overlap)
    a = uv[:, edges[:, 0]]                                # (C, E, 2)
    d = uv[:, edges[:, 1]] - a
    le = np.maximum(np.linalg.norm(d, axis=2), 1e-9)      # (C, E)
    u = d / le[..., None]
    sd = p2 - p1
    ls = np.maximum(np.linalg.norm(sd, axis=1), 1e-9)     # (M,)
    us = sd / ls[:, None]
    cosang = np.abs(np.einsum("mi,cei->cme", us, u))      # (C, M, E)
    r1 = p1[None, :, None, :] - a[:, None]                # (C, M, E, 2)
    r2 = p2[None, :, None, :] - a[:, None]
    n0, n1 = -u[..., 1][:, None], u[..., 0][:, None]      # (C, 1, E)
    d1 = np.abs(r1[..., 0] * n0 + r1[..., 1] * n1)
    d2 = np.abs(r2[..., 0] * n0 + r2[..., 1] * n1)
    ux, uy = u[..., 0][:, None], u[..., 1][:, None]
    t1 = r1[..., 0] * ux + r1[..., 1] * uy
    t2 = r2[..., 0] * ux + r2[..., 1] * uy
    lo, hi = np.minimum(t1, t2), np.maximum(t1, t2)
    overlap = np.clip(np.minimum(hi, le[:, None]) - np.maximum(lo, 0), 0, None)
    ok = (cosang >= np.cos(max_angle)) & (d1 <= max_dist_px) & (d2 <= max_dist_px) & \
        (overlap >= min_overlap * np.minimum(ls[None, :, None], le[:, None]))
    return np.nonzero(ok)


def refine_on_edges_batch(camera: Camera, camera_in_base: Pose, points: np.ndarray,
                          edges: np.ndarray, theta0: np.ndarray, p1: np.ndarray,
                          p2: np.ndarray, *, free=(True, True, False, True), rounds: int = 3,
                          max_dist_px: float = 5.0, max_angle: float = np.radians(6.0),
                          prior_sigma=(0.05, 0.05, 0.01, np.radians(10.0)), samples: int = 5,
                          corner_px: float = 2.5, corner_weight: float = 0.5,
                          prior_weight: float = 0.3, basis: np.ndarray | None = None,
                          iterations: int = 8, tol: float = 1e-3):
    """Refine C upright poses at once by least squares of model edges to image edges.

    The residual of an image segment is the distance of ``samples`` points along it to
    the infinite projected model line it is associated with, so partial (occluded)
    edges pull only across, never along; a segment end within ``corner_px`` of a
    projected model corner also pulls that corner onto it (``corner_weight``).
    Association is redone each round with a shrinking window.  A weak prior on each
    free component (``prior_sigma``, metres/radians) keeps under-determined cases (two
    parallel edges) at the initial value along the unobserved direction and stops the
    outline from collapsing edge-on onto a single image edge (a degenerate
    zero-residual solution).

    ``basis`` (4, k) replaces ``free`` by k directions in (x, y, z, yaw) space along
    which theta may move (``theta = theta0 + basis @ q``), e.g. the direction of a
    bound wall, so the refinement stays on the pose space's manifold; the prior then
    applies to q with ``prior_sigma[:k]``.

    Every candidate has its own associations and its own Levenberg-Marquardt damping
    (:func:`_levenberg_marquardt`); the residuals of all candidates and their exact
    Jacobian are one batched projection (:class:`_EdgeResiduals`), so the cost grows
    with the number of residuals, not with Python calls per candidate.

    Parameters
    ----------
    points : (P, 3) or (C, P, 3)
        Model points, shared or one set per candidate (e.g. the silhouette each start
        pose sees, :func:`bpcsp.engine.visible_outline`).
    theta0 : (C, 4)
        Initial (x, y, z, yaw) of each candidate.

    Returns
    -------
    theta : (C, 4) refined poses
    infos : list of C dicts with ``rms_px``, ``n_segments``, ``edges_supported`` (per
        model edge total supporting length in px) and ``segments`` (indices).
    """
    start = np.array(theta0, float).reshape(-1, 4)
    n_c = len(start)
    points = np.asarray(points, float)
    if points.ndim == 3 and len(points) != n_c:
        raise ValueError(f"expected one point set per candidate ({n_c}), got {len(points)}")
    prior_sigma = np.asarray(prior_sigma, float)
    if basis is None:
        free_idx = np.flatnonzero(np.asarray(free, bool))
        basis = np.eye(4)[:, free_idx]
        q_sigma = prior_sigma[free_idx]
    else:
        basis = np.asarray(basis, float).reshape(4, -1)
        q_sigma = prior_sigma[:basis.shape[1]]
    q = np.zeros((n_c, basis.shape[1]))
    theta = start.copy()
    infos = [{"rms_px": np.inf, "n_segments": 0, "edges_supported": np.zeros(len(edges)),
              "segments": np.zeros(0, int)} for _ in range(n_c)]
    active = np.ones(n_c, bool)
    prev_assoc, converged, last = None, False, None
    for rnd in range(rounds):
        uv = project_params(camera, camera_in_base, points, theta)
        active &= np.all(np.isfinite(uv), axis=(1, 2))
        if not active.any():
            break
        cc, seg, edge = associate_edges(uv, edges, p1, p2,
                                         max_dist_px=max(1.5, max_dist_px / (2 ** rnd)),
                                         max_angle=max_angle)
        keep = active[cc]
        cc, seg, edge = cc[keep], seg[keep], edge[keep]
        active &= np.bincount(cc, minlength=n_c) > 0      # nothing to fit: stays as is
        if not active.any():
            break
        assoc = np.stack([cc, seg, edge])
        same = prev_assoc is not None and prev_assoc.shape == assoc.shape and \
            np.array_equal(prev_assoc, assoc)
        if same and converged:
            break                     # the same associations: the same least-squares optimum
        prev_assoc = assoc
        problem = _EdgeResiduals(camera, camera_in_base, points, edges, start, basis, q_sigma,
                                 uv, (cc, seg, edge), p1, p2, samples=samples,
                                 corner_px=corner_px, corner_weight=corner_weight,
                                 prior_weight=prior_weight)
        q, converged = _levenberg_marquardt(problem, q, active, q_sigma,
                                            iterations=iterations, tol=tol)
        theta = start + q @ basis.T
        last = (theta, problem, np.flatnonzero(active))
        if same:
            break
    if last is not None:
        theta, problem, act = last
        _fit_statistics(problem, theta, act, infos)
    return theta, infos


class _EdgeResiduals:
    """One round's associations (candidate ``cc``, image segment ``seg``, model edge
    ``edge``) as a least-squares problem in the (C, k) parameters q.

    Residuals: ``samples`` points along each segment to the projected model line,
    weighted by sqrt(segment length / samples); segment ends near a model corner to
    that corner; the prior q / sigma.  ``owner`` maps each residual to its candidate.
    """

    def __init__(self, camera, camera_in_base, points, edges, start, basis, q_sigma, uv,
                 assoc, p1, p2, *, samples, corner_px, corner_weight, prior_weight):
        cc, seg, edge = assoc
        n_c, k = len(start), basis.shape[1]
        self.camera, self.camera_in_base, self.points = camera, camera_in_base, points
        self.start, self.basis, self.q_sigma = start, basis, q_sigma
        self.cc, self.seg, self.edge, self.edges = cc, seg, edge, edges
        self.samples, self.corner_weight, self.prior_weight = samples, corner_weight, prior_weight
        self.n_c = n_c
        if not _REFERENCE:
            (self.seg_len, self.seg_pts, self.w, self.c_pt, self.c_c, self.c_idx, self.ia,
             self.ib, self.owner, self.jp) = _kernels.edge_problem(
                np.ascontiguousarray(uv, float), np.ascontiguousarray(edges, np.int64),
                np.ascontiguousarray(p1, float), np.ascontiguousarray(p2, float),
                np.asarray(cc, np.int64), np.asarray(seg, np.int64),
                np.asarray(edge, np.int64), np.linspace(0.0, 1.0, samples),
                float(corner_px), n_c, k,
                np.asarray(prior_weight / np.asarray(q_sigma, float), float).reshape(k))
            return
        t = np.linspace(0.0, 1.0, samples)
        self.seg_len = np.linalg.norm(p2 - p1, axis=1)
        self.seg_pts = p1[seg, None, :] + t[None, :, None] * (p2[seg] - p1[seg])[:, None, :]
        self.w = np.sqrt(self.seg_len[seg] / samples)[:, None]                 # (Q, 1)
        # segment ends that sit on a model corner also pin the position along the edge
        ends = np.concatenate([p1[seg], p2[seg]])                               # (2Q, 2)
        end_edge = np.concatenate([edge, edge])
        end_c = np.concatenate([cc, cc])
        cand = np.stack([uv[end_c, edges[end_edge, 0]], uv[end_c, edges[end_edge, 1]]], 1)
        dd = np.linalg.norm(cand - ends[:, None, :], axis=2)
        which = np.argmin(dd, 1)
        at_corner = dd[np.arange(len(ends)), which] <= corner_px
        self.c_pt, self.c_c = ends[at_corner], end_c[at_corner]
        self.c_idx = edges[end_edge[at_corner], which[at_corner]]
        self.ia, self.ib = edges[edge, 0], edges[edge, 1]
        self.owner = np.concatenate([np.repeat(cc, samples), np.repeat(self.c_c, 2),
                                     np.repeat(np.arange(n_c), k)])
        jp = np.zeros((n_c, k, k))
        jp[:, np.arange(k), np.arange(k)] = prior_weight / q_sigma
        self.jp = jp.reshape(-1, k)
        if _REFERENCE:
            self.onehot = np.zeros((n_c, len(self.owner)))
            self.onehot[self.owner, np.arange(len(self.owner))] = 1.0

    def per_candidate(self, v):
        """Sums of per-residual values ``v`` (..., R) per candidate."""
        return self.onehot @ v

    def sum_squares(self, r):
        """r^T r per candidate (C,)."""
        if _REFERENCE:
            return self.per_candidate(r * r)
        return _kernels.sum_squares(self.owner, r, self.n_c)

    def normal_equations(self, jac, r):
        """J^T J (C, k, k) and J^T r (C, k) per candidate."""
        if _REFERENCE:
            return (np.einsum("cr,ar,br->cab", self.onehot, jac, jac),
                    self.onehot @ (jac * r[None]).T)
        return _kernels.normal_equations(self.owner, np.ascontiguousarray(jac), r,
                                         self.n_c)[:2]

    def stacked(self, qs):
        """Residual vectors (F, R) for F stacked (C, k) parameter sets."""
        f = len(qs)
        cc, ia, ib, seg_pts, w = self.cc, self.ia, self.ib, self.seg_pts, self.w
        th = self.start[None] + qs @ self.basis.T                               # (F, C, 4)
        pts = self.points
        if pts.ndim == 3:                                 # one point set per candidate
            pts = np.broadcast_to(pts, (f,) + pts.shape).reshape((-1,) + pts.shape[1:])
        uvm = project_params(self.camera, self.camera_in_base, pts,
                             th.reshape(-1, 4)).reshape(f, len(self.start), -1, 2)
        a = uvm[:, cc, ia]                                                      # (F, Q, 2)
        d = uvm[:, cc, ib] - a
        nrm = np.maximum(np.sqrt(d[..., 0] ** 2 + d[..., 1] ** 2), 1e-9)
        nx, ny = -d[..., 1] / nrm, d[..., 0] / nrm
        r = ((seg_pts[None, :, :, 0] - a[:, :, None, 0]) * nx[:, :, None]
             + (seg_pts[None, :, :, 1] - a[:, :, None, 1]) * ny[:, :, None]) * w[None]
        rc = (uvm[:, self.c_c, self.c_idx] - self.c_pt[None]) * self.corner_weight
        prior = qs / self.q_sigma * self.prior_weight                           # (F, C, k)
        out = np.concatenate([r.reshape(f, -1), rc.reshape(f, -1), prior.reshape(f, -1)], 1)
        return np.where(np.isfinite(out), out, 1e3)

    def at(self, qv):
        """Residuals (R,) and their exact Jacobian (k, R) at (C, k) parameters, from one
        projection; the Jacobian is None with lens distortion.  A line residual moves
        with the normal displacement of the model edge at the point's foot:
        d r = -n . ((1 - l) d a + l d b) w, with l the foot's fraction along the edge."""
        cc, ia, ib, seg_pts, w, k = (self.cc, self.ia, self.ib, self.seg_pts, self.w,
                                     self.basis.shape[1])
        th = self.start + qv @ self.basis.T
        uvm, juv = project_params_jac(self.camera, self.camera_in_base, self.points, th)
        if juv is None:
            return self.stacked(qv[None])[0], None
        juv = juv @ self.basis                                                  # (C, P, 2, k)
        if not _REFERENCE:
            return _kernels.edge_residuals(
                uvm, np.ascontiguousarray(juv), cc, ia, ib, seg_pts, w, self.c_c, self.c_idx,
                self.c_pt, float(self.corner_weight), np.ascontiguousarray(qv, float),
                self.q_sigma, float(self.prior_weight), self.jp)
        a = uvm[cc, ia]                                                         # (Q, 2)
        d = uvm[cc, ib] - a
        ln = np.maximum(np.sqrt(d[:, 0] ** 2 + d[:, 1] ** 2), 1e-9)
        tx_, ty_ = d[:, 0] / ln, d[:, 1] / ln
        nx, ny = -ty_, tx_
        rx = seg_pts[..., 0] - a[:, None, 0]                                    # (Q, S)
        ry = seg_pts[..., 1] - a[:, None, 1]
        r_line = (rx * nx[:, None] + ry * ny[:, None]) * w
        rc = (uvm[self.c_c, self.c_idx] - self.c_pt) * self.corner_weight       # (Nc, 2)
        res = np.concatenate([r_line.ravel(), rc.ravel(),
                              (qv / self.q_sigma * self.prior_weight).ravel()])
        lam_ = (rx * tx_[:, None] + ry * ty_[:, None]) / ln[:, None]            # (Q, S)
        ja, jb = juv[cc, ia], juv[cc, ib]                                       # (Q, 2, k)
        na = nx[:, None] * ja[:, 0] + ny[:, None] * ja[:, 1]                  # (Q, k)
        nb = nx[:, None] * jb[:, 0] + ny[:, None] * jb[:, 1]
        jl = -((1 - lam_)[..., None] * na[:, None] + lam_[..., None] * nb[:, None]) * \
            w[..., None]                                                        # (Q, S, k)
        jc = juv[self.c_c, self.c_idx] * self.corner_weight                     # (Nc, 2, k)
        out = np.concatenate([jl.reshape(-1, k), jc.reshape(-1, k), self.jp])
        return (np.where(np.isfinite(res), res, 1e3),
                np.where(np.isfinite(out), out, 0.0).T)


def _levenberg_marquardt(problem: _EdgeResiduals, q, active, q_sigma, *, iterations: int,
                         tol: float):
    """Batched Levenberg-Marquardt: every candidate its own damping and convergence.
    Residuals and Jacobian come from one projection; an accepted step's are the next
    iteration's (forward differences where the Jacobian is not exact).  Returns (q,
    whether every candidate converged)."""
    n_c, k = q.shape
    if not (_REFERENCE or problem.camera.has_distortion):
        pr = problem
        r_mat, t_vec = _camera_frame(pr.camera_in_base)
        q, conv = _kernels.lm_edges(
            np.ascontiguousarray(pr.camera.K, float), r_mat, t_vec,
            np.ascontiguousarray(pr.points, float), pr.start, np.ascontiguousarray(pr.basis),
            np.ascontiguousarray(q, float), np.asarray(active, bool), MIN_DEPTH, pr.cc, pr.ia,
            pr.ib, pr.seg_pts, pr.w, pr.c_c, pr.c_idx, pr.c_pt, float(pr.corner_weight),
            np.asarray(q_sigma, float), float(pr.prior_weight), pr.jp, pr.owner,
            int(iterations), float(tol))
        return q, bool(conv)
    h = 1e-6 * q_sigma
    owner = problem.owner
    r, jac = problem.at(q)
    exact = jac is not None
    cost = problem.sum_squares(r)
    lam = np.full(n_c, 1e-3)
    done = ~active
    eye = np.eye(k)
    for _ in range(iterations):
        if not exact:
            shifted = q[None] + (eye * h[:, None])[:, None, :]      # (k, C, k)
            jac = (problem.stacked(shifted) - r[None]) / h[:, None]  # (k, R)
        jtj, g = problem.normal_equations(jac, r)                    # (C, k, k), (C, k)
        diag = np.einsum("cii->ci", jtj)
        amat = jtj + (lam[:, None] * (diag + 1e-12))[:, :, None] * eye[None]
        step = -np.linalg.solve(amat, g[..., None])[..., 0]
        step[done] = 0.0
        r_new, jac_new = problem.at(q + step)
        cost_new = problem.sum_squares(r_new)
        better = (cost_new < cost) & ~done
        gain = cost - cost_new
        q = np.where(better[:, None], q + step, q)
        rows = better[owner]
        r = np.where(rows, r_new, r)
        if exact:
            jac = np.where(rows[None, :], jac_new, jac)
        cost = np.where(better, cost_new, cost)
        lam = np.where(better, np.maximum(lam * 0.3, 1e-9), np.where(done, lam, lam * 10))
        small = np.all(np.abs(step) <= tol * q_sigma, axis=1) | \
            (gain <= 1e-5 * np.maximum(cost, 1e-12))
        # converged: a tiny accepted step, or steps failing until the damping has
        # shrunk them ~10^3-fold (at the optimum every step fails)
        done |= (better & small) | (~better & (lam > 1.0))
        if done.all():
            break
    return q, bool(done.all())


def _fit_statistics(problem: _EdgeResiduals, theta, act, infos) -> None:
    """RMS, segments and per-edge support of the last round's associations at
    ``theta``, written into ``infos`` for the active candidates."""
    cc, seg, edge, seg_pts = problem.cc, problem.seg, problem.edge, problem.seg_pts
    n_c, n_e = len(theta), len(problem.edges)
    uvm = project_params(problem.camera, problem.camera_in_base, problem.points, theta)
    ia, ib = problem.ia, problem.ib
    a = uvm[cc, ia]
    de = uvm[cc, ib] - a
    le = np.maximum(np.linalg.norm(de, axis=1), 1e-9)
    nvec = np.stack([-de[:, 1], de[:, 0]], 1) / le[:, None]
    res = np.einsum("qsi,qi->qs", seg_pts - a[:, None, :], nvec)
    sq = np.bincount(cc, weights=np.sum(res ** 2, 1), minlength=n_c)
    nq = np.bincount(cc, minlength=n_c)
    sup = np.zeros((n_c, n_e))
    np.add.at(sup, (cc, edge), problem.seg_len[seg])
    for c in act:
        sel = cc == c
        infos[c] = {"rms_px": float(np.sqrt(sq[c] / (nq[c] * problem.samples))),
                    "n_segments": int(nq[c]), "edges_supported": sup[c], "segments": seg[sel]}
