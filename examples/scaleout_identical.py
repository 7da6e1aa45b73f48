"""detect --batch in one process, on a local pool and on a Dask cluster: identical output.

Synthesizes (or reuses) the quick protocol set (60 images), runs the batch three ways
with timing left out, and prints the SHA-256 of each output.

    python examples/scaleout_identical.py [DATA_DIR] [--scenario NAME] [--angle DEG]

``--scenario`` / ``--angle`` keep one scenario / one viewing angle of the protocol (a
smaller set: ``--scenario easy --angle 0`` is 4 images); use a DATA_DIR of its own.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
import time
from pathlib import Path

from bpcsp.io import read_manifest
from bpcsp.search import run_batch
from bpcsp.synth import write_dataset
from bpcsp.synth.protocol import THESIS_ANGLES_DEG, THESIS_SCENARIOS


def main(data_dir: str = "runs/data-seed0-quick", scenario: str | None = None,
         angle: float | None = None) -> int:
    manifest = write_dataset(data_dir, per_position=1, progress=False,
                             scenarios=(scenario,) if scenario else THESIS_SCENARIOS,
                             angles=(angle,) if angle is not None else THESIS_ANGLES_DEG)
    lines = read_manifest(manifest)
    base = Path(manifest).parent

    def dump(records):
        return "".join(json.dumps(r) + "\n" for r in records)

    outputs = {}
    t = time.perf_counter()
    outputs["one process"] = dump(run_batch(lines, base, timing=False))
    outputs["--jobs 2"] = dump(run_batch(lines, base, jobs=2, timing=False))
    try:
        from dask.distributed import LocalCluster
    except ImportError:
        print("dask.distributed not installed: pip install '.[dask]'")
    else:
        with LocalCluster(n_workers=2, threads_per_worker=1, dashboard_address=None) as cl:
            outputs["dask"] = dump(run_batch(lines, base, timing=False,
                                             scheduler=cl.scheduler_address))
    for name, text in outputs.items():
        print(f"{name:12s} {hashlib.sha256(text.encode()).hexdigest()[:16]}  "
              f"{text.count(chr(10))} lines")
    same = len(set(outputs.values())) == 1
    print(f"identical: {same}  ({time.perf_counter() - t:.0f} s)")
    return 0 if same else 1


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("data_dir", nargs="?", default="runs/data-seed0-quick")
    ap.add_argument("--scenario", choices=THESIS_SCENARIOS)
    ap.add_argument("--angle", type=float)
    a = ap.parse_args()
    sys.exit(main(a.data_dir, a.scenario, a.angle))
