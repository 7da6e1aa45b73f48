"""The covariance of one detection: Gauss-Newton at the refinement's optimum.

The refinement (:func:`bpcsp.engine.refine_on_edges`) minimises the distances of image
edge points to the projected model edges over the pose's free components.  At its
optimum the same residuals give the covariance of those components,
``Sigma = sigma^2 (J^T J)^-1``, with ``sigma`` the robust (MAD) scale of the edge points'
residuals.  Neighbouring edge pixels are not independent (the blur before Canny, the
sub-pixel refinement), so the variance is multiplied by ``inflation`` (default 4: an
edge pixel's noise is correlated over about four pixels), and a systematic term is
added: the whole outline shifted by ``systematic_px`` (which edge of a bevelled cover
the image shows), ``sigma_sys^2 (J^T J / L)^-1`` with L the outline's edge length in
pixels -- small face-on, centimetres along the wall at a grazing view, where a pixel
in the image is centimetres along the line of sight.

On a bound wall the free components are ``(s, z, yaw)``: s along the wall (its +Y),
z the height, yaw about Z; elsewhere ``(x, y, z, yaw)`` in the fixed frame.
"""

from __future__ import annotations

import numpy as np

from ..engine import associate_edges, project_params, project_params_jac
from ..geometry import Camera, Pose

__all__ = ["edge_covariance", "covariance_6x6"]

#: Below this the scale of edge residuals is not believed (the renderer's edges are too
#: clean; a real camera's are not): pixels.
MIN_SIGMA_PX = 0.15


def _basis(wall: Pose | None) -> np.ndarray:
    """(4, k) directions in (x, y, z, yaw) of the free components."""
    if wall is None:
        return np.eye(4)
    d = wall.rotation.as_matrix()[:, 1]
    return np.array([[d[0], 0.0, 0.0], [d[1], 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])


def edge_covariance(camera: Camera, camera_in_fixed: Pose, model, theta: np.ndarray,
                    p1: np.ndarray, p2: np.ndarray, *, wall: Pose | None = None,
                    max_dist_px: float = 2.0, max_angle: float = np.radians(6.0),
                    samples: int = 5, inflation: float = 4.0,
                    min_sigma_px: float = MIN_SIGMA_PX,
                    systematic_px: float = 0.5) -> dict:
    """Covariance of the free components of an upright pose from the image edges.

    Parameters
    ----------
    theta : (4,) (x, y, z, yaw) of the object in the fixed frame (the refined pose).
    p1, p2 : (M, 2) image edge segments (the sense result's image features).
    wall : Pose, optional
        The bound wall: the components are then (s, z, yaw) about it.

    Returns
    -------
    dict with ``cov`` (k, k) (None when fewer than two model edges are seen),
    ``names`` (the components), ``sigma_px`` (the residuals' robust scale),
    ``n_points`` and ``edges_seen``.
    """
    theta = np.asarray(theta, float).reshape(1, 4)
    names = ("x", "y", "z", "yaw") if wall is None else ("s", "z", "yaw")
    basis = _basis(wall)
    k = basis.shape[1]
    out = {"cov": None, "names": names, "sigma_px": float("nan"), "n_points": 0,
           "edges_seen": 0}
    if len(p1) == 0:
        return out
    points, edges = model.points, model.edges
    uv = project_params(camera, camera_in_fixed, points, theta)
    if not np.all(np.isfinite(uv)):
        return out
    _, seg, edge = associate_edges(uv, edges, p1, p2, max_dist_px=max_dist_px,
                                   max_angle=max_angle)
    if len(seg):
        # each image segment measures the nearest model edge only: at a grazing view
        # two edges a few pixels apart would otherwise both claim it, and their
        # difference would pretend to fix the position along the wall
        a0, d0 = uv[0, edges[edge, 0]], uv[0, edges[edge, 1]] - uv[0, edges[edge, 0]]
        n0 = np.stack([-d0[:, 1], d0[:, 0]], 1) / np.maximum(
            np.linalg.norm(d0, axis=1, keepdims=True), 1e-9)
        mid = 0.5 * (p1[seg] + p2[seg])
        dist = np.abs(np.einsum("qi,qi->q", mid - a0, n0))
        order = np.lexsort((dist, seg))
        first = np.ones(len(order), bool)
        first[1:] = seg[order][1:] != seg[order][:-1]
        keep = order[first]
        seg, edge = seg[keep], edge[keep]
    out["edges_seen"] = int(len(np.unique(edge)))
    if out["edges_seen"] < 2:
        return out
    t = np.linspace(0.0, 1.0, samples)
    seg_pts = p1[seg, None, :] + t[None, :, None] * (p2[seg] - p1[seg])[:, None, :]
    seg_len = np.linalg.norm(p2[seg] - p1[seg], axis=1)
    w = np.sqrt(np.maximum(seg_len, 1.0) / samples)[:, None]          # (Q, 1)
    ia, ib = edges[edge, 0], edges[edge, 1]
    uvj, juv = project_params_jac(camera, camera_in_fixed, points, theta)
    if juv is None:                         # lens distortion: forward differences
        h = 1e-6
        juv = np.empty(uv.shape + (4,))
        for j in range(4):
            th = theta.copy()
            th[0, j] += h
            juv[..., j] = (project_params(camera, camera_in_fixed, points, th) - uv) / h
    juv = (juv @ basis)[0]                                               # (P, 2, k)
    uvj = uvj[0]
    a = uvj[ia]
    d = uvj[ib] - a
    ln = np.maximum(np.linalg.norm(d, axis=1), 1e-9)
    tx, ty = d[:, 0] / ln, d[:, 1] / ln
    nx, ny = -ty, tx
    rx, ry = seg_pts[..., 0] - a[:, None, 0], seg_pts[..., 1] - a[:, None, 1]
    res = rx * nx[:, None] + ry * ny[:, None]                           # (Q, S) px
    lam = (rx * tx[:, None] + ry * ty[:, None]) / ln[:, None]
    ja, jb = juv[ia], juv[ib]                                            # (Q, 2, k)
    na = nx[:, None] * ja[:, 0] + ny[:, None] * ja[:, 1]                # (Q, k)
    nb = nx[:, None] * jb[:, 0] + ny[:, None] * jb[:, 1]
    jl = -((1 - lam)[..., None] * na[:, None] + lam[..., None] * nb[:, None]) * w[..., None]
    jac = jl.reshape(-1, k)
    r = res.ravel()
    med = np.median(r)
    sigma = max(1.4826 * float(np.median(np.abs(r - med))), min_sigma_px)
    info = jac.T @ jac
    out["sigma_px"] = sigma
    out["n_points"] = int(len(r))
    # a shift of the whole outline by systematic_px (which edge of a bevelled cover
    # the image shows, the model's outline against the real one) does not average
    # out over its pixels: its covariance is that of one pixel's worth of the
    # outline's information, sigma_sys^2 (J^T J / L)^-1 with L the edge length
    length = float(np.sum(w[:, 0] ** 2) * samples)
    scale = (sigma ** 2) * inflation + systematic_px ** 2 * length
    try:
        cov = np.linalg.inv(info + 1e-12 * np.eye(k)) * scale
    except np.linalg.LinAlgError:
        return out
    out["cov"] = 0.5 * (cov + cov.T)
    out["info"] = info / scale
    return out


def covariance_6x6(cov4: np.ndarray, *, tilt_sigma: float = np.radians(0.1)) -> np.ndarray:
    """A (x, y, z, yaw) covariance as 6x6, translation then rotation (roll, pitch, yaw);
    roll and pitch are held by the upright constraint (``tilt_sigma`` each)."""
    c = np.asarray(cov4, float)
    out = np.zeros((6, 6))
    idx = [0, 1, 2, 5]
    out[np.ix_(idx, idx)] = c
    out[3, 3] = out[4, 4] = tilt_sigma ** 2
    return out
