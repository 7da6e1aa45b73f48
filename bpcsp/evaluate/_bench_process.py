"""``bpcsp bench``: ``detect --batch`` as a user runs it, one whole process per run.

The in-process end-to-end figure times ``BatchDetector.process`` per line; a user pays
more: the interpreter, the imports, the manifest and output files, the first call of
every path.  Here ``python -m bpcsp.cli detect --batch`` runs in a subprocess (pinned to
the bench's CPU, one OpenCV thread, as ``--jobs 1`` sets) over the bench frames, and

    per frame = (wall time of the run - wall time of the same command on an empty
                 manifest) / lines,

each the fastest of ``repeats`` runs (other processes only ever add time; on a shared
machine the median of three runs still moved by 10 ms a frame), as a ratio to the floor
measured in the same bench run on the same frames.  It is a *mean* over the frames (a
frame that falls back to the unbound search counts in full), where the in-process
figure is the median frame.  Start-up (the empty run) is reported beside it.

Two manifests of the same frames, each listed ``copies`` times:

* ``moving``: copy k's camera is moved k mm along base_link's x (beyond the Detector
  cache's 0.1 mm), so every line builds its Detector and primes, as on a robot that
  moves between frames (what the in-process figure measures);
* ``tripod``: the copies keep their pose, so a frame's Detector is reused from the
  second copy on (:data:`bpcsp.search.DETECTOR_CACHE_SIZE`), as for a batch from one
  tripod or a robot standing still.

The mean per frame hides a one-time cost that the empty manifest does not pay: the first
frame of a process loads every compiled kernel it calls from numba's cache (~36
signatures on the default method: numba's own first-use set-up, its typing registries,
~0.19 s CPU, then ~4.5 ms CPU a kernel to unserialize; with the kernel modules imported
on first use ~0.45-0.55 s, which is ~10-12 ms a frame over 48 lines).  So the
``moving`` manifest is also run ``short_copies`` times the frames long, and each
method's row splits the run into

    steady per frame  = (run of the long manifest - run of the short one) / (their
                         difference in lines)      -- the slope, no one-time costs;
    first-frame extra = run of the short manifest - start-up - steady x its lines,

beside the start-up: run = start-up + first-frame extra + lines x steady.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

__all__ = ["run_process_bench", "process_markdown", "process_manifests"]


def process_manifests(base: Path, lines: list, copies: int, short_copies: int = 0) -> dict:
    """Write the ``moving`` and ``tripod`` manifests (``copies`` x the bench frames), with
    ``short_copies`` a ``moving-short`` one (the first ``short_copies`` copies of
    ``moving``), and an empty one into ``base``; returns kind -> (path, number of
    lines)."""
    out = {}
    kinds = [("moving", copies), ("tripod", copies)]
    if short_copies:
        kinds.append(("moving-short", short_copies))
    for kind, n_copies in kinds:
        rows = []
        for k in range(n_copies):
            for line in lines:
                row = json.loads(json.dumps(line))
                if kind.startswith("moving") and k:
                    pose = row["camera_pose"]
                    pose["xyz"] = [float(pose["xyz"][0]) + 1e-3 * k] + list(pose["xyz"][1:])
                rows.append(row)
        path = base / f".bench-process-{kind}.jsonl"
        path.write_text("".join(json.dumps(r) + "\n" for r in rows))
        out[kind] = (path, len(rows))
    empty = base / ".bench-process-empty.jsonl"
    empty.write_text("")
    out["empty"] = (empty, 0)
    return out


def _env() -> dict:
    import bpcsp

    root = str(Path(bpcsp.__file__).resolve().parent.parent)
    env = dict(os.environ)
    env["PYTHONPATH"] = root + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH")
                                else "")
    return env


def _children_cpu_ms() -> float:
    """User + system CPU time of the waited-for children so far, ms (0 where the
    platform has no ``resource``)."""
    try:
        import resource
    except ImportError:  # pragma: no cover - not POSIX
        return 0.0
    ru = resource.getrusage(resource.RUSAGE_CHILDREN)
    return (ru.ru_utime + ru.ru_stime) * 1e3


def _run(manifest: Path, out: Path, method: str | None, env: dict) -> tuple:
    """(wall ms, CPU ms: user + system) of one whole ``detect --batch`` process."""
    cmd = [sys.executable, "-m", "bpcsp.cli", "detect", "--batch", str(manifest), "--out",
           str(out), "--no-timing", "--force"]
    if method is not None:
        cmd += ["--method", method]
    c0 = _children_cpu_ms()
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                          text=True, check=False)
    dt = time.perf_counter() - t0
    cpu_ms = _children_cpu_ms() - c0
    if proc.returncode != 0:
        raise RuntimeError(f"detect --batch failed ({proc.returncode}): "
                           f"{(proc.stderr or proc.stdout).strip().splitlines()[-1:]}")
    return dt * 1e3, cpu_ms


def run_process_bench(base: Path, lines: list, *, repeats: int = 5, copies: int = 4,
                      short_copies: int = 1, methods=(None, "priming"),
                      floor_fn=None) -> dict:
    """Whole-process ``detect --batch`` per frame (see the module notes).

    ``floor_fn()`` is called between the runs (a floor measurement of the same frames,
    appended by the caller to its floor list); returns a dict with ``startup_ms`` and
    per (method, kind) ``total_ms`` (fastest run), ``per_frame_ms`` (the mean over the
    lines, start-up subtracted), ``lines``; the ``moving`` rows also ``steady_ms`` (the
    slope between ``short_copies`` and ``copies`` copies) and ``first_frame_extra_ms``
    (None without a short manifest: ``short_copies`` 0 or not below ``copies``).
    """
    short = int(short_copies) if 0 < int(short_copies) < int(copies) else 0
    manifests = process_manifests(Path(base), lines, copies, short)
    env = _env()
    runs = [("empty", None)]
    for m in methods:
        runs += [("moving", m)] + ([("moving-short", m)] if short else [])
    runs += [("tripod", None)]
    times: dict = {r: [] for r in runs}
    cpu: dict = {r: [] for r in runs}       # the same runs' CPU time (user + system)
    with tempfile.TemporaryDirectory(prefix="bpcsp-bench-") as tmp:
        out = Path(tmp) / "out.jsonl"
        for _rep in range(repeats):
            for kind, method in runs:
                if floor_fn is not None:
                    floor_fn()
                wall_ms, cpu_ms = _run(manifests[kind][0], out, method, env)
                times[kind, method].append(wall_ms)
                cpu[kind, method].append(cpu_ms)
    startup = float(np.min(times["empty", None]))
    startup_cpu = float(np.min(cpu["empty", None]))
    rows = []
    for kind, method in runs[1:]:
        if kind == "moving-short":
            continue
        n = manifests[kind][1]
        total = float(np.min(times[kind, method]))
        row = {"method": "default" if method is None else method, "kind": kind,
               "lines": n, "frames": len(lines), "copies": copies,
               "total_ms": total, "runs_ms": times[kind, method],
               "per_frame_ms": (total - startup) / n if n else None}
        total_cpu = float(np.min(cpu[kind, method]))
        row.update({"cpu_ms": total_cpu, "cpu_runs_ms": cpu[kind, method],
                    "cpu_per_frame_ms": (total_cpu - startup_cpu) / n if n else None})
        if kind == "moving":
            row["steady_ms"] = row["first_frame_extra_ms"] = None
            row["cpu_steady_ms"] = row["cpu_first_frame_extra_ms"] = None
            if short and n > manifests["moving-short"][1]:
                n_s = manifests["moving-short"][1]
                t_s = float(np.min(times["moving-short", method]))
                steady = (total - t_s) / (n - n_s)
                c_s = float(np.min(cpu["moving-short", method]))
                c_steady = (total_cpu - c_s) / (n - n_s)
                row.update({"short_lines": n_s, "short_total_ms": t_s,
                            "short_runs_ms": times["moving-short", method],
                            "steady_ms": steady,
                            "first_frame_extra_ms": t_s - startup - steady * n_s,
                            "short_cpu_ms": c_s, "cpu_steady_ms": c_steady,
                            "cpu_first_frame_extra_ms": c_s - startup_cpu - c_steady * n_s})
        rows.append(row)
    for path, _n in manifests.values():
        path.unlink(missing_ok=True)
    return {"what": "python -m bpcsp.cli detect --batch MANIFEST --out OUT --no-timing "
                    "[--method M] in a subprocess; per frame = (fastest run - fastest run "
                    "on an empty manifest) / lines, the mean over the frames; steady = the "
                    "slope between two manifest lengths",
            "repeats": repeats, "startup_ms": startup, "startup_runs_ms": times["empty", None],
            "startup_cpu_ms": startup_cpu,
            "short_copies": short, "rows": rows}


def process_markdown(proc: dict, floor_ms: float | None) -> list:
    """Markdown lines of the whole-process section."""
    def r(ms):
        return "–" if ms is None or not floor_ms else f"{ms / floor_ms:.1f}"

    def ms(v):
        return "–" if v is None else f"{v:.1f} ms"

    out = ["", "## detect --batch as a user runs it (whole process), per frame, x floor", "",
           f"`{proc['what']}`; {proc['repeats']} runs each.  Start-up (interpreter, "
           f"imports, files; the empty manifest): {proc['startup_ms']:.0f} ms.", "",
           "| method | manifest | lines | run (fastest) | per frame (mean) | x floor |"
           " first-frame extra | steady per frame | x floor |",
           "|---|---|---:|---:|---:|---:|---:|---:|---:|"]
    for row in proc["rows"]:
        what = ("every line a new camera pose" if row["kind"] == "moving" else
                "poses repeat (Detector cache)")
        steady = row.get("steady_ms")
        extra = row.get("first_frame_extra_ms")
        out.append(f"| {row['method']} | {row['kind']}: {row['frames']} frames x "
                   f"{row['copies']}, {what} | {row['lines']} | {row['total_ms']:.0f} ms | "
                   f"{row['per_frame_ms']:.1f} ms | **{r(row['per_frame_ms'])}** | "
                   f"{'–' if extra is None else f'{extra:.0f} ms'} | {ms(steady)} | "
                   f"{'–' if steady is None else f'**{r(steady)}**'} |")
    if proc.get("startup_cpu_ms") is not None:
        # CPU time (user + system of the process, the fastest run): what other processes
        # on a shared machine do to the wall clock it mostly leaves out
        out += ["", f"The same runs in CPU time (user + system of the process; start-up "
                    f"{proc['startup_cpu_ms']:.0f} ms), less sensitive to other processes' "
                    "load than the wall clock:", "",
                "| method | manifest | CPU per frame (mean) | x floor (wall) | first-frame "
                "extra | steady per frame | x floor (wall) |",
                "|---|---|---:|---:|---:|---:|---:|"]
        for row in proc["rows"]:
            if row.get("cpu_per_frame_ms") is None:
                continue
            steady = row.get("cpu_steady_ms")
            extra = row.get("cpu_first_frame_extra_ms")
            out.append(f"| {row['method']} | {row['kind']} | {ms(row['cpu_per_frame_ms'])} | "
                       f"{r(row['cpu_per_frame_ms'])} | "
                       f"{'–' if extra is None else f'{extra:.0f} ms'} | {ms(steady)} | "
                       f"{r(steady)} |")
    if any(row.get("steady_ms") is not None for row in proc["rows"]):
        out += ["", f"First-frame extra and steady: the `moving` manifest also run "
                    f"{proc.get('short_copies')} x the frames long; steady = (long run - "
                    "short run) / (difference in lines), first-frame extra = short run - "
                    "start-up - steady x its lines (the first frame loads the compiled "
                    "kernels it calls from numba's cache; the empty manifest calls none)."]
    return out
