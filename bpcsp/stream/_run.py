"""``run_track``: drive a :class:`Tracker` over a stream of frames and write its outputs.

``DIR/frames.jsonl``
    One line per frame, written and flushed as the frame is done: ``{"stamp", "image",
    "detections", "timing_ms", "counts"}`` (detections in the fixed frame, each with its
    ``track``), or ``{"stamp", "image", "error"}`` for a frame that could not be used.
``DIR/map.json``
    The confirmed map (:class:`SceneMap`), written atomically at the start, whenever a
    track is confirmed or leaves the map, every ``map_every`` frames, and at the end:
    a run killed at any point leaves a valid map of what it had.

``timing_ms`` of a frame adds ``read`` (the time the source took to produce it: decode
and tf) and ``write`` (its line, the map and the recording) to the tracker's stages.
"""

from __future__ import annotations

import json
import math
import sys
import time
from pathlib import Path

import numpy as np

from ..errors import BpcspError, InputError
from ._map import wall_pose, write_json_atomic
from ._tracker import Tracker

__all__ = ["run_track"]

#: Box colours (RGBA) of the recording, by entity.
COLOURS = {"outlet": (0.1, 0.8, 0.2, 0.6), "light_switch": (0.2, 0.4, 1.0, 0.6),
           "wall": (0.7, 0.7, 0.7, 0.3)}


def _line(rec: dict) -> str:
    return json.dumps(rec, allow_nan=False, default=_default) + "\n"


def _default(o):
    if isinstance(o, (np.floating, np.integer)):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")


def _open_recorder(record):
    if record is None or hasattr(record, "write_frame"):
        return record, False
    try:
        from ._record import Recorder
    except ImportError as exc:
        raise InputError("--record needs the recorder (bpcsp.stream._record) and "
                         "foxglove-sdk: pip install 'bpcsp[viz]'", field="record") from exc
    return Recorder(str(record)), True


def _record_frame(recorder, tracker: Tracker, frame, result) -> None:
    fixed = tracker.fixed_frame
    transforms = {getattr(frame, "camera_frame", "camera_optical_frame"):
                  (fixed, frame.camera_in_fixed)}
    if getattr(frame, "base_in_fixed", None) is not None:
        transforms["base_link"] = (fixed, frame.base_in_fixed)
    boxes = []
    for t in tracker.map.mapped_objects:
        pose = tracker.map.object_estimate(t)[0]
        transforms[t.id] = (fixed, pose)
        size = tracker.models[t.entity].size if t.entity in tracker.models else np.zeros(3)
        boxes.append((t.id, fixed, pose, tuple(float(v) for v in size),
                      COLOURS.get(t.entity, (1.0, 0.6, 0.0, 0.6))))
    for t in tracker.map.mapped_walls:
        pose = wall_pose(t)
        transforms[t.id] = (fixed, pose)
        length = (t.extent[1] - t.extent[0]) if t.extent else 1.0
        # the wall as a thin slab behind its front plane, 1.2 m high
        centre = pose.compose(type(pose).from_euler([-0.01, 0.0, 0.6]))
        boxes.append((t.id, fixed, centre, (0.02, float(length), 1.2), COLOURS["wall"]))
    recorder.write_frame(frame.stamp, frame.image,
                         [np.asarray(p["outline_px"], float) for p in result.predicted],
                         [np.asarray(f["outline_px"], float) for f in result.fitted],
                         transforms, boxes, camera=frame.camera)


def run_track(source_iter, out_dir, targets=("wall", "outlet", "light_switch"),
              fixed_frame: str = "odom", record=None, progress: bool = False, *,
              tracker: Tracker | None = None, ontology=None, map_every: int = 10) -> dict:
    """Track every frame of ``source_iter`` and write ``out_dir``'s frames.jsonl and
    map.json (see the module notes).

    Parameters
    ----------
    source_iter : iterable of Frame
        Objects with ``stamp, index, name, image, camera, camera_in_fixed`` and
        ``error`` (:class:`bpcsp.io.Frame`).
    out_dir : path
        Created if missing.
    targets, fixed_frame : see :class:`Tracker`.
    record : path or Recorder, optional
        An MCAP recording (:class:`bpcsp.stream._record.Recorder`), or any object with
        its ``write_frame`` / ``close``.
    progress : bool
        One line per frame on stderr.
    tracker : Tracker, optional
        Use this tracker (its map keeps growing) instead of a new one.

    Returns
    -------
    dict
        ``frames``, ``errors``, ``objects``, ``walls`` (in the map), ``median_ms``
        (per processed frame, total including read and write), ``out``.
    """
    out = Path(out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(f"cannot create the output directory ({exc.strerror})",
                         source=str(out)) from exc
    tracker = tracker or Tracker(targets, ontology, fixed_frame)
    map_path = out / "map.json"
    write_json_atomic(map_path, tracker.map.to_dict())
    recorder, own_recorder = _open_recorder(record)
    n = errors = 0
    totals = []
    it = iter(source_iter)
    in_map = set()
    try:
        with open(out / "frames.jsonl", "w") as fh:
            while True:
                t_read = time.perf_counter()
                try:
                    frame = next(it)
                except StopIteration:
                    break
                except BpcspError as exc:
                    # the source itself failed (a truncated bag): one error line, the
                    # outputs so far stay
                    fh.write(_line({"stamp": None, "image": None,
                                    "error": str(exc).splitlines()[0]}))
                    fh.flush()
                    errors += 1
                    break
                read_ms = (time.perf_counter() - t_read) * 1e3
                n += 1
                name = getattr(frame, "name", None)
                stamp = float(frame.stamp) if frame.stamp is not None else None
                if stamp is not None and not math.isfinite(stamp):
                    stamp = None       # a source's unusable stamp (its error says so): JSON null
                error = getattr(frame, "error", None)
                if error is None and (frame.image is None or frame.camera is None or
                                      frame.camera_in_fixed is None):
                    error = "frame without an image, a camera or a camera pose"
                result = None
                if error is None:
                    try:
                        result = tracker.update(frame.image, frame.camera,
                                                frame.camera_in_fixed, stamp, name)
                    except (BpcspError, ValueError) as exc:
                        error = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
                t_write = time.perf_counter()
                if error is not None:
                    errors += 1
                    fh.write(_line({"stamp": stamp, "image": name if name is not None
                                    else getattr(frame, "index", n - 1), "error": error}))
                    fh.flush()
                    if progress:
                        print(f"frame {n - 1}: error: {error}", file=sys.stderr)
                    continue
                rec = result.record()
                now = {t.id for t in tracker.map.mapped_objects} | \
                    {t.id for t in tracker.map.mapped_walls}
                if now != in_map or n % max(1, map_every) == 0:
                    write_json_atomic(map_path, tracker.map.to_dict())
                    in_map = now
                if recorder is not None:
                    _record_frame(recorder, tracker, frame, result)
                write_ms = (time.perf_counter() - t_write) * 1e3
                tm = dict(rec["timing_ms"])
                tm["read"] = round(read_ms, 3)
                tm["write"] = round(write_ms, 3)
                tm["total"] = round(tm.get("total", 0.0) + read_ms + write_ms, 3)
                rec["timing_ms"] = tm
                fh.write(_line(rec))
                fh.flush()
                totals.append(tm["total"])
                if progress:
                    print(f"frame {n - 1} ({stamp:.3f}): {len(rec['detections'])} detections, "
                          f"map {len(tracker.map.mapped_objects)} objects, "
                          f"{tm['total']:.1f} ms", file=sys.stderr)
    finally:
        write_json_atomic(map_path, tracker.map.to_dict())
        if recorder is not None and own_recorder:
            recorder.close()
        close = getattr(source_iter, "close", None)
        if callable(close):
            close()
    return {"frames": n, "errors": errors, "objects": len(tracker.map.mapped_objects),
            "walls": len(tracker.map.mapped_walls),
            "median_ms": float(np.median(totals)) if totals else None, "out": str(out)}
