"""Writing ROS 2 (sqlite3 or MCAP storage) and ROS 1 bags through ``rosbags``: images,
camera_info and tf, as a camera driver and robot_state_publisher would record them.

Used by the synthesizer's sequences and by the tests of the bag readers.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from ..errors import InputError
from ..geometry import Camera, Pose
from ._ros import CAMERA_INFO_TYPE, COMPRESSED_TYPE, IMAGE_TYPE, TF_TYPE

__all__ = ["BagWriter"]


class BagWriter:
    """Write one bag, message by message (stamps in seconds).

    Parameters
    ----------
    path : str or Path
        A ROS 2 bag directory (must not exist), or a ``.bag`` file for ROS 1.
    storage : {"mcap", "sqlite3"}
        ROS 2 storage plugin (ignored for ROS 1).

    Examples
    --------
    >>> with BagWriter("out_bag") as bag:                      # doctest: +SKIP
    ...     bag.write_tf(0.0, [("odom", "base_link", Pose.identity())])
    ...     bag.write_camera_info("/camera/camera_info", 0.0, camera)
    ...     bag.write_image("/camera/image_raw/compressed", 0.0, image)
    """

    def __init__(self, path, *, storage: str = "mcap"):
        try:
            from rosbags.typesys import Stores, get_typestore
        except ImportError as exc:
            raise InputError("writing ROS bags needs the rosbags package: pip install "
                             "'bpcsp[ros]'") from exc
        self.path = Path(path)
        self.ros1 = self.path.suffix.lower() == ".bag"
        if self.path.exists():
            raise InputError("exists already; not overwriting", source=str(self.path))
        if self.ros1:
            from rosbags.rosbag1 import Writer

            from rosbags.typesys import get_types_from_msg

            self.typestore = get_typestore(Stores.ROS1_NOETIC)
            if TF_TYPE not in self.typestore.types:   # noetic's store lacks tf2_msgs
                self.typestore.register(get_types_from_msg(
                    "geometry_msgs/TransformStamped[] transforms", TF_TYPE))
            self._writer = Writer(self.path)
        else:
            from rosbags.rosbag2 import StoragePlugin, Writer

            plugins = {"mcap": StoragePlugin.MCAP, "sqlite3": StoragePlugin.SQLITE3}
            if storage not in plugins:
                raise InputError(f"unknown storage {storage!r}; expected mcap or sqlite3",
                                 field="storage")
            self.typestore = get_typestore(Stores.ROS2_HUMBLE)
            self._writer = Writer(self.path, version=9, storage_plugin=plugins[storage])
        self._writer.open()
        self._conns: dict = {}
        self._seq = 0
        self.counts: dict[str, int] = {}

    # plumbing -----------------------------------------------------------------
    def _t(self, name):
        return self.typestore.types[name]

    def _conn(self, topic: str, msgtype: str):
        c = self._conns.get(topic)
        if c is None:
            c = self._conns[topic] = self._writer.add_connection(topic, msgtype,
                                                                 typestore=self.typestore)
        return c

    def write_raw(self, topic: str, msgtype: str, stamp: float, msg) -> None:
        """Serialise ``msg`` (a rosbags message object) and write it at ``stamp``."""
        conn = self._conn(topic, msgtype)
        data = (self.typestore.serialize_ros1(msg, msgtype) if self.ros1
                else self.typestore.serialize_cdr(msg, msgtype))
        self._writer.write(conn, int(round(stamp * 1e9)), data)
        self.counts[topic] = self.counts.get(topic, 0) + 1

    def header(self, stamp: float, frame: str):
        sec = int(np.floor(stamp))
        nsec = int(round((stamp - sec) * 1e9))
        if nsec >= 1_000_000_000:
            sec, nsec = sec + 1, nsec - 1_000_000_000
        t = self._t("builtin_interfaces/msg/Time")(sec=sec, nanosec=nsec)
        if self.ros1:
            self._seq += 1
            return self._t("std_msgs/msg/Header")(seq=self._seq, stamp=t, frame_id=frame)
        return self._t("std_msgs/msg/Header")(stamp=t, frame_id=frame)

    # messages -----------------------------------------------------------------
    def write_image(self, topic: str, stamp: float, image: np.ndarray, *,
                    frame_id: str = "camera_optical_frame", compressed: bool | None = None,
                    encoding: str | None = None, jpeg_quality: int = 90,
                    data: bytes | None = None, fmt: str = "jpeg") -> None:
        """An Image (``encoding`` mono8 / bgr8 / rgb8 / anything for tests) or a
        CompressedImage (JPEG, or ``data`` as given with format ``fmt``).

        ``compressed`` defaults to whether the topic ends in ``/compressed``."""
        if compressed is None:
            compressed = topic.endswith("/compressed")
        hdr = self.header(stamp, frame_id)
        if compressed:
            if data is None:
                ok, buf = cv2.imencode(".png" if fmt == "png" else ".jpg", image,
                                       [cv2.IMWRITE_JPEG_QUALITY, int(jpeg_quality)])
                if not ok:  # pragma: no cover - cv2 encodes any uint8 image
                    raise InputError("cannot encode the image", field="image")
                data = buf.tobytes()
            msg = self._t(COMPRESSED_TYPE)(header=hdr, format=fmt,
                                           data=np.frombuffer(data, np.uint8))
            self.write_raw(topic, COMPRESSED_TYPE, stamp, msg)
            return
        img = np.ascontiguousarray(image)
        if encoding is None:
            encoding = "mono8" if img.ndim == 2 else "bgr8"
        if encoding == "rgb8":
            img = np.ascontiguousarray(img[..., ::-1])
        h, w = img.shape[:2]
        ch = 1 if img.ndim == 2 else img.shape[2]
        msg = self._t(IMAGE_TYPE)(header=hdr, height=h, width=w, encoding=encoding,
                                  is_bigendian=0, step=w * ch * img.itemsize,
                                  data=np.frombuffer(img.tobytes(), np.uint8))
        self.write_raw(topic, IMAGE_TYPE, stamp, msg)

    def write_camera_info(self, topic: str, stamp: float, camera: Camera, *,
                          frame_id: str = "camera_optical_frame") -> None:
        roi = self._t("sensor_msgs/msg/RegionOfInterest")(x_offset=0, y_offset=0, height=0,
                                                          width=0, do_rectify=False)
        fields = dict(
            header=self.header(stamp, frame_id), height=camera.height, width=camera.width,
            distortion_model=camera.distortion_model, binning_x=0, binning_y=0, roi=roi)
        mats = dict(d=np.array(camera.dist, float), k=np.array(camera.K, float).reshape(-1),
                    r=np.array(camera.rectification, float).reshape(-1),
                    p=np.array(camera.projection, float).reshape(-1))
        for k, v in mats.items():
            fields[k.upper() if self.ros1 else k] = v
        self.write_raw(topic, CAMERA_INFO_TYPE, stamp, self._t(CAMERA_INFO_TYPE)(**fields))

    def write_tf(self, stamp: float, transforms, *, static: bool = False) -> None:
        """One TFMessage on ``/tf`` (or ``/tf_static``) with ``[(parent, child, Pose)]``
        (the pose of child in parent), all stamped ``stamp``."""
        T = self._t("geometry_msgs/msg/TransformStamped")
        V = self._t("geometry_msgs/msg/Vector3")
        Q = self._t("geometry_msgs/msg/Quaternion")
        TR = self._t("geometry_msgs/msg/Transform")
        out = []
        for parent, child, pose in transforms:
            if not isinstance(pose, Pose):
                raise InputError(f"expected a Pose, got {type(pose).__name__}", field="pose")
            x, y, z = (float(v) for v in pose.xyz)
            qx, qy, qz, qw = (float(v) for v in pose.quat_xyzw)
            out.append(T(header=self.header(stamp, parent), child_frame_id=child,
                         transform=TR(translation=V(x=x, y=y, z=z),
                                      rotation=Q(x=qx, y=qy, z=qz, w=qw))))
        topic = "/tf_static" if static else "/tf"
        self.write_raw(topic, TF_TYPE, stamp, self._t(TF_TYPE)(transforms=out))

    def close(self) -> None:
        if self._writer is not None:
            self._writer.close()
            self._writer = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
