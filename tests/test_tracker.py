"""The tracker, its fusion and its outputs (issue 15, DESIGN.md §9).

Rendered sequences (tests/_track_sequences.py): one prop wall, the camera moving; the
fixed frame is the scene's wall frame W (its z = 0 plane is the floor).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

sys.path.insert(0, str(Path(__file__).parent))
from _track_sequences import SeqFrame, render_sequence  # noqa: E402

from bpcsp.errors import InputError  # noqa: E402
from bpcsp.geometry import Pose  # noqa: E402
from bpcsp.stream import (FusionParams, Measurement, SceneMap, Track, Tracker,  # noqa: E402
                          covariance_6x6, edge_covariance, run_track, write_json_atomic)


# --- fusion --------------------------------------------------------------------------
def _meas(value, sigma, i, xy=(0.0, 0.0), view=0.0):
    return Measurement(float(i), np.asarray(value, float), np.diag(np.square(sigma)),
                       np.asarray(xy, float), view, i)


SIG = np.array([0.003, 0.003, 0.003, np.radians(0.3)])


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 10_000), wild=st.floats(20.0, 500.0))
def test_one_wild_measurement_does_not_move_the_estimate(seed, wild):
    """Ten good measurements and one far outlier forced into the track: the estimate
    moves by less than half of one measurement's sigma (Huber: the outlier's pull is
    bounded by huber / n effective sigmas, ~0.2, plus the reweighting of the good
    ones), whereas a plain mean would move by wild/11 >= 1.8 sigmas."""
    rng = np.random.default_rng(seed)
    truth = np.array([1.0, 0.5, 0.3048, 0.2])
    good = [truth + rng.normal(0, SIG) for _ in range(10)]
    t = Track("outlet_1", "outlet", "object")
    for i, v in enumerate(good):
        t.add(_meas(v, SIG, i))
    before = t.x.copy()
    direction = rng.normal(size=4)
    direction /= np.linalg.norm(direction)
    t.add(_meas(truth + wild * SIG * direction, SIG, 10))
    moved = (t.x - before) / SIG
    assert np.linalg.norm(moved) < 0.5
    assert t.weights[-1] < 0.2


def test_gate_rejects_a_far_measurement_and_yaw_wraps():
    t = Track("o", "outlet", "object")
    t.add(_meas([0, 0, 0.3, np.pi - 0.001], SIG, 0))
    near = _meas([0.001, 0, 0.3, -np.pi + 0.001], SIG, 1)      # across the wrap: close
    far = _meas([0.05, 0, 0.3, np.pi], SIG, 2)                  # 5 cm off: outside
    assert np.sqrt(t.distance2(near)) < t.params.gate
    assert np.sqrt(t.distance2(far)) > t.params.gate
    t.add(near)
    assert abs(abs(t.x[3]) - np.pi) < 0.01


def test_confirmation_needs_three_frames_or_two_views():
    t = Track("o", "outlet", "object")
    t.add(_meas([0, 0, 0.3, 0], SIG, 0))
    t.add(_meas([0, 0, 0.3, 0], SIG, 1, xy=(0.05, 0.0)))
    assert not t.confirmed                       # two frames from about one view
    t.add(_meas([0, 0, 0.3, 0], SIG, 2))
    assert t.confirmed
    t2 = Track("o2", "outlet", "object")
    t2.add(_meas([0, 0, 0.3, 0], SIG, 0))
    t2.add(_meas([0, 0, 0.3, 0], SIG, 1, xy=(0.5, 0.0)))   # a second, distinct view
    assert t2.confirmed
    t3 = Track("o3", "outlet", "object")
    t3.add(_meas([0, 0, 0.3, 0], SIG, 0))
    for _ in range(3):
        t3.miss()
    assert t3.dropped and not t3.confirmed


def test_unconfirmed_tracks_never_reach_the_map(tmp_path):
    m = SceneMap("odom")
    t = m.new_track("outlet", "object")
    t.add(_meas([1, 0, 0.3, 0], SIG, 0))
    assert m.to_dict()["objects"] == []
    t.add(_meas([1, 0, 0.3, 0], SIG, 1))
    t.add(_meas([1, 0, 0.3, 0], SIG, 2))
    d = m.to_dict()
    assert [o["id"] for o in d["objects"]] == ["outlet_1"]
    cov = np.reshape(d["objects"][0]["covariance"], (6, 6))
    assert np.allclose(cov, cov.T) and np.all(np.linalg.eigvalsh(cov) > 0)
    # a confirmed track that keeps being missed loses confidence (and leaves the map
    # only below FusionParams.min_confidence)
    c0 = m.to_dict()["objects"][0]["confidence"]
    for _ in range(10):
        t.miss()
    assert m.to_dict()["objects"][0]["confidence"] < 0.05 * c0
    strict = SceneMap("odom", FusionParams(min_confidence=0.1))
    t2 = strict.new_track("outlet", "object")
    for i in range(3):
        t2.add(_meas([1, 0, 0.3, 0], SIG, i))
    assert len(strict.to_dict()["objects"]) == 1
    for _ in range(10):
        t2.miss()
    assert strict.to_dict()["objects"] == []


def test_write_json_atomic_leaves_one_valid_file(tmp_path):
    p = tmp_path / "map.json"
    write_json_atomic(p, {"frame": "odom", "objects": [], "walls": []})
    write_json_atomic(p, {"frame": "odom", "objects": [{"id": 1}], "walls": []})
    assert json.loads(p.read_text())["objects"] == [{"id": 1}]
    assert [f.name for f in tmp_path.iterdir()] == ["map.json"]
    with pytest.raises(TypeError):
        write_json_atomic(p, {"bad": object()})
    assert json.loads(p.read_text())["objects"] == [{"id": 1}]     # old map kept
    assert [f.name for f in tmp_path.iterdir()] == ["map.json"]


def test_covariance_6x6_layout():
    c = covariance_6x6(np.diag([1.0, 2.0, 3.0, 4.0]))
    assert np.allclose(np.diag(c)[[0, 1, 2, 5]], [1, 2, 3, 4])
    assert c[3, 3] > 0 and c[4, 4] > 0


# --- rendered sequences ---------------------------------------------------------------
@pytest.fixture(scope="module")
def approach():
    return render_sequence("easy", "approach", 8)


@pytest.fixture(scope="module")
def switch_seq():
    return render_sequence("switch", "static", 5,
                           views=[(20.0, 2.2), (15.0, 2.1), (10.0, 2.0), (5.0, 1.9),
                                  (0.0, 1.8)])


def _run(frames, **kw):
    tr = Tracker(targets=("wall", "outlet", "light_switch"), **kw)
    results = [tr.update(f.image, f.camera, f.camera_in_fixed, f.stamp, f.name)
               for f in frames]
    return tr, results


def _match(map_dict, entity, truth: Pose):
    return [o for o in map_dict["objects"] if o["entity"] == entity and
            np.linalg.norm(np.array(o["xyz"]) - truth.xyz) < 0.3]


def _errors(o, truth: Pose):
    err = float(np.linalg.norm(np.array(o["xyz"]) - truth.xyz))
    dyaw = abs(float(np.degrees(np.angle(np.exp(1j * (o["rpy"][2] - truth.euler[0]))))))
    return err, dyaw


def test_approach_maps_the_outlet_once_within_5mm_and_half_a_degree(approach):
    tr, results = _run(approach)
    m = tr.map.to_dict()
    truth = approach[0].truth["outlet"][0]
    found = _match(m, "outlet", truth)
    assert len(found) == 1
    err, dyaw = _errors(found[0], truth)
    assert err <= 0.005 and dyaw <= 0.5, (err, dyaw)
    assert [o["entity"] for o in m["objects"]] == ["outlet"]      # nothing else
    assert len(m["walls"]) == 1
    # once mapped, detected in every frame where it is in view
    oid = found[0]["id"]
    mapped_at = next(i for i, r in enumerate(results)
                     if any(d.get("track") == oid and d.get("status") == "confirmed"
                            for d in r.detections))
    later = [any(d.get("track") == oid for d in r.detections)
             for f, r in zip(approach[mapped_at:], results[mapped_at:])
             if f.visible["outlet"][0]]
    assert len(later) >= 5 and np.mean(later) >= 0.95
    # the mapped wall is bound from the map (no wall detector) and the mapped outlet
    # is refined from its prediction, not searched
    assert not results[-1].counts["wall_detector"]
    assert results[-1].counts.get("top_down_found", 0) == 1
    assert results[-1].predicted and results[-1].fitted
    # each detection is in the fixed frame and carries its covariance
    d = next(d for d in results[-1].detections if d["entity"] == "outlet")
    assert d["frame"] == "odom" and d["track"] == oid and d["parent"] == m["walls"][0]["id"]
    cov = np.reshape(d["covariance"], (6, 6))
    assert np.all(np.linalg.eigvalsh(cov) > 0)
    assert 1e-4 < np.sqrt(cov[0, 0] + cov[1, 1]) < 0.02


def test_edge_covariance_grows_with_range(approach):
    """The image's covariance of s along the wall: farther frames, larger sigma."""
    tr, results = _run(approach[:1])
    far = approach[0]
    sig = []
    for f in (approach[0], approach[-1]):
        t2, rs = _run([f])
        d = next(d for d in rs[0].detections if d["entity"] == "outlet")
        sig.append(np.sqrt(np.reshape(d["covariance"], (6, 6))[1, 1]))
    rng = [np.linalg.norm(f.camera_in_fixed.xyz - f.truth["outlet"][0].xyz)
           for f in (far, approach[-1])]
    assert rng[0] > rng[1] and sig[0] > sig[1]


def test_edge_covariance_direct(approach):
    f = approach[-1]
    tr = Tracker(targets=("outlet",))
    model = tr.models["outlet"]
    truth = f.truth["outlet"][0]
    theta = np.r_[truth.xyz, truth.euler[0]]
    # edges from the image (the tracker's edge extraction of the whole frame)
    from bpcsp.features import extract_oriented_edges
    imf = extract_oriented_edges(f.image)
    wall = Pose.from_euler([0.0, 0.0, 0.0])
    out = edge_covariance(f.camera, f.camera_in_fixed, model, theta, imf.p1, imf.p2,
                          wall=wall)
    assert out["names"] == ("s", "z", "yaw") and out["edges_seen"] >= 3
    c = out["cov"]
    assert np.all(np.linalg.eigvalsh(c) > 0)
    assert 1e-5 < np.sqrt(c[0, 0]) < 0.01 and 1e-5 < np.sqrt(c[1, 1]) < 0.01
    none = edge_covariance(f.camera, f.camera_in_fixed, model, theta + [0.5, 0.5, 0, 0],
                           imf.p1, imf.p2, wall=wall)
    assert none["cov"] is None                        # nothing there: no covariance


def test_switch_wall_maps_outlet_and_switch(switch_seq):
    tr, results = _run(switch_seq)
    m = tr.map.to_dict()
    for entity in ("outlet", "light_switch"):
        truth = switch_seq[0].truth[entity][0]
        found = _match(m, entity, truth)
        assert len(found) == 1, (entity, m["objects"])
        err, dyaw = _errors(found[0], truth)
        assert err <= 0.005 and dyaw <= 0.5, (entity, err, dyaw)
    assert len(m["objects"]) == 2


def test_a_wild_camera_pose_does_not_move_the_map(approach):
    """One frame whose camera pose is 10 cm off: its detection is not associated (a
    new tentative track, never confirmed) and the mapped outlet stays put."""
    tr, _ = _run(approach[:5])
    before = {o["id"]: np.array(o["xyz"]) for o in tr.map.to_dict()["objects"]}
    f = approach[5]
    bad = Pose(f.camera_in_fixed.xyz + [0.0, 0.10, 0.0], f.camera_in_fixed.quat_xyzw)
    tr.update(f.image, f.camera, bad, f.stamp, f.name)
    after = {o["id"]: np.array(o["xyz"]) for o in tr.map.to_dict()["objects"]}
    assert before.keys() == after.keys() and len(before) == 1
    for k in before:
        assert np.linalg.norm(after[k] - before[k]) < 0.001
    for f in approach[6:]:
        tr.update(f.image, f.camera, f.camera_in_fixed, f.stamp, f.name)
    assert len(tr.map.to_dict()["objects"]) == 1


def test_tracker_input_errors(approach):
    tr = Tracker(targets=("wall", "outlet"))
    f = approach[0]
    with pytest.raises(InputError):
        tr.update(f.image[:100], f.camera, f.camera_in_fixed, 0.0)
    with pytest.raises(InputError):
        tr.update(f.image, f.camera, "not a pose", 0.0)
    with pytest.raises(InputError):
        Tracker(targets=("wall", "toaster"))


# --- run_track ------------------------------------------------------------------------
class _FakeRecorder:
    def __init__(self):
        self.frames = []

    def write_frame(self, stamp, image, predicted, fitted, transforms, boxes, *, camera=None):
        self.frames.append((stamp, len(predicted), len(fitted), dict(transforms), list(boxes)))

    def close(self):
        pass


def test_run_track_writes_frames_and_map(tmp_path, approach):
    frames = list(approach[:4])
    frames.insert(2, SeqFrame(stamp=0.15, index=99, name="broken", image=None,
                              camera=None, camera_in_fixed=None,
                              error="tf: no transform from odom to camera_optical_frame"))
    rec = _FakeRecorder()
    summary = run_track(iter(frames), tmp_path / "out", ("wall", "outlet"), "odom",
                        record=rec)
    lines = [json.loads(x) for x in (tmp_path / "out" / "frames.jsonl").read_text()
             .splitlines()]
    assert len(lines) == 5 and summary["frames"] == 5 and summary["errors"] == 1
    assert lines[2] == {"stamp": 0.15, "image": "broken",
                        "error": "tf: no transform from odom to camera_optical_frame"}
    ok = [x for x in lines if "error" not in x]
    for x in ok:
        assert {"stamp", "image", "detections", "timing_ms"} <= set(x)
        assert x["timing_ms"]["total"] > 0 and "read" in x["timing_ms"]
        for d in x["detections"]:
            assert d["frame"] == "odom" and "track" in d
    m = json.loads((tmp_path / "out" / "map.json").read_text())
    assert m["frame"] == "odom" and len(m["objects"]) == 1 and len(m["walls"]) == 1
    o = m["objects"][0]
    assert set(o) >= {"id", "entity", "xyz", "quat_xyzw", "covariance", "n_frames",
                      "first_stamp", "last_stamp", "parent"}
    assert len(o["covariance"]) == 36 and o["parent"] == m["walls"][0]["id"]
    assert o["first_stamp"] <= o["last_stamp"]
    assert len(rec.frames) == 4
    assert any(b[0] == o["id"] for b in rec.frames[-1][4])
    assert "camera_optical_frame" in rec.frames[-1][3]


def test_run_track_keeps_outputs_when_the_source_fails(tmp_path, approach):
    def source():
        yield approach[0]
        yield approach[1]
        raise InputError("truncated bag: unexpected end of file", source="x.mcap")

    summary = run_track(source(), tmp_path, ("wall", "outlet"), "odom")
    lines = (tmp_path / "frames.jsonl").read_text().splitlines()
    assert len(lines) == 3 and "truncated" in json.loads(lines[-1])["error"]
    assert summary["errors"] == 1
    json.loads((tmp_path / "map.json").read_text())            # a valid map


def test_track_command_on_a_manifest(tmp_path, approach):
    io = pytest.importorskip("bpcsp.io")
    if not hasattr(io, "open_source"):
        pytest.skip("bpcsp.io.open_source (stream-io) not merged yet")
    import cv2

    from bpcsp.cli import main
    from bpcsp.io import write_camera_info

    write_camera_info(approach[0].camera, tmp_path / "cam.yaml")
    with open(tmp_path / "frames.jsonl", "w") as fh:
        for f in approach[:4]:
            cv2.imwrite(str(tmp_path / f"{f.name}.png"), f.image)
            p = f.camera_in_fixed
            fh.write(json.dumps({"image": f"{f.name}.png", "stamp": f.stamp,
                                 "camera_info": "cam.yaml",
                                 "camera_pose": {"parent": "odom",
                                                 "child": "camera_optical_frame",
                                                 "xyz": list(p.xyz),
                                                 "quat_xyzw": list(p.quat_xyzw)}}) + "\n")
    rc = main(["track", str(tmp_path / "frames.jsonl"), "--out", str(tmp_path / "out"),
               "--targets", "wall,outlet"])
    assert rc == 0
    m = json.loads((tmp_path / "out" / "map.json").read_text())
    assert len(m["objects"]) == 1
    assert main(["track", str(tmp_path / "nothing.bag"), "--out", str(tmp_path / "o2")]) == 2
