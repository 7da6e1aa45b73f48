"""Detectors behind the CLI: one image (:class:`Detector`) or a manifest (:class:`BatchDetector`).

A detector binds a target (model + constraints), a camera and a camera pose; it primes
once and senses many images.  Batch mode primes once per distinct camera pose and
target and reads each camera_info file once.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .baseline import BaselineParams, detect_baseline
from .constraints import thesis_outlet_constraints
from .engine import SenseParams, prime, sense, thesis_pose_samples
from .errors import BpcspError, InputError
from .geometry import CAMERA_OPTICAL_IN_LINK, Camera, Pose, PoseArray
from .io import read_camera_info, read_image, to_gray
from .model import ObjectModel

__all__ = ["Target", "get_target", "Detector", "BatchDetector", "METHODS",
           "parse_camera_pose", "output_line", "read_manifest", "run_batch"]

#: Detection methods.
#:  priming         back-projective priming on the ontology's pose space (the sampler)
#:  priming-thesis  the thesis taken literally: the hard-coded 110-pose disc, free
#:                  solvePnP on the fit, the fixed roll/pitch/height check after
#:                  clustering, no refinement (DESIGN.md 8)
#:  baseline        the bottom-up quadrilateral detector (thesis 5.6)
#:  priming+wall    hierarchical: detect the wall, bind it, prime the target on the
#:                  collapsed pose space (bpcsp.search); batch mode only reports the
#:                  target's detections
METHODS = ("priming", "priming-thesis", "baseline")
BATCH_METHODS = METHODS + ("priming+wall",)
INCH = 0.0254


@dataclass(frozen=True)
class Target:
    """What to look for: an ontology entity and its model."""

    entity: str
    model: ObjectModel
    kind: object = None


_ONTOLOGY_CACHE: dict = {}


def load_ontology(*names):
    """The merged ontology of ``names`` (bundled names or paths), cached per process."""
    from .constraints import Ontology

    key = tuple(str(n) for n in names) or ("residential",)
    if key not in _ONTOLOGY_CACHE:
        _ONTOLOGY_CACHE[key] = Ontology.load(*key)
    return _ONTOLOGY_CACHE[key]


def get_target(name, ontology=None) -> Target:
    if isinstance(name, Target):
        return name
    onto = ontology or load_ontology()
    if name not in onto or onto[name].model_name is None:
        raise InputError(f"unknown target {name!r}; known targets: {', '.join(onto.targets())}",
                         field="target")
    kind = onto[name]
    return Target(name, kind.model(), kind)


def parse_camera_pose(data, *, frame: str = "camera_optical_frame", source: str | None = None
                      ) -> Pose:
    """Pose of camera_optical_frame in base_link from "x y z qx qy qz qw", a list, or
    a manifest mapping ``{"parent", "child", "xyz", "quat_xyzw"}``.

    A ``camera_link`` pose is converted with the REP 103 link -> optical rotation.
    """
    from .io._manifest import camera_pose_values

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


class Detector:
    """Find one target in images of one camera at one pose.

    Parameters
    ----------
    target : str or Target
        An ontology entity with a model (``outlet``, ``light_switch``, ...).
    camera : Camera
    camera_in_base : Pose
        Pose of camera_optical_frame in base_link.
    method : {"priming", "priming-thesis", "baseline"}
    scene : SceneGraph, optional
        The live constraints (bound walls); a fresh one from the ontology by default.
    samples : PoseArray, optional
        Override the pose-space samples (base_link).
    params : SenseParams or BaselineParams, optional
    fraction : float
        Sampler density: neighbouring back-projections this fraction of the wave-1
        tolerances apart (DESIGN.md 5).
    """

    def __init__(self, target, camera: Camera, camera_in_base: Pose, *, method: str = "priming",
                 scene=None, samples: PoseArray | None = None, params=None, validator=None,
                 ontology=None, fraction: float = 0.5):
        if method not in METHODS:
            raise InputError(f"unknown method {method!r}; expected one of {', '.join(METHODS)}",
                             field="method")
        from .constraints import SceneGraph

        self.ontology = ontology or load_ontology()
        self.target = get_target(target, self.ontology)
        self.camera = camera
        self.camera_in_base = camera_in_base
        self.method = method
        self.scene = scene or SceneGraph(self.ontology, camera, camera_in_base)
        self.fraction = fraction
        self.pose_space = self.scene.pose_space(self.target.entity)
        if validator is not None:
            self.validator = validator
        elif method == "priming-thesis":
            h = self.target.kind.relation("height_above") if self.target.kind else None
            self.validator = thesis_outlet_constraints(*((h.value, h.tolerance) if h else ()))
        else:
            self.validator = self.pose_space
        if params is None:
            if method == "baseline":
                params = BaselineParams()
            elif method == "priming-thesis":
                params = SenseParams(pose_method="pnp", validate_before_clustering=False,
                                     refine=False)
            else:
                params = SenseParams()
        self.params = params
        self._samples = samples
        self.primed = None
        self.prime_ms = 0.0

    def samples(self) -> PoseArray:
        if self._samples is not None:
            return self._samples
        if self.method == "priming-thesis":
            h = self.target.kind.relation("height_above") if self.target.kind else None
            return thesis_pose_samples(self.camera_in_base,
                                       height=h.value if h else 12 * INCH)
        return self.pose_space.sample(fraction=self.fraction)

    def prime(self):
        t = time.perf_counter()
        self.primed = prime(self.target.model, self.camera, self.camera_in_base,
                            self.samples())
        self.prime_ms = (time.perf_counter() - t) * 1e3
        return self.primed

    def detect(self, image):
        """Detections in ``image`` (a :class:`~bpcsp.engine.SenseResult`).

        An empty pose space (the camera cannot see where the target may be) gives an
        empty result whose ``counts["empty_pose_space"]`` holds the reason.
        """
        gray = to_gray(image)
        if gray.shape[::-1] != (self.camera.width, self.camera.height):
            raise InputError(f"image is {gray.shape[1]}x{gray.shape[0]} but the camera file "
                             f"says {self.camera.width}x{self.camera.height}", field="image")
        if self.method == "baseline":
            return detect_baseline(gray, self.target.model, self.camera, self.camera_in_base,
                                   validator=self.validator, params=self.params,
                                   entity=self.target.entity)
        if self.primed is None:
            self.prime()
        result = sense(gray, self.primed, params=self.params, validator=self.validator,
                       entity=self.target.entity)
        if self.pose_space.empty:
            result.counts["empty_pose_space"] = self.pose_space.reason
        return result


def output_line(image_name: str, result, *, timing: dict | None = None) -> dict:
    """A detect/batch output record (DESIGN.md section 6)."""
    t = dict(result.times_ms)
    if timing:
        t.update(timing)
    t["total"] = sum(v for k, v in t.items() if k != "total")
    return {"image": image_name, "detections": [d.to_dict() for d in result.detections],
            "timing_ms": {k: round(float(v), 3) for k, v in t.items()}}


class BatchDetector:
    """Runs manifest lines; primes once per distinct (camera_info, camera pose, target).

    ``process(line, base_dir)`` returns the output line; a bad line gives a line with an
    ``"error"`` field instead of raising.
    """

    def __init__(self, method: str = "priming", *, params=None, samples_fn=None,
                 fraction: float = 0.5, ontology=None, fallback: str = "no-wall"):
        if method not in BATCH_METHODS:
            raise InputError(f"unknown method {method!r}; expected one of "
                             f"{', '.join(BATCH_METHODS)}", field="method")
        self.method = method
        self.params = params
        self.samples_fn = samples_fn
        self.fraction = fraction
        self.ontology = ontology
        self.fallback = fallback          # priming+wall: see bpcsp.search.search
        self._cameras: dict[str, Camera] = {}
        self._detectors: dict[tuple, Detector] = {}

    def _camera(self, path: Path) -> Camera:
        key = str(path)
        if key not in self._cameras:
            self._cameras[key] = read_camera_info(path)
        return self._cameras[key]

    def detector_for(self, camera_path: Path, camera_in_base: Pose, target: str) -> Detector:
        key = (str(camera_path), tuple(np.round(camera_in_base.xyz, 9)),
               tuple(np.round(camera_in_base.quat_xyzw, 9)), target)
        det = self._detectors.get(key)
        if det is None:
            camera = self._camera(camera_path)
            samples = self.samples_fn(camera, camera_in_base, target) if self.samples_fn else None
            det = Detector(target, camera, camera_in_base, method=self.method,
                           params=self.params, samples=samples, fraction=self.fraction,
                           ontology=self.ontology)
            self._detectors[key] = det
        return det

    def process(self, line: dict, base_dir: Path | str = ".") -> dict:
        base_dir = Path(base_dir)
        name = line.get("image") if isinstance(line, dict) else None
        try:
            from .io._manifest import check_manifest_line

            check_manifest_line(line)
            cam_in_base = parse_camera_pose(line["camera_pose"])
            camera = self._camera(base_dir / line["camera_info"])
            t0 = time.perf_counter()
            # the header is checked against the camera's size before decoding
            image = read_image(base_dir / line["image"], size=(camera.width, camera.height))
            t_read = (time.perf_counter() - t0) * 1e3
            target = line.get("target", "outlet")
            if self.method == "priming+wall":
                return self._search(name, image, base_dir / line["camera_info"], cam_in_base,
                                    target, t_read)
            det = self.detector_for(base_dir / line["camera_info"], cam_in_base, target)
            t1 = time.perf_counter()
            primed_now = det.primed is None and det.method == "priming"
            if primed_now:
                det.prime()
            t_prime = (time.perf_counter() - t1) * 1e3 if primed_now else 0.0
            result = det.detect(image)
            rec = output_line(name, result, timing={"read": t_read, "prime": t_prime})
            if det.primed is not None:
                rec["backprojections"] = len(det.primed)
            return rec
        except (BpcspError, ValueError, OSError) as exc:
            return {"image": name, "error": str(exc)}


    def _search(self, name, image, camera_path, cam_in_base, target, t_read):
        from .search import search

        camera = self._camera(camera_path)
        res = search(image, camera, cam_in_base, targets=("wall", target), params=self.params,
                     fraction=self.fraction, ontology=self.ontology, fallback=self.fallback)
        result = res.results[target]
        timing = {"read": t_read, "wall": res.times_ms.get("wall", 0.0),
                  "prime": res.times_ms.get(target, 0.0) - sum(result.times_ms.values())}
        rec = output_line(name, result, timing=timing)
        rec["backprojections"] = res.backprojections[target]
        rec["wall_found"] = bool(res.wall)
        return rec


def read_manifest(path) -> list:
    """Lines of a manifest JSONL file; a line that is not JSON becomes an error marker."""
    out = []
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise InputError(f"cannot read manifest ({exc.strerror})", source=str(path)) from exc
    for n, raw in enumerate(text.splitlines(), 1):
        if not raw.strip():
            continue
        try:
            out.append(json.loads(raw))
        except json.JSONDecodeError as exc:
            out.append({"_error": f"{path}:{n}: not valid JSON ({exc.msg})"})
    return out


_WORKER_DETECTORS: dict = {}


def _process_chunk(method: str, base_dir: str, lines: list, timing: bool,
                   ontology: tuple = (), fallback: str = "no-wall") -> list:
    """Worker entry point: one BatchDetector per process and method (primes reused)."""
    import cv2

    cv2.setNumThreads(1)      # one process per core: OpenCV threads would only compete
    det = _WORKER_DETECTORS.get((method, ontology, fallback))
    if det is None:
        det = _WORKER_DETECTORS[(method, ontology, fallback)] = BatchDetector(
            method=method, ontology=load_ontology("residential", *ontology) if ontology
            else None, fallback=fallback)
    out = []
    for line in lines:
        rec = ({"image": None, "error": line["_error"]} if "_error" in line
               else det.process(line, Path(base_dir)))
        if not timing:
            rec.pop("timing_ms", None)
        out.append(rec)
    return out


def run_batch(lines: list, base_dir, *, method: str = "priming", jobs: int = 1,
              scheduler: str | None = None, chunk: int = 8, timing: bool = True,
              ontology: tuple = (), fallback: str = "no-wall"):
    """Process manifest lines in order, yielding one output record per line.

    ``jobs > 1`` runs chunks on a local process pool; ``scheduler`` ("tcp://host:port"
    or a ``dask.distributed.Client``) runs them on a Dask cluster.  Results come back
    in manifest order and equal a single process's (timing aside; ``timing=False``
    drops ``timing_ms`` for byte-identical files).
    """
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise InputError(f"expected a positive integer, got {jobs!r}", field="jobs")
    chunks = [lines[i:i + chunk] for i in range(0, len(lines), chunk)]
    base = str(Path(base_dir))
    if scheduler is not None:
        try:
            from dask.distributed import Client
        except ImportError as exc:
            raise InputError("--scheduler needs dask.distributed: pip install "
                             "'bpcsp[dask]'", field="scheduler") from exc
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
        for c in chunks:
            yield from _process_chunk(method, base, c, timing, ontology, fallback)
        return
    import concurrent.futures as cf
    import multiprocessing

    with cf.ProcessPoolExecutor(jobs, mp_context=multiprocessing.get_context("spawn")) as pool:
        for recs in pool.map(_process_chunk, [method] * len(chunks), [base] * len(chunks),
                             chunks, [timing] * len(chunks), [ontology] * len(chunks),
                             [fallback] * len(chunks)):
            yield from recs
