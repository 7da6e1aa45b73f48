"""Frames and poses (single and batch), the tf-like FrameTree, a TfBuffer with time, and
the Camera."""

from ._camera import Camera, PnPResult
from ._frames import CAMERA_OPTICAL_IN_LINK, ROBOT_URDF, FrameTree
from ._pose import Pose, PoseArray, check_points, check_quaternion
from ._tf_buffer import TfBuffer, slerp_quaternions

__all__ = ["Pose", "PoseArray", "FrameTree", "Camera", "PnPResult", "CAMERA_OPTICAL_IN_LINK",
           "ROBOT_URDF", "check_points", "check_quaternion", "TfBuffer",
           "slerp_quaternions"]
