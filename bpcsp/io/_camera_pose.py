"""Camera poses as users and manifests write them."""

from __future__ import annotations

from ..errors import InputError
from ..geometry import CAMERA_OPTICAL_IN_LINK, Pose

__all__ = ["parse_camera_pose"]


def parse_camera_pose(data, *, frame: str = "camera_optical_frame", source: str | None = None
                      ) -> Pose:
    """Pose of camera_optical_frame in base_link from "x y z qx qy qz qw", a list, or
    a manifest mapping ``{"parent", "child", "xyz", "quat_xyzw"}``.

    A ``camera_link`` pose is converted with the REP 103 link -> optical rotation.
    """
    from ._manifest import camera_pose_values   # types and magnitudes, naming the field

    values, frame = camera_pose_values(data, source=source, frame=frame)
    try:
        pose = Pose(values[:3], values[3:])
    except InputError as exc:
        raise InputError(str(exc), source=source, field="camera_pose") from exc
    if frame == "camera_link":
        return pose.compose(CAMERA_OPTICAL_IN_LINK)
    if frame != "camera_optical_frame":
        raise InputError(f"expected camera_optical_frame or camera_link, got {frame!r}",
                         source=source, field="camera_frame")
    return pose
