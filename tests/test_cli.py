"""`bpcsp detect`: single image, batch mode, and one-line errors with exit status 2."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest

from _scenes import camera_pose, outlet_pose, write_scene_set
from bpcsp.cli import main

ROOT = Path(__file__).resolve().parent.parent


def _outlet_poses(cib):
    """The rendered outlets' poses (ground truth of img0..img9)."""
    return [outlet_pose(1.5 + 0.25 * (k % 4), [0, 45][k % 2], cib, lateral=0.05 * (k % 3 - 1))
            for k in range(10)]


@pytest.fixture(scope="module")
def scene_dir(tmp_path_factory):
    """Ten rendered images (outlet at varying distance/angle), a camera file, a manifest."""
    d = tmp_path_factory.mktemp("scene")
    cib = camera_pose()
    rng = np.random.default_rng(1)
    poses = _outlet_poses(cib)
    lines = write_scene_set(d, poses, [int(rng.integers(1 << 30)) for _ in poses],
                            target="outlet")
    (d / "manifest.jsonl").write_text("".join(json.dumps(x) + "\n" for x in lines))
    pose_str = " ".join(repr(float(v)) for v in list(cib.xyz) + list(cib.quat_xyzw))
    return d, lines, pose_str


def _run(capsys, *argv):
    code = main(list(argv))
    out = capsys.readouterr()
    return code, out.out, out.err


def test_detect_single_image_prints_detection(scene_dir, capsys):
    d, _, pose = scene_dir
    code, out, err = _run(capsys, "detect", str(d / "img0.png"), "--camera",
                          str(d / "camera_info.yaml"), "--camera-pose", pose, "--json")
    assert code == 0, err
    rec = json.loads(out)
    assert len(rec["detections"]) == 1
    det = rec["detections"][0]
    assert det["entity"] == "outlet" and det["frame"] == "base_link"
    from bpcsp.geometry import Pose

    truth = _outlet_poses(camera_pose())[0]
    assert Pose(det["xyz"], det["quat_xyzw"]).distance_to(truth) < 0.03
    assert np.degrees(Pose(det["xyz"], det["quat_xyzw"]).angle_to(truth)) < 5.0
    assert list(det) == ["entity", "frame", "xyz", "quat_xyzw", "rpy", "score", "corners_px",
                         "n_features", "covariance"]
    cov = np.reshape(det["covariance"], (6, 6))
    assert np.allclose(cov, cov.T) and np.all(np.diag(cov) > 0)
    assert "record" in rec and rec["record"]["counts"]["accepted"] == 1


def test_detect_with_urdf_and_draw(scene_dir, capsys, tmp_path):
    d, _, _ = scene_dir
    out_png = tmp_path / "annotated.png"
    code, out, err = _run(capsys, "detect", str(d / "img0.png"), "--camera",
                          str(d / "camera_info.yaml"), "--urdf",
                          str(ROOT / "bpcsp" / "data" / "thesis_robot.urdf"),
                          "--draw", str(out_png))
    assert code == 0, err
    assert "1 detection" in out
    img = cv2.imread(str(out_png))
    assert img is not None and img.shape[1] == 2 * 640


def test_camera_link_pose_is_converted(scene_dir, capsys):
    d, _, _ = scene_dir
    from bpcsp.geometry import CAMERA_OPTICAL_IN_LINK

    link = camera_pose().compose(CAMERA_OPTICAL_IN_LINK.inverse())
    pose = " ".join(f"{v:.12g}" for v in list(link.xyz) + list(link.quat_xyzw))
    code, out, err = _run(capsys, "detect", str(d / "img0.png"), "--camera",
                          str(d / "camera_info.yaml"), "--camera-pose", pose,
                          "--camera-frame", "camera_link")
    assert code == 0, err
    assert "1 detection" in out


def test_batch_equals_single_calls(scene_dir, capsys, tmp_path):
    d, lines, pose = scene_dir
    # 50 manifest lines: the 10 images five times over
    big = d / "manifest50.jsonl"
    big.write_text("".join(json.dumps(lines[k % 10]) + "\n" for k in range(50)))
    out = tmp_path / "det.jsonl"
    code, _, err = _run(capsys, "detect", "--batch", str(big), "--out", str(out))
    assert code == 0, err
    batch = [json.loads(x) for x in out.read_text().splitlines()]
    assert len(batch) == 50
    for k in range(50):
        code, single, err = _run(capsys, "detect", str(d / lines[k % 10]["image"]), "--camera",
                                 str(d / "camera_info.yaml"), "--camera-pose", pose, "--json")
        assert code == 0, err
        assert json.loads(single)["detections"] == batch[k]["detections"]


def test_batch_bad_line_gives_error_line_and_goes_on(scene_dir, capsys, tmp_path):
    d, lines, _ = scene_dir
    bad = d / "manifest_bad.jsonl"
    bad.write_text(json.dumps({"image": "missing.png", "camera_info": "camera_info.yaml",
                               "camera_pose": lines[0]["camera_pose"]}) + "\n"
                   + "{not json\n" + json.dumps(lines[0]) + "\n")
    out = tmp_path / "det.jsonl"
    code, _, err = _run(capsys, "detect", "--batch", str(bad), "--out", str(out))
    assert code == 0, err
    recs = [json.loads(x) for x in out.read_text().splitlines()]
    assert "missing.png" in recs[0]["error"]
    assert "not valid JSON" in recs[1]["error"]
    assert len(recs[2]["detections"]) == 1


def test_no_outlet_gives_empty_list(scene_dir, capsys, tmp_path):
    d, _, pose = scene_dir
    blank = tmp_path / "blank.png"
    cv2.imwrite(str(blank), np.full((480, 640, 3), 180, np.uint8))
    code, out, err = _run(capsys, "detect", str(blank), "--camera", str(d / "camera_info.yaml"),
                          "--camera-pose", pose, "--json")
    assert code == 0, err
    assert json.loads(out)["detections"] == []


def _bad_inputs(d, pose, tmp_path):
    corrupt = tmp_path / "corrupt.png"
    corrupt.write_bytes(b"\x89PNG not really")
    small = tmp_path / "small.png"
    cv2.imwrite(str(small), np.zeros((240, 320), np.uint8))
    badyaml = tmp_path / "bad.yaml"
    badyaml.write_text("image_width: [640\n")
    cam = str(d / "camera_info.yaml")
    img = str(d / "img0.png")
    return [
        (["detect", str(tmp_path / "nope.png"), "--camera", cam, "--camera-pose", pose],
         "nope.png"),
        (["detect", str(corrupt), "--camera", cam, "--camera-pose", pose], "cannot decode"),
        (["detect", str(small), "--camera", cam, "--camera-pose", pose], "320x240"),
        (["detect", img, "--camera", str(badyaml), "--camera-pose", pose], "not valid YAML"),
        (["detect", img, "--camera", cam, "--camera-pose", "0 0 0.5 0 0 0 2"], "unit quaternion"),
        (["detect", img, "--camera", cam, "--camera-pose", pose, "--target", "toaster"],
         "unknown target"),
    ]


def test_bad_inputs_exit_2_with_one_line(scene_dir, capsys, tmp_path):
    d, _, pose = scene_dir
    for argv, needle in _bad_inputs(d, pose, tmp_path):
        code, out, err = _run(capsys, *argv)
        assert code == 2, (argv, out, err)
        lines = err.strip().splitlines()
        assert len(lines) == 1 and needle in lines[0], (argv, err)
        assert "Traceback" not in err


def test_console_script_runs_as_a_process(scene_dir):
    d, _, pose = scene_dir
    proc = subprocess.run([sys.executable, "-m", "bpcsp.cli", "detect", str(d / "nope.png"),
                           "--camera", str(d / "camera_info.yaml"), "--camera-pose", pose],
                          capture_output=True, text=True, cwd=ROOT)
    assert proc.returncode == 2
    assert proc.stderr.count("\n") == 1 and "Traceback" not in proc.stderr


def test_detect_method_priming_wall_runs_the_hierarchical_search(capsys):
    """`detect --method priming+wall` on the bundled scene: the wall first, then the
    outlet on it, at the ground truth (1.898, 0.000, 0.305) m within 1 cm."""
    data = ROOT / "examples" / "data"
    code, out, err = _run(capsys, "detect", str(data / "outlet_decoys.png"), "--camera",
                          str(data / "camera_info.yaml"), "--urdf",
                          str(ROOT / "bpcsp" / "data" / "thesis_robot.urdf"),
                          "--method", "priming+wall", "--fallback", "always", "--json")
    assert code == 0, err
    rec = json.loads(out)
    by_entity = {}
    for d in rec["detections"]:
        by_entity.setdefault(d["entity"], []).append(d)
    assert len(by_entity["wall"]) == 1 and len(by_entity["outlet"]) == 1
    assert np.linalg.norm(np.subtract(by_entity["outlet"][0]["xyz"], [1.898, 0.0, 0.305])) < 0.01


def test_score_prints_the_rates_of_a_batch_output(tmp_path, capsys):
    # two rendered protocol images, the default method's batch output, then score: both
    # outlets found; an output line missing counts as a miss
    from bpcsp.synth import write_dataset

    man = write_dataset(tmp_path / "data", scenarios=("easy",), angles=(0,),
                        distances=(1.5, 2.0), per_position=1, progress=False)
    out = tmp_path / "det.jsonl"
    code, _, err = _run(capsys, "detect", "--batch", str(man), "--out", str(out), "--no-timing")
    assert code == 0, err
    code, text, err = _run(capsys, "score", str(man), str(out), "--cells")
    assert code == 0, err
    lines = text.splitlines()
    assert lines[0].startswith("all") and "images    2" in lines[0] and "TP 100.0%" in lines[0]
    assert "FP   0.0%" in lines[0] and any(line.startswith("easy 0 deg") for line in lines)
    out.write_text(out.read_text().splitlines()[0] + "\n")
    code, text, _ = _run(capsys, "score", str(man), str(out))
    assert "TP  50.0%" in text.splitlines()[0]
    code, _, err = _run(capsys, "score", str(tmp_path / "nope.jsonl"), str(out))
    assert code == 2 and "nope.jsonl" in err


def test_draw_a_hierarchical_detection_from_another_primed_space(tmp_path, capsys):
    """--draw with the wall-first search on a scene where the outlet comes from a space
    other than the frame wall's line (an alternative or re-ranged wall): the cyan
    back-projection is the detection's own, not an index into the frame wall's line
    (this scene raised IndexError there)."""
    from bpcsp.synth import write_dataset

    man = write_dataset(tmp_path / "d", seed=5, scenarios=("wall-samecolour",), angles=(0,),
                        distances=(1.75,), per_position=1, progress=False)
    line = json.loads(Path(man).read_text().splitlines()[0])
    p = line["camera_pose"]
    pose = " ".join(f"{v:.12g}" for v in p["xyz"] + p["quat_xyzw"])
    out_png = tmp_path / "annotated.png"
    code, out, err = _run(capsys, "detect", str(Path(man).parent / line["image"]),
                          "--camera", str(Path(man).parent / line["camera_info"]),
                          "--camera-pose", pose, "--method", "priming+wall",
                          "--draw", str(out_png))
    assert code == 0, err
    assert "1 detection" in out
    assert cv2.imread(str(out_png)) is not None
