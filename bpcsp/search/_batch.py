"""The batch runner: manifest lines in, one output record per line out, in order.

:class:`BatchDetector` primes once per distinct (camera_info, camera pose, target) and
reads each camera_info file once; :func:`run_batch` spreads chunks over a local process
pool or a Dask cluster and returns the lines in manifest order.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np

from ..constraints import load_ontology
from ..detectors import BATCH_METHODS, Detector
from ..errors import BpcspError, InputError
from ..geometry import Camera, Pose
from ..io import output_line, parse_camera_pose, read_camera_info, read_image
from ._hierarchical import search

__all__ = ["BatchDetector", "read_manifest", "run_batch"]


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
            if not isinstance(line, dict):
                raise InputError("expected a JSON object", field="manifest line")
            for k in ("image", "camera_info", "camera_pose"):
                if k not in line:
                    raise InputError("missing key", field=k)
            t0 = time.perf_counter()
            image = read_image(base_dir / line["image"])
            t_read = (time.perf_counter() - t0) * 1e3
            cam_in_base = parse_camera_pose(line["camera_pose"])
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

        camera = self._camera(camera_path)
        res = search(image, camera, cam_in_base, targets=("wall", target), params=self.params,
                     fraction=self.fraction, ontology=self.ontology, fallback=self.fallback)
        result = res.results[target]
        timing = {"read": t_read, "wall": res.times_ms.get("wall", 0.0),
                  "prime": res.times_ms.get(target, 0.0) - sum(result.times_ms.values())}
        rec = res.output_line(name, target, timing=timing)
        rec["backprojections"] = res.backprojections[target]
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
