"""A calibrated pinhole camera (OpenCV model) that projects batches of poses.

Points handed to :meth:`Camera.project` and :meth:`Camera.solve_pnp` are in
``camera_optical_frame`` (X right, Y down, Z forward), the frame OpenCV projects with.

References: thesis section 3.3.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import cv2
import numpy as np

from ..errors import InputError
from ._pose import Pose, PoseArray, check_points

__all__ = ["Camera", "PnPResult"]

#: Points closer than this to the camera plane count as behind it (metres).
MIN_DEPTH = 1e-3


class PnPResult(NamedTuple):
    """Outcome of :meth:`Camera.solve_pnp`; falsy when the estimation failed."""

    pose: Pose | None
    reprojection_error_px: float
    message: str = ""

    def __bool__(self) -> bool:
        return self.pose is not None


@dataclass(frozen=True, eq=False)
class Camera:
    """Intrinsics of one camera.

    Parameters
    ----------
    K : (3, 3) array_like
        Camera matrix [[fx, 0, cx], [0, fy, cy], [0, 0, 1]] in pixels.
    width, height : int
        Image size in pixels.
    dist : (k,) array_like, optional
        Distortion coefficients of ``distortion_model`` (OpenCV order, k in 4, 5, 8,
        12, 14); zeros when omitted.
    name : str
        ``camera_name`` of the camera_info file.
    distortion_model : str
        ``plumb_bob`` or ``rational_polynomial`` (ROS names).
    """

    K: np.ndarray
    width: int
    height: int
    dist: np.ndarray | None = None
    name: str = "camera"
    distortion_model: str = "plumb_bob"
    rectification: np.ndarray | None = None
    projection: np.ndarray | None = None

    def __post_init__(self):
        k = check_points(self.K, "camera_matrix", ndim_last=3)
        if k.shape != (3, 3):
            raise InputError(f"expected a 3x3 matrix, got shape {k.shape}", field="camera_matrix")
        if not (k[0, 0] > 0 and k[1, 1] > 0):
            raise InputError(f"focal lengths must be positive, got fx={k[0, 0]:g}, fy={k[1, 1]:g}",
                             field="camera_matrix")
        if not np.allclose(k[2], [0, 0, 1]) or k[1, 0] != 0 or k[2, 0] != 0:
            raise InputError("expected the last row [0, 0, 1] and no lower entries",
                             field="camera_matrix")
        for name in ("width", "height"):
            v = getattr(self, name)
            if not isinstance(v, (int, np.integer)) or isinstance(v, bool) or v <= 0:
                raise InputError(f"expected a positive integer, got {v!r}", field=f"image_{name}")
        d = np.zeros(5) if self.dist is None else np.array(self.dist, dtype=float).reshape(-1)
        if d.size not in (0, 4, 5, 8, 12, 14):
            raise InputError(f"expected 4, 5, 8, 12 or 14 coefficients, got {d.size}",
                             field="distortion_coefficients")
        if not np.all(np.isfinite(d)):
            raise InputError("contains NaN or infinity", field="distortion_coefficients")
        if d.size == 0:
            d = np.zeros(5)
        rect = np.eye(3) if self.rectification is None else check_points(
            self.rectification, "rectification_matrix", ndim_last=3)
        proj = (np.hstack([k, np.zeros((3, 1))]) if self.projection is None
                else check_points(self.projection, "projection_matrix", ndim_last=4))
        if rect.shape != (3, 3):
            raise InputError(f"expected a 3x3 matrix, got shape {rect.shape}",
                             field="rectification_matrix")
        if proj.shape != (3, 4):
            raise InputError(f"expected a 3x4 matrix, got shape {proj.shape}",
                             field="projection_matrix")
        for attr, val in (("K", k), ("dist", d), ("rectification", rect), ("projection", proj)):
            val = np.array(val, dtype=float)
            val.setflags(write=False)
            object.__setattr__(self, attr, val)
        object.__setattr__(self, "width", int(self.width))
        object.__setattr__(self, "height", int(self.height))
        # read in the hot path (thousands of projections per image): computed once
        object.__setattr__(self, "_has_distortion", bool(np.any(self.dist != 0)))

    # construction -------------------------------------------------------------
    def check_image_size(self, image) -> None:
        """Raise InputError unless ``image`` (an array, H x W [x C]) is this camera's size."""
        h, w = np.shape(image)[:2]
        if (w, h) != (self.width, self.height):
            raise InputError(f"image is {w}x{h} but the camera file says "
                             f"{self.width}x{self.height}", field="image")

    @classmethod
    def from_fov(cls, width: int, height: int, hfov_deg: float) -> "Camera":
        """An ideal camera with square pixels and the given horizontal field of view."""
        f = 0.5 * width / np.tan(np.radians(hfov_deg) / 2)
        return cls(np.array([[f, 0, (width - 1) / 2], [0, f, (height - 1) / 2], [0, 0, 1]]),
                   width, height)

    @property
    def fx(self) -> float:
        return float(self.K[0, 0])

    @property
    def fy(self) -> float:
        return float(self.K[1, 1])

    @property
    def has_distortion(self) -> bool:
        return self._has_distortion

    # projection ---------------------------------------------------------------
    def project_points(self, points_cam) -> np.ndarray:
        """Project ``(..., 3)`` points in camera_optical_frame to ``(..., 2)`` pixels.

        Points behind the camera give NaN.
        """
        p = check_points(points_cam)
        if not self.has_distortion:
            return self.pinhole(p)[0]
        shape = p.shape[:-1]
        flat = p.reshape(-1, 3)
        front = flat[:, 2] > MIN_DEPTH
        out = np.full((len(flat), 2), np.nan)
        if np.any(front):
            uv, _ = cv2.projectPoints(flat[front].reshape(-1, 1, 3), np.zeros(3), np.zeros(3),
                                      self.K, self.dist)
            out[front] = uv.reshape(-1, 2)
        return out.reshape(*shape, 2)

    def pinhole(self, points_cam: np.ndarray):
        """The pinhole model alone (no lens distortion): pixels ``(..., 2)`` of
        camera-frame points ``(..., 3)`` and their inverse depth ``(...)``, both NaN
        behind the camera.  The one projection every batch path uses (the engine's
        upright poses and their Jacobian build on it)."""
        k = self.K
        zc = points_cam[..., 2]
        behind = zc <= MIN_DEPTH
        inv = 1.0 / np.where(behind, 1.0, zc)
        if behind.any():
            inv[behind] = np.nan
        uv = np.empty(points_cam.shape[:-1] + (2,))
        z = np.where(behind, 1.0, zc)
        uv[..., 0] = k[0, 0] * points_cam[..., 0] / z + k[0, 1] * points_cam[..., 1] / z + k[0, 2]
        uv[..., 1] = k[1, 1] * points_cam[..., 1] / z + k[1, 2]
        if behind.any():
            uv[behind] = np.nan
        return uv, inv

    def project(self, points, poses: "Pose | PoseArray") -> np.ndarray:
        """Project model points ``(P, 3)`` for one pose or a batch of N poses at once.

        Parameters
        ----------
        points : (P, 3) array_like
            Model points in the model's own frame, metres.
        poses : Pose or PoseArray
            Pose(s) of the model in camera_optical_frame.

        Returns
        -------
        (P, 2) or (N, P, 2) ndarray
            Pixel coordinates; NaN where a point is behind the camera.
        """
        return self.project_points(poses.apply(points))

    def visible(self, points_cam, *, margin_px: float = 0.0) -> np.ndarray:
        """Bool mask ``(...)``: in front of the camera and inside the image."""
        uv = self.project_points(points_cam)
        with np.errstate(invalid="ignore"):
            return ((uv[..., 0] >= -margin_px) & (uv[..., 0] <= self.width - 1 + margin_px)
                    & (uv[..., 1] >= -margin_px) & (uv[..., 1] <= self.height - 1 + margin_px))

    def rays(self, pixels) -> np.ndarray:
        """Unit viewing rays ``(..., 3)`` in camera_optical_frame for pixels ``(..., 2)``."""
        uv = check_points(pixels, "pixels", ndim_last=2)
        shape = uv.shape[:-1]
        flat = uv.reshape(-1, 1, 2)
        if self.has_distortion:
            # OpenCV's default runs a fixed 5 iterations, which leaves ~1e-5 errors in
            # the corners under strong distortion: iterate until convergence instead.
            criteria = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 100, 1e-10)
            if hasattr(cv2, "undistortPointsIter"):  # OpenCV 4.x
                xy = cv2.undistortPointsIter(flat, self.K, self.dist, None, None, criteria)
            else:  # OpenCV 5: undistortPoints takes the criteria
                xy = cv2.undistortPoints(flat, self.K, self.dist, None, None, None, criteria)
            xy = xy.reshape(-1, 2)
            d = np.empty((len(xy), 3))
            d[:, :2] = xy
        else:
            y = (flat[:, 0, 1] - self.K[1, 2]) / self.K[1, 1]
            x = (flat[:, 0, 0] - self.K[0, 2] - self.K[0, 1] * y) / self.K[0, 0]
            # (x, y, 1) written in place: the values of stacking and concatenating them,
            # without the two temporaries (the wall detector casts rays ~10 times a frame)
            d = np.empty((len(x), 3))
            d[:, 0], d[:, 1] = x, y
        d[:, 2] = 1.0
        d /= np.linalg.norm(d, axis=1, keepdims=True)
        return d.reshape(*shape, 3)

    # pose from correspondences ------------------------------------------------
    def solve_pnp(self, object_points, image_points, *, method: str = "iterative",
                  guess: Pose | None = None) -> PnPResult:
        """Pose of the model in camera_optical_frame from 2-D/3-D correspondences.

        Parameters
        ----------
        object_points : (P, 3) array_like
            Model points, metres.
        image_points : (P, 2) array_like
            Their pixels.
        method : {"iterative", "ippe", "sqpnp", "epnp"}
            OpenCV's solver; ``"ippe"`` is the planar-object method.
        guess : Pose, optional
            Starting pose for the iterative solver.

        Returns
        -------
        PnPResult
            Falsy (``pose is None``) with a message when the estimation fails.
        """
        obj = check_points(object_points, "object_points").reshape(-1, 3)
        img = check_points(image_points, "image_points", ndim_last=2).reshape(-1, 2)
        if len(obj) != len(img):
            raise InputError(f"{len(obj)} object points but {len(img)} image points",
                             field="image_points")
        flags = {"iterative": cv2.SOLVEPNP_ITERATIVE, "ippe": cv2.SOLVEPNP_IPPE,
                 "sqpnp": cv2.SOLVEPNP_SQPNP, "epnp": cv2.SOLVEPNP_EPNP}
        if method not in flags:
            raise InputError(f"unknown method {method!r}; expected one of {sorted(flags)}",
                             field="method")
        if len(obj) < 4:
            return PnPResult(None, np.inf, f"need at least 4 correspondences, got {len(obj)}")
        try:
            if guess is not None and method == "iterative":
                ok, rvec, tvec = cv2.solvePnP(obj, img, self.K, self.dist,
                                              rvec=guess.rvec.reshape(3, 1).copy(),
                                              tvec=guess.tvec.reshape(3, 1).copy(),
                                              useExtrinsicGuess=True, flags=flags[method])
            else:
                ok, rvec, tvec = cv2.solvePnP(obj, img, self.K, self.dist, flags=flags[method])
        except cv2.error as exc:
            return PnPResult(None, np.inf, f"solvePnP failed: {exc.msg if hasattr(exc, 'msg') else exc}")
        if not ok:
            return PnPResult(None, np.inf, "solvePnP found no solution")
        if not (np.all(np.isfinite(rvec)) and np.all(np.isfinite(tvec))):
            # e.g. IPPE on an exactly fronto-parallel plane off the model origin
            return PnPResult(None, np.inf, "solvePnP returned a non-finite pose")
        pose = Pose.from_rvec_tvec(rvec, tvec)
        err = float(np.sqrt(np.mean(np.sum((self.project(obj, pose) - img) ** 2, -1))))
        return PnPResult(pose, err, "")
