"""One frame of a stream: a stamped image, its camera and its camera pose in the fixed
frame (DESIGN.md section 9)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..geometry import Camera, Pose

__all__ = ["Frame"]


@dataclass(eq=False)
class Frame:
    """A stamped image of a stream, as a :func:`~bpcsp.io.open_source` yields it.

    Attributes
    ----------
    stamp : float
        Seconds (the image header's stamp; the log time when the header has none).
    index : int
        Position of the frame in its source (0, 1, ...), counting error frames too.
    name : str
        What to call the frame in outputs: the manifest's image path, or
        ``"<topic>#<index>"`` / ``"<video>#<index>"``.
    image : (H, W) or (H, W, 3) uint8 array, or None
        Gray or BGR; None when ``error`` is set and no image could be decoded.
    camera : Camera or None
        Intrinsics at this stamp.
    camera_in_fixed : Pose or None
        Pose of ``camera_optical_frame`` in ``fixed_frame`` at ``stamp``; None when
        the camera chain cannot be looked up, and then ``error`` says why.
    base_in_fixed : Pose or None
        Pose of the robot's base frame in ``fixed_frame`` when tf has it.
    fixed_frame : str
        ``odom`` or ``map``: where the scene map lives.
    error : str or None
        Why the frame cannot be used (one line), or None.
    camera_frame : str
        The image's ``header.frame_id`` (the optical frame looked up).
    """

    stamp: float
    index: int
    name: str
    image: np.ndarray | None
    camera: Camera | None
    camera_in_fixed: Pose | None
    base_in_fixed: Pose | None = None
    fixed_frame: str = "odom"
    error: str | None = None
    camera_frame: str = "camera_optical_frame"

    @property
    def ok(self) -> bool:
        """True when the frame has an image, a camera and a camera pose."""
        return (self.error is None and self.image is not None and self.camera is not None
                and self.camera_in_fixed is not None)

    def __repr__(self) -> str:
        what = f"error={self.error!r}" if self.error else (
            f"image={self.image.shape if self.image is not None else None}")
        return f"Frame({self.index}, stamp={self.stamp:.6f}, {self.name!r}, {what})"
