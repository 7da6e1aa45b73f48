"""A plate lies on a wall: the image check of a candidate's implied wall (issue 16.3).

A candidate plate implies a wall: the vertical plane through it, facing the way the
plate faces, standing on the floor (base_link z = 0).  Even when no wall is bound, that
wall must not be contradicted by what the frame shows:

* **beyond a wall seen** -- a plate more than ``max_behind_m`` behind a wall the frame
  shows (the bound or detected wall's plane, its +X into the room) is hidden by it;
* **in the air over floor texture** -- where the implied wall's foot is in view, the
  wall (or its baseboard) covers the floor above the foot: on the plane 3-15 cm above
  the foot the image is as plain as a wall.  When the floor in front of the foot is
  textured (wood planks, a rug: a median gradient at least ``min_texture`` times the
  noise) and the plane above the foot is nearly as textured (ratio at least
  ``max_texture_ratio``), the floor continues past the foot: nothing stands there
  (plank seams fitted as a plate "standing in the air").

A plain floor, a foot out of view or behind the camera leave the check undetermined:
it passes.  :meth:`WallMounted.check` returns, per pose, None or the reason, named
``wall_mounted: ...``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..features import FrameGradient, median, to_gray

__all__ = ["WallMounted"]


@dataclass(frozen=True)
class WallMounted:
    """The check that a candidate plate is on a wall (see the module docstring).

    Attributes
    ----------
    max_behind_m : float
        A plate further than this behind the wall seen is rejected (0.05 m).
    half_length_m : float
        The foot is examined within this distance along the plate's plane (0.4 m).
    heights_m : tuple of float
        Heights above the foot sampled on the plane (3-15 cm: where a baseboard stands).
    depths_m : tuple of float
        Distances in front of the foot sampled on the floor (0.1-0.4 m).
    min_texture : float
        The floor in front counts as textured when its median gradient is at least this
        many times the gradient noise (2.0) and at least ``min_gradient``.
    min_gradient : float
        Gray levels per pixel (2.0): a quantised plain floor has no measurable noise.
    max_texture_ratio : float
        Texture above the foot over texture in front from which the floor is taken to
        continue (0.6).
    blur_sigma : float
        Gaussian blur before the gradient (1.0 px).
    """

    max_behind_m: float = 0.05
    half_length_m: float = 0.4
    heights_m: tuple = (0.03, 0.07, 0.11, 0.15)
    depths_m: tuple = (0.1, 0.2, 0.3, 0.4)
    min_texture: float = 2.0
    min_gradient: float = 2.0
    max_texture_ratio: float = 0.6
    blur_sigma: float = 1.0
    name: str = "wall_mounted"

    def check(self, gray, camera, camera_in_base, poses, *, wall=None,
              grad: FrameGradient | None = None) -> list:
        """Per pose (Pose objects in base_link, the plate's X its normal): None when
        nothing contradicts a wall under it, else the reason (``wall_mounted: ...``).
        ``wall``: the pose of a wall the frame shows (X into the room), optional."""
        poses = list(poses)
        out = self.behind_wall(poses, wall) if wall is not None else [None] * len(poses)
        rest = [i for i, r in enumerate(out) if r is None]
        for i, r in zip(rest, self.in_the_air(gray, camera, camera_in_base,
                                              [poses[i] for i in rest], grad=grad)):
            out[i] = r
        return out

    def behind_wall(self, poses, wall) -> list:
        """Per pose: None, or the reason it stands more than ``max_behind_m`` behind
        ``wall`` (a Pose in base_link, X into the room: hidden by it)."""
        n = wall.rotation.as_matrix()[:, 0]
        o = np.asarray(wall.xyz, float)
        out = []
        for p in poses:
            behind = float(n @ (np.asarray(p.xyz, float) - o))
            out.append(f"{self.name}: {-behind:.2f} m behind the wall seen (hidden by it)"
                       if behind < -self.max_behind_m else None)
        return out

    def in_the_air(self, gray, camera, camera_in_base, poses, *,
                   grad: FrameGradient | None = None) -> list:
        """Per pose: None, or the reason the floor's texture continues past the foot of
        the wall it implies (nothing stands there)."""
        out = [None] * len(poses)
        gray = to_gray(gray)
        sigma = {}

        def noise():                       # the frame's gradient noise, once, when needed
            if not sigma:
                sigma["s"] = float((grad or FrameGradient.from_gray(gray)).sigma)
            return sigma["s"]

        for i, p in enumerate(poses):
            ratio = self._texture_ratio(gray, noise, camera, camera_in_base, p)
            if ratio is not None and ratio >= self.max_texture_ratio:
                out[i] = (f"{self.name}: the floor's texture continues past its wall's "
                          f"foot (ratio {ratio:.2f} >= {self.max_texture_ratio:g}): "
                          "standing in the air over the floor")
        return out

    def _magnitude(self, gray, uv):
        """Gradient magnitude (gray levels per pixel, after ``blur_sigma``) sampled at
        the points ``uv`` (M, 2), computed over their bounding box only."""
        import cv2

        pad = int(np.ceil(3 * self.blur_sigma)) + 3
        h, w = gray.shape[:2]
        x0, y0 = np.maximum(np.floor(uv.min(0)).astype(int) - pad, 0)
        x1, y1 = np.minimum(np.ceil(uv.max(0)).astype(int) + pad + 1, [w, h])
        g = np.asarray(gray[y0:y1, x0:x1], np.float32)
        if self.blur_sigma > 0:
            g = cv2.GaussianBlur(g, (0, 0), self.blur_sigma)
        gx = cv2.Sobel(g, cv2.CV_32F, 1, 0, ksize=3) / 8.0
        gy = cv2.Sobel(g, cv2.CV_32F, 0, 1, ksize=3) / 8.0
        mag = np.hypot(gx, gy)
        q = (uv - [x0, y0]).astype(np.float32)
        return cv2.remap(mag, np.ascontiguousarray(q[:, 0:1]), np.ascontiguousarray(q[:, 1:2]),
                         cv2.INTER_LINEAR).ravel()

    def _texture_ratio(self, gray, noise, camera, camera_in_base, pose):
        """Median gradient on the plane above the foot over that on the floor in front
        of it; None when undetermined (out of view, a plain floor)."""
        R = pose.rotation.as_matrix()
        normal = R[:, 0] * np.array([1.0, 1.0, 0.0])
        along = R[:, 1] * np.array([1.0, 1.0, 0.0])
        if np.linalg.norm(normal) < 0.5:
            return None
        normal /= np.linalg.norm(normal)
        along /= np.linalg.norm(along)
        foot = np.asarray(pose.xyz, float) * np.array([1.0, 1.0, 0.0])
        s = np.linspace(-self.half_length_m, self.half_length_m, 33)
        up = np.array([0.0, 0.0, 1.0])
        above = np.concatenate([foot + s[:, None] * along + h * up for h in self.heights_m])
        front = np.concatenate([foot + s[:, None] * along + d * normal for d in self.depths_m])
        inv = camera_in_base.inverse()
        h, w = camera.height, camera.width

        def in_view(pts):
            uv = np.asarray(camera.project_points(inv.apply(pts)), float)
            with np.errstate(invalid="ignore"):
                ok = np.all(np.isfinite(uv), 1) & (uv[:, 0] >= 2) & (uv[:, 0] <= w - 3) & \
                    (uv[:, 1] >= 2) & (uv[:, 1] <= h - 3)
            return (uv[ok], ok.sum() >= 0.25 * len(pts))

        # the camera must see the front of the plate's plane
        cam = np.asarray(camera_in_base.xyz, float)
        if float(normal @ (cam - foot)) <= 0:
            return None
        (ua, va), (uf, vf) = in_view(above), in_view(front)
        if not (va and vf):
            return None
        v = self._magnitude(gray, np.concatenate([ua, uf]))
        # (np.median's values by one single-kth partition: features._order)
        a, f = float(median(v[:len(ua)])), float(median(v[len(ua):]))
        if f < max(self.min_texture * noise(), self.min_gradient):
            return None
        return a / f
