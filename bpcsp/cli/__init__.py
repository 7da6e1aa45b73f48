"""The ``bpcsp`` command line: detect | search | track | synth | experiment | bench | show |
measure-wall | score.

One module per command, each with ``register(subparsers)`` and ``run(args)``.  User
mistakes print one line ``bpcsp: error: ...`` and exit with status 2.
"""

from __future__ import annotations

import argparse
import sys

from ..errors import BpcspError
from . import bench, detect, experiment, measure_wall, score, search, show, synth, track

__all__ = ["main", "build_parser"]

COMMANDS = (detect, search, track, synth, experiment, bench, show, measure_wall, score)


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="bpcsp", description=(
        "Back-projective priming: find objects and their 3-D pose from one calibrated "
        "camera, guided by scene constraints."))
    sub = ap.add_subparsers(dest="command", required=True)
    for command in COMMANDS:
        command.register(sub)
    return ap


def main(argv=None) -> int:
    from .._malloc import keep_freed_memory

    keep_freed_memory()          # frame-sized buffers reused, not page-faulted anew
    ap = build_parser()
    args = ap.parse_args(argv)
    try:
        return args.func(args)
    except (BpcspError, ValueError, OSError) as exc:
        msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        print(f"bpcsp: error: {msg}", file=sys.stderr)
        return 2
    except MemoryError:
        print("bpcsp: error: out of memory", file=sys.stderr)
        return 2
    except KeyboardInterrupt:  # pragma: no cover
        return 130
