"""Where a plate is seen from: the angle between its normal and the line of sight
(an upright plate's, or any pose's own +X), and whether the foot of the wall it implies
is in the image."""

from __future__ import annotations

import numpy as np

from ._line_sensing import view_cosine
from ..geometry import Camera, Pose

__all__ = ["view_angle", "normal_view_angle", "foot_in_view"]


def view_angle(camera_in_base: Pose, plate: Pose) -> float:
    """Degrees between an upright plate's normal and the direction from it to the
    camera (either side)."""
    c = abs(view_cosine(camera_in_base, plate.xyz, plate.rpy[2]))
    return float(np.degrees(np.arccos(min(1.0, c))))


def normal_view_angle(camera_in_base: Pose, plate: Pose) -> float:
    """Degrees between ``plate``'s own normal (its +X, whatever its orientation: a
    plate lying on the floor too) and the line of sight to it (either side)."""
    R = plate.rotation.as_matrix()
    sight = np.asarray(plate.xyz, float) - np.asarray(camera_in_base.xyz, float)
    sight /= max(np.linalg.norm(sight), 1e-9)
    return float(np.degrees(np.arccos(min(1.0, abs(float(R[:, 0] @ sight))))))


def foot_in_view(camera: Camera, camera_in_base: Pose, plate: Pose,
                 margin: float = 2.0) -> bool:
    """Whether the foot of the wall a plate implies (its plane at floor height, 0.3 m
    either side of the plate) is in the image: in front of the camera and inside the
    frame at the plate or at either side."""
    R = plate.rotation.as_matrix()
    along = R[:, 1] * np.array([1.0, 1.0, 0.0])
    base = np.array(plate.xyz, float) * np.array([1.0, 1.0, 0.0])
    pts = base[None, :] + np.array([-0.3, 0.0, 0.3])[:, None] * along[None, :]
    uv = camera.project_points(camera_in_base.inverse().apply(pts))
    with np.errstate(invalid="ignore"):
        ok = np.isfinite(uv).all(1) & (uv[:, 0] >= margin) & \
            (uv[:, 0] <= camera.width - 1 - margin) & (uv[:, 1] >= margin) & \
            (uv[:, 1] <= camera.height - 1 - margin)
    return bool(ok.any())
