"""The batch runner's Detector cache (issue 14.3): frames whose camera and camera pose
are equal within the stated tolerance share one Detector (pose space, primed
back-projections); a changed pose or camera never does; the cache is a small LRU, and
a line gives the same record from a cached Detector as from a fresh one."""

from __future__ import annotations

import json

import numpy as np
import pytest

from _scenes import camera_pose, outlet_pose, write_scene_set
from bpcsp.geometry import Pose
from bpcsp.io import write_camera_info
from bpcsp.search import BatchDetector
from bpcsp.search._batch import POSE_REUSE_M, POSE_REUSE_QUAT, camera_key, pose_key


@pytest.fixture(scope="module")
def scene(tmp_path_factory):
    d = tmp_path_factory.mktemp("cache")
    cib = camera_pose()
    lines = write_scene_set(d, [outlet_pose(1.6, 30, cib), outlet_pose(1.8, -30, cib)],
                            [0, 1])
    return d, lines, cib


def _moved(pose: Pose, dxyz=(0.0, 0.0, 0.0), dyaw_deg=0.0) -> Pose:
    turn = Pose.from_euler([0.0, 0.0, 0.0], yaw=np.radians(dyaw_deg))
    p = turn.compose(pose)
    return Pose(np.asarray(p.xyz, float) + np.asarray(dxyz, float), p.quat_xyzw)


def test_pose_key_tolerance():
    cib = camera_pose()
    k = pose_key(cib)
    # a robot standing still: jitter far below the grid step mostly rounds alike, and a
    # quaternion's sign never matters
    assert pose_key(Pose(cib.xyz, -np.asarray(cib.quat_xyzw))) == k
    assert pose_key(Pose(cib.xyz, cib.quat_xyzw)) == k
    # moved by 10 grid steps (1 mm) or turned by 0.05 degrees: another key
    assert pose_key(_moved(cib, (10 * POSE_REUSE_M, 0, 0))) != k
    assert pose_key(_moved(cib, (0, 0, 10 * POSE_REUSE_M))) != k
    assert pose_key(_moved(cib, dyaw_deg=0.05)) != k
    # and the tolerance is what the constants say: keys equal only within one grid step
    rng = np.random.default_rng(0)
    for _ in range(200):
        d = rng.normal(0, 3 * POSE_REUSE_M, 3)
        moved = _moved(cib, d)
        if pose_key(moved) == k:
            assert np.all(np.abs(d) < POSE_REUSE_M + 1e-12)
    assert POSE_REUSE_QUAT > 0


def test_same_pose_shares_changed_pose_does_not(scene):
    d, lines, cib = scene
    b = BatchDetector()
    cam = d / "camera_info.yaml"
    first = b.detector_for(cam, cib, "outlet")
    assert b.detector_for(cam, Pose(cib.xyz, cib.quat_xyzw), "outlet") is first
    assert (b.built, b.reused) == (1, 1)
    moved = b.detector_for(cam, _moved(cib, (0.002, 0, 0)), "outlet")
    turned = b.detector_for(cam, _moved(cib, dyaw_deg=0.5), "outlet")
    assert moved is not first and turned is not first and moved is not turned
    # primed at its cell's centre: within half a grid step of its own pose
    assert np.allclose(moved.camera_in_base.xyz, np.asarray(cib.xyz) + [0.002, 0, 0],
                       rtol=0, atol=POSE_REUSE_M / 2 + 1e-12)
    assert b.detector_for(cam, cib, "light_switch") is not first        # another target
    assert b.built == 4


def test_changed_camera_does_not_share_equal_camera_does(scene, tmp_path):
    d, lines, cib = scene
    from bpcsp.io import read_camera_info

    b = BatchDetector()
    cam = read_camera_info(d / "camera_info.yaml")
    write_camera_info(cam, tmp_path / "copy.yaml")          # the same camera, another file
    other = type(cam)(np.asarray(cam.K) * [[1.01], [1.01], [1.0]], cam.width, cam.height)
    write_camera_info(other, tmp_path / "zoomed.yaml")
    first = b.detector_for(d / "camera_info.yaml", cib, "outlet")
    assert b.detector_for(tmp_path / "copy.yaml", cib, "outlet") is first
    zoomed = b.detector_for(tmp_path / "zoomed.yaml", cib, "outlet")
    assert zoomed is not first
    assert np.isclose(zoomed.camera.fx, 1.01 * cam.fx)
    assert camera_key(cam) != camera_key(other)


def test_lru_drops_the_least_recently_used(scene):
    d, lines, cib = scene
    b = BatchDetector()
    b.cache_size = 2
    cam = d / "camera_info.yaml"
    poses = [_moved(cib, (0.01 * k, 0, 0)) for k in range(3)]
    a = b.detector_for(cam, poses[0], "outlet")
    b.detector_for(cam, poses[1], "outlet")
    assert b.detector_for(cam, poses[0], "outlet") is a      # used again: kept
    b.detector_for(cam, poses[2], "outlet")                  # drops poses[1]
    assert b.detector_for(cam, poses[0], "outlet") is a
    assert len(b._detectors) == 2
    built = b.built
    b.detector_for(cam, poses[1], "outlet")
    assert b.built == built + 1


def test_cached_detector_gives_the_fresh_records(scene):
    """Each line twice through one BatchDetector (the second from the cache) and once
    through a fresh one each: the same records (timing aside)."""
    d, lines, cib = scene
    shared = BatchDetector()
    recs = []
    for line in lines + lines:
        r = shared.process(line, d)
        r.pop("timing_ms", None)
        recs.append(json.dumps(r))
    assert shared.built == 1 and shared.reused == 2 * len(lines) - 1
    for k, line in enumerate(lines):
        fresh = BatchDetector().process(line, d)
        fresh.pop("timing_ms", None)
        assert recs[k] == recs[k + len(lines)] == json.dumps(fresh)
    assert any(r["detections"] for r in map(json.loads, recs))   # it found something


def test_a_cell_s_record_does_not_depend_on_which_line_primed_it(scene):
    """Two lines whose poses share a cell but differ (jitter within the grid step): the
    second's record is the same after the first primed the Detector as from a fresh
    BatchDetector (how lines fall on processes must not change records, issue 14)."""
    d, lines, cib = scene
    k = pose_key(cib)
    # a pose in the same cell, 0.03 mm away and turned a little inside the cell
    q = np.asarray(cib.quat_xyzw, float)
    q = q + np.where(np.arange(4) == 0, 2e-6, -1e-6)
    jit = Pose(np.asarray(cib.xyz, float) + [3e-5, -2e-5, 1e-5], q / np.linalg.norm(q))
    assert pose_key(jit) == k and not np.allclose(jit.xyz, cib.xyz, atol=1e-6)
    assert not np.allclose(jit.quat_xyzw, cib.quat_xyzw, rtol=0, atol=1e-7)
    second = dict(lines[0], camera_pose={"parent": "base_link",
                                         "child": "camera_optical_frame",
                                         "xyz": jit.xyz.tolist(),
                                         "quat_xyzw": jit.quat_xyzw.tolist()})
    shared = BatchDetector()
    shared.process(lines[1], d)
    after = shared.process(second, d)
    fresh = BatchDetector().process(second, d)
    assert shared.reused == 1
    for r in (after, fresh):
        r.pop("timing_ms", None)
    assert json.dumps(after) == json.dumps(fresh)
    assert after["detections"]
