"""Every script in examples/ runs, in a fresh interpreter, with a small argument set.

A new script without an entry in SMOKE fails test_every_example_has_a_smoke_run: add one.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = ROOT / "examples"

#: script (relative to examples/) -> (arguments; {tmp} is a fresh folder), and the lines
#: (regular expressions) its output must contain.
SMOKE = {
    "record_bag.py": (
        ["--out", "{tmp}/run.mcap", "--frames", "5"],
        [r"^wrote .*run\.mcap: 5 frames, 15 outlines$"]),
    "topdown_sensing.py": (
        ["{tmp}/sensing.png"],
        [r"^wrote .*sensing\.png: Canny covers the long edges \d+% / \d+%, top-down support "
         r"\d+% / \d+%$"]),
    "scaleout_identical.py": (
        ["{tmp}/data", "--scenario", "easy", "--angle", "0"],
        [r"^one process +[0-9a-f]{16}  4 lines$", r"^--jobs 2 +[0-9a-f]{16}  4 lines$",
         r"^identical: True "]),
    "thermostat/detect_thermostat.py": (
        ["--scenes", "1", "--draw", "{tmp}/draw"],
        [r"^ontology residential\+thermostat: thermostat -> ",
         r"^a00_d1\.75_r0: thermostat at xyz=\(.*error [0-4]\.\d cm",
         r"decoy at 50 in: not reported",
         r"^position error: median [0-4]\.\d cm, max [0-4]\.\d cm over 1 images"]),
}


def _has_dask():
    try:
        import dask.distributed  # noqa: F401
    except ImportError:
        return False
    return True


def _scripts():
    return sorted(p.relative_to(EXAMPLES).as_posix() for p in EXAMPLES.rglob("*.py"))


def test_every_example_has_a_smoke_run():
    assert _scripts(), "no example scripts found"
    assert set(_scripts()) == set(SMOKE)


@pytest.mark.parametrize("script", sorted(SMOKE))
def test_example_runs(script, tmp_path):
    args, expected = SMOKE[script]
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(
        [str(ROOT)] + [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p])}
    proc = subprocess.run([sys.executable, str(EXAMPLES / script),
                           *[a.format(tmp=tmp_path) for a in args]],
                          cwd=tmp_path, env=env, capture_output=True, text=True, timeout=240)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    if script == "scaleout_identical.py" and _has_dask():
        expected = expected + [r"^dask +[0-9a-f]{16}  4 lines$"]
    for pattern in expected:
        assert re.search(pattern, proc.stdout, re.M), (pattern, proc.stdout[-2000:])
    if script == "thermostat/detect_thermostat.py":
        drawn = sorted(p.name for p in (tmp_path / "draw").iterdir())
        assert drawn == ["a00_d1.75_r0.png", "a00_d1.75_r0_detected.png"]
