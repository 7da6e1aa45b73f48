"""The batch runner: manifest lines in, one output record per line out, in order.

:class:`BatchDetector` primes once per distinct (camera, camera pose, target) -- a small
LRU cache keyed on the rounded pose (:func:`pose_key`) -- and reads each camera_info
file once; :func:`run_batch` spreads chunks over a local process
pool or a Dask cluster and returns the lines in manifest order.
"""

from __future__ import annotations

import time
from collections import OrderedDict
from pathlib import Path

import numpy as np

from ..constraints import load_ontology
from ..detectors import BATCH_METHODS, Detector
from ..errors import BpcspError, InputError
from ..geometry import Camera, Pose
from .._lifeline import die_with_parent
from ..io import (ManifestError, check_manifest_line, output_line, parse_camera_pose,
                  read_camera_info, read_image, read_manifest)

__all__ = ["BatchDetector", "read_manifest", "run_batch", "POSE_REUSE_M", "POSE_REUSE_QUAT",
           "DETECTOR_CACHE_SIZE", "pose_key", "camera_key", "snapped_pose"]

#: Camera poses whose positions round alike at this step (metres) and whose quaternions
#: round alike at POSE_REUSE_QUAT share one primed Detector (pose space, back-projections).
POSE_REUSE_M = 1e-4
POSE_REUSE_QUAT = 1e-5
#: Detectors kept per BatchDetector (least recently used dropped first): a batch from a
#: few tripods or a robot that stops at a few places reuses them; a moving robot's
#: stream does not pile up one primed unbound space (2700 back-projections) per frame.
DETECTOR_CACHE_SIZE = 16


def camera_key(camera: Camera) -> tuple:
    """What makes two camera_info files the same camera for detection: size, the
    distortion model and every matrix, exactly (the camera_name aside) -- a manifest
    whose every frame names its own copy of one camera_info still shares Detectors."""
    arr = lambda a: None if a is None else np.asarray(a, float).tobytes()  # noqa: E731
    return (int(camera.width), int(camera.height), str(camera.distortion_model),
            arr(camera.K), arr(camera.dist), arr(camera.rectification), arr(camera.projection))


def pose_key(camera_in_base: Pose) -> tuple:
    """The rounded pose two frames share a Detector by: position on a POSE_REUSE_M grid,
    the quaternion (sign fixed, w >= 0) on a POSE_REUSE_QUAT grid -- at most 0.05 mm and
    about 0.001 degrees apart, far below the 2 cm / 2 degree accuracy scale."""
    q = camera_in_base.quat_xyzw * np.sign(camera_in_base.quat_xyzw[3] or 1.0)
    return (tuple(np.round(camera_in_base.xyz / POSE_REUSE_M).astype(int).tolist()),
            tuple(np.round(q / POSE_REUSE_QUAT).astype(int).tolist()))


def snapped_pose(camera_in_base: Pose) -> Pose:
    """A fixed representative of ``camera_in_base``'s :func:`pose_key` cell -- its grid
    point, the quaternion normalised -- the pose every frame of the cell is detected
    with, whichever of them primed its Detector (so a record does not depend on which
    line came first, nor on how lines are split over processes).  It lies within
    0.05 mm per axis (0.09 mm) and about 0.001 degrees of every pose of the cell; it is
    not always in the cell itself (normalising moves it), and nothing needs it to be."""
    k_xyz, k_q = pose_key(camera_in_base)
    q = np.asarray(k_q, float) * POSE_REUSE_QUAT
    return Pose(np.asarray(k_xyz, float) * POSE_REUSE_M, q / np.linalg.norm(q))


#: methods that read the gray frame only (the unbound searches and the baseline)
_GRAY_METHODS = ("priming", "priming-thesis", "baseline")


class BatchDetector:
    """Runs manifest lines; primes once per distinct (camera_info, camera pose, target).

    ``process(line, base_dir)`` returns the output line; a bad line gives a line with an
    ``"error"`` field instead of raising.
    """

    def __init__(self, method: str | None = None, *, params=None, samples_fn=None,
                 fraction: float = 0.5, ontology=None, fallback: str = "own-wall"):
        # None: each target's default method (bpcsp.detectors.default_method)
        if method is not None and method not in BATCH_METHODS:
            raise InputError(f"unknown method {method!r}; expected one of "
                             f"{', '.join(BATCH_METHODS)}", field="method")
        self.method = method
        self.params = params
        self.samples_fn = samples_fn
        self.fraction = fraction
        self.ontology = ontology
        self.fallback = fallback          # priming+wall: see bpcsp.detectors.Detector
        self._cameras: dict[str, Camera] = {}
        self._detectors: OrderedDict[tuple, Detector] = OrderedDict()
        self.cache_size = DETECTOR_CACHE_SIZE
        #: Detector cache hits and misses (a miss builds a Detector)
        self.reused = self.built = 0

    def _camera(self, path: Path) -> Camera:
        key = str(path)
        if key not in self._cameras:
            self._cameras[key] = read_camera_info(path)
        return self._cameras[key]

    def detector_for(self, camera_path: Path, camera_in_base: Pose, target: str) -> Detector:
        """The Detector of this camera, camera pose and target (primed once, reused by
        every line with the same ones).

        Cameras equal under :func:`camera_key` and poses equal under :func:`pose_key` (a
        robot standing still, a batch from one tripod) share it; the last
        :data:`DETECTOR_CACHE_SIZE` distinct ones are kept.  It is primed at, and every
        line of the cell detected with, the cell's representative pose
        (:func:`snapped_pose`, within 0.09 mm and about 0.001 degrees of the line's own
        pose)."""
        camera = self._camera(camera_path)
        key = camera_key(camera) + pose_key(camera_in_base) + (target,)
        det = self._detectors.get(key)
        if det is not None:
            self._detectors.move_to_end(key)
            self.reused += 1
            return det
        camera_in_base = snapped_pose(camera_in_base)
        samples = self.samples_fn(camera, camera_in_base, target) if self.samples_fn else None
        det = Detector(target, camera, camera_in_base, method=self.method,
                       params=self.params, samples=samples, fraction=self.fraction,
                       ontology=self.ontology, fallback=self.fallback)
        self._detectors[key] = det
        self.built += 1
        while len(self._detectors) > max(1, int(self.cache_size)):
            self._detectors.popitem(last=False)
        return det

    def process(self, line: dict, base_dir: Path | str = ".") -> dict:
        base_dir = Path(base_dir)
        name = line.get("image") if isinstance(line, dict) else None
        name = name if isinstance(name, str) else None
        try:
            check_manifest_line(line)
            cam_in_base = parse_camera_pose(line["camera_pose"])
            camera = self._camera(base_dir / line["camera_info"])
            t0 = time.perf_counter()
            # the header is checked against the camera's size before decoding; in colour
            # for the wall-first search (the wall detector reads chroma), gray (a JPEG's
            # luma only) for the methods that read gray alone
            image = read_image(base_dir / line["image"], size=(camera.width, camera.height),
                               gray=self.method in _GRAY_METHODS)
            timing = {"read": (time.perf_counter() - t0) * 1e3}
            det = self.detector_for(base_dir / line["camera_info"], cam_in_base,
                                    line.get("target", "outlet"))
            if det.method in ("priming", "priming-thesis"):
                t1 = time.perf_counter()
                primed_now = det.primed is None and det.method == "priming"
                if primed_now:
                    det.prime()
                timing["prime"] = (time.perf_counter() - t1) * 1e3 if primed_now else 0.0
            result = det.detect(image)
            rec = output_line(name, result, timing=timing)
            if det.method == "priming+wall":
                rec["backprojections"] = int(result.counts.get("backprojections", 0)
                                             + result.counts.get("backprojections_on_wall", 0)
                                             * bool(result.counts.get("fallback")))
            elif det.primed is not None:
                rec["backprojections"] = len(det.primed)
            return rec
        except (BpcspError, ValueError, OSError) as exc:
            return {"image": name, "error": str(exc)}
        except MemoryError:
            return {"image": name, "error": "out of memory"}
        except Exception as exc:          # a bug must not lose the batch: record it, go on
            return {"image": name, "error": f"internal error ({type(exc).__name__}: "
                                            f"{str(exc).splitlines()[0] if str(exc) else ''})"}


_WORKER_DETECTORS: dict = {}


def _run_line(det: "BatchDetector", line, base_dir: Path, timing: bool) -> dict:
    if isinstance(line, ManifestError):
        rec = dict(line)
    elif isinstance(line, dict) and "_error" in line:          # older callers' marker
        rec = {"image": line.get("image"), "error": line["_error"]}
    else:
        rec = det.process(line, base_dir)
    if not timing:
        rec.pop("timing_ms", None)
    return rec


def _worker_detector(method: str, ontology: tuple, fallback: str) -> "BatchDetector":
    det = _WORKER_DETECTORS.get((method, ontology, fallback))
    if det is None:
        det = _WORKER_DETECTORS[(method, ontology, fallback)] = BatchDetector(
            method=method, ontology=load_ontology("residential", *ontology) if ontology
            else None, fallback=fallback)
    return det


def _process_chunk(method: str, base_dir: str, lines: list, timing: bool,
                   ontology: tuple = (), fallback: str = "own-wall") -> list:
    """Worker entry point: one BatchDetector per process and method (primes reused)."""
    import cv2

    from .._malloc import keep_freed_memory

    cv2.setNumThreads(1)      # one process per core: OpenCV threads would only compete
    keep_freed_memory()       # as the command line's own process (bpcsp._malloc)
    det = _worker_detector(method, ontology, fallback)
    return [_run_line(det, line, Path(base_dir), timing) for line in lines]


def _chunks(lines, size: int):
    buf = []
    for line in lines:
        buf.append(line)
        if len(buf) >= size:
            yield buf
            buf = []
    if buf:
        yield buf


def run_batch(lines, base_dir, *, method: str | None = None, jobs: int = 1,
              scheduler: str | None = None, chunk: int = 1, timing: bool = True,
              ontology: tuple = (), fallback: str = "own-wall"):
    """Process manifest lines in order, yielding one output record per line.

    ``lines`` is any iterable (read lazily: a few chunks ahead of the output).
    ``jobs > 1`` runs chunks of ``chunk`` lines on a local process pool whose workers
    die with this process; ``scheduler`` ("tcp://host:port" or a
    ``dask.distributed.Client``) runs them on a Dask cluster.  Results come back in
    manifest order, each as soon as it and all before it are done, and equal a single
    process's (timing aside; ``timing=False`` drops ``timing_ms`` for byte-identical
    files).  Closing the generator stops the workers.
    """
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise InputError(f"expected a positive integer, got {jobs!r}", field="jobs")
    if isinstance(chunk, bool) or not isinstance(chunk, int) or chunk < 1:
        raise InputError(f"expected a positive integer, got {chunk!r}", field="chunk")
    base = str(Path(base_dir))
    if scheduler is not None:
        try:
            from dask.distributed import Client
        except ImportError as exc:
            raise InputError("--scheduler needs dask.distributed: pip install "
                             "'bpcsp[dask]'", field="scheduler") from exc
        chunks = list(_chunks(lines, chunk))
        client = scheduler if isinstance(scheduler, Client) else Client(scheduler)
        try:
            futures = client.map(_process_chunk, [method] * len(chunks), [base] * len(chunks),
                                 chunks, [timing] * len(chunks), [ontology] * len(chunks),
                                 [fallback] * len(chunks), pure=False)
            for fut in futures:
                yield from fut.result()
        finally:
            if client is not scheduler:
                client.close()
        return
    if jobs == 1:
        import cv2

        cv2.setNumThreads(1)              # as in a worker: the same numbers either way
        det = None
        for line in lines:                 # one line at a time: each record as it is done
            if det is None:
                det = _worker_detector(method, ontology, fallback)
            yield _run_line(det, line, Path(base), timing)
        return
    import collections
    import concurrent.futures as cf
    import multiprocessing
    import os

    pool = cf.ProcessPoolExecutor(jobs, mp_context=multiprocessing.get_context("spawn"),
                                  initializer=die_with_parent, initargs=(os.getpid(),))
    pending: collections.deque = collections.deque()
    try:
        it = _chunks(lines, chunk)
        for c in it:
            pending.append(pool.submit(_process_chunk, method, base, c, timing, ontology,
                                       fallback))
            if len(pending) >= 2 * jobs:   # a bounded window: the manifest is read lazily
                yield from pending.popleft().result()
        while pending:
            yield from pending.popleft().result()
    finally:
        if pending:                        # stopped early (closed, SIGTERM, an error)
            for f in pending:
                f.cancel()
            for p in list(getattr(pool, "_processes", {}).values()):
                p.kill()
        pool.shutdown(wait=True, cancel_futures=True)
