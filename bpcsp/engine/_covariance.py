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

from ._manifold import associate_edges, project_params, project_params_jac
from ..geometry import Camera, Pose

__all__ = ["edge_covariance", "covariance_6x6", "detection_covariance", "line_covariance"]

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
    # lens distortion: forward differences
    uvj, juv = project_params_jac(camera, camera_in_fixed, points, theta, differences=1e-6)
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


#: Where the image says nothing about a component (a plate's yaw seen square on, its
#: position along the line of sight of a single far edge), what bounds it is the pose
#: space the search ran in: one sigma of the prior, metres for x, y, z (s on a wall),
#: radians for yaw.  Half a metre and 45 degrees: the scale of an unbound pose space
#: (4 m of range, yaw within the ``faces: camera`` cone).
PRIOR_SIGMA = (0.5, 0.5, 0.5, np.radians(45.0))


#: The least a bound wall's sigmas are believed: distance (m), yaw (rad).
MIN_WALL_SIGMA = (0.003, np.radians(0.2))


def _wall_sigmas(wall) -> tuple[float, float]:
    """(yaw sigma rad, distance sigma m) of a bound wall: its own where it reports them
    (1 degree, 1 cm where not), floored at :data:`MIN_WALL_SIGMA` -- a wall's line fit
    claims tenths of a millimetre; what its foot is (the boundary's ridge, the
    baseboard's shadow) is uncertain by millimetres."""
    sy = float(getattr(wall, "yaw_sigma", float("nan")))
    sn = float(getattr(wall, "distance_sigma", float("nan")))
    sy = max(sy, MIN_WALL_SIGMA[1]) if np.isfinite(sy) else np.radians(1.0)
    sn = max(sn, MIN_WALL_SIGMA[0]) if np.isfinite(sn) else 0.01
    return sy, sn


def detection_covariance(camera: Camera, camera_in_base: Pose, model, det,
                         p1: np.ndarray, p2: np.ndarray, *, wall=None,
                         prior_sigma=PRIOR_SIGMA, **kwargs) -> np.ndarray | None:
    """The 6x6 covariance of one detection's pose in base_link (translation, then
    roll, pitch, yaw), from the image edges at its refined pose.

    Unbound, (x, y, z, yaw) are measured by the edges; a component the edges do not
    fix (a small plate's yaw seen square on: the width changes by cos(yaw), to second
    order) is bounded by ``prior_sigma`` only -- the record says so instead of
    claiming the refinement's point estimate.  On a bound wall (``wall``, a
    :class:`bpcsp.detectors.WallResult` or anything with ``pose`` and optionally
    ``yaw_sigma`` / ``distance_sigma``) the edges measure (s, z) along the wall; yaw
    and the distance from the wall are the wall's.  A height held in the output (the
    detection's ``pose_checked`` from a z-free refinement differs from its pose) adds
    the difference as a variance: the reported z is the ontology's, not the image's.
    ``kwargs`` go to :func:`edge_covariance`.  None when fewer than two model edges
    are seen.
    """
    pose = det.pose_base
    pc = getattr(det, "pose_checked", None)
    z_img = float(pc.xyz[2]) if pc is not None and np.isfinite(pc.xyz[2]) else \
        float(pose.xyz[2])
    theta = np.r_[pose.xyz[:2], z_img, pose.euler[0]]
    wall_pose = getattr(wall, "pose", wall) if wall is not None else None
    out = edge_covariance(camera, camera_in_base, model, theta, p1, p2, wall=wall_pose,
                          **kwargs)
    info = out.get("info")
    if info is None:
        return None
    sig = np.asarray(prior_sigma, float)
    cov4 = np.zeros((4, 4))
    if wall_pose is None:
        cov4 = np.linalg.inv(info + np.diag(1.0 / sig ** 2))
    else:
        r = wall_pose.rotation.as_matrix()
        nrm, along = r[:2, 0], r[:2, 1]
        sz = np.linalg.inv(info[:2, :2] + np.diag(1.0 / sig[[0, 2]] ** 2))
        sy, sn = _wall_sigmas(wall)
        cov4[:2, :2] = sz[0, 0] * np.outer(along, along) + sn ** 2 * np.outer(nrm, nrm)
        cov4[:2, 2] = cov4[2, :2] = sz[0, 1] * along
        cov4[2, 2] = sz[1, 1]
        cov4[3, 3] = sy ** 2
    held = z_img - float(pose.xyz[2])
    if np.isfinite(held) and abs(held) > 1e-9:
        cov4[2, 2] += held ** 2
    return covariance_6x6(0.5 * (cov4 + cov4.T))


def line_covariance(camera: Camera, camera_in_base: Pose, pose: Pose, wall, *,
                    px_sigma: float = 1.0, z_sigma: float = 0.05) -> np.ndarray:
    """The 6x6 covariance of a detection on a bound wall placed without fitted outline
    edges (a taped or edge-on cover found from its openings, `detectors._line_partial`):
    along the wall, ``px_sigma`` pixels of image motion at its range and view angle
    (edge on a pixel is centimetres: range / (f cos(view))); the height ``z_sigma``;
    yaw and the distance from the wall the wall's (as :func:`detection_covariance`)."""
    wall_pose = getattr(wall, "pose", wall)
    r = wall_pose.rotation.as_matrix()
    nrm, along = r[:2, 0], r[:2, 1]
    ray = np.asarray(pose.xyz, float) - np.asarray(camera_in_base.xyz, float)
    rng = float(np.linalg.norm(ray))
    cos_view = abs(float(np.r_[nrm, 0.0] @ ray)) / max(rng, 1e-9)
    f = float(camera.K[0, 0])
    ss = px_sigma * rng / (f * max(cos_view, 0.05))
    sy, sn = _wall_sigmas(wall)
    cov4 = np.zeros((4, 4))
    cov4[:2, :2] = ss ** 2 * np.outer(along, along) + sn ** 2 * np.outer(nrm, nrm)
    cov4[2, 2] = z_sigma ** 2
    cov4[3, 3] = sy ** 2
    return covariance_6x6(cov4)
