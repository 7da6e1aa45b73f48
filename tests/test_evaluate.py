"""Tests of bpcsp.evaluate: scoring (thesis 5.5), tables 6.1-6.7, plots, experiment runs."""

from __future__ import annotations

import fcntl
import json
import math
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from bpcsp import InputError
from bpcsp.evaluate import (ExperimentError, ImageRecord, ImageScore, RunResult, evaluate_run,
                            load_thesis_results, plot_errors, plot_tp_rates, rotation_errors,
                            run_experiment, score_image, tables, thesis_value, to_json,
                            to_markdown)

DEG = math.pi / 180

# ----------------------------------------------------------------------------- helpers

GT_XYZ = [2.0, 0.1, 0.3048]
GT_RPY = [0.0, 0.0, math.pi]  # outlet facing the robot


def quat(rpy):
    roll, pitch, yaw = rpy
    return Rotation.from_euler("ZYX", [yaw, pitch, roll]).as_quat().tolist()


def gt_record(xyz=GT_XYZ, rpy=GT_RPY, entity="outlet", extra=()):
    objects = [{"entity": entity, "frame": "base_link", "xyz": list(xyz), "quat_xyzw": quat(rpy),
                "rpy": list(rpy), "corners_px": [[0, 0], [1, 0], [1, 1], [0, 1]]}]
    objects += list(extra)
    return {"image": "img.png", "scenario": "easy", "angle_deg": 0, "distance_m": 1.5, "repeat": 0,
            "camera_pose": {"parent": "base_link", "child": "camera_optical_frame",
                            "xyz": [0, 0, 0.5], "quat_xyzw": [-0.5, 0.5, -0.5, 0.5]},
            "objects": objects, "decoys": [], "wall": {}}


def det(xyz=GT_XYZ, rpy=GT_RPY, entity="outlet", use_quat=True, frame="base_link"):
    d = {"entity": entity, "frame": frame, "xyz": list(xyz), "rpy": list(rpy), "score": 0.9,
         "corners_px": [[0, 0], [1, 0], [1, 1], [0, 1]], "n_features": 4}
    if use_quat:
        d["quat_xyzw"] = quat(rpy)
    return d


def shifted(dx=0.0, dy=0.0, dz=0.0):
    return [GT_XYZ[0] + dx, GT_XYZ[1] + dy, GT_XYZ[2] + dz]


def rot_matrix_axis(axis, angle):
    c, s = math.cos(angle), math.sin(angle)
    if axis == "x":
        return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])
    if axis == "y":
        return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


# ----------------------------------------------------------------------------- scoring


@pytest.mark.parametrize("offset, tp, n_fp", [(0.29, True, 0), (0.31, False, 1), (0.0, True, 0)])
def test_acceptance_radius(offset, tp, n_fp):
    s = score_image([det(shifted(dy=offset))], gt_record())
    assert (s.tp, s.n_fp) == (tp, n_fp)
    if tp:
        assert s.trans_err == pytest.approx(offset, abs=1e-12)
    else:
        assert s.trans_err is None and s.rot_err_thesis_rad is None and not s.strict


def test_radius_is_configurable():
    assert not score_image([det(shifted(dx=0.31))], gt_record()).tp
    assert score_image([det(shifted(dx=0.31))], gt_record(), radius=0.32).tp


def test_two_in_region_closest_is_tp_other_is_fp():
    dets = [det(shifted(dx=0.2)), det(shifted(dz=0.05)), det(shifted(dy=1.0))]
    s = score_image(dets, gt_record())
    assert s.tp and s.n_tp == 1 and s.n_fp == 2 and s.fp
    assert s.matches[0].det_index == 1
    assert s.fp_indices == (0, 2)
    assert s.trans_err == pytest.approx(0.05)


def test_other_entities_ignored():
    dets = [det(shifted(dx=0.01), entity="light_switch"), det(shifted(dy=2.0), entity="light_switch")]
    s = score_image(dets, gt_record())
    assert (s.tp, s.n_fp, s.n_det, s.n_gt) == (False, 0, 0, 1)
    s = score_image(dets, gt_record(), entity="light_switch")
    assert (s.tp, s.n_fp, s.n_gt) == (False, 2, 0)


def test_no_detections():
    s = score_image([], gt_record())
    assert s == ImageScore(tp=False, n_fp=0, n_gt=1)


def test_rotation_error_thesis_yaw3_roll2_is_5deg():
    rpy = [GT_RPY[0], GT_RPY[1], GT_RPY[2]]
    # detection frame = GT frame rotated by yaw 3° then roll 2° (intrinsic, in the GT frame)
    g = Rotation.from_quat(quat(rpy))
    d = g * Rotation.from_euler("ZYX", [3 * DEG, 0, 2 * DEG])
    dd = det(shifted(dx=0.01))
    dd["quat_xyzw"] = d.as_quat().tolist()
    s = score_image([dd], gt_record())
    assert s.rot_err_thesis_rad == pytest.approx(5 * DEG, abs=1e-9)
    # geodesic from the trace of Rz(3°)·Rx(2°), built by hand
    r = rot_matrix_axis("z", 3 * DEG) @ rot_matrix_axis("x", 2 * DEG)
    expected = math.acos((np.trace(r) - 1) / 2)
    assert s.rot_err_geodesic_rad == pytest.approx(expected, abs=1e-9)
    assert expected < 5 * DEG
    roll, pitch, yaw = s.matches[0].rpy_err_rad
    assert (roll, pitch, yaw) == pytest.approx((2 * DEG, 0.0, 3 * DEG), abs=1e-9)


def test_rotation_error_from_rpy_only_and_wrapping():
    # yaw 179° vs -179°: the difference is 2°, not 358°
    g = gt_record(rpy=[0, 0, 179 * DEG])
    s = score_image([det(GT_XYZ, [0, 0, -179 * DEG], use_quat=False)], g)
    assert s.rot_err_thesis_rad == pytest.approx(2 * DEG, abs=1e-9)
    assert s.rot_err_geodesic_rad == pytest.approx(2 * DEG, abs=1e-9)


def test_rotation_errors_pitch():
    g = Rotation.identity()
    thesis, geo, rpy = rotation_errors(g, Rotation.from_euler("y", -4 * DEG))
    assert thesis == pytest.approx(4 * DEG) and geo == pytest.approx(4 * DEG)
    assert rpy[1] == pytest.approx(-4 * DEG)


@pytest.mark.parametrize("dx, dyaw_deg, strict", [(0.015, 1.0, True), (0.0199, 1.99, True),
                                                   (0.025, 0.0, False), (0.01, 3.0, False)])
def test_strict(dx, dyaw_deg, strict):
    s = score_image([det(shifted(dx=dx), [0, 0, math.pi + dyaw_deg * DEG])], gt_record())
    assert s.tp and s.strict is strict


def test_detection_in_camera_frame_is_transformed():
    g = gt_record()
    cam = Rotation.from_quat(g["camera_pose"]["quat_xyzw"])
    t = np.array(g["camera_pose"]["xyz"])
    obj_rot = Rotation.from_quat(quat(GT_RPY))
    xyz_cam = cam.inv().apply(np.array(GT_XYZ) - t)
    d = {"entity": "outlet", "frame": "camera_optical_frame", "xyz": xyz_cam.tolist(),
         "quat_xyzw": (cam.inv() * obj_rot).as_quat().tolist()}
    s = score_image([d], g)
    assert s.tp and s.trans_err == pytest.approx(0, abs=1e-9)
    assert s.rot_err_geodesic_rad == pytest.approx(0, abs=1e-7)
    with pytest.raises(InputError, match="frame 'map'"):
        score_image([{**d, "frame": "map"}], g)


def test_bad_detection_raises():
    with pytest.raises(InputError, match="xyz"):
        score_image([{"entity": "outlet", "xyz": [1, 2], "quat_xyzw": [0, 0, 0, 1]}], gt_record())
    with pytest.raises(InputError, match="quat_xyzw"):
        score_image([{"entity": "outlet", "xyz": [1, 2, 3]}], gt_record())


# ----------------------------------------------------------------------------- evaluate_run


def _write_jsonl(path, lines):
    path.write_text("".join(json.dumps(x) + "\n" for x in lines), encoding="utf-8")


def test_evaluate_run_errors_and_missing(tmp_path):
    data = tmp_path / "data"
    (data / "gt").mkdir(parents=True)
    manifest = []
    for i, scen in enumerate(["easy", "easy", "decoy", "decoy"]):
        g = gt_record()
        g.update(scenario=scen, image=f"img{i}.png")
        (data / "gt" / f"{i}.json").write_text(json.dumps(g))
        manifest.append({"image": f"img{i}.png", "camera_info": "cam.yaml", "target": "outlet",
                         "camera_pose": g["camera_pose"], "ground_truth": f"gt/{i}.json",
                         "scenario": scen, "angle_deg": 45, "distance_m": 2.0, "repeat": i})
    _write_jsonl(data / "manifest.jsonl", manifest)
    out = [
        {"image": "img0.png", "detections": [det(shifted(dx=0.01))], "timing_ms": {"a": 1, "total": 3}},
        {"image": "img1.png", "error": "boom", "timing_ms": {"total": 5}},
        {"image": str((data / "img2.png").resolve()), "detections": [det(shifted(dy=0.5))],
         "timing_ms": {"a": 3, "total": 7}},
        {"image": "elsewhere.png", "detections": []},
    ]
    _write_jsonl(tmp_path / "det.jsonl", out)
    with pytest.raises(InputError, match="1 of 4 images"):
        evaluate_run(data / "manifest.jsonl", tmp_path / "det.jsonl", method_name="x")
    res = evaluate_run(data / "manifest.jsonl", tmp_path / "det.jsonl", method_name="x", missing="miss")
    assert [r.status for r in res.records] == ["ok", "error", "ok", "missing"]
    assert (res.n_images, res.n_errors, res.n_missing, res.n_unmatched_lines) == (4, 1, 1, 1)
    assert res.tp_rate == 0.25 and res.fp_rate == 0.25
    assert res.records[1].error == "boom"
    assert res.records[0].angle_deg == 45.0 and res.records[2].scenario == "decoy"
    assert res.timing_median_ms() == {"a": 2.0, "total": 5.0}
    assert res.median_trans_err == pytest.approx(0.01)
    res = evaluate_run(data / "manifest.jsonl", tmp_path / "det.jsonl", method_name="x", missing="skip")
    assert res.n_images == 3


# ----------------------------------------------------------------------------- tables


def _rec(scenario, angle, dist, *, tp, n_fp=0, trans=None, rot_deg=None, geo_deg=None, strict=False,
         timing=None):
    score = ImageScore(tp=tp, n_fp=n_fp, trans_err=trans,
                       rot_err_thesis_rad=None if rot_deg is None else rot_deg * DEG,
                       rot_err_geodesic_rad=None if geo_deg is None else geo_deg * DEG,
                       strict=strict, n_tp=int(tp), n_gt=1, n_det=int(tp) + n_fp)
    return ImageRecord(image=f"{scenario}-{angle}-{dist}-{trans}-{n_fp}.png", scenario=scenario,
                       angle_deg=float(angle), distance_m=dist, repeat=0, target="outlet",
                       score=score, timing_ms=timing or {})


@pytest.fixture
def small_results():
    priming = RunResult("priming", (
        _rec("easy", 0, 1.5, tp=True, trans=0.01, rot_deg=1.0, geo_deg=0.8, strict=True,
             timing={"sense": 10, "total": 20}),
        _rec("easy", 0, 2.0, tp=True, trans=0.03, rot_deg=3.0, geo_deg=2.5, n_fp=1,
             timing={"sense": 30, "total": 40}),
        _rec("easy", 45, 1.5, tp=False, n_fp=2, timing={"prime": 5, "sense": 20, "total": 30}),
        _rec("decoy", 0, 1.5, tp=False),
    ))
    other = RunResult("other", (
        _rec("easy", 0, 1.5, tp=False, n_fp=1),
        _rec("decoy", 45, 2.0, tp=True, trans=0.1, rot_deg=10.0, geo_deg=9.0),
    ))
    return {"priming": priming, "other": other}


def test_tables_by_hand(small_results):
    t = tables(small_results)
    assert t["methods"] == ["priming", "other"]
    assert t["thesis_methods"] == {"priming": "BP-Priming", "other": None}
    T = t["tables"]
    t61 = T["6.1"]
    assert t61["rows"] == ["1.5 m", "2.0 m", "All"] and t61["columns"] == ["0°", "45°", "All"]
    assert t61["values"]["priming"] == [[50.0, 0.0, pytest.approx(100 / 3)],
                                        [100.0, None, 100.0],
                                        [pytest.approx(200 / 3), 0.0, 50.0]]
    assert t61["n"]["priming"] == [[2, 1, 3], [1, 0, 1], [3, 1, 4]]
    assert T["6.2"]["values"]["priming"] == [[0.0, 100.0, pytest.approx(100 / 3)],
                                             [100.0, None, 100.0],
                                             [pytest.approx(100 / 3), 100.0, 50.0]]
    # thesis cells are matched by label (row 1 is 2.0 m)
    assert T["6.1"]["thesis"]["priming"] == [[78.0, 92.0, 75.0], [58.0, 74.0, 47.0], [66.0, 73.0, 55.0]]
    assert T["6.1"]["thesis_printed"]["priming"][1] == ["58", "74", "47"]
    assert T["6.1"]["thesis"]["other"] is None
    t63 = T["6.3"]
    assert t63["rows"] == ["0°", "45°"] and t63["columns"] == ["easy", "decoy"]
    assert t63["values"]["priming"] == [[100.0, 0.0], [0.0, None]]
    assert t63["values"]["other"] == [[0.0, None], [None, 100.0]]
    assert t63["thesis_printed"]["priming"] == [["100.0", "92.5"], ["97.5", "90.0"]]
    assert T["6.4"]["values"]["priming"] == [[50.0, 0.0], [100.0, None]]
    assert T["6.5"]["values"]["priming"] == [[pytest.approx(0.02), None], [None, None]]
    assert T["6.5"]["n"]["priming"] == [[2, 0], [0, 0]]
    assert T["6.6"]["values"]["priming"] == [[pytest.approx(2.0), None], [None, None]]
    assert T["6.6"]["values"]["other"] == [[None, None], [None, pytest.approx(10.0)]]
    assert T["6.7"]["rows"] == ["0° TP", "0° FP", "45° TP", "45° FP"]
    assert T["6.7"]["values"]["priming"] == [[100.0, 0.0], [50.0, 0.0], [0.0, None], [100.0, None]]
    assert T["strict"]["values"]["priming"][-1][-1] == 25.0
    assert T["median_translation"]["values"]["priming"][0][0] == pytest.approx(0.02)
    assert T["mean_geodesic_rotation"]["values"]["priming"][0][0] == pytest.approx(1.65)
    assert T["timing"]["rows"] == ["sense", "prime", "total"]
    assert T["timing"]["values"]["priming"][0][0] == 20.0  # median sense
    assert T["timing"]["values"]["priming"][2] == [30.0, 30.0, pytest.approx(38.0)]
    assert T["timing"]["values"]["other"][0] == [None, None, None]
    assert T["summary"]["values"]["priming"][0][:5] == [4.0, 0.0, 50.0, 50.0, 25.0]
    json.loads(to_json(t))


def test_tables_thesis_mapping_override(small_results):
    t = tables(small_results, thesis_methods={"other": "Baseline"})
    assert t["tables"]["6.3"]["thesis_printed"]["other"] == [["97.5", "82.5"], ["100.0", "100.0"]]
    assert t["tables"]["6.3"]["thesis"]["priming"] is None
    assert t["tables"]["6.7"]["thesis"]["other"] is None  # 6.7 is BP-Priming only


def test_thesis_data():
    th = load_thesis_results()
    t67 = th["tables"]["6.7"]
    assert t67["data"]["BP-Priming"][t67["rows"].index("0° TP")][t67["columns"].index("easy")] == 100.0
    assert thesis_value("6.7", "BP-Priming", "45° TP", "challenge") == 40.0
    assert thesis_value("6.7", "BP-Priming", "85° TP", "decoy") == 52.5
    assert thesis_value("6.3", "BP-Priming", "85°", "decoy") == 52.0  # as printed (sic)
    assert thesis_value("6.5", "Baseline", "0°", "low-contrast") is None  # NA
    assert thesis_value("6.6", "Baseline", "0°", "occlusion") == 22.75
    assert thesis_value("6.1", "BP-Priming", "All", "All") == 55
    assert thesis_value("6.2", "Baseline", "1.5 m", "85°") == 10.0
    assert thesis_value("6.7", "Baseline", "0° TP", "easy") is None
    for tid in ("6.1", "6.2", "6.3", "6.4", "6.5", "6.6"):
        assert set(th["tables"][tid]["data"]) == {"Baseline", "BP-Priming"}
    th["tables"]["6.7"]["data"]["BP-Priming"][0][0] = -1  # a copy: the source is unchanged
    assert thesis_value("6.7", "BP-Priming", "0° TP", "easy") == 100.0


def test_markdown(small_results):
    md = to_markdown(tables(small_results))
    assert "### Table 6.1" in md and "### Table 6.7" in md and "Strict accuracy" in md
    assert "| 1.5 m | priming | 50.0 (78) | 0.0 (92) | 33.3 (75) |" in md
    assert "| priming | 0° | 100.0 (100.0) | 0.0 (92.5) |" in md  # 6.3
    assert "| priming | 0° | 0.020 (0.026) | NA (0.028) |" in md  # 6.5: NA = no TP
    assert "| other | 0° | 0.0 | – |" in md  # no thesis figures, no image
    assert "`priming` ↔ BP-Priming" in md
    for line in md.splitlines():
        if line.startswith("|"):
            assert line.endswith("|")


def test_plots(small_results, tmp_path):
    t = tables(small_results)
    p1 = plot_tp_rates(t, tmp_path / "a" / "tp.png")
    p2 = plot_errors(small_results, tmp_path / "err.png")
    for p in (p1, p2):
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    empty = {"m": RunResult("m", ())}
    plot_errors(empty, tmp_path / "empty.png")
    plot_tp_rates(tables(empty), tmp_path / "empty_tp.png")


# ----------------------------------------------------------------------------- run_experiment

FAKE_POSITIONS = [("easy", 0, 1.5), ("easy", 45, 2.0), ("decoy", 0, 1.5), ("decoy", 85, 2.25),
                  ("occlusion", 45, 1.75), ("challenge", 85, 2.0)]


def fake_synthesize(out_dir, *, seed=0, scenarios=(), angles=(), distances=(), per_position=10,
                    progress=True):
    out_dir = Path(out_dir)
    (out_dir / "images").mkdir(parents=True, exist_ok=True)
    (out_dir / "gt").mkdir(exist_ok=True)
    (out_dir / "camera_info.yaml").write_text("image_width: 8\nimage_height: 6\n")
    lines = []
    for i, (scen, angle, dist) in enumerate(FAKE_POSITIONS):
        name = f"{scen}_{angle}_{dist}_{i}"
        (out_dir / "images" / f"{name}.png").write_bytes(b"fake image %d seed %d" % (i, seed))
        g = gt_record(xyz=[dist, 0.1 * i, 0.3048])
        g.update(image=f"images/{name}.png", scenario=scen, angle_deg=angle, distance_m=dist, repeat=0)
        (out_dir / "gt" / f"{name}.json").write_text(json.dumps(g))
        lines.append({"image": f"images/{name}.png", "camera_info": "camera_info.yaml",
                      "camera_pose": g["camera_pose"], "target": "outlet",
                      "ground_truth": f"gt/{name}.json", "scenario": scen, "angle_deg": angle,
                      "distance_m": dist, "repeat": 0})
    _write_jsonl(out_dir / "manifest.jsonl", lines)
    return out_dir / "manifest.jsonl"


PROCESSED: list[tuple[str, str]] = []


class SimulatedKill(Exception):
    pass


class FakeDetector:
    """Detects the ground-truth outlet with a method-dependent offset (picklable)."""

    def __init__(self, method, fail_after=None):
        self.method, self.fail_after, self.n = method, fail_after, 0

    def process(self, line, base_dir):
        if self.fail_after is not None and self.n >= self.fail_after:
            raise SimulatedKill("simulated kill")
        self.n += 1
        PROCESSED.append((self.method, line["image"]))
        g = json.loads((Path(base_dir) / line["ground_truth"]).read_text())
        o = g["objects"][0]
        if "challenge" in line["image"]:
            return {"image": line["image"], "error": "no features", "timing_ms": {"total": 1.0}}
        off = 0.01 if self.method == "priming" else 0.05
        dets = [det([o["xyz"][0] + off, o["xyz"][1], o["xyz"][2]], o["rpy"])]
        if "decoy" in line["image"]:
            dets.append(det([o["xyz"][0], o["xyz"][1] + 0.6, o["xyz"][2]], o["rpy"]))
        return {"image": line["image"], "detections": dets,
                "timing_ms": {"prime": 2.0, "sense": 3.0, "total": 5.0}}


class FakeFactory:
    def __init__(self, fail_after=None):
        self.fail_after = fail_after

    def __call__(self, method):
        return FakeDetector(method, self.fail_after)


def _run(out, **kw):
    kw.setdefault("methods", ("priming", "baseline"))
    kw.setdefault("detector_factory", FakeFactory())
    return run_experiment(out_dir=out, quick=True, progress=False, synthesize=fake_synthesize, **kw)


def test_run_experiment_writes_everything(tmp_path):
    PROCESSED.clear()
    t = _run(tmp_path / "run")
    out = tmp_path / "run"
    for name in ("tables.md", "tables.json", "tp_rates.png", "errors.png", "run.json",
                 "priming/detections.jsonl", "baseline/detections.jsonl"):
        assert (out / name).is_file(), name
    assert (tmp_path / "data-seed0-quick" / "manifest.jsonl").is_file()  # default data_dir
    run = json.loads((out / "run.json").read_text())
    assert run["params"]["methods"] == ["priming", "baseline"] and run["params"]["quick"] is True
    assert run["params"]["dataset"].startswith("sha256:")
    assert len(PROCESSED) == 12
    s = t["tables"]["summary"]["values"]
    assert s["priming"][0][:4] == [6.0, 1.0, pytest.approx(500 / 6), pytest.approx(200 / 6)]
    assert t["tables"]["6.5"]["values"]["baseline"][0][0] == pytest.approx(0.05)
    md = (out / "tables.md").read_text()
    assert "(100.0)" in md and "### Table 6.3" in md
    assert json.loads((out / "tables.json").read_text())["run"]["seed"] == 0
    # rerun: nothing left to do, same report
    PROCESSED.clear()
    _run(out)
    assert PROCESSED == []


def _images(path):
    return [json.loads(x)["image"] for x in path.read_text().splitlines()]


def test_run_experiment_resumes_after_kill(tmp_path):
    out = tmp_path / "run"
    PROCESSED.clear()
    with pytest.raises(SimulatedKill):
        _run(out, methods=("priming",), detector_factory=FakeFactory(fail_after=3))
    assert len(_images(out / "priming" / "detections.jsonl")) == 3
    first = list(PROCESSED)
    # a kill in the middle of a write leaves a partial line: it is dropped and redone
    with (out / "priming" / "detections.jsonl").open("a") as fh:
        fh.write('{"image": "images/partial')
    PROCESSED.clear()
    _run(out, methods=("priming",))
    manifest = [json.loads(x)["image"] for x in
                (tmp_path / "data-seed0-quick" / "manifest.jsonl").read_text().splitlines()]
    assert [img for _, img in PROCESSED] == manifest[3:]
    assert [img for _, img in first] == manifest[:3]
    assert _images(out / "priming" / "detections.jsonl") == manifest  # each once, in order


def test_run_experiment_refuses_other_run(tmp_path):
    out = tmp_path / "run"
    _run(out, methods=("priming",))
    with pytest.raises(ExperimentError, match=r"different run.*differs in seed.*another --out"):
        _run(out, methods=("priming",), seed=1)
    with pytest.raises(ExperimentError, match="different run"):
        _run(out, methods=("priming", "baseline"))
    # a different data set with the same parameters is refused too
    (tmp_path / "data-seed0-quick" / "images" / "easy_0_1.5_0.png").write_bytes(b"changed")

    def keep(out_dir, **kw):
        return Path(out_dir) / "manifest.jsonl"

    with pytest.raises(ExperimentError, match="differs in dataset"):
        run_experiment(out_dir=out, methods=("priming",), quick=True, progress=False,
                       synthesize=keep, detector_factory=FakeFactory())


def test_run_experiment_lock(tmp_path):
    out = tmp_path / "run"
    out.mkdir()
    with open(out / ".lock", "a+") as fh:
        fcntl.flock(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        with pytest.raises(ExperimentError, match="in use by another run"):
            _run(out)
    assert not (out / "run.json").exists()


def test_run_experiment_foreign_folder(tmp_path):
    out = tmp_path / "run"
    (out / "x").mkdir(parents=True)
    (out / "x" / "detections.jsonl").write_text("")
    with pytest.raises(ExperimentError, match="no run.json"):
        _run(out)


def test_run_experiment_bad_arguments(tmp_path):
    with pytest.raises(InputError, match="jobs"):
        _run(tmp_path / "r", jobs=0)
    with pytest.raises(InputError, match="folder names"):
        _run(tmp_path / "r", methods=("../x",))
    with pytest.raises(InputError, match="picklable"):
        _run(tmp_path / "r", jobs=2, detector_factory=lambda m: FakeDetector(m))


def test_run_experiment_jobs2_identical(tmp_path):
    _run(tmp_path / "one", jobs=1)
    _run(tmp_path / "two", jobs=2)
    for m in ("priming", "baseline"):
        a = (tmp_path / "one" / m / "detections.jsonl").read_bytes()
        b = (tmp_path / "two" / m / "detections.jsonl").read_bytes()
        assert a == b and len(a.splitlines()) == 6
    assert (tmp_path / "one" / "tables.json").read_bytes() == (tmp_path / "two" / "tables.json").read_bytes()


def test_run_experiment_on_dask_equals_local(tmp_path):
    distributed = pytest.importorskip("dask.distributed")
    local = _run(tmp_path / "local", methods=("priming",))
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                                  dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        _run(tmp_path / "dask", methods=("priming",), scheduler=client)
    a = (tmp_path / "local" / "priming" / "detections.jsonl").read_text()
    b = (tmp_path / "dask" / "priming" / "detections.jsonl").read_text()
    assert a == b and a.count("\n") == len(FAKE_POSITIONS)
    assert local["tables"]


def test_work_table_ratios_against_the_first_method():
    def rec(scen, bp, sense_ms):
        r = _rec(scen, 0, 1.5, tp=True, timing={"features": sense_ms / 2, "wave1": sense_ms / 2,
                                                "prime": 7.0, "wall": 30.0,
                                                "total": sense_ms + 40})
        return ImageRecord(**{**r.__dict__, "backprojections": float(bp)})

    flat = RunResult("priming", (rec("decoy", 2700, 120), rec("decoy", 2700, 100),
                                 rec("challenge", 2700, 80)))
    wall = RunResult("priming+wall", (rec("decoy", 40, 20), rec("decoy", 40, 30),
                                      rec("challenge", 45, 20)))
    w = tables({"priming": flat, "priming+wall": wall})["tables"]["work"]
    assert w["columns"] == ["decoy", "challenge", "All"]
    v = w["values"]["priming+wall"]
    assert v[0] == [40.0, 45.0, pytest.approx(125 / 3)]      # mean back-projections
    assert v[1] == [25.0, 20.0, 20.0]                           # median sense (no prime, wall)
    assert v[3][0] == pytest.approx(2700 / 40)                 # back-projection ratio
    assert v[4] == [pytest.approx(110 / 25), pytest.approx(4.0), pytest.approx(100 / 20)]
    assert w["values"]["priming"][4] == [1.0, 1.0, 1.0]
    assert "Work per image" in to_markdown(tables({"priming": flat, "priming+wall": wall}))


def test_run_experiment_lens_gets_its_own_data_set(tmp_path):
    # --lens wide renders through the wide camera into its own folder, recorded in run.json
    seen = []

    def synth(out_dir, **kw):
        seen.append((Path(out_dir).name, kw.get("lens", "default")))
        return fake_synthesize(out_dir, **{k: v for k, v in kw.items() if k != "lens"})

    run_experiment(out_dir=tmp_path / "wide", methods=("priming",), quick=True, progress=False,
                   synthesize=synth, detector_factory=FakeFactory(), lens="wide")
    assert seen == [("data-seed0-quick-lens-wide", "wide")]
    run = json.loads((tmp_path / "wide" / "run.json").read_text())
    assert run["params"]["lens"] == "wide"


def test_run_experiment_refuses_another_lens_before_rendering(tmp_path):
    # a folder of the default camera's run is refused for --lens wide before anything is
    # rendered (the check of run.json comes first)
    out = tmp_path / "run"
    _run(out, methods=("priming",))
    rendered = []

    def synth(out_dir, **kw):
        rendered.append(out_dir)
        return fake_synthesize(out_dir, **{k: v for k, v in kw.items() if k != "lens"})

    with pytest.raises(ExperimentError, match="differs in lens"):
        run_experiment(out_dir=out, methods=("priming",), quick=True, progress=False,
                       synthesize=synth, detector_factory=FakeFactory(), lens="wide")
    assert rendered == []
