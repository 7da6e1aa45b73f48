"""detect --batch in one process, on a local pool and on a Dask cluster: identical output.

Synthesizes (or reuses) the quick protocol set (60 images), runs the batch three ways
with timing left out, and prints the SHA-256 of each output.

    python examples/scaleout_identical.py [DATA_DIR]
"""

from __future__ import annotations

import hashlib
import json
import sys
import time
from pathlib import Path

from bpcsp.search import read_manifest, run_batch
from bpcsp.synth import write_dataset


def main(data_dir: str = "runs/data-seed0-quick") -> int:
    manifest = write_dataset(data_dir, per_position=1, progress=False)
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
    sys.exit(main(*sys.argv[1:]))
