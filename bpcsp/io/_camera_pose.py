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
    if isinstance(data, dict):
        parent = data.get("parent", "base_link")
        frame = data.get("child", frame)
        if parent != "base_link":
            raise InputError(f"expected parent 'base_link', got {parent!r}", source=source,
                             field="camera_pose.parent")
        for k in ("xyz", "quat_xyzw"):
            if k not in data:
                raise InputError("missing key", source=source, field=f"camera_pose.{k}")
        values = list(data["xyz"]) + list(data["quat_xyzw"])
    elif isinstance(data, str):
        try:
            values = [float(v) for v in data.replace(",", " ").split()]
        except ValueError as exc:
            raise InputError(f"expected 7 numbers 'x y z qx qy qz qw', got {data!r}",
                             source=source, field="camera_pose") from exc
    else:
        values = list(data)
    if len(values) != 7:
        raise InputError(f"expected 7 numbers (x y z qx qy qz qw), got {len(values)}",
                         source=source, field="camera_pose")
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
