"""Streams of stamped frames: ROS 1 / ROS 2 bags, video files, stamped manifests.

:func:`open_source` looks at what a path is and returns a :class:`Source`, an iterator
of :class:`~bpcsp.io.Frame` in stamp order.  Everything that makes the whole source
unusable (no image topic, a camera_info that never arrives, an unreadable bag) raises
:class:`~bpcsp.errors.InputError` with one line when the source is opened; a problem
of one frame (tf lacks the camera chain at its stamp, an unknown encoding, a corrupt
JPEG) yields a Frame with ``error`` set.  A bag that breaks off part-way yields the
frames before the break, then raises InputError.

Camera poses come from a :class:`~bpcsp.geometry.TfBuffer` in every case: a bag's
``/tf`` and ``/tf_static``; a video's JSONL of stamped poses and fixed camera pose; a
manifest's per-line ``camera_pose``.

References: DESIGN.md section 9.
"""

from __future__ import annotations

import heapq
import json
import math
from pathlib import Path
from typing import Iterator, NamedTuple

import numpy as np

from ..errors import FrameLookupError, InputError
from ..geometry import CAMERA_OPTICAL_IN_LINK, Camera, Pose, TfBuffer
from ._camera_info import read_camera_info
from ._frame import Frame
from ._image import read_image
from ._ros import (CAMERA_INFO_TYPE, COMPRESSED_TYPE, IMAGE_TYPE, TF_TYPE, FrameError,
                   add_tf_message, camera_from_msg, decode_image, frame_id, stamp_of)

__all__ = ["open_source", "Source", "VIDEO_SUFFIXES", "parse_stamped_pose"]

VIDEO_SUFFIXES = (".mp4", ".avi", ".mkv", ".mov", ".webm", ".m4v", ".mpg", ".mpeg")
MANIFEST_SUFFIXES = (".jsonl", ".json", ".ndjson")
OPTICAL = "camera_optical_frame"
#: Frames of a bag are re-ordered by header stamp within this many messages.
REORDER_WINDOW = 16


class Source:
    """An opened stream: iterate it for :class:`~bpcsp.io.Frame` objects.

    Attributes: ``path``, ``kind`` (``ros2``, ``ros1``, ``video``, ``manifest``),
    ``fixed_frame``, ``image_topic`` / ``camera_info_topic`` (bags), ``tf`` (the
    :class:`~bpcsp.geometry.TfBuffer` of the whole source), ``warnings`` (lines about
    transforms that could not be used), ``n_frames`` (frames expected, if known).
    """

    def __init__(self, path, kind: str, fixed_frame: str, frames, *, tf: TfBuffer,
                 image_topic=None, camera_info_topic=None, n_frames=None, warnings=(),
                 close=None):
        self.path, self.kind, self.fixed_frame, self.tf = str(path), kind, fixed_frame, tf
        self.image_topic, self.camera_info_topic = image_topic, camera_info_topic
        self.n_frames = n_frames
        self.warnings = list(warnings)
        self._frames = frames
        self._close = close

    def __iter__(self) -> Iterator[Frame]:
        return self

    def __next__(self) -> Frame:
        return next(self._frames)

    def close(self) -> None:
        """Release the file (also done when the frames run out or the Source is
        garbage-collected)."""
        close, self._close = getattr(self, "_close", None), None
        if close is not None:
            self._frames.close()
            close()

    def __del__(self):
        self.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def __repr__(self) -> str:
        return f"Source({self.kind}, {self.path!r}, image_topic={self.image_topic!r})"


def open_source(path, *, fixed_frame: str = "odom", image_topic: str | None = None,
                camera_info_topic: str | None = None, camera_info=None, camera_pose=None,
                poses=None, base_frame: str = "base_link",
                video_start: float | None = None) -> Source:
    """Open a ROS 2 bag (directory or ``.mcap`` / ``.db3``), a ROS 1 ``.bag``, a video
    file or a JSONL manifest of stamped frames.

    Parameters
    ----------
    path : str or Path
    fixed_frame : str
        Frame the camera poses are looked up in (``odom`` or ``map``).
    image_topic, camera_info_topic : str, optional
        Bags: the topics to read; by default the one ``Image`` / ``CompressedImage``
        topic and its ``<namespace>/camera_info`` sibling (or the only CameraInfo topic).
    camera_info : path, optional
        A camera_info YAML: a video's intrinsics, or overrides a bag's CameraInfo.
        Without it a bag frame uses the newest CameraInfo stamped at or before it
        (the first one for frames before any).
    camera_pose : Pose, str or dict, optional
        A fixed camera pose added as a static transform: a Pose or
        ``"x y z qx qy qz qw"`` is ``camera_optical_frame`` in ``base_frame`` when
        ``poses`` or a bag provides the base's motion, else in ``fixed_frame``; a dict
        ``{"parent", "child", "xyz", "quat_xyzw"}`` says its frames (``child``
        ``camera_link`` is converted with the REP 103 rotation).
    poses : path, optional
        A video's JSONL of stamped poses, one per line: ``{"stamp", "parent", "child",
        "xyz", "quat_xyzw"}`` (parent default ``fixed_frame``, child default
        ``camera_optical_frame``), interpolated at each frame's stamp.
    base_frame : str
        The robot's base frame, reported as ``Frame.base_in_fixed`` when tf has it.
    video_start : float, optional
        Stamp of a video's first frame (default: the first stamp in ``poses``, else 0);
        frame i is at ``video_start + i / fps``.
    """
    p = Path(path)
    if not p.exists():
        raise InputError("no such file or directory", source=str(p))
    _refuse_special_files(p)
    opts = dict(fixed_frame=fixed_frame, camera_info=camera_info, camera_pose=camera_pose,
                base_frame=base_frame)
    suffix = p.suffix.lower()
    if p.is_dir() or suffix in (".mcap", ".db3", ".bag"):
        return _open_bag(p, image_topic=image_topic, camera_info_topic=camera_info_topic,
                         **opts)
    if suffix in VIDEO_SUFFIXES:
        return _open_video(p, poses=poses, video_start=video_start, **opts)
    if suffix in MANIFEST_SUFFIXES:
        return _open_manifest(p, **opts)
    raise InputError(f"unknown kind of source {p.suffix or p.name!r}; expected a ROS 2 bag "
                     f"directory, .mcap, .db3, a ROS 1 .bag, a video "
                     f"({', '.join(VIDEO_SUFFIXES)}) or a JSONL manifest", source=str(p))


# --- shared ---------------------------------------------------------------------------
def _camera_pose_transform(camera_pose, parent_default: str, source: str):
    """(parent, child, Pose) of a fixed camera pose given as Pose, str or dict."""
    parent, child = parent_default, OPTICAL
    if isinstance(camera_pose, Pose):
        return parent, child, camera_pose
    if isinstance(camera_pose, dict):
        parent = str(camera_pose.get("parent", parent_default))
        child = str(camera_pose.get("child", OPTICAL))
        for k in ("xyz", "quat_xyzw"):
            if k not in camera_pose:
                raise InputError("missing key", source=source, field=f"camera_pose.{k}")
        values = list(camera_pose["xyz"]) + list(camera_pose["quat_xyzw"])
    elif isinstance(camera_pose, str):
        try:
            values = [float(v) for v in camera_pose.replace(",", " ").split()]
        except ValueError as exc:
            raise InputError(f"expected 7 numbers 'x y z qx qy qz qw', got {camera_pose!r}",
                             source=source, field="camera_pose") from exc
    else:
        values = list(camera_pose)
    if len(values) != 7:
        raise InputError(f"expected 7 numbers (x y z qx qy qz qw), got {len(values)}",
                         source=source, field="camera_pose")
    try:
        pose = Pose(values[:3], values[3:])
    except InputError as exc:
        raise InputError(str(exc), source=source, field="camera_pose") from exc
    return parent, child, pose


def _add_fixed_camera(tf: TfBuffer, camera_pose, parent_default: str, source: str) -> None:
    parent, child, pose = _camera_pose_transform(camera_pose, parent_default, source)
    try:
        tf.set_transform(parent, child, 0.0, pose, static=True)
        if child == "camera_link" and OPTICAL not in tf.frames:
            tf.set_transform("camera_link", OPTICAL, 0.0, CAMERA_OPTICAL_IN_LINK, static=True)
    except InputError as exc:
        raise InputError(f"camera pose: {exc}", source=source, field="camera_pose") from exc


def _poses_of(tf: TfBuffer, fixed: str, camera_frame: str, base: str, stamp: float):
    """(camera_in_fixed, base_in_fixed, error) at ``stamp``."""
    try:
        cam = tf.lookup(fixed, camera_frame, stamp)
    except FrameLookupError as exc:
        return None, None, f"no camera pose at t={stamp:.6f}: {exc}"
    try:
        base_pose = tf.lookup(fixed, base, stamp) if base in tf.frames else None
    except FrameLookupError:
        base_pose = None
    return cam, base_pose, None


# --- ROS bags -------------------------------------------------------------------------
def _rosbags():
    try:
        from rosbags.highlevel import AnyReader
        from rosbags.typesys import Stores, get_typestore
    except ImportError as exc:
        raise InputError("reading ROS bags needs the rosbags package: pip install "
                         "'bpcsp[ros]'") from exc
    return AnyReader, Stores, get_typestore


def _one_line(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return f"{type(exc).__name__}: {text[0]}" if text else type(exc).__name__


def _default_image_topic(conns, source: str) -> str:
    images = sorted({c.topic for c in conns if c.msgtype in (IMAGE_TYPE, COMPRESSED_TYPE)})
    if not images:
        topics = ", ".join(sorted({f"{c.topic} ({c.msgtype})" for c in conns})) or "none"
        raise InputError(f"no sensor_msgs/Image or CompressedImage topic; topics: {topics}",
                         source=source)
    if len(images) == 2 and images[1] == images[0] + "/compressed":
        return images[1]          # one camera through image_transport: the smaller one
    if len(images) > 1:
        raise InputError(f"several image topics ({', '.join(images)}); choose one with "
                         "--image-topic", source=source)
    return images[0]


def _default_info_topic(conns, image_topic: str) -> str | None:
    infos = sorted({c.topic for c in conns if c.msgtype == CAMERA_INFO_TYPE})
    base = image_topic[:-len("/compressed")] if image_topic.endswith("/compressed") \
        else image_topic
    ns = base.rsplit("/", 1)[0] if "/" in base.strip("/") else ""
    sibling = f"{ns}/camera_info"
    if sibling in infos:
        return sibling
    return infos[0] if len(infos) == 1 else None


def _refuse_special_files(p: Path) -> None:
    """A source (or a file of a bag directory) that is a FIFO, a device or a socket: an
    error naming it, before anything opens it (OpenCV and rosbags block on a FIFO)."""
    import os
    import stat

    from .._files import _what

    for f in ([p, *p.iterdir()] if p.is_dir() else [p]):
        try:
            mode = os.stat(f).st_mode
        except OSError:
            continue                        # a dangling link in a bag folder: not read
        if not (stat.S_ISREG(mode) or stat.S_ISDIR(mode)):
            raise InputError(f"not a regular file ({_what(mode)})", source=str(f))


def _open_bag(path: Path, *, fixed_frame, image_topic, camera_info_topic, camera_info,
              camera_pose, base_frame) -> Source:
    AnyReader, Stores, get_typestore = _rosbags()
    src = str(path)
    ros1 = path.suffix.lower() == ".bag"
    store = get_typestore(Stores.ROS1_NOETIC if ros1 else Stores.ROS2_HUMBLE)
    warnings: list[str] = []
    try:
        reader = AnyReader([path], default_typestore=store)
        reader.open()
    except Exception as exc:   # rosbags raises its own errors, struct/OS errors on bad files
        reader = _salvage_mcap(path, store)
        if reader is None:
            raise InputError(f"cannot read the bag ({_one_line(exc)})", source=src) from exc
        warnings.append(f"rosbags cannot open the bag ({_one_line(exc)}); read the "
                        f"{reader.n_messages} complete messages of {reader.path.name} "
                        f"in file order (a recording that was killed?)")
    try:
        conns = list(reader.connections)
        topic = image_topic or _default_image_topic(conns, src)
        img_conns = [c for c in conns if c.topic == topic]
        if not img_conns:
            raise InputError(f"no topic {topic!r}; image topics: " + (", ".join(sorted(
                {c.topic for c in conns if c.msgtype in (IMAGE_TYPE, COMPRESSED_TYPE)}))
                or "none"), source=src, field="image_topic")
        if img_conns[0].msgtype not in (IMAGE_TYPE, COMPRESSED_TYPE):
            raise InputError(f"{topic} carries {img_conns[0].msgtype}, not an image",
                             source=src, field="image_topic")
        tf = TfBuffer(cache_s=math.inf)
        cameras: list[tuple[float, Camera]] = []
        fixed_camera = read_camera_info(camera_info) if camera_info is not None else None
        info_topic = camera_info_topic or (None if fixed_camera else
                                           _default_info_topic(conns, topic))
        if fixed_camera is None and info_topic is None:
            raise InputError(f"no camera_info topic for {topic} (none named "
                             f"<namespace>/camera_info); give --camera-info-topic or a "
                             f"camera_info YAML", source=src)
        tf_conns = [c for c in conns if c.msgtype == TF_TYPE and c.topic in ("/tf",
                                                                             "/tf_static")]
        info_conns = [c for c in conns if c.topic == info_topic] if fixed_camera is None \
            else []
        if camera_info_topic and not info_conns and fixed_camera is None:
            raise InputError(f"no topic {camera_info_topic!r}", source=src,
                             field="camera_info_topic")
        # pass 1: the small messages (tf, camera_info) of the whole bag
        try:
            for conn, t_ns, raw in reader.messages(connections=tf_conns + info_conns):
                msg = reader.deserialize(raw, conn.msgtype)
                if conn.msgtype == TF_TYPE:
                    warnings += add_tf_message(tf, msg, static=conn.topic == "/tf_static")
                else:
                    cam = camera_from_msg(msg, source=f"{src}: {conn.topic}")
                    if not cameras or not _same_camera(cameras[-1][1], cam):
                        st = stamp_of(msg.header) or 1e-9 * t_ns
                        cameras.append((st, cam))
        except InputError:
            raise
        except Exception as exc:
            raise InputError(f"cannot read the bag ({_one_line(exc)})", source=src) from exc
        if fixed_camera is None and not cameras:
            raise InputError(f"camera_info never arrives on {info_topic} (0 messages); give "
                             f"a camera_info YAML", source=src)
        if camera_pose is not None:
            _add_fixed_camera(tf, camera_pose, base_frame, src)
        n = sum(c.msgcount for c in img_conns)
    except BaseException:
        _close_reader(reader)
        raise
    frames = _bag_frames(reader, img_conns, tf, cameras, fixed_camera, fixed_frame,
                         base_frame, src)
    return Source(path, "ros1" if ros1 else "ros2", fixed_frame, frames, tf=tf,
                  image_topic=topic, camera_info_topic=info_topic, n_frames=n,
                  warnings=warnings, close=lambda: _close_reader(reader))


class _SalvagedConnection(NamedTuple):
    id: int
    topic: str
    msgtype: str
    msgcount: int


class _SalvagedMcap:
    """The complete messages of an MCAP file without its summary (a recording that was
    killed), read in file order with the mcap package; the reader interface of
    rosbags' AnyReader that :func:`_open_bag` uses."""

    def __init__(self, path: Path, typestore):
        self.path, self.typestore, self.stack = path, typestore, True
        counts: dict[int, int] = {}
        self._channels: dict[int, tuple[str, str]] = {}
        self.n_messages = 0
        for kind, rec in self._records():
            if kind == "channel":
                self._channels[rec.id] = (rec.topic, self._schemas.get(rec.schema_id, ""))
            elif kind == "message":
                counts[rec.channel_id] = counts.get(rec.channel_id, 0) + 1
                self.n_messages += 1
        self.connections = [_SalvagedConnection(cid, t, m, counts.get(cid, 0))
                            for cid, (t, m) in sorted(self._channels.items())]

    def _records(self):
        from mcap.records import Channel, Message, Schema
        from mcap.stream_reader import StreamReader

        self._schemas: dict[int, str] = getattr(self, "_schemas", {})
        with open(self.path, "rb") as fh:
            records = StreamReader(fh).records
            while True:
                try:
                    rec = next(records)
                except StopIteration:
                    return
                except Exception:      # the truncated tail: stop at the last whole record
                    return
                if isinstance(rec, Schema):
                    self._schemas[rec.id] = rec.name
                elif isinstance(rec, Channel):
                    yield "channel", rec
                elif isinstance(rec, Message):
                    yield "message", rec

    def messages(self, connections=()):
        ids = {c.id: c for c in connections} or {c.id: c for c in self.connections}
        for kind, rec in self._records():
            if kind == "message" and rec.channel_id in ids:
                yield ids[rec.channel_id], rec.log_time, rec.data

    def deserialize(self, raw, msgtype):
        return self.typestore.deserialize_cdr(raw, msgtype)

    def close(self):
        self.stack = None


def _salvage_mcap(path: Path, typestore):
    """A :class:`_SalvagedMcap` of a ROS 2 MCAP file (or a bag directory's one .mcap)
    that rosbags cannot open, or None when there is nothing to salvage."""
    try:
        import mcap  # noqa: F401
    except ImportError:
        return None
    files = sorted(path.glob("*.mcap")) if path.is_dir() else [path]
    if len(files) != 1 or files[0].suffix.lower() != ".mcap":
        return None
    try:
        reader = _SalvagedMcap(files[0], typestore)
    except Exception:
        return None
    return reader if reader.n_messages else None


def _same_camera(a: Camera, b: Camera) -> bool:
    return (a.width == b.width and a.height == b.height and np.array_equal(a.K, b.K)
            and np.array_equal(a.dist, b.dist))


def _bag_frames(reader, img_conns, tf, cameras, fixed_camera, fixed, base, src):
    stamps = [s for s, _ in cameras]
    index = 0
    heap: list = []
    topic = img_conns[0].topic
    try:
        try:
            for conn, t_ns, raw in reader.messages(connections=img_conns):
                frame = _bag_frame(reader, conn, t_ns, raw, index, topic, tf, cameras,
                                   stamps, fixed_camera, fixed, base)
                heapq.heappush(heap, (frame.stamp, index, frame))
                index += 1
                if len(heap) > REORDER_WINDOW:
                    yield heapq.heappop(heap)[2]
        except Exception as exc:
            while heap:
                yield heapq.heappop(heap)[2]
            raise InputError(f"the bag breaks off after {index} frames of {topic} "
                             f"({_one_line(exc)})", source=src) from exc
        while heap:
            yield heapq.heappop(heap)[2]
    finally:
        _close_reader(reader)


def _close_reader(reader) -> None:
    if reader.stack is not None:     # AnyReader.close() fails on a closed reader
        reader.close()


def _bag_frame(reader, conn, t_ns, raw, index, topic, tf, cameras, stamps, fixed_camera,
               fixed, base) -> Frame:
    name = f"{topic}#{index}"
    stamp = 1e-9 * t_ns
    try:
        msg = reader.deserialize(raw, conn.msgtype)
    except Exception as exc:
        return Frame(stamp, index, name, None, None, None, fixed_frame=fixed,
                     error=f"cannot deserialise the {conn.msgtype} message ({_one_line(exc)})")
    stamp = stamp_of(msg.header) or stamp
    cam_frame = frame_id(msg.header.frame_id) or OPTICAL
    if fixed_camera is not None:
        camera = fixed_camera
    else:
        i = int(np.searchsorted(stamps, stamp, side="right")) - 1
        camera = cameras[max(i, 0)][1]
    try:
        image = decode_image(msg, conn.msgtype)
    except FrameError as exc:
        return Frame(stamp, index, name, None, camera, None, fixed_frame=fixed,
                     error=str(exc), camera_frame=cam_frame)
    error = None
    if image.shape[:2] != (camera.height, camera.width):
        error = (f"image is {image.shape[1]}x{image.shape[0]} but camera_info says "
                 f"{camera.width}x{camera.height}")
    cam_pose, base_pose, pose_error = _poses_of(tf, fixed, cam_frame, base, stamp)
    return Frame(stamp, index, name, image, camera, cam_pose, base_pose, fixed_frame=fixed,
                 error=error or pose_error, camera_frame=cam_frame)


# --- video ----------------------------------------------------------------------------
def parse_stamped_pose(data: dict, *, fixed_frame: str, where: str):
    """(stamp, parent, child, Pose) of one line of a stamped-poses JSONL file."""
    if not isinstance(data, dict):
        raise InputError(f"expected a JSON object, got {type(data).__name__}", source=where)
    for k in ("stamp", "xyz", "quat_xyzw"):
        if k not in data:
            raise InputError("missing key", source=where, field=k)
    try:
        stamp = float(data["stamp"])
    except (TypeError, ValueError) as exc:
        raise InputError(f"expected seconds, got {data['stamp']!r}", source=where,
                         field="stamp") from exc
    if not math.isfinite(stamp):
        raise InputError("expected a finite stamp", source=where, field="stamp")
    try:
        pose = Pose(data["xyz"], data["quat_xyzw"])
    except InputError as exc:
        raise InputError(str(exc), source=where) from exc
    return stamp, str(data.get("parent", fixed_frame)), str(data.get("child", OPTICAL)), pose


def _read_jsonl(path: Path) -> list:
    from .._files import read_text

    # a regular file within the manifest cap, UTF-8 (a FIFO as --poses blocked forever)
    text = read_text(path, "manifest")
    out = []
    for n, raw in enumerate(text.splitlines(), 1):
        if raw.strip():
            try:
                out.append((n, json.loads(raw)))
            except json.JSONDecodeError as exc:
                out.append((n, exc))
            except (ValueError, RecursionError) as exc:   # 5000-digit ints, deep nesting
                out.append((n, json.JSONDecodeError(
                    "nested too deeply" if isinstance(exc, RecursionError)
                    else str(exc).splitlines()[0][:80], "", 0)))
    return out


def _open_video(path: Path, *, fixed_frame, camera_info, camera_pose, poses, base_frame,
                video_start) -> Source:
    import cv2

    src = str(path)
    if camera_info is None:
        raise InputError("a video needs a camera_info YAML (--camera-info)", source=src)
    if camera_pose is None and poses is None:
        raise InputError("a video needs a camera pose (--camera-pose) or a JSONL of "
                         "stamped poses (--poses)", source=src)
    camera = read_camera_info(camera_info)
    tf = TfBuffer(cache_s=math.inf)
    first = None
    children = set()
    if poses is not None:
        pp = Path(poses)
        for n, data in _read_jsonl(pp):
            where = f"{pp}:{n}"
            if isinstance(data, Exception):
                raise InputError(f"not valid JSON ({data.msg})", source=where)
            stamp, parent, child, pose = parse_stamped_pose(data, fixed_frame=fixed_frame,
                                                            where=where)
            try:
                tf.set_transform(parent, child, stamp, pose)
            except InputError as exc:
                raise InputError(str(exc), source=where) from exc
            first = stamp if first is None else min(first, stamp)
            children.add(child)
        if first is None:
            raise InputError("no poses in the file", source=str(pp))
        if "camera_link" in children and OPTICAL not in children:
            tf.set_transform("camera_link", OPTICAL, 0.0, CAMERA_OPTICAL_IN_LINK, static=True)
    if camera_pose is not None:
        moving = base_frame in children
        _add_fixed_camera(tf, camera_pose, base_frame if moving else fixed_frame, src)
    cap = cv2.VideoCapture(src)
    if not cap.isOpened():
        raise InputError("cannot open the video (unknown container or codec)", source=src)
    fps = float(cap.get(cv2.CAP_PROP_FPS) or 0.0)
    if not fps > 0:
        cap.release()
        raise InputError("the video does not say its frame rate", source=src)
    start = float(video_start) if video_start is not None else (first or 0.0)
    n = int(cap.get(cv2.CAP_PROP_FRAME_COUNT) or 0) or None

    def frames():
        try:
            i = 0
            while True:
                ok, image = cap.read()
                if not ok:
                    return
                stamp = start + i / fps
                name = f"{path.name}#{i}"
                error = None
                if image.shape[:2] != (camera.height, camera.width):
                    error = (f"image is {image.shape[1]}x{image.shape[0]} but camera_info "
                             f"says {camera.width}x{camera.height}")
                cam_pose, base_pose, pose_error = _poses_of(tf, fixed_frame, OPTICAL,
                                                            base_frame, stamp)
                yield Frame(stamp, i, name, image, camera, cam_pose, base_pose,
                            fixed_frame=fixed_frame, error=error or pose_error)
                i += 1
        finally:
            cap.release()

    return Source(path, "video", fixed_frame, frames(), tf=tf, n_frames=n,
                  close=cap.release)


# --- stamped manifest -----------------------------------------------------------------
def _open_manifest(path: Path, *, fixed_frame, camera_info, camera_pose, base_frame) -> Source:
    lines = _read_jsonl(path)
    if not lines:
        raise InputError("the manifest has no lines", source=str(path))
    keyed = []
    last = -math.inf
    for order, (n, data) in enumerate(lines):
        stamp = data.get("stamp") if isinstance(data, dict) else None
        ok = isinstance(stamp, (int, float)) and not isinstance(stamp, bool) \
            and math.isfinite(stamp)
        key = float(stamp) if ok else last
        last = key if ok else last
        keyed.append((key, order, n, data))
    keyed.sort(key=lambda k: (k[0], k[1]))
    fixed_cam = read_camera_info(camera_info) if camera_info is not None else None
    tf = TfBuffer(cache_s=math.inf)

    def frames():
        cams: dict = {}
        for index, (key, _order, n, data) in enumerate(keyed):
            yield _manifest_frame(path, n, data, index, key, fixed_frame, fixed_cam,
                                  camera_pose, base_frame, cams)

    return Source(path, "manifest", fixed_frame, frames(), tf=tf, n_frames=len(keyed))


def _manifest_frame(path: Path, n: int, data, index: int, key: float, fixed: str,
                    fixed_cam, camera_pose, base_frame: str, cams: dict) -> Frame:
    where = f"{path}:{n}"
    stamp = key if math.isfinite(key) else float("nan")

    def bad(msg, name=None, image=None, camera=None):
        return Frame(stamp, index, name or where, image, camera, None, fixed_frame=fixed,
                     error=f"{where}: {msg}")

    if isinstance(data, Exception):
        return bad(f"not valid JSON ({data.msg})")
    if not isinstance(data, dict):
        return bad(f"expected a JSON object, got {type(data).__name__}")
    name = data.get("image")
    if not isinstance(name, str):
        return bad("missing key: image")
    st = data.get("stamp")
    if not isinstance(st, (int, float)) or isinstance(st, bool) or not math.isfinite(st):
        return bad(f"stamp: expected seconds, got {st!r}", name)
    try:
        if fixed_cam is not None:
            camera = fixed_cam
        else:
            if "camera_info" not in data:
                return bad("missing key: camera_info", name)
            info = path.parent / str(data["camera_info"])
            camera = cams.get(str(info))
            if camera is None:
                camera = cams[str(info)] = read_camera_info(info)
    except InputError as exc:
        return bad(str(exc), name)
    try:
        image = read_image(path.parent / name)
    except InputError as exc:
        return bad(str(exc), name, camera=camera)
    pose_spec = data.get("camera_pose", camera_pose)
    if pose_spec is None:
        return bad("missing key: camera_pose", name, image, camera)
    tf = TfBuffer()
    try:
        parent, child, pose = _camera_pose_transform(pose_spec, fixed, where)
        allowed = (fixed, base_frame) if "base_pose" in data else (fixed,)
        if parent not in allowed:
            return bad(f"camera_pose.parent is {parent!r}; expected the fixed frame "
                       f"{fixed!r} (or {base_frame!r} with a base_pose)", name, image, camera)
        tf.set_transform(parent, child, st, pose, static=True)
        if child == "camera_link":
            tf.set_transform("camera_link", OPTICAL, st, CAMERA_OPTICAL_IN_LINK, static=True)
        if "base_pose" in data:
            bp, bc, bpose = _camera_pose_transform(data["base_pose"], fixed, where)
            if bc == OPTICAL:
                bc = base_frame
            tf.set_transform(bp, bc, st, bpose, static=True)
    except InputError as exc:
        return bad(str(exc), name, image, camera)
    cam_pose, base_pose, err = _poses_of(tf, fixed, OPTICAL, base_frame, st)
    if err:
        err = f"{where}: camera_pose: {err}"
    return Frame(float(st), index, name, image, camera, cam_pose, base_pose,
                 fixed_frame=fixed, error=err)
