"""A recording people can look at: per frame the image, the predicted and fitted
outlines, the camera and the mapped objects, as an MCAP file with Foxglove's schemas
(Foxglove opens it; rerun imports MCAP).

Written through ``foxglove-sdk`` (the optional extra ``bpcsp[viz]``), one
:class:`foxglove.Context` per recording so two recordings never share channels.

Topics (schema):

- ``/camera/image/compressed`` (``foxglove.CompressedImage``, JPEG, frame
  ``camera_optical_frame``)
- ``/camera/calibration`` (``foxglove.CameraCalibration``, when a camera is given)
- ``/camera/annotations`` (``foxglove.ImageAnnotations``: predicted outlines thin
  yellow, fitted outlines green)
- ``/tf`` (``foxglove.FrameTransforms``)
- ``/map`` (``foxglove.SceneUpdate``: one cube per object, labelled)
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from ..errors import InputError
from ..geometry import Camera, Pose

__all__ = ["Recorder", "TOPICS", "PREDICTED_COLOUR", "FITTED_COLOUR"]

TOPICS = {"image": "/camera/image/compressed", "calibration": "/camera/calibration",
          "annotations": "/camera/annotations", "tf": "/tf", "map": "/map"}
PREDICTED_COLOUR = (1.0, 0.85, 0.1, 0.9)
FITTED_COLOUR = (0.1, 0.9, 0.2, 1.0)


def _foxglove():
    try:
        import foxglove
        from foxglove import channels
        from foxglove import messages as schemas
    except ImportError as exc:
        raise InputError("--record needs foxglove-sdk: pip install 'bpcsp[viz]'") from exc
    return foxglove, channels, schemas


def _colour(c, schemas):
    c = tuple(float(v) for v in c)
    if len(c) == 3:
        c = c + (1.0,)
    if len(c) != 4 or not all(0.0 <= v <= 1.0 for v in c):
        raise InputError(f"expected (r, g, b[, a]) in [0, 1], got {c!r}", field="colour")
    return schemas.Color(r=c[0], g=c[1], b=c[2], a=c[3])


class Recorder:
    """Write one MCAP recording, frame by frame.

    Parameters
    ----------
    path : str or Path
        The ``.mcap`` file to create (an existing file is replaced only with
        ``overwrite=True``).
    camera_frame : str
        frame_id of the image, the calibration and the annotations.
    jpeg_quality : int
        Quality of the recorded images.

    Examples
    --------
    >>> with Recorder("run.mcap") as rec:                   # doctest: +SKIP
    ...     rec.write_frame(1.0, image, [pred_px], [fit_px],
    ...                     {"camera_optical_frame": ("odom", cam_in_odom)},
    ...                     [("outlet_0", "odom", outlet_in_odom, (0.006, 0.07, 0.115),
    ...                       (0.1, 0.9, 0.2))], camera=camera)
    """

    def __init__(self, path, *, camera_frame: str = "camera_optical_frame",
                 jpeg_quality: int = 80, overwrite: bool = False):
        foxglove, channels, schemas = _foxglove()
        self.path = Path(path)
        if self.path.exists() and not overwrite:
            raise InputError("exists already; not overwriting", source=str(self.path))
        self.camera_frame = camera_frame
        self.jpeg_quality = int(jpeg_quality)
        self._s = schemas
        self._ctx = foxglove.Context()
        try:
            self._writer = foxglove.open_mcap(str(self.path), allow_overwrite=overwrite,
                                              context=self._ctx)
        except Exception as exc:    # the SDK raises its own FoxgloveError
            raise InputError(f"cannot create the recording ({exc})",
                             source=str(self.path)) from exc
        ctx = self._ctx
        self._image = channels.CompressedImageChannel(TOPICS["image"], context=ctx)
        self._calib = channels.CameraCalibrationChannel(TOPICS["calibration"], context=ctx)
        self._ann = channels.ImageAnnotationsChannel(TOPICS["annotations"], context=ctx)
        self._tf = channels.FrameTransformsChannel(TOPICS["tf"], context=ctx)
        self._map = channels.SceneUpdateChannel(TOPICS["map"], context=ctx)
        self._ids: set[str] = set()
        self.n_frames = 0

    # helpers ------------------------------------------------------------------
    def _ts(self, stamp: float):
        sec = int(np.floor(stamp))
        return self._s.Timestamp(sec, int(round((stamp - sec) * 1e9)) % 1_000_000_000)

    def _pose(self, p: Pose):
        s = self._s
        x, y, z = (float(v) for v in p.xyz)
        qx, qy, qz, qw = (float(v) for v in p.quat_xyzw)
        return s.Pose(position=s.Vector3(x=x, y=y, z=z),
                      orientation=s.Quaternion(x=qx, y=qy, z=qz, w=qw))

    def _outline(self, ts, poly, colour, thickness):
        pts = np.asarray(poly, float).reshape(-1, 2)
        pts = pts[np.all(np.isfinite(pts), axis=1)]
        return self._s.PointsAnnotation(
            timestamp=ts, type=self._s.PointsAnnotationType.LineLoop,
            points=[self._s.Point2(x=float(u), y=float(v)) for u, v in pts],
            outline_color=_colour(colour, self._s), thickness=float(thickness))

    # the one call per frame ---------------------------------------------------
    def write_frame(self, stamp: float, image: np.ndarray | None, predicted_outlines=(),
                    fitted_outlines=(), transforms=None, boxes=(), *,
                    camera: Camera | None = None) -> None:
        """Record one frame.

        Parameters
        ----------
        stamp : float
            Seconds; the messages' timestamps and log times.
        image : (H, W) or (H, W, 3) uint8, or None
            Gray or BGR; recorded as JPEG.
        predicted_outlines, fitted_outlines : list of (N, 2) arrays
            Closed polylines in pixels.
        transforms : dict child -> (parent, Pose)
            E.g. ``{"camera_optical_frame": ("odom", camera_in_odom)}``.
        boxes : list of (id, frame, Pose, size_xyz, colour)
            Mapped objects: a cube of ``size_xyz`` (metres, in the object's frame)
            centred at the Pose in ``frame``; ``colour`` (r, g, b[, a]) in [0, 1].
            An id recorded before and absent now is deleted from the scene.
        camera : Camera, optional
            Recorded as CameraCalibration, so Foxglove's 3-D panel can place the image.
        """
        if self._writer is None:
            raise InputError("the recording is closed", source=str(self.path))
        s = self._s
        stamp = float(stamp)
        if not np.isfinite(stamp):
            raise InputError(f"expected a finite stamp, got {stamp!r}", field="stamp")
        log_time = int(round(stamp * 1e9))
        ts = self._ts(stamp)
        # build every message first: a bad argument writes nothing of the frame
        out = []
        if image is not None:
            ok, buf = cv2.imencode(".jpg", np.ascontiguousarray(image),
                                   [cv2.IMWRITE_JPEG_QUALITY, self.jpeg_quality])
            if not ok:
                raise InputError(f"cannot encode an image of shape {np.shape(image)}",
                                 field="image")
            out.append((self._image, s.CompressedImage(
                timestamp=ts, frame_id=self.camera_frame, data=buf.tobytes(),
                format="jpeg")))
        if camera is not None:
            out.append((self._calib, s.CameraCalibration(
                timestamp=ts, frame_id=self.camera_frame, width=camera.width,
                height=camera.height, distortion_model=camera.distortion_model,
                D=[float(v) for v in camera.dist], K=[float(v) for v in camera.K.ravel()],
                R=[float(v) for v in camera.rectification.ravel()],
                P=[float(v) for v in camera.projection.ravel()])))
        points = [self._outline(ts, p, PREDICTED_COLOUR, 1.0) for p in predicted_outlines]
        points += [self._outline(ts, p, FITTED_COLOUR, 2.0) for p in fitted_outlines]
        out.append((self._ann, s.ImageAnnotations(timestamp=ts, points=points)))
        tfs = []
        for child, (parent, pose) in (transforms or {}).items():
            if not isinstance(pose, Pose):
                raise InputError(f"expected a Pose for {child!r}, got "
                                 f"{type(pose).__name__}", field="transforms")
            x, y, z = (float(v) for v in pose.xyz)
            qx, qy, qz, qw = (float(v) for v in pose.quat_xyzw)
            tfs.append(s.FrameTransform(timestamp=ts, parent_frame_id=str(parent),
                                        child_frame_id=str(child),
                                        translation=s.Vector3(x=x, y=y, z=z),
                                        rotation=s.Quaternion(x=qx, y=qy, z=qz, w=qw)))
        if tfs:
            out.append((self._tf, s.FrameTransforms(transforms=tfs)))
        entities, ids = [], set()
        for box in boxes:
            oid, frame, pose, size, colour = box
            oid = str(oid)
            ids.add(oid)
            sx, sy, sz = (float(v) for v in size)
            above = pose.compose(Pose([0.0, 0.0, sz / 2 + 0.03]))
            entities.append(s.SceneEntity(
                timestamp=ts, frame_id=str(frame), id=oid,
                cubes=[s.CubePrimitive(pose=self._pose(pose),
                                       size=s.Vector3(x=sx, y=sy, z=sz),
                                       color=_colour(colour, s))],
                texts=[s.TextPrimitive(pose=self._pose(above), billboard=True,
                                       font_size=14.0, scale_invariant=True,
                                       color=_colour((1, 1, 1, 1), s), text=oid)]))
        gone = [s.SceneEntityDeletion(timestamp=ts, id=i) for i in sorted(self._ids - ids)]
        if entities or gone:
            out.append((self._map, s.SceneUpdate(deletions=gone, entities=entities)))
        for channel, msg in out:
            channel.log(msg, log_time=log_time)
        self._ids = ids
        self.n_frames += 1

    def close(self) -> None:
        """Finish the file (its summary and index); further frames raise."""
        if self._writer is not None:
            self._writer.close()
            self._writer = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
