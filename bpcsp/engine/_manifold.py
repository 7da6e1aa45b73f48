"""Pose estimation on the constraint manifold of an upright object (DESIGN.md 8.3).

An object on a wall that stands on a level floor has roll = pitch = 0 in base_link;
its pose has four components, (x, y, z, yaw), of which the constraints may hold some
(z at the building-code height).  Estimating only the free components from image
evidence is far better conditioned than a free 6-DoF PnP followed by a ±5° check on
a 20-30 px rectangle.

``solve_upright`` fits model points to target pixels for many candidates at once
(batched Levenberg-Marquardt); ``refine_on_edges`` fits projected model edges to
image edge segments for one candidate (a small Levenberg-Marquardt whose Jacobian is
one batched projection).
"""

from __future__ import annotations

import numpy as np

from ..geometry import Camera, Pose, PoseArray

__all__ = ["UPRIGHT_COMPONENTS", "params_from_poses", "poses_from_params", "project_params",
           "solve_upright", "refine_on_edges"]

#: Names of the components of an upright pose, in parameter order.
UPRIGHT_COMPONENTS = ("x", "y", "z", "yaw")


def params_from_poses(poses: PoseArray) -> np.ndarray:
    """(N, 4) of (x, y, z, yaw) in base_link (roll and pitch are dropped)."""
    return np.c_[poses.xyz, poses.euler[:, 0]]


def poses_from_params(theta: np.ndarray) -> PoseArray:
    theta = np.atleast_2d(theta)
    return PoseArray.from_euler(theta[:, :3], theta[:, 3])


def project_params(camera: Camera, camera_in_base: Pose, points: np.ndarray,
                   theta: np.ndarray) -> np.ndarray:
    """Project model ``points`` (P, 3) for upright poses ``theta`` (F, 4): (F, P, 2)."""
    theta = np.atleast_2d(theta)
    r, t = _camera_frame(camera_in_base)
    c, s = np.cos(theta[:, 3]), np.sin(theta[:, 3])
    # camera coordinates = R^T (Rz(yaw) p + xyz - t) = M p + b, with M = R^T Rz(yaw)
    rt = r.T
    m = np.empty((len(theta), 3, 3))
    m[:, :, 0] = c[:, None] * rt[None, :, 0] + s[:, None] * rt[None, :, 1]
    m[:, :, 1] = -s[:, None] * rt[None, :, 0] + c[:, None] * rt[None, :, 1]
    m[:, :, 2] = rt[None, :, 2]
    b = (theta[:, :3] - t) @ r                                        # (F, 3)
    pc = np.einsum("fij,pj->fpi", m, points) + b[:, None, :]          # (F, P, 3)
    if camera.has_distortion:
        return camera.project_points(pc)
    k = camera.K
    zc = pc[..., 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = np.where(zc > 1e-3, 1.0 / zc, np.nan)
    out = np.empty(pc.shape[:2] + (2,))
    out[..., 0] = (k[0, 0] * pc[..., 0] + k[0, 1] * pc[..., 1]) * inv + k[0, 2]
    out[..., 1] = k[1, 1] * pc[..., 1] * inv + k[1, 2]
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
    step_eps = 1e-4
    lam = np.full(f, 1e-3)

    def resid(th):
        r = project_params(camera, camera_in_base, points, th).reshape(f, -1) - targets
        return np.where(np.isfinite(r), r, 1e3)

    r = resid(theta)
    cost = np.sum(r * r, 1)
    done = np.zeros(f, bool)
    for _ in range(iterations):
        jac = np.empty((f, r.shape[1], k))
        for j in range(k):
            th = theta + step_eps * basis[:, j]
            jac[:, :, j] = (resid(th) - r) / step_eps
        jtj = np.einsum("fri,frj->fij", jac, jac)
        jtr = np.einsum("fri,fr->fi", jac, r)
        diag = np.einsum("fii->fi", jtj)
        a = jtj + (lam[:, None] * (diag + 1e-9))[:, :, None] * np.eye(k)[None]
        try:
            step = -np.linalg.solve(a, jtr[..., None])[..., 0]
        except np.linalg.LinAlgError:
            step = -np.linalg.lstsq(a.reshape(-1, k), jtr.reshape(-1), rcond=None)[0].reshape(f, k)
        delta = step @ basis.T
        # a trust region: steps are shortened to at most 0.25 m and 0.35 rad, so a
        # far-off candidate cannot jump to a spurious minimum behind the camera
        shrink = np.minimum(1.0, np.minimum(0.25 / np.maximum(np.abs(delta[:, :3]).max(1), 1e-12),
                                            0.35 / np.maximum(np.abs(delta[:, 3]), 1e-12)))
        trial = theta + delta * shrink[:, None]
        r_new = resid(trial)
        cost_new = np.sum(r_new * r_new, 1)
        better = cost_new < cost
        gain = np.where(better, cost - cost_new, 0.0)
        theta = np.where(better[:, None], trial, theta)
        r = np.where(better[:, None], r_new, r)
        cost = np.where(better, cost_new, cost)
        lam = np.where(better, lam * 0.3, lam * 10.0)
        # stop once every candidate has converged: an accepted step gained < 1e-6 px²
        # per residual, or steps keep failing (damping grown to >= 1)
        done |= (better & (gain < 1e-6 * r.shape[1])) | (~better & (lam >= 1.0))
        if done.all():
            break
    rms = np.sqrt(cost / (r.shape[1] / 2))
    return theta, rms


def _point_line_residuals(uv_model: np.ndarray, edges: np.ndarray, assoc_edge: np.ndarray,
                          seg_pts: np.ndarray) -> np.ndarray:
    """Signed distances of image segment sample points to their projected model lines."""
    a = uv_model[edges[assoc_edge, 0]]
    b = uv_model[edges[assoc_edge, 1]]
    d = b - a
    n = np.stack([-d[:, 1], d[:, 0]], 1) / np.maximum(np.linalg.norm(d, axis=1), 1e-9)[:, None]
    return np.einsum("qsi,qi->qs", seg_pts - a[:, None, :], n)


def associate_edges(uv_model: np.ndarray, edges: np.ndarray, p1: np.ndarray, p2: np.ndarray,
                    *, max_dist_px: float, max_angle: float, min_overlap: float = 0.3):
    """Image segments lying on each projected model edge.

    Returns
    -------
    seg : (Q,) image segment indices
    edge : (Q,) model edge indices
    """
    a = uv_model[edges[:, 0]]                           # (E, 2)
    b = uv_model[edges[:, 1]]
    d = b - a
    le = np.maximum(np.linalg.norm(d, axis=1), 1e-9)
    u = d / le[:, None]
    n = np.stack([-u[:, 1], u[:, 0]], 1)
    sd = p2 - p1
    ls = np.maximum(np.linalg.norm(sd, axis=1), 1e-9)
    us = sd / ls[:, None]
    cosang = np.abs(us @ u.T)                           # (M, E)
    ang_ok = cosang >= np.cos(max_angle)
    d1 = np.abs(np.einsum("mei,ei->me", p1[:, None, :] - a[None], n))
    d2 = np.abs(np.einsum("mei,ei->me", p2[:, None, :] - a[None], n))
    dist_ok = (d1 <= max_dist_px) & (d2 <= max_dist_px)
    t1 = np.einsum("mei,ei->me", p1[:, None, :] - a[None], u)
    t2 = np.einsum("mei,ei->me", p2[:, None, :] - a[None], u)
    lo, hi = np.minimum(t1, t2), np.maximum(t1, t2)
    overlap = np.clip(np.minimum(hi, le[None]) - np.maximum(lo, 0), 0, None)
    ov_ok = overlap >= min_overlap * np.minimum(ls[:, None], le[None])
    ok = ang_ok & dist_ok & ov_ok
    seg, edge = np.nonzero(ok)
    return seg, edge


def _lm(fun, q0: np.ndarray, scale: np.ndarray, *, iterations: int = 20,
        tol: float = 1e-6) -> np.ndarray:
    """Levenberg-Marquardt for a handful of parameters; ``fun`` maps (F, k) parameter
    vectors to (F, R) residuals, so the forward-difference Jacobian is one call."""
    q = np.array(q0, float)
    k = len(q)
    scale = np.asarray(scale, float)
    r = fun(q[None])[0]
    cost = r @ r
    lam = 1e-3
    eye = np.eye(k)
    h = 1e-6 * scale
    for _ in range(iterations):
        jr = fun(q[None] + eye * h[:, None])                       # (k, R)
        jac = ((jr - r[None]) / h[:, None]).T                        # (R, k)
        jtj = jac.T @ jac
        g = jac.T @ r
        for _inner in range(8):
            a = jtj + lam * np.diag(np.diag(jtj) + 1e-12)
            try:
                step = -np.linalg.solve(a, g)
            except np.linalg.LinAlgError:
                step = -np.linalg.lstsq(a, g, rcond=None)[0]
            r_new = fun((q + step)[None])[0]
            cost_new = r_new @ r_new
            if cost_new < cost:
                break
            lam *= 10.0
        else:
            return q
        q = q + step
        done = np.all(np.abs(step) <= tol * scale) or cost - cost_new <= 1e-10 * max(cost, 1e-12)
        r, cost = r_new, cost_new
        lam = max(lam * 0.3, 1e-9)
        if done:
            break
    return q


def refine_on_edges(camera: Camera, camera_in_base: Pose, points: np.ndarray,
                    edges: np.ndarray, theta0: np.ndarray, p1: np.ndarray, p2: np.ndarray,
                    *, free=(True, True, False, True), rounds: int = 3,
                    max_dist_px: float = 5.0, max_angle: float = np.radians(6.0),
                    prior_sigma=(0.05, 0.05, 0.01, np.radians(10.0)), samples: int = 5,
                    corner_px: float = 2.5, corner_weight: float = 0.5,
                    prior_weight: float = 0.3, basis: np.ndarray | None = None):
    """Refine one upright pose by least squares of model edges to image edge segments.

    The residual of an image segment is the distance of ``samples`` points along it to
    the infinite projected model line it is associated with, so partial (occluded)
    edges pull only across, never along; a segment end within ``corner_px`` of a
    projected model corner also pulls that corner onto it (``corner_weight``).  Association is redone each round.  A weak
    prior on each free component (``prior_sigma``, metres/radians) keeps
    under-determined cases (two parallel edges) at the initial value along the
    unobserved direction and stops the outline from collapsing edge-on onto a single
    image edge (a degenerate zero-residual solution).

    ``basis`` (4, k) replaces ``free`` by k directions in (x, y, z, yaw) space along
    which theta may move (``theta = theta0 + basis @ q``), e.g. the direction of a
    bound wall, so the refinement stays on the pose space's manifold; the prior then
    applies to q with ``prior_sigma[:k]``.

    Returns
    -------
    theta : (4,) refined (x, y, z, yaw)
    info : dict with ``rms_px``, ``n_segments``, ``edges_supported`` (per model edge
        total supporting length in px) and ``segments`` (indices).
    """
    theta = np.array(theta0, float).copy()
    start = theta.copy()
    prior_sigma = np.asarray(prior_sigma, float)
    if basis is None:
        free_idx = np.flatnonzero(np.asarray(free, bool))
        basis = np.eye(4)[:, free_idx]
        q_sigma = prior_sigma[free_idx]
    else:
        basis = np.asarray(basis, float).reshape(4, -1)
        q_sigma = prior_sigma[:basis.shape[1]]
    q_total = np.zeros(basis.shape[1])
    t = np.linspace(0.0, 1.0, samples)
    info = {"rms_px": np.inf, "n_segments": 0, "edges_supported": np.zeros(len(edges)),
            "segments": np.zeros(0, int)}
    for rnd in range(rounds):
        uv = project_params(camera, camera_in_base, points, theta)[0]
        if not np.all(np.isfinite(uv)):
            break
        dist = max(1.5, max_dist_px / (2 ** rnd))
        seg, edge = associate_edges(uv, edges, p1, p2, max_dist_px=dist, max_angle=max_angle)
        if len(seg) == 0:
            break
        seg_pts = p1[seg, None, :] + t[None, :, None] * (p2[seg] - p1[seg])[:, None, :]
        w = np.sqrt(np.linalg.norm(p2[seg] - p1[seg], axis=1) / samples)[:, None]
        # segment ends that sit on a model corner also pin the position along the edge
        ends = np.concatenate([p1[seg], p2[seg]])                     # (2Q, 2)
        end_edge = np.concatenate([edge, edge])
        cand = np.stack([uv[edges[end_edge, 0]], uv[edges[end_edge, 1]]], 1)   # (2Q, 2, 2)
        dd = np.linalg.norm(cand - ends[:, None, :], axis=2)
        which = np.argmin(dd, 1)
        at_corner = dd[np.arange(len(ends)), which] <= corner_px
        c_pt = ends[at_corner]
        c_idx = edges[end_edge[at_corner], which[at_corner]]
        seg_rel = seg_pts                                              # (Q, S, 2)
        ia, ib = edges[edge, 0], edges[edge, 1]

        def fun(qs):
            """Residuals (F, R) for F parameter vectors at once."""
            th = start + qs @ basis.T
            uvm = project_params(camera, camera_in_base, points, th)       # (F, P, 2)
            a = uvm[:, ia]                                                  # (F, Q, 2)
            d = uvm[:, ib] - a
            nrm = np.sqrt(d[..., 0] ** 2 + d[..., 1] ** 2)
            nrm = np.maximum(nrm, 1e-9)
            nx, ny = -d[..., 1] / nrm, d[..., 0] / nrm
            r = ((seg_rel[None, :, :, 0] - a[:, :, None, 0]) * nx[:, :, None]
                 + (seg_rel[None, :, :, 1] - a[:, :, None, 1]) * ny[:, :, None]) * w[None]
            rc = (uvm[:, c_idx] - c_pt[None]).reshape(len(qs), -1) * corner_weight
            prior = qs / q_sigma * prior_weight
            out = np.concatenate([r.reshape(len(qs), -1), rc, prior], 1)
            return np.where(np.isfinite(out), out, 1e3)

        q_total = _lm(fun, q_total, q_sigma)
        theta = start + basis @ q_total
        uvm = project_params(camera, camera_in_base, points, theta)[0]
        r = _point_line_residuals(uvm, edges, edge, seg_pts)
        lengths = np.linalg.norm(p2[seg] - p1[seg], axis=1)
        support = np.zeros(len(edges))
        np.add.at(support, edge, lengths)
        info = {"rms_px": float(np.sqrt(np.mean(r ** 2))), "n_segments": int(len(seg)),
                "edges_supported": support, "segments": seg}
    return theta, info
