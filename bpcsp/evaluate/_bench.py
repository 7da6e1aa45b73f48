"""``bpcsp bench``: time per stage of sense() and prime() against a floor, the pairing
scaling study, and the peers (baseline, LINE-2D) on the same synthesized frames.

Every figure is a ratio to *the floor*: grayscale + Gaussian pre-blur + Canny +
``findContours`` of the same 640x480 protocol frames with the pipeline's own edge
parameters, measured in the same run, interleaved with the stages.  Ratios are
comparable across machines and loads where milliseconds are not.  Nothing here is
asserted in tests; the benchmark is the place for numbers.

Frames are rendered by :mod:`bpcsp.synth` once and cached (``~/.cache/bpcsp/
bench-seed<seed>`` by default; rendering takes about a second per frame).  Frame i is
scenario ``i mod 5``, viewing angle ``i mod 3``, distance ``i mod 4`` of the thesis
protocol, so the default 12 frames cover every angle x distance pair.

Example
-------
>>> from bpcsp.evaluate import run_bench, bench_markdown      # doctest: +SKIP
>>> print(bench_markdown(run_bench(frames=12)))                # doctest: +SKIP
"""

from __future__ import annotations

import contextlib
import cProfile
import datetime as _dt
import io
import json
import math
import os
import platform
import pstats
import sys
import time
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from ..synth.protocol import THESIS_ANGLES_DEG, THESIS_DISTANCES_M, THESIS_SCENARIOS

__all__ = ["run_bench", "bench_markdown", "run_scaling", "scaling_markdown", "run_peers",
           "peers_markdown", "protocol_frames",
           "controlled_features", "floor_ms", "machine_info", "BENCH_STAGES", "BENCH_TARGETS",
           "FLOOR_DEFINITION", "default_bench_dir"]

#: sense() stages in execution order, with the names the issue uses.
BENCH_STAGES: tuple[tuple[str, str], ...] = (
    ("features", "image features"),
    ("wave1", "wave-1 matching"),
    ("pairing", "pairing"),
    ("fits", "fits"),
    ("wave2", "wave-2"),
    ("pose", "PnP + validation"),
    ("clustering", "clustering"),
    ("refinement", "refinement"),
)

#: Targets (single process, one core) as ratios to the floor.
BENCH_TARGETS: tuple[dict, ...] = (
    {"id": "sense-110", "what": "sense(), 110 back-projections", "max_ratio": 4.0},
    {"id": "sense-2000", "what": "sense(), 2000 back-projections", "max_ratio": 15.0},
    {"id": "prime-2000", "what": "prime() of 2000 poses", "max_ratio": 10.0},
    {"id": "end-to-end", "what": "detect --batch per image, the default method (read, wall, "
     "prime on the line, sense, refine, write)", "max_ratio": 10.0},
    {"id": "end-to-end-priming", "what": "detect --batch per image, unbound priming (read, "
     "prime, sense, refine, write)", "max_ratio": 15.0},
    {"id": "wall", "what": "detect_wall per frame (the wall detector, the decoded frame in, as detect passes it)",
     "max_ratio": 3.0},
    {"id": "end-to-end-process", "what": "detect --batch per frame as a user runs it, the "
     "default method (a whole process, less its start-up; every line a new camera pose)",
     "max_ratio": 10.0},
)

#: The parts of a ``detect --batch`` line in the end-to-end figure.
E2E_COMPONENTS = ("total", "read", "setup", "wall", "prime", "sense", "verify", "write")
_E2E_LABELS = {"read": "read (decode)", "setup": "setup (Detector, scene, record)",
               "prime": "prime (pose space, samples, back-projection)",
               "verify": "verify (joint evidence, outline ends, plate check)"}

FLOOR_DEFINITION = ("cv2.cvtColor(BGR->gray) + GaussianBlur(sigma=EdgeParams.blur_sigma) + "
                    "Canny(EdgeParams.canny_low/high, L2gradient) + findContours(RETR_LIST, "
                    "CHAIN_APPROX_NONE) of the same 640x480 frame; without the pre-blur Canny "
                    "at the pipeline's low thresholds returns thousands of noise contours")

#: Protocol cycle of the bench frames (thesis 5.3-5.4).
_SCENARIOS, _ANGLES, _DISTANCES = THESIS_SCENARIOS, THESIS_ANGLES_DEG, THESIS_DISTANCES_M

#: What makes each stage cost what it does (from cProfile of this implementation);
#: quoted in the note of a missed target next to the measured hot spots.
_STAGE_WHY = {
    "features": ("the floor is only Canny + contours; on top of it come approxPolyDP of every "
                 "contour (one cv2 call each), the L1 Sobel magnitude and the compiled "
                 "per-segment loops (features/_edge_kernels.py: the sub-pixel ridge fit, its "
                 "extension along the ridge, the x-sorted duplicate merge)"),
    "wave1": ("compiled (features/_match_kernels.py): per bp_feature the k best image "
              "features of its own and the two neighbouring orientation bins within an "
              "x-sorted position window"),
    "pairing": "one float-key sort of the matches and the angle/scale filters over the pairs",
    "fits": "vectorised 2-D scale + translation per pair",
    "wave2": "compiled: the 8 nearest image features of every fitted feature, an x-sorted scan",
    "pose": ("solve_upright's Levenberg-Marquardt compiled (engine/_kernels.py) over every "
             "wave-2 fit from its 2-D similarity turned into 3-D, a z-held solve for the "
             "fits that can pass the height check, plus the validator's vectorised checks"),
    "clustering": "min-label propagation over fits and their shared image features",
    "refinement": ("every cluster winner and up to two yaw alternatives, each from its fit "
                   "and from its mirror yaw, in one compiled Levenberg-Marquardt per round "
                   "(engine/_kernels.py: association, residuals, Jacobian, normal equations "
                   "per candidate), then a z-free batch for the height check; outline "
                   "coverage, re-projection, re-validation in numpy"),
    "prime": ("pose composition and pinhole projection of every model point compiled "
              "(engine/_kernels.py), then the edges of every back-projection; on a bound "
              "wall the line's pose space first (the closed-form interval, the sampler's "
              "walk along the line compiled: constraints/_walk_kernel.py)"),
    "read": ("PNG decode of a 640x480 frame: libdeflate's inflate (about three quarters "
             "of it), then the row filters and the BGR order (the default method: the wall "
             "detector reads colour) or the gray (the gray-only methods) in one compiled "
             "pass (bpcsp.io._png_kernels, cv2's pixels bit for bit)"),
    "setup": ("a new camera pose builds a Detector (target, ontology, SceneGraph; the "
              "model's file resolved once per process, its version checked by one stat); "
              "per line the manifest line's checks, the camera pose, the scene with the "
              "wall bound, the detections' covariances, the re-ranged search's outline "
              "refinement and the output record"),
    "verify": ("joint evidence, the outline-ends check (features.edge_extensions: a "
               "gradient of the detection's roi, profiles past each corner), the plate "
               "check (the whole frame's FrameGradient once per frame for its noise: the "
               "float blur, then both Sobels interleaved in one compiled pass, "
               "features/_gradient_kernels.py; the inner features on up to 81 poses "
               "around each fit, the slits edge on; the socket-pitch correlation, its "
               "templates built once per model and pixel scale: "
               "detectors/_pitch_templates.py) and the wall-mounted check (its own "
               "blur and Sobel over the foot's box)"),
    "line_gradient": ("FrameGradient of the line's roi: the float blur, both Sobels in one "
                      "compiled pass, the noise median"),
    "line_coarse": ("the coarse scan: every subdivided pose of the line measured in one "
                    "sense_edges call (one remap between compiled passes: the sample grid, "
                    "the profile peaks of both signs and the tallies, "
                    "features/_sensing_kernels.py), per sign rule; the visible outline "
                    "compiled (detectors/_line_kernels.py); projection and pose checks in "
                    "numpy"),
    "line_refine": ("Gauss-Newton along the line per candidate: a sense_edges call per "
                    "step at one pose, the linearisation, the height check, the verdict"),
    "write": "json.dumps of the output line and the file write",
    "wall": ("detect_wall: the band's blur + Sobel, candidate edges on the band downscaled "
             "2x (Canny, contours), then compiled line searches (detectors/_wall_kernels.py: "
             "band image, bottom-line search, ridge points, baseboard vote, IRLS fit, "
             "grouping) around cv2.remap; Python around the kernels per candidate; the "
             "occlusion evidence on the candidate that would rank first (floor profiles "
             "and anisotropy, their geometry compiled: detectors/_evidence_kernels.py, "
             "on a floor gradient computed only in the rows read, the band's rows "
             "reused); the crossing-line evidence behind it (grid, masks and thin-line "
             "test compiled: detectors/_crossing_kernels.py, around one remap per "
             "gradient component) and the floor-seam family test (a primed line search "
             "of ~100 lines)"),
}

#: Functions that start each stage inside sense() (for the per-stage hot spots).
_STAGE_ROOTS = {
    "features": ("extract_oriented_edges", "to_gray"),
    "wave1": ("match_wave1",),
    "pairing": ("pair_fits", "match_pairs"),
    "wave2": ("wave2",),
    "pose": ("fit_poses", "validate"),
    "clustering": ("cluster_step",),
    "refinement": ("refine_groups", "final_verdicts", "nms"),
    "prime": ("prime",),
    "setup": ("detector_for",),
    "verify": ("_verify",),
    "line_gradient": ("from_gray",),
    "line_coarse": ("_score",),
    "line_refine": ("refine",),
    "read": ("read_image",),
    "wall": ("detect_wall",),
}


# --------------------------------------------------------------------------- helpers


def default_bench_dir(seed: int = 0) -> Path:
    """Frame cache of the benchmark: ``$BPCSP_CACHE`` or ``~/.cache/bpcsp``, then
    ``bench-seed<seed>`` (``-r<renderer version>`` after the first renderer change, so a
    new renderer never meets a stale cache)."""
    from ..synth._dataset import RENDERER_VERSION

    root = os.environ.get("BPCSP_CACHE") or os.path.join(os.path.expanduser("~"), ".cache",
                                                         "bpcsp")
    suffix = "" if RENDERER_VERSION == 1 else f"-r{RENDERER_VERSION}"
    return Path(root) / f"bench-seed{int(seed)}{suffix}"


def _version(mod: str) -> str | None:
    try:
        from importlib.metadata import version

        return version(mod)
    except Exception:  # noqa: BLE001 - not installed / not a distribution
        return None


def _cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.lower().startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def machine_info(threads: dict | None = None) -> dict:
    """CPU, OS, Python and library versions, and the thread settings of the run."""
    import scipy

    import bpcsp

    try:
        affinity = sorted(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        affinity = None
    return {
        "cpu": _cpu_model(), "logical_cpus": os.cpu_count(), "cpu_affinity": affinity,
        "platform": platform.platform(), "python": platform.python_version(),
        "libraries": {"bpcsp": bpcsp.__version__, "numpy": np.__version__,
                      "scipy": scipy.__version__, "opencv": cv2.__version__,
                      "opencv-python-headless": _version("opencv-python-headless"),
                      "opencv-contrib-python-headless": _version("opencv-contrib-python-headless"),
                      "cvxpy": _version("cvxpy"), "matplotlib": _version("matplotlib")},
        "cv2_linemod": hasattr(cv2, "linemod"),
        "threads": dict(threads or {}),
        "env": {k: os.environ.get(k) for k in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS",
                                                "MKL_NUM_THREADS") if os.environ.get(k)},
    }


@contextlib.contextmanager
def single_core(pin: bool = True):
    """One OpenCV thread and (``pin``) the process pinned to one CPU; restored after.

    Yields the settings as a dict for the report.
    """
    old_threads = cv2.getNumThreads()
    old_aff = None
    info = {"cv2_threads": 1}
    cv2.setNumThreads(1)
    if pin and hasattr(os, "sched_setaffinity"):
        try:
            old_aff = os.sched_getaffinity(0)
            cpu = max(old_aff)
            os.sched_setaffinity(0, {cpu})
            info["pinned_cpu"] = cpu
        except OSError:  # pragma: no cover - not permitted
            old_aff = None
    info.setdefault("pinned_cpu", None)
    try:
        yield info
    finally:
        cv2.setNumThreads(old_threads)
        if old_aff is not None:
            os.sched_setaffinity(0, old_aff)


def protocol_frames(frames: int = 12, *, data_dir=None, seed: int = 0,
                    progress: bool = False) -> tuple[Path, list]:
    """Render (or reuse) ``frames`` protocol frames; returns (folder, manifest lines).

    Frame i is scenario ``i mod 5``, angle ``i mod 3``, distance ``i mod 4``,
    repeat ``i // 60``; images already in the folder are not rendered again.
    """
    from ..errors import InputError
    from ..synth import write_dataset

    if isinstance(frames, bool) or not isinstance(frames, int) or frames < 1:
        raise InputError(f"expected a positive number of frames, got {frames!r}",
                         field="frames")
    out = Path(data_dir) if data_dir is not None else default_bench_dir(seed)
    lines = []
    it: Iterable = range(frames)
    if progress:
        try:
            from tqdm import tqdm
            it = tqdm(it, desc="bench frames", unit="img", file=sys.stderr)
        except ImportError:  # pragma: no cover
            pass
    for i in it:
        s = _SCENARIOS[i % len(_SCENARIOS)]
        a, d = _ANGLES[i % len(_ANGLES)], _DISTANCES[i % len(_DISTANCES)]
        rep = i // (len(_SCENARIOS) * len(_ANGLES) * len(_DISTANCES))
        manifest = write_dataset(out, seed=seed, scenarios=(s,), angles=(a,), distances=(d,),
                                 per_position=rep + 1, progress=False)
        text = manifest.read_text().splitlines()
        lines.append(json.loads(text[rep]))
    (out / "bench-manifest.jsonl").write_text("".join(json.dumps(x) + "\n" for x in lines))
    return out, lines


def _edge_params():
    from ..engine import SenseParams

    return SenseParams().edges


def floor_ms(image, edges=None) -> float:
    """One measurement of the floor on ``image`` (milliseconds); see FLOOR_DEFINITION."""
    return floor_times(image, edges)[0]


def floor_times(image, edges=None) -> tuple[float, float]:
    """One measurement of the floor on ``image``: (wall ms, CPU ms of this process --
    ``time.process_time``, which another process's load on a shared machine leaves
    mostly out)."""
    e = edges or _edge_params()
    c0 = time.process_time()
    t0 = time.perf_counter()
    gray = cv2.cvtColor(image, cv2.COLOR_BGR2GRAY) if image.ndim == 3 else image
    if e.blur_sigma > 0:
        gray = cv2.GaussianBlur(gray, (0, 0), e.blur_sigma)
    canny = cv2.Canny(gray, e.canny_low, e.canny_high, L2gradient=True)
    cv2.findContours(canny, cv2.RETR_LIST, cv2.CHAIN_APPROX_NONE)
    return (time.perf_counter() - t0) * 1e3, (time.process_time() - c0) * 1e3


def _median(values) -> float | None:
    v = [float(x) for x in values if x is not None and np.isfinite(x)]
    return float(np.median(v)) if v else None


def _ratio(ms, floor) -> float | None:
    if ms is None or not floor:
        return None
    return float(ms) / float(floor)


def _plain(obj):
    """JSON-safe copy: numpy scalars/arrays to Python, NaN/inf to None, tuples to lists."""
    if isinstance(obj, dict):
        return {str(k): _plain(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_plain(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return [_plain(v) for v in obj.tolist()]
    if isinstance(obj, (np.bool_, bool)):
        return bool(obj)
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        f = float(obj)
        return f if math.isfinite(f) else None
    if isinstance(obj, Path):
        return str(obj)
    return obj


def write_bench_json(result: dict, path) -> Path:
    """Write a bench result as JSON (plain types, no NaN), creating the folder."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(_plain(result), indent=1, allow_nan=False) + "\n")
    return path


class _Frame:
    """One bench frame: image, ground truth, camera, pose and the priming Detector."""

    def __init__(self, base: Path, line: dict, cameras: dict):
        from ..io import read_camera_info, read_image
        from ..detectors import Detector
        from ..io import parse_camera_pose

        self.base, self.line = base, line
        self.name = line["image"]
        self.image = read_image(base / line["image"])
        gt_rel = line.get("ground_truth")
        self.ground_truth = json.loads((base / gt_rel).read_text()) if gt_rel else {}
        key = str(base / line["camera_info"])
        if key not in cameras:
            cameras[key] = read_camera_info(base / line["camera_info"])
        self.camera = cameras[key]
        self.camera_in_base = parse_camera_pose(line["camera_pose"])
        self.target = line.get("target", "outlet")
        self.detector = Detector(self.target, self.camera, self.camera_in_base, method="priming")


def samples_of_size(detector, size: int, *, rng=None):
    """Exactly ``size`` visible pose samples of the detector's pose space.

    The pose space is sampled ever denser (fraction 0.5, 0.35, ...) until at least
    ``size`` samples are visible, then ``size`` of them are drawn without replacement
    (``rng``). Returns (PoseArray, info) where info says the fraction used and whether
    the pose space had to be tiled (fewer visible samples than ``size``).
    """
    from ..engine import prime

    rng = rng if rng is not None else np.random.default_rng(0)
    det = detector
    fraction, visible = 0.5, None
    for _ in range(10):
        s = det.pose_space.sample(fraction=fraction)
        primed = prime(det.target.model, det.camera, det.camera_in_base, s)
        visible = primed.poses_base
        if len(visible) >= size:
            break
        fraction *= 0.7
    n = len(visible)
    if n == 0:
        return visible, {"fraction": fraction, "available": 0, "tiled": False}
    if n >= size:
        idx = np.sort(rng.choice(n, size, replace=False))
    else:
        idx = np.resize(np.arange(n), size)
    return visible[idx], {"fraction": round(fraction, 4), "available": n, "tiled": n < size}


# --------------------------------------------------------------------------- profiling


def _func_label(key) -> str:
    file, line, name = key
    if file == "~":
        return name
    parts = Path(file).parts
    if "bpcsp" in parts:
        i = len(parts) - 1 - parts[::-1].index("bpcsp")
        file = "/".join(parts[i:])
    elif "site-packages" in parts:
        i = parts.index("site-packages")
        file = "/".join(parts[i + 1:])
    else:
        file = Path(file).name
    return f"{file}:{line}({name})"


def _hotspots(stats: pstats.Stats, *, calls: int = 1, top: int = 8, roots=None,
              entry: str = "sense") -> list:
    """Top functions by self time (ms per call of the profiled code).

    With ``roots`` (function names) only the time spent under those functions is
    ranked: each function's self time is weighted by the share of its cumulative time
    that comes from calls inside the roots' subtrees (propagated along the profile's
    caller -> callee edges, gprof style).  A root that ``entry`` calls counts only its
    calls from ``entry`` (match_fitted is wave 2 when sense() calls it, refinement when
    the refinement does).
    """
    raw = stats.stats  # {func: (cc, nc, tt, ct, callers{caller: (cc, nc, tt, ct)})}
    weight: dict = {}
    if roots:
        callees: dict = {}
        for f, (_, _, _, _, callers) in raw.items():
            for c, edge in callers.items():
                callees.setdefault(c, []).append((f, edge[3] if isinstance(edge, tuple)
                                                  else 0.0))
        root_w = {}
        for k, (_, _, _, ct, callers) in raw.items():
            if k[2] not in roots:
                continue
            from_entry = [e for c, e in callers.items() if c[2] == entry]
            if from_entry and ct > 0:
                root_w[k] = min(1.0, sum(e[3] for e in from_entry) / ct)
            else:
                root_w[k] = 1.0
        order, seen = list(root_w), set(root_w)
        i = 0
        while i < len(order):
            for g, _ in callees.get(order[i], ()):
                if g not in seen:
                    seen.add(g)
                    order.append(g)
            i += 1
        # w(g) = sum over callers c of w(c) * ct(c -> g) / ct(g), solved by sweeps in
        # breadth-first order (callers mostly before callees) until it settles
        callers_of: dict = {}
        for f in order:
            for g, ect in callees.get(f, ()):
                callers_of.setdefault(g, []).append((f, ect))
        weight = dict(root_w)
        for _ in range(50):
            change = 0.0
            for g in order:
                if g in root_w:
                    continue
                ct_g = raw[g][3]
                if ct_g <= 0:
                    continue
                wg = min(1.0, sum(weight.get(c, 0.0) * ect for c, ect in callers_of.get(g, ()))
                         / ct_g)
                change = max(change, abs(wg - weight.get(g, 0.0)))
                weight[g] = wg
            if change < 1e-6:
                break
        keys = [k for k in weight if weight[k] > 0]
    else:
        keys = list(raw)
        weight = {k: 1.0 for k in keys}
    rows = []
    for k in sorted(keys, key=lambda k: -raw[k][2] * weight[k])[:top]:
        cc, nc, tt, ct, _ = raw[k]
        w = weight[k]
        rows.append({"function": _func_label(k), "calls": round(nc * w / max(1, calls), 1),
                     "self_ms": tt * w * 1e3 / calls, "cumulative_ms": ct * w * 1e3 / calls})
    return rows


# --------------------------------------------------------------------------- stage bench


def run_bench(frames: int = 12, json_out=None, sizes: Sequence[int] = (110, 500, 2000), *,
              data_dir=None, seed: int = 0, repeats: int = 3, warmup: int = 1,
              end_to_end: bool = True, profile: bool = True, pin: bool = True,
              progress: bool = False, process: bool = False, process_repeats: int = 5,
              process_copies: int = 4) -> dict:
    """Median time per sense() stage and of prime() for each number of back-projections,
    and of ``detect --batch`` per image, each as a ratio to the floor.

    Parameters
    ----------
    frames : int
        Protocol frames (rendered once into ``data_dir`` and reused).
    json_out : path, optional
        Also write the result there as JSON.
    sizes : sequence of int
        Numbers of back-projections; each is drawn from the frame's pose space.
    data_dir : path, optional
        Frame cache; :func:`default_bench_dir` by default.
    repeats, warmup : int
        Timed and untimed runs per frame and size; the median over repeats is taken
        per frame, then the median over frames.
    end_to_end : bool
        Also time ``BatchDetector("priming").process`` + writing the output line.
    profile : bool
        cProfile one sense() per size (and one batch line) after the timing, for the
        hot spots named in the notes.
    pin : bool
        Pin the process to one CPU (and cv2 to one thread) while measuring.
    process : bool
        Also time ``detect --batch`` as a user runs it, a whole process per run
        (:func:`bpcsp.evaluate._bench_process.run_process_bench`: ``process_repeats``
        runs of the frames listed ``process_copies`` times, less the start-up).

    Returns
    -------
    dict
        ``machine``, ``floor``, ``sizes`` (per size: stages with median ms and ratio,
        sense and prime totals, median counts), ``end_to_end``, ``targets`` (met or
        not, with a note naming the stage that holds a missed one back), ``hotspots``.

    Notes
    -----
    1. Render/reuse the frames; for each frame and size draw the pose samples and
       prime once (untimed).
    2. For every repeat, frame and size (size order rotated per repeat): one floor
       measurement, prime() timed, sense() timed (wall clock and its own stage
       timer).
    3. End to end: a fresh BatchDetector per repeat processes every frame (each frame
       has its own camera pose, so each primes), the line is written to a file.  The
       default method's sensing is reported by the line sensor's stages
       (:data:`bpcsp.detectors.LINE_STAGES`), bottom-up sense()'s where it ran.
    4. With ``process``: the whole-process runs, a floor measurement between runs.
    5. Ratios = median ms / median floor ms of the same run.
    """
    from ..detectors import LINE_STAGES, WallParams, detect_wall
    from ..engine import prime, sense
    from ..search import BatchDetector

    sizes = [int(s) for s in sizes]
    base, lines = protocol_frames(frames, data_dir=data_dir, seed=seed, progress=progress)
    cameras: dict = {}
    edges = _edge_params()
    floors: list[float] = []
    started = _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")
    t_start = time.perf_counter()
    with single_core(pin) as threads:
        fr = [_Frame(base, ln, cameras) for ln in lines]
        primed: dict = {}
        info: dict = {}
        samples: dict = {}
        for k, f in enumerate(fr):
            for s in sizes:
                rng = np.random.default_rng([seed, k, s])
                smp, inf = samples_of_size(f.detector, s, rng=rng)
                samples[k, s] = smp
                info[k, s] = inf
                primed[k, s] = prime(f.detector.target.model, f.camera, f.camera_in_base, smp)
        per = {(k, s): {"sense": [], "prime": [], "stages": [], "counts": []}
               for k in range(len(fr)) for s in sizes}
        wall_ms: list[list] = [[] for _ in fr]
        wall_found = [False] * len(fr)
        wall_half_ms: list[list] = [[] for _ in fr]
        wall_half_found = [False] * len(fr)
        half_params = WallParams(search_scale=0.5)
        for rep in range(warmup + repeats):
            order = sizes[rep % len(sizes):] + sizes[:rep % len(sizes)]
            for k, f in enumerate(fr):
                det = f.detector
                for s in order:
                    fl = floor_ms(f.image, edges)
                    t0 = time.perf_counter()
                    prime(det.target.model, f.camera, f.camera_in_base, samples[k, s])
                    t1 = time.perf_counter()
                    r = sense(f.image, primed[k, s], params=det.params, validator=det.validator,
                              entity=det.target.entity)
                    t2 = time.perf_counter()
                    if rep < warmup:
                        continue
                    floors.append(fl)
                    rec = per[k, s]
                    rec["prime"].append((t1 - t0) * 1e3)
                    rec["sense"].append((t2 - t1) * 1e3)
                    rec["stages"].append(dict(r.times_ms))
                    rec["counts"].append(dict(r.counts))
                # the wall detector on the same frame, next to its own floor measurement
                fl = floor_ms(f.image, edges)
                t0 = time.perf_counter()
                w = detect_wall(f.image, f.camera, f.camera_in_base)
                t1 = time.perf_counter()
                if rep >= warmup:
                    floors.append(fl)
                    wall_ms[k].append((t1 - t0) * 1e3)
                    wall_found[k] = bool(w)
                # ... and searched on the frame halved (WallParams.search_scale 0.5,
                # detectors/_wall_pyramid.py), beside it: the same run's ratio
                t0 = time.perf_counter()
                w = detect_wall(f.image, f.camera, f.camera_in_base, params=half_params)
                t1 = time.perf_counter()
                if rep >= warmup:
                    wall_half_ms[k].append((t1 - t0) * 1e3)
                    wall_half_found[k] = bool(w)
        e2e = {}
        e2e_cpu: dict = {}          # per method, per frame: CPU ms of process + write
        floors_cpu: list[float] = []
        for e2e_method in (("default", "priming") if end_to_end else ()):
            cpu_rows: list[list] = [[] for _ in fr]
            e2e_rows: list[list] = [[] for _ in fr]
            out_path = base / ".bench-detections.jsonl"
            for rep in range(warmup + repeats):
                runner = BatchDetector(None if e2e_method == "default" else e2e_method)
                with open(out_path, "w") as fh:
                    for k, f in enumerate(fr):
                        fl, fl_cpu = floor_times(f.image, edges)
                        c0 = time.process_time()
                        t0 = time.perf_counter()
                        rec = runner.process(f.line, base)
                        t1 = time.perf_counter()
                        fh.write(json.dumps(rec) + "\n")
                        fh.flush()
                        t2 = time.perf_counter()
                        c2 = time.process_time()
                        if rep < warmup:
                            continue
                        floors.append(fl)
                        floors_cpu.append(fl_cpu)
                        cpu_rows[k].append((c2 - c0) * 1e3)
                        n_bp = rec.get("backprojections", 0)
                        tm = dict(rec.get("timing_ms", {}))
                        tm.pop("total", None)
                        outside = ("read", "prime", "wall", "verify")
                        sense_ms = sum(v for kk, v in tm.items() if kk not in outside)
                        e2e_rows[k].append({
                            "total": (t2 - t0) * 1e3, "read": tm.get("read", 0.0),
                            "wall": tm.get("wall", 0.0),
                            "prime": tm.get("prime", 0.0), "sense": sense_ms,
                            "verify": tm.get("verify", 0.0),
                            "write": (t2 - t1) * 1e3,
                            "setup": max(0.0, (t1 - t0) * 1e3 - sum(
                                tm.get(kk, 0.0) for kk in outside) - sense_ms),
                            "error": rec.get("error"), "backprojections": n_bp,
                            "stages": {kk: v for kk, v in tm.items() if kk not in outside},
                        })
            with contextlib.suppress(OSError):
                out_path.unlink()
            e2e[e2e_method] = e2e_rows
            e2e_cpu[e2e_method] = cpu_rows
        proc = None
        if process:
            from ._bench_process import run_process_bench

            n_fl = [0]

            def floor_between():
                f = fr[n_fl[0] % len(fr)]
                n_fl[0] += 1
                floors.append(floor_ms(f.image, edges))

            proc = run_process_bench(base, lines, repeats=process_repeats,
                                     copies=process_copies, floor_fn=floor_between)
        hot = {}
        if profile:
            # one call per frame (frames differ in what reaches refinement); per call
            n_fr = len(fr)

            def run_all(fn):
                prof = cProfile.Profile()
                for k in range(n_fr):
                    prof.enable()
                    fn(k)
                    prof.disable()
                return pstats.Stats(prof, stream=io.StringIO())

            for s in sizes:
                st = run_all(lambda k, s=s: sense(fr[k].image, primed[k, s],
                                                  params=fr[k].detector.params,
                                                  validator=fr[k].detector.validator,
                                                  entity=fr[k].detector.target.entity))
                hot[f"sense-{s}"] = {"stats": st, "calls": n_fr}
            s_max = max(sizes)
            st = run_all(lambda k: prime(fr[k].detector.target.model, fr[k].camera,
                                         fr[k].camera_in_base, samples[k, s_max]))
            hot[f"prime-{s_max}"] = {"stats": st, "calls": n_fr}
            if end_to_end:
                for key, m in (("end-to-end", None), ("end-to-end-priming", "priming")):
                    runner = BatchDetector(m)
                    st = run_all(lambda k, runner=runner: runner.process(fr[k].line, base))
                    hot[key] = {"stats": st, "calls": n_fr}
            st = run_all(lambda k: detect_wall(fr[k].image, fr[k].camera, fr[k].camera_in_base))
            hot["wall"] = {"stats": st, "calls": n_fr}
    floor_med = _median(floors)
    result: dict[str, Any] = {
        "schema": "bpcsp-bench/1",
        "created": started,
        "wall_s": round(time.perf_counter() - t_start, 2),
        "machine": machine_info(threads),
        "data_dir": str(base), "seed": seed,
        "frames": [f.name for f in fr], "repeats": repeats, "warmup": warmup,
        "floor": {"definition": FLOOR_DEFINITION, "median_ms": floor_med,
                  "min_ms": float(min(floors)) if floors else None,
                  "p90_ms": float(np.percentile(floors, 90)) if floors else None,
                  "n": len(floors)},
        "stage_names": dict(BENCH_STAGES),
    }
    size_rows = []
    for s in sizes:
        stage_frame_meds = {name: [] for name, _ in BENCH_STAGES}
        sense_meds, prime_meds = [], []
        counts_all: dict[str, list] = {}
        for k in range(len(fr)):
            rec = per[k, s]
            sense_meds.append(_median(rec["sense"]))
            prime_meds.append(_median(rec["prime"]))
            for name, _ in BENCH_STAGES:
                stage_frame_meds[name].append(_median([t.get(name, 0.0) for t in rec["stages"]]))
            for c in rec["counts"]:
                for key, v in c.items():
                    numeric = isinstance(v, (int, float, np.integer, np.floating))
                    if numeric and not isinstance(v, bool):
                        counts_all.setdefault(key, []).append(float(v))
        stages = {}
        for name, label in BENCH_STAGES:
            ms = _median(stage_frame_meds[name])
            stages[name] = {"label": label, "median_ms": ms, "ratio": _ratio(ms, floor_med)}
        sense_ms = _median(sense_meds)
        # sense() work outside its own stage timer (building the rejected detections)
        other = _median([_median([w - sum(t.values()) for w, t in zip(per[k, s]["sense"],
                                                                      per[k, s]["stages"])])
                         for k in range(len(fr))])
        stages["other"] = {"label": "other (rejected detections, untimed by sense)",
                           "median_ms": max(0.0, other or 0.0),
                           "ratio": _ratio(max(0.0, other or 0.0), floor_med)}
        prime_ms = _median(prime_meds)
        size_rows.append({
            "requested": s,
            "backprojections": _median([len(primed[k, s]) for k in range(len(fr))]),
            "sampling": [info[k, s] for k in range(len(fr))],
            "stages": stages,
            "sense": {"median_ms": sense_ms, "ratio": _ratio(sense_ms, floor_med),
                      "min_frame_ms": min((v for v in sense_meds if v is not None), default=None),
                      "max_frame_ms": max((v for v in sense_meds if v is not None), default=None)},
            "prime": {"median_ms": prime_ms, "ratio": _ratio(prime_ms, floor_med)},
            "counts": {key: _median(v) for key, v in counts_all.items()},
        })
    result["sizes"] = size_rows
    wall_med = _median([_median(v) for v in wall_ms if v])
    result["wall"] = {"what": "detect_wall(frame, camera, camera_in_base) per frame",
                      "median_ms": wall_med, "ratio": _ratio(wall_med, floor_med),
                      "found": int(sum(wall_found)), "frames": len(fr)}
    half_med = _median([_median(v) for v in wall_half_ms if v])
    result["wall_half"] = {"what": "detect_wall(..., params=WallParams(search_scale=0.5)) "
                                   "per frame (the hypotheses on the frame halved)",
                           "median_ms": half_med, "ratio": _ratio(half_med, floor_med),
                           "found": int(sum(wall_half_found)), "frames": len(fr)}
    for e2e_method, e2e_rows in e2e.items():
        comp = {}
        for key in E2E_COMPONENTS:
            per_frame = [_median([r[key] for r in rows]) for rows in e2e_rows if rows]
            ms = _median(per_frame)
            mean = float(np.mean(per_frame)) if per_frame else None
            comp[key] = {"median_ms": ms, "ratio": _ratio(ms, floor_med),
                         "mean_ms": mean, "mean_ratio": _ratio(mean, floor_med)}
        st = {}
        # the line sensor's stages (the default method on a bound wall), then bottom-up
        # sense()'s (the unbound method; the default one's fallbacks): medians over
        # frames, and on how many frames the stage ran at all
        for name, label in tuple(LINE_STAGES) + BENCH_STAGES:
            ms = _median([_median([r["stages"].get(name, 0.0) for r in rows])
                          for rows in e2e_rows if rows])
            ran = sum(1 for rows in e2e_rows if any(r["stages"].get(name) for r in rows))
            mean = float(np.mean([np.mean([r["stages"].get(name, 0.0) for r in rows])
                                  for rows in e2e_rows if rows]))
            st[name] = {"label": label, "median_ms": ms, "ratio": _ratio(ms, floor_med),
                        "mean_ms": mean, "mean_ratio": _ratio(mean, floor_med),
                        "frames": ran, "line": name in dict(LINE_STAGES)}
        errors = sorted({r["error"] for rows in e2e_rows for r in rows if r["error"]})
        flat = [r["backprojections"] for rows in e2e_rows for r in rows]
        result["end_to_end" if e2e_method == "default" else "end_to_end_priming"] = {
            "method": e2e_method,
            "backprojections": _median(flat),
            "backprojections_range": [min(flat, default=None), max(flat, default=None)],
            "what": (f"BatchDetector({'default' if e2e_method == 'default' else e2e_method!r})"
                     ".process(line) + json line write, fresh BatchDetector per repeat; "
                     "every protocol frame has its own camera pose, so every line builds a "
                     "Detector and primes"),
            "components": comp, "stages": st, "errors": errors,
        }
        # the same frames in CPU time, over the floor's CPU time in the same loop: what
        # other processes' load does to the wall clock this mostly leaves out
        cpu_med = _median([_median(v) for v in e2e_cpu.get(e2e_method, []) if v])
        cpu_floor = _median(floors_cpu)
        result["end_to_end" if e2e_method == "default" else "end_to_end_priming"]["cpu"] = {
            "median_ms": cpu_med, "floor_ms": cpu_floor, "ratio": _ratio(cpu_med, cpu_floor)}
    if proc is not None:
        for row in proc["rows"]:
            row["ratio"] = _ratio(row["per_frame_ms"], floor_med)
        result["process"] = proc
    result["hotspots"] = {k: {"top": _hotspots(v["stats"], calls=v["calls"]),
                              "by_stage": {stage: _hotspots(v["stats"], calls=v["calls"],
                                                            top=5, roots=roots)
                                           for stage, roots in _STAGE_ROOTS.items()}}
                          for k, v in hot.items()}
    result["targets"] = _targets(result)
    result = _plain(result)
    if json_out is not None:
        write_bench_json(result, json_out)
    return result


def _row_of(result, size):
    for r in result.get("sizes", []):
        if r["requested"] == size:
            return r
    return None


def _holdback(parts: dict, floor: float | None, hot: dict | None, *, limit: float) -> str:
    """Note naming the part that holds a missed target back, why, and its hot spots."""
    items = [(k, v["median_ms"]) for k, v in parts.items() if v.get("median_ms") is not None]
    total = sum(ms for _, ms in items) or 1.0
    items.sort(key=lambda kv: -kv[1])
    if not items:
        return "no stage times"
    bits = []
    for name, ms in items[:2]:
        r = _ratio(ms, floor)
        bits.append(f"{name} {ms:.1f} ms = {r:.1f}x floor ({100 * ms / total:.0f}%)")
    top = items[0][0]
    note = "held back by " + "; then ".join(bits)
    if items[0][1] / (floor or 1.0) > limit:
        note += f" -- {top} alone exceeds the target"
    why = _STAGE_WHY.get(top)
    if why:
        note += f". Why: {why}"
    if hot:
        spots = hot.get("by_stage", {}).get(top) or []
        spots = [h for h in spots if h["self_ms"] >= 0.05][:3]
        if spots:
            note += ". Hot spots (self ms/call): " + ", ".join(
                f"{h['function']} {h['self_ms']:.2f}" for h in spots)
    return note


def _targets(result: dict) -> list:
    floor = result["floor"]["median_ms"]
    hot = result.get("hotspots", {})
    out = []
    for t in BENCH_TARGETS:
        row = dict(t)
        measured, parts, hk = None, None, None
        if t["id"].startswith("sense-"):
            r = _row_of(result, int(t["id"].split("-")[1]))
            if r:
                measured = r["sense"]["ratio"]
                parts = r["stages"]
                hk = hot.get(t["id"])
        elif t["id"] == "prime-2000":
            r = _row_of(result, 2000)
            if r:
                measured = r["prime"]["ratio"]
                parts = {"prime": r["prime"]}
                hk = hot.get("prime-2000")
        elif t["id"] == "end-to-end-process" and result.get("process"):
            rows = [r for r in result["process"]["rows"]
                    if r["method"] == "default" and r["kind"] == "moving"]
            if rows:
                measured = rows[0]["ratio"]
                r0 = rows[0]
                if r0.get("steady_ms") is not None:
                    # per frame = steady + the first frame's one-time extra over the lines
                    parts = {"steady per frame": {"median_ms": r0["steady_ms"]},
                             "first-frame extra / lines": {
                                 "median_ms": r0["first_frame_extra_ms"] / r0["lines"]}}
                else:
                    parts = {"per frame": {"median_ms": r0["per_frame_ms"]}}
        elif t["id"] == "wall" and "wall" in result:
            measured = result["wall"]["ratio"]
            parts = {"wall": result["wall"]}
            hk = hot.get("wall")
        elif t["id"] in ("end-to-end", "end-to-end-priming"):
            key = "end_to_end" if t["id"] == "end-to-end" else "end_to_end_priming"
            if key in result:
                c = result[key]["components"]
                measured = c["total"]["ratio"]
                parts = {k: c[k] for k in E2E_COMPONENTS if k not in ("total", "sense")}
                parts.update({name: v for name, v in result[key]["stages"].items()})
                hk = hot.get(t["id"])
        row["measured_ratio"] = measured
        if measured is None:
            row["met"] = None
            row["note"] = "not measured in this run"
        else:
            row["met"] = bool(measured <= t["max_ratio"])
            row["note"] = "" if row["met"] else _holdback(parts, floor, hk,
                                                          limit=t["max_ratio"])
        out.append(row)
    return out


def _fmt(v, spec=".1f", none="–"):
    if v is None:
        return none
    return format(v, spec)


def bench_markdown(result: dict) -> str:
    """The benchmark (and scaling / peers sections when present) as Markdown."""
    out = []
    m = result.get("machine", {})
    out.append("# bpcsp bench")
    out.append("")
    if m:
        libs = ", ".join(f"{k} {v}" for k, v in m.get("libraries", {}).items() if v)
        thr = m.get("threads", {})
        out.append(f"- CPU: {m.get('cpu')} ({m.get('logical_cpus')} logical CPUs); "
                   f"pinned to CPU {thr.get('pinned_cpu')}, cv2 threads "
                   f"{thr.get('cv2_threads')}")
        out.append(f"- {m.get('platform')}, Python {m.get('python')}; {libs}")
        if m.get("env"):
            out.append(f"- thread env: {m['env']}")
    if "floor" in result:
        f = result["floor"]
        out.append(f"- floor: {_fmt(f['median_ms'], '.3f')} ms median (min "
                   f"{_fmt(f['min_ms'], '.3f')}, p90 {_fmt(f['p90_ms'], '.3f')}, n={f['n']}) = "
                   f"{f['definition']}")
        out.append(f"- {len(result['frames'])} frames ({result['data_dir']}), {result['repeats']}"
                   f" repeats after {result['warmup']} warm-up; medians per frame, then over "
                   f"frames; every figure is x floor")
    if result.get("sizes"):
        sizes = result["sizes"]
        out.append("")
        out.append("## sense() stages and prime(), x floor")
        out.append("")
        out.append("| stage | " + " | ".join(f"{int(r['requested'])} bp" for r in sizes) + " |")
        out.append("|---|" + "---:|" * len(sizes))
        for name, label in BENCH_STAGES + (("other", "other (outside sense's timer)"),):
            out.append(f"| {label} | " + " | ".join(
                _fmt(r["stages"].get(name, {}).get("ratio"), ".2f") for r in sizes) + " |")
        out.append("| **sense() total** | " + " | ".join(
            f"**{_fmt(r['sense']['ratio'], '.1f')}**" for r in sizes) + " |")
        out.append("| **prime()** | " + " | ".join(
            f"**{_fmt(r['prime']['ratio'], '.2f')}**" for r in sizes) + " |")
        out.append("| sense() ms | " + " | ".join(
            _fmt(r["sense"]["median_ms"], ".1f") for r in sizes) + " |")
        out.append("| prime() ms | " + " | ".join(
            _fmt(r["prime"]["median_ms"], ".2f") for r in sizes) + " |")
        for key in ("image_features", "matches", "pairs_examined", "pairs", "fits_wave2",
                    "valid", "clusters", "accepted"):
            out.append(f"| {key} (median) | " + " | ".join(
                _fmt(r["counts"].get(key), ".0f") for r in sizes) + " |")
    for key in ("end_to_end", "end_to_end_priming"):
        if not result.get(key):
            continue
        e = result[key]
        c = e["components"]
        out.append("")
        out.append(f"## detect --batch, per image, x floor ({e.get('method', 'priming')} method)")
        out.append("")
        rng_ = e.get("backprojections_range") or [None, None]
        out.append(f"Back-projections sensed: median {_fmt(e.get('backprojections'), '.0f')} "
                   f"per frame ({_fmt(rng_[0], '.0f')}-{_fmt(rng_[1], '.0f')}).  The median "
                   f"frame; the mean over frames: {_fmt(c['total'].get('mean_ratio'), '.1f')}x "
                   f"({_fmt(c['total'].get('mean_ms'), '.1f')} ms).")
        out.append("")
        keys = [k for k in E2E_COMPONENTS if k in c]
        out.append("| " + " | ".join(_E2E_LABELS.get(k, k) for k in keys) + " |")
        out.append("|" + "---:|" * len(keys))
        out.append("| " + " | ".join(f"{_fmt(c[k]['ratio'], '.1f')} "
                                     f"({_fmt(c[k]['median_ms'], '.1f')} ms)"
                                     for k in keys) + " |")
        out.append("")
        cpu = e.get("cpu") or {}
        if cpu.get("median_ms") is not None:
            out.append(f"In CPU time (`time.process_time` of the same calls, over the "
                       f"floor's CPU time in the same loop, {_fmt(cpu.get('floor_ms'), '.2f')} "
                       f"ms): the median frame {_fmt(cpu['median_ms'], '.1f')} ms = "
                       f"**{_fmt(cpu.get('ratio'), '.1f')}x** (the wall clock's ratio moves "
                       "with other processes' load, this one much less).")
            out.append("")
        n_fr = len(result.get("frames", []))
        line = [v for v in e["stages"].values() if v.get("line") and v.get("frames")]
        bottom = [v for v in e["stages"].values() if not v.get("line") and v.get("frames")]
        if line:
            out.append(f"Line sensing stages inside sense (top-down on the bound wall's "
                       f"line, on {max(v['frames'] for v in line)} of {n_fr} frames): "
                       + ", ".join(f"{v['label']} {_fmt(v['ratio'], '.2f')}" for v in line))
            out.append("")
        if bottom:
            out.append(f"Bottom-up sense() stages inside sense (on "
                       f"{max(v['frames'] for v in bottom)} of {n_fr} frames; median over "
                       "frames, mean in brackets): " + ", ".join(
                           f"{v['label']} {_fmt(v['ratio'], '.1f')} "
                           f"({_fmt(v.get('mean_ratio'), '.1f')})" for v in bottom))
        elif not line:
            out.append("sense() stages inside: none ran")
        if e.get("errors"):
            out.append(f"errors: {e['errors']}")
    if result.get("process"):
        from ._bench_process import process_markdown

        out.extend(process_markdown(result["process"], result["floor"]["median_ms"]))
    if result.get("wall"):
        w = result["wall"]
        out.append("")
        out.append("## wall detector, per frame, x floor")
        out.append("")
        out.append(f"`{w['what']}`: {_fmt(w['ratio'], '.1f')}x "
                   f"({_fmt(w['median_ms'], '.1f')} ms), a wall found on {w['found']} of "
                   f"{w['frames']} frames")
        h = result.get("wall_half")
        if h:
            out.append("")
            out.append(f"`{h['what']}`: {_fmt(h['ratio'], '.1f')}x "
                       f"({_fmt(h['median_ms'], '.1f')} ms), a wall found on {h['found']} of "
                       f"{h['frames']} frames")
    if result.get("targets"):
        out.append("")
        out.append("## Targets (single process, one core)")
        out.append("")
        out.append("| target | limit | measured | met | note |")
        out.append("|---|---:|---:|:---:|---|")
        for t in result["targets"]:
            met = "–" if t["met"] is None else ("yes" if t["met"] else "**no**")
            out.append(f"| {t['what']} | {t['max_ratio']:.0f}x | "
                       f"{_fmt(t['measured_ratio'], '.1f')}x | {met} | {t['note']} |")
    if result.get("hotspots"):
        out.append("")
        out.append("## Hot spots (cProfile, one call per frame; self ms per call)")
        for key, h in result["hotspots"].items():
            out.append("")
            out.append(f"**{key}**: " + "; ".join(
                f"{x['function']} {x['self_ms']:.2f} ({x['calls']:g} calls)"
                for x in h["top"][:6]))
            by = h.get("by_stage", {})
            tot = {st: sum(x["self_ms"] for x in rows) for st, rows in by.items()}
            for st in sorted(tot, key=lambda k: -tot[k])[:3]:
                if not by[st] or tot[st] <= 0:
                    continue
                out.append(f"  - {st}: " + "; ".join(
                    f"{x['function']} {x['self_ms']:.2f}" for x in by[st][:4]))
    if result.get("scaling"):
        out.append("")
        out.append(scaling_markdown(result["scaling"]))
    if result.get("peers"):
        out.append("")
        out.append(peers_markdown(result["peers"]))
    return "\n".join(out) + "\n"


# --------------------------------------------------------------------------- scaling


def controlled_features(primed, n: int, *, base=None, tol=None, rng=None, spread: float = 0.05,
                        max_rounds: int = 40):
    """Image features under which every bp_feature has at least ``n`` wave-1 candidates.

    Starting from ``base`` (e.g. a frame's image features; none by default), jittered
    copies of the bp_features short of ``n`` candidates are added (midpoint within
    ``spread`` image widths, angle within 2 deg, length within 10%: all well inside the
    wave-1 tolerances) until none is short.  With ``max_matches_per_feature = N <= n``
    every bp_feature then keeps exactly N matches, so the pairs examined are exactly
    ``L*N - 1`` (second-order) and ``C(L,2)*N^2`` (exhaustive) per back-projection.

    Returns
    -------
    OrientedEdges
    """
    from ..features import OrientedEdges
    from ..features._matching import WAVE1, similarity

    tol = tol or WAVE1
    rng = rng if rng is not None else np.random.default_rng(0)
    bp = primed.bp_features
    width = float(bp.image_width)
    if base is None:
        base = OrientedEdges.empty(width)
    p1, p2, owner = [base.p1], [base.p2], [base.owner]
    next_owner = int(base.owner.max()) + 1 if len(base) else 0
    mid_bp = bp.midpoints_px
    len_bp = bp.lengths_px
    for _ in range(max_rounds):
        cur1, cur2 = np.concatenate(p1), np.concatenate(p2)
        cur = OrientedEdges(cur1, cur2, np.zeros(len(cur1), int), width)
        counts = np.zeros(len(bp), int)
        if len(cur):
            for start in range(0, len(bp), 2048):
                sl = slice(start, start + 2048)
                _, ok = similarity(bp.x[sl, None], bp.y[sl, None], bp.length[sl, None],
                                   bp.angle[sl, None], cur.x[None], cur.y[None],
                                   cur.length[None], cur.angle[None], tol)
                counts[sl] = ok.sum(1)
        short = np.flatnonzero(counts < n)
        if len(short) == 0:
            break
        # add a quarter of the deficit (at least one) per short feature: copies also
        # serve the feature's neighbours, so the set stays near the minimum
        k = np.maximum(1, (n - counts[short] + 3) // 4)
        src = np.repeat(short, k)
        r = spread * width * np.sqrt(rng.uniform(0, 1, len(src)))
        phi = rng.uniform(0, 2 * np.pi, len(src))
        mid = mid_bp[src] + np.c_[r * np.cos(phi), r * np.sin(phi)]
        ang = bp.angle[src] + np.radians(rng.uniform(-2, 2, len(src)))
        half = 0.5 * len_bp[src] * rng.uniform(0.9, 1.1, len(src))
        d = np.c_[np.cos(ang), np.sin(ang)] * half[:, None]
        p1.append(mid - d)
        p2.append(mid + d)
        owner.append(np.arange(next_owner, next_owner + len(src)))
        next_owner += len(src)
    else:  # pragma: no cover - only with absurd n
        raise RuntimeError(f"could not give every bp_feature {n} candidates")
    return OrientedEdges(np.concatenate(p1), np.concatenate(p2), np.concatenate(owner), width)


def _loglog_slope(x, y) -> float | None:
    x = np.asarray(x, float)
    y = np.asarray(y, float)
    ok = (x > 0) & (y > 0) & np.isfinite(y)
    if ok.sum() < 2:
        return None
    return float(np.polyfit(np.log(x[ok]), np.log(y[ok]), 1)[0])


def run_scaling(ns: Sequence[int] = (5, 10, 20, 40, 80), *, frame: int = 0, data_dir=None,
                seed: int = 0, backprojections: int = 110, repeats: int = 5, warmup: int = 1,
                modes: Sequence[str] = ("second-order", "exhaustive"), out_dir=None,
                pin: bool = True, primed=None, image_features=None, floor_image=None,
                progress: bool = False) -> dict:
    """Pairs examined and time against the matches per feature N, for both pairings.

    Parameters
    ----------
    ns : sequence of int
        Matches kept per bp_feature (``SenseParams.max_matches_per_feature``).
    frame : int
        Protocol frame whose image features and camera pose are used.
    backprojections : int
        Back-projections (drawn from the frame's pose space).
    out_dir : path, optional
        Where to write ``scaling.png`` (the log-log plot).
    primed, image_features, floor_image : optional
        Controlled inputs instead of a protocol frame (tests): a BackProjections, the
        base image features, an image for the floor.

    Returns
    -------
    dict
        ``rows`` (per mode and N: pairs examined in total and per back-projection, the
        closed form ``L*N-1`` / ``C(L,2)*N^2``, exact or not, pairs kept, stage ms and
        ratios), ``exponents`` (least-squares slopes on log-log), ``pair_ratio`` at
        N=10 against the thesis's 39 vs 600, ``plot``.

    Notes
    -----
    The image features are the frame's own plus jittered clutter copies of the
    bp_features (:func:`controlled_features`), enough that every bp_feature has at least
    max(ns) wave-1 candidates: N is then controlled exactly.  Wave 2 is asked for more
    distinct features than the model has, so no fit reaches pose estimation: the study
    times the stages that the pairing drives (pairing, fits, wave 2) and nothing else.
    """
    from ..engine import NoValidator, SenseParams, prime, sense
    from ..features import extract_oriented_edges

    ns = sorted({int(n) for n in ns})
    edges = _edge_params()
    src = {}
    with single_core(pin) as threads:
        if primed is None:
            base, lines = protocol_frames(frame + 1, data_dir=data_dir, seed=seed,
                                          progress=progress)
            f = _Frame(base, lines[frame], {})
            smp, _ = samples_of_size(f.detector, backprojections,
                                     rng=np.random.default_rng([seed, frame, backprojections]))
            primed = prime(f.detector.target.model, f.camera, f.camera_in_base, smp)
            image_features = extract_oriented_edges(f.image, edges)
            floor_image = f.image
            src = {"frame": f.name}
        n_edges = len(primed.model.edges)
        imf = controlled_features(primed, max(ns), base=image_features,
                                  rng=np.random.default_rng(seed))
        floors = []
        rows = []
        params0 = SenseParams(refine=False, min_matched_features=n_edges + 1)
        for mode in modes:
            for n in ns:
                p = params0.with_(pairing=mode, max_matches_per_feature=n)
                times = []
                counts = None
                rep, spent = 0, 0.0
                # at least `repeats` timed runs; cheap calls repeat up to 0.3 s / 15 runs
                while rep < warmup + repeats or (spent < 0.3 and rep < warmup + 15):
                    fl = floor_ms(floor_image, edges) if floor_image is not None else None
                    t0 = time.perf_counter()
                    r = sense(None, primed, params=p, validator=NoValidator(),
                              image_features=imf)
                    rep += 1
                    if rep <= warmup:
                        continue
                    spent += time.perf_counter() - t0
                    if fl is not None:
                        floors.append(fl)
                    times.append(dict(r.times_ms))
                    counts = dict(r.counts)
                nb = int(counts["backprojections"])
                expect = nb * (n_edges * n - 1) if mode == "second-order" else \
                    nb * (n_edges * (n_edges - 1) // 2) * n * n
                med = {k: _median([t.get(k, 0.0) for t in times])
                       for k in ("wave1", "pairing", "fits", "wave2")}
                rows.append({
                    "mode": mode, "N": n, "backprojections": nb, "L": n_edges,
                    "matches": int(counts["matches"]),
                    "pairs_examined": int(counts["pairs_examined"]),
                    "pairs_examined_per_bp": counts["pairs_examined"] / max(1, nb),
                    "expected": int(expect),
                    "expected_per_bp": expect / max(1, nb),
                    "exact": int(counts["pairs_examined"]) == int(expect),
                    "pairs": int(counts["pairs"]), "fits": int(counts["fits"]),
                    "ms": med,
                    "pairing_ms": med["pairing"],
                    "downstream_ms": sum(med[k] for k in ("pairing", "fits", "wave2")),
                })
    floor_med = _median(floors)
    for r in rows:
        r["pairing_ratio"] = _ratio(r["pairing_ms"], floor_med)
        r["downstream_ratio"] = _ratio(r["downstream_ms"], floor_med)
    exps = {}
    for mode in modes:
        rr = [r for r in rows if r["mode"] == mode]
        x = [r["N"] for r in rr]
        hi = [r for r in rr if r["N"] >= 20]
        xh = [r["N"] for r in hi]
        exps[mode] = {
            "pairs_examined": _loglog_slope(x, [r["pairs_examined_per_bp"] for r in rr]),
            "pairing_time": _loglog_slope(x, [r["pairing_ms"] for r in rr]),
            "pairing_fits_wave2_time": _loglog_slope(x, [r["downstream_ms"] for r in rr]),
            # without the fixed per-call overhead that flattens the small-N end
            "pairing_time_n_ge_20": _loglog_slope(xh, [r["pairing_ms"] for r in hi]),
            "pairing_fits_wave2_time_n_ge_20": _loglog_slope(xh, [r["downstream_ms"]
                                                                  for r in hi]),
        }
    # the thesis's example: L = 4 features, N = 10 matches each
    def per_bp(mode, n):
        for r in rows:
            if r["mode"] == mode and r["N"] == n:
                return r["pairs_examined_per_bp"]
        return (n_edges * n - 1) if mode == "second-order" else \
            n_edges * (n_edges - 1) / 2 * n * n
    so, ex = per_bp("second-order", 10), per_bp("exhaustive", 10)
    result = {
        "schema": "bpcsp-bench-scaling/1",
        "machine": machine_info(threads), **src,
        "backprojections": int(len(primed)), "L": n_edges,
        "image_features": int(len(imf)),
        "image_features_base": int(len(image_features)) if image_features is not None else 0,
        "floor_ms": floor_med, "ns": ns, "modes": list(modes), "rows": rows,
        "exponents": exps,
        "pair_ratio": {"N": 10, "second_order_per_bp": so, "exhaustive_per_bp": ex,
                       "ratio": ex / so if so else None,
                       "thesis": {"second_order_per_bp": 39, "exhaustive_per_bp": 600,
                                  "ratio": 600 / 39}},
        "notes": ("N controlled exactly by clutter copies of the bp_features (every "
                  "bp_feature has >= max(N) wave-1 candidates); wave 2 is asked for more "
                  "distinct features than the model has, so no fit reaches pose "
                  "estimation. N log N has a local log-log slope of 1 + 1/ln N "
                  "(1.6 at N=5, 1.2 at N=80); N^2 has 2."),
    }
    if out_dir is not None:
        result["plot"] = str(plot_scaling(result, Path(out_dir) / "scaling.png"))
    return _plain(result)


def plot_scaling(scaling: dict, path) -> Path:
    """Log-log plot of pairs examined per back-projection and pairing time against N."""
    from matplotlib.figure import Figure

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig = Figure(figsize=(10, 4.2), layout="constrained")
    ax1, ax2 = fig.subplots(1, 2)
    colors = {"second-order": "#1f77b4", "exhaustive": "#d62728"}
    for mode in scaling["modes"]:
        rr = [r for r in scaling["rows"] if r["mode"] == mode]
        x = np.array([r["N"] for r in rr], float)
        e = scaling["exponents"][mode]
        c = colors.get(mode, "k")
        ax1.plot(x, [r["pairs_examined_per_bp"] for r in rr], "o-", color=c,
                 label=f"{mode} (slope {_fmt(e['pairs_examined'], '.2f')})")
        ax1.plot(x, [r["expected_per_bp"] for r in rr], ":", color=c, lw=1)
        ax2.plot(x, [r["pairing_ms"] for r in rr], "o-", color=c,
                 label=f"{mode} pairing (slope {_fmt(e['pairing_time'], '.2f')})")
        ax2.plot(x, [r["downstream_ms"] for r in rr], "s--", color=c, alpha=0.6,
                 label=f"{mode} pairing+fits+wave 2 "
                       f"(slope {_fmt(e['pairing_fits_wave2_time'], '.2f')})")
    pr = scaling["pair_ratio"]
    ax1.plot([10, 10], [39, 600], "k*", ms=9, label="thesis example (39 vs 600)")
    from matplotlib.ticker import FixedLocator, NullFormatter, NullLocator

    ns = sorted({r["N"] for r in scaling["rows"]})
    for ax in (ax1, ax2):
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.xaxis.set_major_locator(FixedLocator(ns))
        ax.xaxis.set_minor_locator(NullLocator())
        ax.xaxis.set_minor_formatter(NullFormatter())
        ax.set_xticklabels([str(n) for n in ns])
        ax.set_xlabel("matches per feature N")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    ax1.set_ylabel("pairs examined per back-projection")
    ax1.set_title(f"L = {scaling['L']}; at N=10: {_fmt(pr['second_order_per_bp'], '.0f')} vs "
                  f"{_fmt(pr['exhaustive_per_bp'], '.0f')}")
    ax2.set_ylabel("ms (median)")
    ax2.set_title(f"{scaling['backprojections']} back-projections, "
                  f"{scaling['image_features']} image features")
    fig.savefig(path, dpi=110)
    return path


def scaling_markdown(scaling: dict) -> str:
    out = ["## Scaling of the pairing (pairs examined and time against N)", ""]
    out.append(f"{scaling['backprojections']} back-projections of L = {scaling['L']} features, "
               f"{scaling['image_features']} image features ({scaling['image_features_base']} "
               f"of the frame + clutter); floor {_fmt(scaling['floor_ms'], '.3f')} ms.")
    out.append("")
    out.append("| pairing | N | pairs examined / bp | closed form | exact | pairs kept | "
               "pairing ms | x floor | pairing+fits+wave 2 ms | x floor |")
    out.append("|---|---:|---:|---:|:---:|---:|---:|---:|---:|---:|")
    for r in scaling["rows"]:
        form = "L·N−1" if r["mode"] == "second-order" else "C(L,2)·N²"
        out.append(f"| {r['mode']} | {r['N']} | {r['pairs_examined_per_bp']:.1f} | "
                   f"{form} = {r['expected_per_bp']:.0f} | {'yes' if r['exact'] else 'no'} | "
                   f"{r['pairs']} | {_fmt(r['pairing_ms'], '.2f')} | "
                   f"{_fmt(r['pairing_ratio'], '.2f')} | {_fmt(r['downstream_ms'], '.2f')} | "
                   f"{_fmt(r['downstream_ratio'], '.2f')} |")
    out.append("")
    out.append("Fitted log-log exponents (least squares):")
    out.append("")
    out.append("| pairing | pairs examined | pairing time (all N / N ≥ 20) | "
               "pairing+fits+wave 2 time (all N / N ≥ 20) |")
    out.append("|---|---:|---:|---:|")
    for mode, e in scaling["exponents"].items():
        out.append(f"| {mode} | {_fmt(e['pairs_examined'], '.2f')} | "
                   f"{_fmt(e['pairing_time'], '.2f')} / "
                   f"{_fmt(e.get('pairing_time_n_ge_20'), '.2f')} | "
                   f"{_fmt(e['pairing_fits_wave2_time'], '.2f')} / "
                   f"{_fmt(e.get('pairing_fits_wave2_time_n_ge_20'), '.2f')} |")
    pr = scaling["pair_ratio"]
    out.append("")
    out.append(f"Pairs per back-projection at N = 10: {_fmt(pr['second_order_per_bp'], '.0f')} "
               f"(second-order) vs {_fmt(pr['exhaustive_per_bp'], '.0f')} (exhaustive), "
               f"{_fmt(pr['ratio'], '.1f')}x fewer; thesis: 39 vs 600 "
               f"({pr['thesis']['ratio']:.1f}x). Thesis claim: ~N log N vs N².")
    out.append("")
    out.append(scaling["notes"])
    if scaling.get("plot"):
        out.append("")
        out.append(f"![scaling]({Path(scaling['plot']).name})")
    return "\n".join(out)


# --------------------------------------------------------------------------- peers


def run_peers(frames: int = 12, *, data_dir=None, seed: int = 0, methods=None,
              linemod: bool = True, linemod_params=None, pin: bool = True,
              progress: bool = False) -> dict:
    """Priming, its peers (baseline, LINE-2D) on the same frames: TP/FP, strict, time.

    Parameters
    ----------
    methods : sequence of str, optional
        Detector methods (``bpcsp.detectors.METHODS``); all by default.
    linemod : bool
        Run OpenCV's LINE-2D (skipped with a note when cv2.linemod is absent).
    linemod_params : Line2DParams, optional

    Returns
    -------
    dict
        ``methods``: per method, TP rate, FP rate (frames with a false positive), mean
        false positives per frame, strict rate, median translation error of the TPs,
        median time per frame (ms and x floor), split into preparation (Detector +
        prime, or LINE-2D training) and detection; ``skipped`` notes.

    Notes
    -----
    Every frame has its own camera pose, so each method prepares per frame as
    ``detect --batch`` does: priming builds a Detector and primes, LINE-2D renders and
    adds its templates (from the same pose samples priming uses).  The first frame is
    run once untimed per method to warm up.  LINE-2D is reported twice: every match
    above the threshold after pose NMS, and the single best match.
    """
    from ..detectors import METHODS, Detector
    from ._linemod import LINEMOD_MISSING, Line2D, Line2DParams, linemod_available
    from ._scoring import score_image

    methods = list(methods or METHODS)
    base, lines = protocol_frames(frames, data_dir=data_dir, seed=seed, progress=progress)
    edges = _edge_params()
    cameras: dict = {}
    floors = []
    skipped = []
    use_lm = bool(linemod)
    if use_lm and not linemod_available():
        skipped.append(LINEMOD_MISSING)
        use_lm = False
    names = list(methods) + (["line2d", "line2d-top1"] if use_lm else [])
    per = {m: [] for m in names}
    lm_params = linemod_params or Line2DParams()
    with single_core(pin) as threads:
        fr = [_Frame(base, ln, cameras) for ln in lines]
        for it, k in enumerate([0] + list(range(len(fr)))):
            warm = it == 0
            f = fr[k]
            for m in methods:
                fl = floor_ms(f.image, edges)
                if not warm:
                    floors.append(fl)
                t0 = time.perf_counter()
                det = Detector(f.target, f.camera, f.camera_in_base, method=m)
                if m != "baseline":
                    det.prime()
                t1 = time.perf_counter()
                res = det.detect(f.image)
                t2 = time.perf_counter()
                if warm:
                    continue
                dets = [d.to_dict() for d in res.detections]
                per[m].append(_score(score_image, dets, f, (t1 - t0) * 1e3, (t2 - t1) * 1e3))
            if use_lm:
                fl = floor_ms(f.image, edges)
                if not warm:
                    floors.append(fl)
                t0 = time.perf_counter()
                samples = Detector(f.target, f.camera, f.camera_in_base,
                                   method="priming").samples()
                lm = Line2D(f.detector.target.model, f.camera, f.camera_in_base, samples,
                            params=lm_params, entity=f.detector.target.entity).train()
                t1 = time.perf_counter()
                dets, _ = lm.detect(f.image)
                t2 = time.perf_counter()
                if warm:
                    continue
                per["line2d"].append(_score(score_image, dets, f, (t1 - t0) * 1e3,
                                            (t2 - t1) * 1e3, n_templates=lm.n_templates))
                per["line2d-top1"].append(_score(score_image, dets[:1], f, (t1 - t0) * 1e3,
                                                 (t2 - t1) * 1e3, n_templates=lm.n_templates))
    floor_med = _median(floors)
    summary = {}
    for m in names:
        rows = per[m]
        n = len(rows)
        tp = [r["tp"] for r in rows]
        errs = [r["trans_err"] for r in rows if r["trans_err"] is not None]
        rot = [r["rot_err_deg"] for r in rows if r["rot_err_deg"] is not None]
        prep = _median([r["prepare_ms"] for r in rows])
        dt = _median([r["detect_ms"] for r in rows])
        tot = _median([r["prepare_ms"] + r["detect_ms"] for r in rows])
        summary[m] = {
            "frames": n, "tp_rate": sum(tp) / n if n else None,
            "fp_rate": sum(r["n_fp"] > 0 for r in rows) / n if n else None,
            "fp_per_frame": sum(r["n_fp"] for r in rows) / n if n else None,
            "strict_rate": sum(r["strict"] for r in rows) / n if n else None,
            "median_trans_err_m": _median(errs), "median_rot_err_deg": _median(rot),
            "prepare_ms": prep, "detect_ms": dt, "total_ms": tot,
            "total_ratio": _ratio(tot, floor_med), "detect_ratio": _ratio(dt, floor_med),
            "prepare_ratio": _ratio(prep, floor_med),
            "n_templates": _median([r.get("n_templates") for r in rows
                                    if r.get("n_templates") is not None]),
            "per_frame": rows,
        }
    result = {
        "schema": "bpcsp-bench-peers/1", "machine": machine_info(threads),
        "data_dir": str(base), "frames": [f.name for f in fr], "floor_ms": floor_med,
        "methods": summary, "skipped": skipped,
        "linemod_params": dict(lm_params.__dict__) if use_lm else None,
        "notes": ("per frame, as detect --batch: each frame has its own camera pose, so "
                  "'prepare' is Detector + prime() (priming), LINE-2D template rendering + "
                  "addTemplate (same pose samples as priming); TP within 0.3 m, strict "
                  "<= 2 cm and <= 2 deg (thesis 5.5). LINE-2D poses: template pose moved "
                  "on its height plane by the match's pixel shift."),
    }
    return _plain(result)


def _score(score_image, dets, f, prep_ms, det_ms, **extra) -> dict:
    s = score_image(dets, f.ground_truth, entity=f.detector.target.entity)
    return {"image": f.name, "tp": bool(s.tp), "n_fp": int(s.n_fp), "strict": bool(s.strict),
            "n_det": len(dets), "trans_err": s.trans_err,
            "rot_err_deg": (math.degrees(s.rot_err_geodesic_rad)
                            if s.rot_err_geodesic_rad is not None else None),
            "prepare_ms": prep_ms, "detect_ms": det_ms, **extra}


def peers_markdown(peers: dict) -> str:
    out = ["## Peers on the same frames", ""]
    out.append(f"{len(peers['frames'])} frames; floor {_fmt(peers['floor_ms'], '.3f')} ms.")
    out.append("")
    out.append("| method | TP | FP | FP/frame | strict | median err (m / deg) | "
               "time/frame x floor (ms) | prepare x | detect x |")
    out.append("|---|---:|---:|---:|---:|---:|---:|---:|---:|")
    for m, s in peers["methods"].items():
        out.append(f"| {m} | {_fmt(s['tp_rate'], '.2f')} | {_fmt(s['fp_rate'], '.2f')} | "
                   f"{_fmt(s['fp_per_frame'], '.1f')} | {_fmt(s['strict_rate'], '.2f')} | "
                   f"{_fmt(s['median_trans_err_m'], '.3f')} / "
                   f"{_fmt(s['median_rot_err_deg'], '.1f')} | "
                   f"{_fmt(s['total_ratio'], '.1f')} ({_fmt(s['total_ms'], '.1f')}) | "
                   f"{_fmt(s['prepare_ratio'], '.1f')} | {_fmt(s['detect_ratio'], '.1f')} |")
    for note in peers.get("skipped", []):
        out.append("")
        out.append(f"- {note}")
    out.append("")
    out.append(peers["notes"])
    return "\n".join(out)


# --------------------------------------------------------------------------- CLI
