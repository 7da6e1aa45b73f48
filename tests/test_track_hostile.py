"""``bpcsp track`` on broken bags (issue 15's acceptance): a tf without the camera
chain, a camera_info that never arrives, an image encoding it cannot read, a truncated
bag -- each a one-line error (exit 2) or per-frame error records, never a traceback,
and what was already written (frames.jsonl, map.json) kept and valid.

The bags are the small ones of tests/test_sources.py (rosbags writes them); the source
layer's own errors are tested there, this is the command a user runs."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

pytest.importorskip("rosbags")
sys.path.insert(0, str(Path(__file__).parent))
from test_sources import write_bag  # noqa: E402

from bpcsp.cli import main  # noqa: E402


def _track(path, out, capsys, *extra):
    rc = main(["track", str(path), "--out", str(out), "--targets", "wall,outlet", *extra])
    err = capsys.readouterr().err
    assert "Traceback" not in err
    return rc, err.strip()


def _outputs(out):
    """frames.jsonl lines (each valid JSON) and map.json (valid)."""
    lines = [json.loads(s) for s in (out / "frames.jsonl").read_text().splitlines()]
    m = json.loads((out / "map.json").read_text())
    assert m["frame"] == "odom" and isinstance(m["objects"], list)
    return lines, m


def test_tf_without_the_camera_chain_is_a_per_frame_error(tmp_path, capsys):
    rc, _ = _track(write_bag(tmp_path / "bag", tf_camera=False), tmp_path / "out", capsys)
    assert rc == 0
    lines, _ = _outputs(tmp_path / "out")
    assert len(lines) == 6
    for rec in lines:
        assert rec["error"].startswith("no camera pose at t=") and "\n" not in rec["error"]
        assert "camera_optical_frame" in rec["error"]


def test_camera_info_never_arriving_is_one_line_exit_2(tmp_path, capsys):
    rc, err = _track(write_bag(tmp_path / "bag", camera_info=False), tmp_path / "out",
                     capsys)
    assert rc == 2
    assert len(err.splitlines()) == 1 and "camera_info" in err


def test_unreadable_encoding_is_a_per_frame_error(tmp_path, capsys):
    rc, _ = _track(write_bag(tmp_path / "bag", encoding="16UC1"), tmp_path / "out", capsys)
    assert rc == 0
    lines, m = _outputs(tmp_path / "out")
    assert len(lines) == 6 and m["objects"] == []
    assert all(rec["error"].startswith("unsupported image encoding '16UC1'")
               for rec in lines)


@pytest.mark.parametrize("kind", ["mcap", "ros1"])
def test_truncated_bag_is_one_line_exit_2(tmp_path, capsys, kind):
    """A bag cut in the middle (its index or footer lost): rosbags cannot open it --
    one line, exit 2, before anything is written; cut in the header: the same."""
    path = tmp_path / ("in.bag" if kind == "ros1" else "bag")
    write_bag(path, storage="mcap" if kind == "ros1" else kind, n=30)
    data_file = path if kind == "ros1" else next(path.glob("*.mcap"))
    raw = data_file.read_bytes()
    for cut in (len(raw) * 2 // 3, 20):
        data_file.write_bytes(raw[:cut])
        rc, err = _track(path, tmp_path / f"out{cut}", capsys)
        assert rc == 2 and len(err.splitlines()) == 1
        assert "cannot read the bag" in err


def test_killed_recording_keeps_the_frames_before_the_cut(tmp_path, capsys):
    """A recorder killed mid-run (an MCAP file cut, no metadata.yaml): the frames of its
    complete chunks are tracked and written, the run ends normally, the map is valid."""
    import numpy as np

    from bpcsp.geometry import Camera, Pose
    from bpcsp.io import BagWriter

    cam = Camera.from_fov(320, 240, 60.0)
    path = tmp_path / "bag"
    rng = np.random.default_rng(0)
    with BagWriter(path) as bag:
        bag.write_tf(0.0, [("odom", "camera_optical_frame", Pose([0.0, 0.0, 0.5]))],
                     static=True)
        for i in range(30):
            bag.write_camera_info("/camera/camera_info", 1.0 + 0.1 * i, cam)
            bag.write_image("/camera/image_raw", 1.0 + 0.1 * i,
                            rng.integers(0, 255, (240, 320, 3), dtype=np.uint8))
    data_file = next(path.glob("*.mcap"))
    raw = data_file.read_bytes()
    data_file.write_bytes(raw[:len(raw) * 2 // 3])
    (path / "metadata.yaml").unlink()
    rc, err = _track(path, tmp_path / "out", capsys)
    assert rc == 0, err
    lines, _ = _outputs(tmp_path / "out")
    assert 10 <= len(lines) < 30 and not any("error" in rec for rec in lines)
    assert [rec["stamp"] for rec in lines] == pytest.approx(
        [1.0 + 0.1 * i for i in range(len(lines))])


def test_out_is_the_bag_directory_is_refused(tmp_path, capsys):
    """--out DIR gets frames.jsonl and map.json: never inside the bag being read."""
    bag = write_bag(tmp_path / "bag")
    before = sorted(p.name for p in bag.iterdir())
    rc = main(["track", str(bag), "--out", str(bag)])
    err = capsys.readouterr().err
    assert rc == 2 and len(err.splitlines()) == 1, err
    assert "--out is the source directory; refusing to write into it" in err
    assert sorted(p.name for p in bag.iterdir()) == before
