"""The thesis experiment end to end: synthesize the data set, detect, score, report.

Layout of an experiment folder ``out_dir``::

    out_dir/
      .lock                      exclusive lock of the running experiment (flock)
      run.json                   parameters; a later run must match them to resume
      <method>/detections.jsonl  one line per image, appended as images finish
      tables.md  tables.json     tables 6.1-6.7 and extras, ours beside the thesis
      tp_rates.png  errors.png   plots

The data set is cached beside it, in ``out_dir/../data-seed<seed>`` (full) or
``out_dir/../data-seed<seed>-quick``, so runs with the same seed share the images.
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import hashlib
import json
import multiprocessing
import os
import pickle
import re
from collections import deque
from collections.abc import Callable, Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

from ..errors import BpcspError, InputError
from ..io import read_manifest
from ..synth.protocol import (THESIS_ANGLES_DEG, THESIS_DISTANCES_M, THESIS_REPEATS,
                              THESIS_SCENARIOS)
from ._plots import plot_errors, plot_tp_rates
from ._scoring import MANIFEST_KEYS, evaluate_run
from ._tables import tables as make_tables
from ._tables import to_json, to_markdown

__all__ = ["run_experiment", "ExperimentError", "default_data_dir", "dataset_fingerprint",
           "THESIS_SCENARIOS", "THESIS_ANGLES_DEG", "THESIS_DISTANCES_M", "THESIS_REPEATS"]


_RUN_JSON = "run.json"
_DETECTIONS = "detections.jsonl"
_METHOD_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.+-]*$")


class ExperimentError(BpcspError, RuntimeError):
    """An experiment cannot start or resume (folder in use, or holding another run)."""


# --------------------------------------------------------------------------- helpers


def default_data_dir(out_dir: str | Path, *, seed: int = 0, quick: bool = False,
                     scenarios: Sequence[str] | None = None, lens: str = "default") -> Path:
    """Where :func:`run_experiment` caches the synthetic data set by default:
    ``<parent of out_dir>/data-seed<seed>[-quick][-scenarios][-lens-<lens>]``."""
    extra = ""
    if scenarios is not None and tuple(scenarios) != THESIS_SCENARIOS:
        extra = "-" + "+".join(scenarios)
    if lens != "default":
        extra += f"-lens-{lens}"
    return Path(out_dir).resolve().parent / (f"data-seed{seed}" + ("-quick" if quick else "")
                                             + extra)


@contextlib.contextmanager
def _file_lock(path: Path, *, blocking: bool, what: str) -> Iterator[None]:
    """Hold an exclusive ``flock`` on ``path`` for the duration of the block."""
    import fcntl  # POSIX only

    fh = open(path, "a+", encoding="utf-8")  # noqa: SIM115 - held for the block
    try:
        try:
            fcntl.flock(fh.fileno(), fcntl.LOCK_EX | (0 if blocking else fcntl.LOCK_NB))
        except BlockingIOError:
            fh.seek(0)
            holder = fh.read().strip()
            raise ExperimentError(
                f"{what} is in use by another run (lock {path} held"
                + (f" by process {holder}" if holder else "") + "); wait for it to finish "
                "or choose another --out") from None
        fh.seek(0)
        fh.truncate()
        fh.write(f"{os.getpid()}\n")
        fh.flush()
        yield
    finally:
        fh.close()


def dataset_fingerprint(manifest_path: str | Path,
                        manifest: Sequence[Mapping[str, Any]] | None = None) -> str:
    """SHA-256 over the manifest and every file it references (image, camera_info,
    ground truth), as ``"sha256:<hex>"``."""
    manifest_path = Path(manifest_path)
    if manifest is None:
        manifest = read_manifest(manifest_path, strict=True, require=MANIFEST_KEYS)
    h = hashlib.sha256()
    h.update(manifest_path.read_bytes())
    base = manifest_path.parent
    for line in manifest:
        for key in ("image", "camera_info", "ground_truth"):
            rel = line.get(key)
            if not isinstance(rel, str):
                continue
            path = base / rel
            try:
                data = path.read_bytes()
            except OSError as exc:
                raise InputError(f"cannot read {key} of image {line['image']!r} ({exc.strerror})",
                                 source=str(path)) from None
            h.update(f"\0{key}\0{rel}\0{len(data)}\0".encode())
            h.update(data)
    return "sha256:" + h.hexdigest()


def _json_default(obj: Any) -> Any:
    if hasattr(obj, "tolist"):  # numpy arrays and scalars
        return obj.tolist()
    if isinstance(obj, Path):
        return str(obj)
    raise TypeError(f"{type(obj).__name__} is not JSON serialisable")


def _detect_line(detector: Any, line: Mapping[str, Any], base_dir: Path) -> str:
    """Run a detector on one manifest line; the output JSONL line (with newline)."""
    out = detector.process(dict(line), base_dir)
    if not isinstance(out, Mapping):
        raise ExperimentError(f"detector returned {type(out).__name__}, expected a dict, "
                              f"for image {line['image']!r}")
    if "detections" not in out and out.get("error") is None:
        raise ExperimentError(f"detector output for image {line['image']!r} has neither "
                              "'detections' nor 'error'")
    record = {"image": line["image"], **{k: v for k, v in out.items() if k != "image"}}
    return json.dumps(record, default=_json_default) + "\n"


def _default_detector_factory(method: str) -> Any:
    from ..search import BatchDetector  # imported only when used

    return BatchDetector(method=method)


_WORKER: dict[str, Any] = {"factory": None, "detectors": {}}


def _init_worker(factory: Callable[[str], Any]) -> None:
    import cv2

    # one process per core: OpenCV's own threads would only compete with the others
    cv2.setNumThreads(1)
    _WORKER["factory"] = factory
    _WORKER["detectors"] = {}


def _worker_detect(method: str, line: Mapping[str, Any], base_dir: Path) -> str:
    detectors = _WORKER["detectors"]
    if method not in detectors:
        detectors[method] = _WORKER["factory"](method)
    return _detect_line(detectors[method], line, base_dir)


def _resume_state(path: Path, images: set[str]) -> set[str]:
    """Images already in a detections file; drops a trailing partial line (a killed write)."""
    if not path.exists():
        return set()
    data = path.read_bytes()
    if data and not data.endswith(b"\n"):
        keep = data[: data.rfind(b"\n") + 1]
        with path.open("r+b") as fh:
            fh.truncate(len(keep))
        data = keep
    done: set[str] = set()
    for n, text in enumerate(data.decode("utf-8").splitlines(), start=1):
        if not text.strip():
            continue
        try:
            obj = json.loads(text)
        except json.JSONDecodeError:
            raise ExperimentError(f"{path}: line {n} is not valid JSON; the file is damaged "
                                  "(delete it to redo this method)") from None
        image = obj.get("image") if isinstance(obj, dict) else None
        if image not in images:
            raise ExperimentError(f"{path}: line {n} is for image {image!r}, which is not in "
                                  "this data set; choose another --out")
        if image in done:
            raise ExperimentError(f"{path}: image {image!r} appears twice (line {n}); the file "
                                  "is damaged (delete it to redo this method)")
        done.add(image)
    return done


def _params_text(p: Mapping[str, Any]) -> str:
    return ", ".join(f"{k}={p.get(k)!r}" for k in ("methods", "quick", "seed", "scenarios", "lens",
                                                  "dataset") if k in p)


def _check_same_run(previous: Mapping[str, Any], params: Mapping[str, Any], out_dir: Path,
                    keys: Sequence[str]) -> None:
    old = previous.get("params", {})
    differ = [k for k in keys if old.get(k) != params.get(k)]
    if differ:
        raise ExperimentError(
            f"{out_dir} holds a different run: it differs in {', '.join(differ)} "
            f"({_RUN_JSON}: {_params_text(old)}; this run: "
            f"{_params_text({k: params.get(k) for k in keys if k in params or k in old})}); "
            "results of two runs must not mix: "
            "choose another --out (or delete the folder to start over)")


def _write_json_atomic(path: Path, obj: Any) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(obj, indent=2) + "\n", encoding="utf-8")
    os.replace(tmp, path)


def _manifest_from(result: Any, data_dir: Path) -> Path:
    if result is None:
        return data_dir / "manifest.jsonl"
    result = Path(result)
    return result / "manifest.jsonl" if result.is_dir() else result


# --------------------------------------------------------------------------- the experiment


def run_experiment(*, out_dir: str | Path, methods: Sequence[str] = ("priming", "baseline"),
                   quick: bool = False, jobs: int = 1, seed: int = 0,
                   data_dir: str | Path | None = None,
                   detector_factory: Callable[[str], Any] | None = None, progress: bool = True,
                   synthesize: Callable[..., Any] | None = None,
                   scenarios: Sequence[str] | None = None,
                   scheduler: Any = None, lens: str = "default") -> dict[str, Any]:
    """Run the thesis experiment (chapter 5) and write its tables and plots.

    ``scheduler`` (an address or a ``dask.distributed.Client``) runs the detections on
    a Dask cluster instead of local processes; results are still written in order.

    ``scenarios`` selects other scenario families than the thesis's five (e.g.
    ``("switch",)``, the light-switch family), and ``lens`` another camera
    (``"wide"``: f = 470 px, k1 = -0.1); each gets its own data folder.

    Parameters
    ----------
    out_dir : path, keyword-only
        Experiment folder (created). See the module docstring for its layout.
    methods : sequence of str
        Detector methods, each a folder name (e.g. ``"priming"``, ``"baseline"``).
    quick : bool
        One image per position (60 images) instead of ten (600 images).
    jobs : int
        Worker processes; results are written in manifest order whatever ``jobs`` is,
        so the output equals that of ``jobs=1``.
    seed : int
        Seed of the synthetic data set.
    data_dir : path, optional
        Data set folder; default :func:`default_data_dir` (beside ``out_dir``).
    detector_factory : callable, optional
        ``factory(method) -> detector`` with ``detector.process(line, base_dir) -> dict``
        (one detection output line). Default: ``bpcsp.search.BatchDetector(method=m)``.
        With ``jobs > 1`` it must be picklable (a module-level function or class).
    progress : bool
        Show tqdm progress bars.
    synthesize : callable, optional
        Replaces ``bpcsp.synth.write_dataset`` (same signature); returns the manifest
        path or its folder.

    Returns
    -------
    dict
        The tables (:func:`tables`), plus ``"run"``: the run parameters.

    Raises
    ------
    ExperimentError
        ``out_dir`` is in use by another process, or holds a run with other parameters
        (methods, quick, seed or data set).

    Notes
    -----
    1. Lock ``out_dir/.lock`` (exclusive ``flock``, not waiting).
    2. Check ``run.json`` against methods/quick/seed; synthesize (or reuse) the data
       set under a lock of its folder; check the data set's fingerprint; write
       ``run.json``.
    3. Per method, skip the images already in ``<method>/detections.jsonl`` and append
       one line per remaining image, flushed as it finishes, so a killed run resumes
       where it stopped. An exception from a detector stops the run (rerun to resume);
       a detector reports a per-image failure with an ``error`` line instead.
    4. Score every method (:func:`evaluate_run`), write ``tables.md``,
       ``tables.json``, ``tp_rates.png`` and ``errors.png``.

    References
    ----------
    Thesis 5.3-5.5 and chapter 6.
    """
    from tqdm import tqdm

    out_dir = Path(out_dir)
    methods = tuple(methods)
    if not methods:
        raise InputError("expected at least one method", field="methods")
    for m in methods:
        if not isinstance(m, str) or not _METHOD_NAME.match(m):
            raise InputError(f"method names must be simple folder names, got {m!r}", field="methods")
    if detector_factory is None:       # the bundled detectors: known names only (before
        from ..detectors import METHODS  # the data set is rendered, which takes minutes)

        unknown = [m for m in methods if m not in METHODS]
        if unknown:
            raise InputError(f"unknown method {unknown[0]!r}; expected one of "
                             f"{', '.join(METHODS)}", field="methods")
    if len(set(methods)) != len(methods):
        raise InputError(f"methods listed twice: {list(methods)}", field="methods")
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise InputError(f"expected a positive integer, got {jobs!r}", field="jobs")
    factory = detector_factory if detector_factory is not None else _default_detector_factory
    if jobs > 1:
        try:
            pickle.dumps(factory)
        except Exception as exc:  # pickling errors come in many types
            raise InputError(f"with jobs > 1 the detector factory must be picklable (a "
                             f"module-level function or class): {exc}", field="detector_factory") from None
    if synthesize is None:
        from bpcsp.synth import write_dataset as synthesize
    scenarios = tuple(scenarios) if scenarios is not None else THESIS_SCENARIOS
    data_dir = Path(data_dir) if data_dir is not None else default_data_dir(
        out_dir, seed=seed, quick=quick, scenarios=scenarios, lens=lens)

    out_dir.mkdir(parents=True, exist_ok=True)
    with _file_lock(out_dir / ".lock", blocking=False, what=str(out_dir)):
        params: dict[str, Any] = {"methods": list(methods), "quick": bool(quick), "seed": int(seed)}
        if scenarios != THESIS_SCENARIOS:
            params["scenarios"] = list(scenarios)
        if lens != "default":
            params["lens"] = lens
        run_path = out_dir / _RUN_JSON
        previous = None
        if run_path.exists():
            try:
                previous = json.loads(run_path.read_text(encoding="utf-8"))
            except json.JSONDecodeError:
                raise ExperimentError(f"{run_path} is damaged; choose another --out") from None
            _check_same_run(previous, params, out_dir,
                            ("methods", "quick", "seed", "scenarios", "lens"))
        elif any(out_dir.glob(f"*/{_DETECTIONS}")):
            raise ExperimentError(f"{out_dir} holds detections but no {_RUN_JSON}; it is not "
                                  "a folder of this run: choose another --out")

        # data set (shared between runs: synthesize under its own, waiting, lock)
        data_dir.mkdir(parents=True, exist_ok=True)
        with _file_lock(data_dir / ".lock", blocking=True, what=str(data_dir)):
            made = synthesize(data_dir, seed=int(seed), scenarios=scenarios,
                              angles=THESIS_ANGLES_DEG, distances=THESIS_DISTANCES_M,
                              per_position=1 if quick else THESIS_REPEATS, progress=progress,
                              **({"lens": lens} if lens != "default" else {}))
            manifest_path = _manifest_from(made, data_dir)
            manifest = read_manifest(manifest_path, strict=True, require=MANIFEST_KEYS)
            params["dataset"] = dataset_fingerprint(manifest_path, manifest)
        if previous is not None:
            _check_same_run(previous, params, out_dir, ("methods", "quick", "seed", "dataset"))
        info = {"params": params, "n_images": len(manifest), "data_dir": str(data_dir.resolve()),
                "manifest": str(manifest_path.resolve())}
        _write_json_atomic(run_path, info)

        # detection, resumable
        base_dir = manifest_path.parent
        images = {line["image"] for line in manifest}
        todo: list[tuple[str, dict[str, Any]]] = []
        n_done = 0
        done_by = {}
        for m in methods:
            (out_dir / m).mkdir(exist_ok=True)
            done_by[m] = _resume_state(out_dir / m / _DETECTIONS, images)
            n_done += len(done_by[m])
        # image by image, every method in turn: the machine's load drifts over a run,
        # and interleaving lets it weigh on every method alike (timing ratios between
        # methods are then measured under the same conditions); each method's file
        # still gets its images in manifest order
        for line in manifest:
            todo += [(m, line) for m in methods if line["image"] not in done_by[m]]

        with contextlib.ExitStack() as stack:
            files = {m: stack.enter_context((out_dir / m / _DETECTIONS).open("a", encoding="utf-8"))
                     for m in methods}
            bar = stack.enter_context(tqdm(total=n_done + len(todo), initial=n_done,
                                           disable=not progress, desc="detect", unit="img"))

            def write(method: str, text: str) -> None:
                files[method].write(text)
                files[method].flush()
                bar.set_postfix_str(method, refresh=False)
                bar.update(1)

            if scheduler is not None and todo:
                _run_dask(todo, factory, base_dir, scheduler, write)
            elif jobs == 1 or not todo:
                detectors: dict[str, Any] = {}
                for m, line in todo:
                    if m not in detectors:
                        detectors[m] = factory(m)
                    write(m, _detect_line(detectors[m], line, base_dir))
            else:
                _run_pool(todo, factory, base_dir, jobs, write)

        # evaluation and report
        results = {m: evaluate_run(manifest_path, out_dir / m / _DETECTIONS, method_name=m)
                   for m in methods}
        report = make_tables(results)
        report["run"] = {"methods": list(methods), "quick": bool(quick), "seed": int(seed),
                         "images": len(manifest), "dataset": params["dataset"][:19]}
        (out_dir / "tables.md").write_text(to_markdown(report), encoding="utf-8")
        (out_dir / "tables.json").write_text(to_json(report), encoding="utf-8")
        plot_tp_rates(report, out_dir / "tp_rates.png")
        plot_errors(results, out_dir / "errors.png")
        return report


def _dask_detect(factory: Callable[[str], Any], method: str, line: Mapping[str, Any],
                 base_dir: Path) -> str:
    if _WORKER["factory"] is not factory:
        _init_worker(factory)
    return _worker_detect(method, line, base_dir)


def _run_dask(todo, factory, base_dir: Path, scheduler: Any,
              write: Callable[[str, str], None]) -> None:
    """Detect on a Dask cluster; hand results to ``write`` in ``todo`` order."""
    try:
        from dask.distributed import Client
    except ImportError as exc:
        raise InputError("--scheduler needs dask.distributed: pip install 'bpcsp[dask]'",
                         field="scheduler") from exc
    client = scheduler if isinstance(scheduler, Client) else Client(scheduler)
    try:
        futures = client.map(_dask_detect, [factory] * len(todo), [m for m, _ in todo],
                             [line for _, line in todo], [base_dir] * len(todo), pure=False)
        for (m, _), fut in zip(todo, futures):
            write(m, fut.result())
    finally:
        if client is not scheduler:
            client.close()


def _run_pool(todo: Sequence[tuple[str, dict[str, Any]]], factory: Callable[[str], Any],
              base_dir: Path, jobs: int, write: Callable[[str, str], None]) -> None:
    """Detect in ``jobs`` processes; hand results to ``write`` in ``todo`` order."""
    window = 2 * jobs + 2
    ctx = multiprocessing.get_context("spawn")  # no fork of a threaded parent
    pending: deque[tuple[str, cf.Future[str]]] = deque()
    ex = cf.ProcessPoolExecutor(max_workers=jobs, mp_context=ctx, initializer=_init_worker,
                                initargs=(factory,))
    try:
        it = iter(todo)
        for m, line in it:
            pending.append((m, ex.submit(_worker_detect, m, line, base_dir)))
            if len(pending) >= window:
                break
        while pending:
            m, fut = pending.popleft()
            try:
                text = fut.result()
            except cf.process.BrokenProcessPool:
                raise ExperimentError(
                    "a detector worker process died. With jobs > 1 the workers are started "
                    "with 'spawn': a script calling run_experiment must do so under "
                    "`if __name__ == \"__main__\":`; otherwise the detector crashed the "
                    "interpreter (try jobs=1 to see the error)") from None
            write(m, text)
            nxt = next(it, None)
            if nxt is not None:
                pending.append((nxt[0], ex.submit(_worker_detect, nxt[0], nxt[1], base_dir)))
    finally:
        for _, fut in pending:
            fut.cancel()
        ex.shutdown(wait=True, cancel_futures=True)
