"""ROS messages (as ``rosbags`` deserialises them, ROS 1 or ROS 2) into bpcsp values:
images, cameras, tf.  No ROS install is needed; nothing here imports rosbags."""

from __future__ import annotations

import cv2
import numpy as np

from ..errors import InputError
from ..geometry import Camera, Pose, TfBuffer

__all__ = ["IMAGE_TYPE", "COMPRESSED_TYPE", "CAMERA_INFO_TYPE", "TF_TYPE", "stamp_of",
           "decode_image", "camera_from_msg", "add_tf_message", "FrameError",
           "RAW_ENCODINGS"]

IMAGE_TYPE = "sensor_msgs/msg/Image"
COMPRESSED_TYPE = "sensor_msgs/msg/CompressedImage"
CAMERA_INFO_TYPE = "sensor_msgs/msg/CameraInfo"
TF_TYPE = "tf2_msgs/msg/TFMessage"

#: Raw encodings read, and the number of 8-bit channels of each.
RAW_ENCODINGS = {"mono8": 1, "8UC1": 1, "bgr8": 3, "rgb8": 3, "8UC3": 3, "bgra8": 4,
                 "rgba8": 4}


class FrameError(ValueError):
    """A problem with one message: the frame gets ``error`` set, the stream goes on."""


def stamp_of(header) -> float:
    """Seconds of a ``std_msgs/Header`` stamp (ROS 1 and ROS 2 both ``sec``/``nanosec``
    in rosbags)."""
    st = header.stamp
    return float(st.sec) + 1e-9 * float(st.nanosec)


def frame_id(name: str) -> str:
    """tf2 names carry no leading slash (ROS 1 bags often have one)."""
    return str(name).lstrip("/")


def decode_image(msg, msgtype: str) -> np.ndarray:
    """A gray (H, W) or BGR (H, W, 3) uint8 array from an Image or CompressedImage.

    Raises :class:`FrameError` naming the encoding or the decoding problem.
    """
    if msgtype == COMPRESSED_TYPE:
        fmt = str(msg.format).lower()
        if fmt and not any(k in fmt for k in ("jpeg", "jpg", "png")):
            raise FrameError(f"unsupported compressed format {msg.format!r}; expected "
                             "jpeg or png")
        buf = np.frombuffer(bytes(msg.data), np.uint8)
        image = cv2.imdecode(buf, cv2.IMREAD_UNCHANGED) if buf.size else None
        if image is None or image.size == 0:
            raise FrameError(f"cannot decode the {msg.format or 'compressed'} image "
                             f"({buf.size} bytes; corrupt or truncated)")
        if image.dtype != np.uint8:
            raise FrameError(f"unsupported {image.dtype} compressed image; expected 8-bit")
        if image.ndim == 3 and image.shape[2] == 4:
            image = cv2.cvtColor(image, cv2.COLOR_BGRA2BGR)
        return image
    enc = str(msg.encoding)
    if enc not in RAW_ENCODINGS:
        raise FrameError(f"unsupported image encoding {enc!r}; expected one of "
                         f"{', '.join(RAW_ENCODINGS)}")
    ch = RAW_ENCODINGS[enc]
    h, w, step = int(msg.height), int(msg.width), int(msg.step)
    data = np.frombuffer(bytes(msg.data), np.uint8)
    if h <= 0 or w <= 0 or step < w * ch or data.size < h * step:
        raise FrameError(f"{enc} image of {w}x{h} (step {step}) needs {h * step} bytes, "
                         f"got {data.size}")
    rows = data[:h * step].reshape(h, step)[:, :w * ch]
    image = rows.reshape(h, w, ch) if ch > 1 else rows.reshape(h, w)
    if enc == "rgb8":
        image = cv2.cvtColor(image, cv2.COLOR_RGB2BGR)
    elif enc == "bgra8":
        image = cv2.cvtColor(image, cv2.COLOR_BGRA2BGR)
    elif enc == "rgba8":
        image = cv2.cvtColor(image, cv2.COLOR_RGBA2BGR)
    return np.ascontiguousarray(image)


def _field(msg, *names):
    for n in names:
        if hasattr(msg, n):
            return getattr(msg, n)
    raise InputError(f"CameraInfo has none of the fields {', '.join(names)}", field=names[0])


def camera_from_msg(msg, *, source: str | None = None) -> Camera:
    """A :class:`~bpcsp.geometry.Camera` from ``sensor_msgs/CameraInfo`` (ROS 1's
    ``K/D/R/P`` or ROS 2's ``k/d/r/p``)."""
    K = np.asarray(_field(msg, "k", "K"), float).reshape(-1)
    D = np.asarray(_field(msg, "d", "D"), float).reshape(-1)
    R = np.asarray(_field(msg, "r", "R"), float).reshape(-1)
    P = np.asarray(_field(msg, "p", "P"), float).reshape(-1)
    model = str(msg.distortion_model) or "plumb_bob"
    if model not in ("plumb_bob", "rational_polynomial"):
        raise InputError(f"unsupported distortion model {model!r}; expected plumb_bob or "
                         "rational_polynomial", source=source, field="distortion_model")
    if K.size != 9 or not np.any(K):
        raise InputError("CameraInfo has no calibration (K is all zero: an uncalibrated "
                         "camera)", source=source, field="K")
    try:
        return Camera(K.reshape(3, 3), int(msg.width), int(msg.height), D,
                      name=frame_id(msg.header.frame_id) or "camera", distortion_model=model,
                      rectification=R.reshape(3, 3) if R.size == 9 and np.any(R) else None,
                      projection=P.reshape(3, 4) if P.size == 12 and np.any(P) else None)
    except InputError as exc:
        raise InputError(f"CameraInfo: {exc}", source=source) from exc


def add_tf_message(tf: TfBuffer, msg, *, static: bool) -> list[str]:
    """Put the transforms of a ``tf2_msgs/TFMessage`` into ``tf``; returns one line per
    transform that could not be used (zero quaternion, a second parent, ...)."""
    problems = []
    for ts in msg.transforms:
        parent, child = frame_id(ts.header.frame_id), frame_id(ts.child_frame_id)
        tr, rot = ts.transform.translation, ts.transform.rotation
        try:
            pose = Pose([tr.x, tr.y, tr.z], [rot.x, rot.y, rot.z, rot.w])
            tf.set_transform(parent, child, stamp_of(ts.header), pose, static=static)
        except InputError as exc:
            problems.append(f"{parent} -> {child}: {exc}")
    return problems
