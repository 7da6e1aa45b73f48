"""examples/topdown_sensing.py: the before/after picture is written and shows what it
says (top-down support of the long edges on the 85-degree low-contrast frame)."""

import importlib.util
import sys
from pathlib import Path

import cv2

EXAMPLE = Path(__file__).resolve().parent.parent / "examples" / "topdown_sensing.py"


def test_picture_written_and_long_edges_supported(tmp_path):
    spec = importlib.util.spec_from_file_location("topdown_sensing", EXAMPLE)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod
    spec.loader.exec_module(mod)
    out = tmp_path / "sensing.png"
    path, coverage, support = mod.picture(str(out))
    img = cv2.imread(path)
    assert img is not None and img.shape[0] > 300 and img.shape[1] > 600
    assert min(support) >= 0.5, support
    assert max(coverage) < 0.5, coverage          # the frame is one Canny misses
