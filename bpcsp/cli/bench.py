"""``bpcsp bench``: every stage's time as a ratio to the floor; the scaling study; peers."""

from __future__ import annotations

import sys
from pathlib import Path

from ..errors import InputError

__all__ = ["register", "run"]


def register(subparsers):
    """Add ``bench`` to an argparse subparsers object."""
    b = subparsers.add_parser("bench", help="time per stage against the floor; scaling "
                                            "study; peers")
    b.add_argument("--json", metavar="OUT.json", help="also write the result as JSON here")
    b.add_argument("--frames", type=int, default=12, help="protocol frames (default 12)")
    b.add_argument("--scaling", action="store_true",
                   help="pairing scaling study (pairs and time against N; log-log plot)")
    b.add_argument("--peers", action="store_true",
                   help="baseline and OpenCV LINE-2D beside priming on the same frames")
    b.add_argument("--out", default="runs/bench", metavar="DIR",
                   help="bench.md, bench.json, scaling.png (default runs/bench)")
    b.add_argument("--data", metavar="DIR", help="frame cache (default ~/.cache/bpcsp/"
                                                 "bench-seed<seed>)")
    b.add_argument("--seed", type=int, default=0)
    b.add_argument("--repeats", type=int, default=3, help="timed runs per frame (default 3)")
    b.add_argument("--sizes", default="110,500,2000",
                   help="back-projection counts, comma-separated (default 110,500,2000)")
    b.add_argument("--no-stages", action="store_true",
                   help="skip the stage benchmark (only --scaling / --peers)")
    b.add_argument("--no-pin", action="store_true", help="do not pin to one CPU")
    b.add_argument("--no-process", action="store_true",
                   help="skip the whole-process detect --batch runs (a subprocess per run)")
    b.add_argument("--process-repeats", type=int, default=5, metavar="N",
                   help="whole-process runs per manifest, the fastest counts (default 5)")
    b.set_defaults(func=run)
    return b


def run(args) -> int:
    """Run ``bpcsp bench`` from an argparse Namespace (attributes as register;
    missing ones take their defaults). Prints the Markdown; returns 0."""
    from ..evaluate import (bench_markdown, machine_info, run_bench, run_peers, run_scaling,
                            write_bench_json)

    g = lambda name, default=None: getattr(args, name, default)  # noqa: E731

    def count(name, default):
        """A positive integer option; missing or None takes the default (0 is an error,
        not the default)."""
        v = g(name, None)
        v = default if v is None else v
        if isinstance(v, bool) or not isinstance(v, int) or v < 1:
            raise InputError(f"--{name.replace('_', '-')}: expected a positive integer, "
                             f"got {v!r}")
        return v

    frames = count("frames", 12)
    out_dir = Path(g("out", None) or "runs/bench")
    data = g("data", None)
    seed = g("seed", 0) or 0
    pin = not g("no_pin", False)
    repeats = count("repeats", 3)
    process_repeats = count("process_repeats", 5)
    try:
        sizes = tuple(int(s) for s in str(g("sizes", "110,500,2000")).split(",") if s.strip())
    except ValueError as exc:
        raise InputError(f"--sizes: expected comma-separated integers ({exc})") from None
    if not sizes or min(sizes) < 1:
        raise InputError("--sizes: expected positive integers")
    if out_dir.exists() and not out_dir.is_dir():      # before minutes of benchmarking
        raise InputError("--out: not a directory", source=str(out_dir))
    progress = sys.stderr.isatty()
    result: dict = {}
    if not g("no_stages", False):
        result = run_bench(frames=frames, sizes=sizes, data_dir=data, seed=seed,
                           repeats=repeats, pin=pin, progress=progress,
                           process=not g("no_process", False),
                           process_repeats=process_repeats)
    else:
        result = {"schema": "bpcsp-bench/1", "machine": machine_info()}
    if g("scaling", False):
        result["scaling"] = run_scaling(data_dir=data, seed=seed, out_dir=out_dir, pin=pin,
                                        progress=progress)
    if g("peers", False):
        result["peers"] = run_peers(frames=frames, data_dir=data, seed=seed, pin=pin,
                                    progress=progress)
    md = bench_markdown(result)
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "bench.md").write_text(md)
    write_bench_json(result, out_dir / "bench.json")
    if g("json", None):
        write_bench_json(result, g("json"))
    print(md)
    return 0
