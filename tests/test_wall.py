"""Wall detection from the floor–baseboard line (bpcsp.wall) on synthesized images."""

from __future__ import annotations

import dataclasses
import io
import json
import zlib

import numpy as np
import pytest

from bpcsp.errors import InputError
from bpcsp.geometry import Pose
from bpcsp.synth import default_camera, make_scene, render_scene
from bpcsp.detectors.wall import WallParams, WallResult, detect_wall
from bpcsp.cli import main as cli_main
from bpcsp.evaluate._wall_measure import measure, wall_errors

# (scenario, angle, distance): every viewing angle, near and far, clutter and the
# raised camera of the switch family
CASES = [("easy", 0, 1.5), ("challenge", 45, 2.25), ("decoy", 85, 1.75),
         ("occlusion", 0, 2.25), ("switch", 45, 1.5)]


def _poses(gt):
    cam = Pose(gt["camera_pose"]["xyz"], gt["camera_pose"]["quat_xyzw"])
    wall = Pose(gt["wall"]["xyz"], gt["wall"]["quat_xyzw"])
    return cam, wall


@pytest.fixture(scope="module")
def rendered():
    out = {}
    for case in CASES:
        image, gt = render_scene(make_scene(*case, 0, seed=3))
        out[case] = (image, gt)
    return out


@pytest.mark.parametrize("case", CASES, ids=lambda c: f"{c[0]}-{c[1]}-{c[2]}")
def test_wall_plane_within_1_deg_and_2_cm(rendered, case):
    image, gt = rendered[case]
    assert gt["baseboard_visible"]
    cam_pose, truth = _poses(gt)
    res = detect_wall(image, default_camera(), cam_pose)
    assert res, res.reason
    yaw_err, dist_err = wall_errors(res.pose, truth, cam_pose)
    assert np.degrees(yaw_err) <= 1.0
    assert dist_err <= 0.02
    # the frame convention: X the horizontal normal toward the camera, Z up, origin on
    # the floor on the wall plane
    r = res.pose.rotation.as_matrix()
    assert np.allclose(r[:, 2], [0, 0, 1], atol=1e-9)
    assert abs(res.pose.xyz[2]) < 1e-12
    to_cam = np.array(cam_pose.xyz[:2]) - res.pose.xyz[:2]
    assert r[:2, 0] @ to_cam > 0
    assert res.distance == pytest.approx(r[:2, 0] @ to_cam, abs=1e-9)
    # the origin lies on the seen extent of the wall's floor line
    ext = res.extent_base
    assert np.allclose(ext[:, 2], 0)
    seg = ext[1, :2] - ext[0, :2]
    t = (res.pose.xyz[:2] - ext[0, :2]) @ seg / (seg @ seg)
    assert -1e-9 <= t <= 1 + 1e-9
    # a baseboard top edge was found at a plausible height; score and lines reported
    assert 0.04 <= res.baseboard_height <= 0.20
    assert 0 < res.score <= 1
    assert res.bottom_line_px.shape == (2, 2) and res.top_line_px.shape == (2, 2)
    assert np.isfinite(res.distance_sigma) and np.isfinite(res.yaw_sigma)


def test_the_baseboard_depth_moves_the_plane_not_the_yaw(rendered):
    image, gt = rendered[("easy", 0, 1.5)]
    cam_pose, _ = _poses(gt)
    a = detect_wall(image, default_camera(), cam_pose)
    b = detect_wall(image, default_camera(), cam_pose,
                    params=WallParams(baseboard_depth=0.0))
    assert a and b
    assert a.distance - b.distance == pytest.approx(0.015, abs=1e-9)
    assert a.yaw == pytest.approx(b.yaw, abs=1e-12)


def test_result_serialises_and_binds_into_the_scene_graph(rendered):
    from bpcsp.constraints import Ontology, SceneGraph

    image, gt = rendered[("challenge", 45, 2.25)]
    cam_pose, _ = _poses(gt)
    cam = default_camera()
    res = detect_wall(image, cam, cam_pose)
    d = json.loads(json.dumps(res.to_dict()))
    assert d["entity"] == "wall" and d["found"] and d["frame"] == "base_link"
    assert len(d["xyz"]) == 3 and len(d["quat_xyzw"]) == 4
    graph = SceneGraph(Ontology.load(), cam, cam_pose)
    res.bind(graph)
    assert graph.bound("wall") == res.pose


def test_uniform_image_has_no_wall():
    cam = default_camera()
    cam_pose = make_scene("easy", 0, 2.0).camera_pose
    res = detect_wall(np.full((480, 640, 3), 128, np.uint8), cam, cam_pose)
    assert not res and isinstance(res, WallResult)
    assert "no floor–wall boundary below the horizon" in res.reason
    assert res.pose is None and res.to_dict()["found"] is False
    with pytest.raises(InputError, match="no wall to bind"):
        res.bind(object())


def test_floor_texture_alone_has_no_wall():
    # the protocol's robot with its camera pitched 35 degrees further down: only the
    # textured floor in front of it is in view
    scene = make_scene("easy", 0, 2.25, 0, seed=3)
    half = np.radians(35.0) / 2   # about the optical x axis (right), z turns toward y (down)
    down = Pose([0, 0, 0], [-np.sin(half), 0, 0, np.cos(half)])
    scene = dataclasses.replace(scene, camera_pose=scene.camera_pose.compose(down))
    image, gt = render_scene(scene)
    assert not gt["baseboard_visible"]
    res = detect_wall(image, scene.camera, scene.camera_pose)
    assert not res
    assert res.reason


def test_camera_looking_at_the_ceiling_finds_no_wall_and_does_not_raise(rendered):
    image, _ = rendered[("easy", 0, 1.5)]
    up = Pose.from_euler([0, 0, 0.5], yaw=-np.pi / 2, roll=-np.pi / 2 + np.radians(80))
    assert up.rotation.as_matrix()[2, 2] > 0.98       # the optical axis points up
    res = detect_wall(image, default_camera(), up)
    assert not res
    assert "floor is not in view" in res.reason
    below = Pose.from_euler([0, 0, -0.1], yaw=-np.pi / 2, roll=-np.pi / 2 - np.radians(15))
    assert not detect_wall(np.full((480, 640), 90, np.uint8), default_camera(), below)
    res = detect_wall(image, default_camera(), below)
    assert not res and "not above the floor" in res.reason


def test_bad_input_raises_naming_the_field():
    cam = default_camera()
    pose = make_scene("easy", 0, 2.0).camera_pose
    with pytest.raises(InputError, match="image"):
        detect_wall(np.zeros((10, 10), np.uint8), cam, pose)
    with pytest.raises(InputError, match="camera_in_base"):
        detect_wall(np.zeros((480, 640), np.uint8), cam, "pose")
    with pytest.raises(InputError, match="min_baseboard_height"):
        WallParams(min_baseboard_height=0.3)
    with pytest.raises(InputError, match="gap_px"):
        WallParams(gap_px=-1)
    with pytest.raises(dataclasses.FrozenInstanceError):
        WallParams().gap_px = 3  # type: ignore[misc]


def test_wall_errors_ignore_the_origin_along_the_wall():
    cam = Pose.from_euler([0.1, 0.0, 0.5])
    truth = Pose.from_euler([2.0, 0.0, 0.0], yaw=np.pi)
    slid = Pose.from_euler([2.0, 0.7, 0.0], yaw=np.pi)
    assert wall_errors(slid, truth, cam) == pytest.approx((0.0, 0.0), abs=1e-12)
    off = Pose.from_euler([2.03, 0.2, 0.0], yaw=np.pi + np.radians(2))
    ang, dd = wall_errors(off, truth, cam)
    assert np.degrees(ang) == pytest.approx(2.0, abs=1e-9)
    # the estimate's plane is 1.93 cos 2° + 0.2 sin 2° from the camera, the truth's 1.9
    assert dd == pytest.approx(1.93 * np.cos(np.radians(2)) + 0.2 * np.sin(np.radians(2))
                               - 1.9, abs=1e-9)


def test_measure_prints_the_fractions(tmp_path, rendered):
    import cv2

    from bpcsp.io import write_camera_info

    write_camera_info(default_camera(), tmp_path / "camera_info.yaml")
    lines = []
    for i, case in enumerate(CASES[:2]):
        image, gt = rendered[case]
        cv2.imwrite(str(tmp_path / f"{i}.png"), image)
        (tmp_path / f"{i}.json").write_text(json.dumps(gt))
        lines.append(json.dumps({"image": f"{i}.png", "camera_info": "camera_info.yaml",
                                 "ground_truth": f"{i}.json", "scenario": case[0],
                                 "angle_deg": case[1], "distance_m": case[2]}))
    (tmp_path / "manifest.jsonl").write_text("\n".join(lines) + "\n")
    buf = io.StringIO()
    summary = measure(tmp_path, out=buf)
    text = buf.getvalue()
    assert summary["n"] == 2 and summary["n_ok"] == 2 and summary["fraction"] == 1.0
    assert "angle 0°" in text and "angle 45°" in text and "median" in text
    assert cli_main(["measure-wall", str(tmp_path / "missing")]) == 2


# --- walls from the boundary alone, hypotheses, seeded sweeps ---------------------------
from _wall_scenes import VARIANTS, render_variant, wide_camera  # noqa: E402

from bpcsp.detectors import WallHypothesis, detect_walls  # noqa: E402


def _sweep_cases(n, seed, scenarios=("easy", "decoy", "low-contrast", "occlusion", "challenge"),
                 angles=(0, 45), distances=(1.5, 1.75, 2.0, 2.25)):
    rng = np.random.default_rng(seed)
    return [(str(rng.choice(scenarios)), int(rng.choice(angles)), float(rng.choice(distances)),
             int(rng.integers(0, 5))) for _ in range(n)]


def _ok(res, truth, cam_pose, dist_tol=0.02, yaw_tol_deg=1.0):
    if not res:
        return False
    yaw_err, dist_err = wall_errors(res.pose, truth, cam_pose)
    return bool(np.degrees(yaw_err) <= yaw_tol_deg and dist_err <= dist_tol)


@pytest.mark.slow
def test_seeded_protocol_sweep_finds_the_wall_in_19_of_20():
    cases = _sweep_cases(20, seed=7, angles=(0, 45, 85))
    hits = 0
    for sc, a, d, r in cases:
        image, gt = render_scene(make_scene(sc, a, d, r, seed=21))
        cam_pose, truth = _poses(gt)
        res = detect_wall(image, default_camera(), cam_pose)
        hits += _ok(res, truth, cam_pose)
        if res:
            assert 0.0 <= res.confidence <= 1.0
            assert res.reason in ("boundary only", "boundary + baseboard")
    assert hits >= 19, f"{hits}/20"


@pytest.mark.parametrize("variant", VARIANTS)
def test_walls_from_the_boundary_in_the_variants(variant):
    # no baseboard, a baseboard the wall's colour, a dark floor, a dark wall; the
    # protocol lens and the wide distorting one; 0 and 45 degrees
    hits = n = 0
    # (a seed per variant that is the same in every process: str hashes are salted per
    # process, so hash(variant) drew other cases on every run -- one of ~150 of them,
    # a wide-lens decoy at 45°, reads a line on a wall without a baseboard as its top)
    seed = zlib.crc32(variant.encode()) % 1000
    for k, (sc, a, d, r) in enumerate(_sweep_cases(6, seed=seed)):
        cam = wide_camera() if k % 2 else None
        image, scene, in_view = render_variant(variant, sc, a, d, r, seed=5, camera=cam)
        if not in_view:
            continue
        res = detect_wall(image, scene.camera, scene.camera_pose)
        n += 1
        hits += _ok(res, scene.wall_pose, scene.camera_pose)
        if variant == "nobase" and res:
            assert res.reason == "boundary only"
            assert np.isnan(res.baseboard_height) and res.top_line_px is None
    assert n >= 5 and hits >= n - 1, f"{hits}/{n}"


def test_the_baseboard_top_is_evidence_not_a_requirement(rendered):
    # ignoring the top edge, the wall is still found from its floor line (the face of
    # the baseboard, 15 mm in front of the wall: not moved back without a top edge)
    p = WallParams(use_top_edge=False)
    hits = 0
    for case in CASES[:4]:
        image, gt = rendered[case]
        cam_pose, truth = _poses(gt)
        res = detect_wall(image, default_camera(), cam_pose, params=p)
        assert not res or res.reason == "boundary only"
        hits += _ok(res, truth, cam_pose, dist_tol=0.025)
    assert hits >= 3
    with_top = detect_wall(*_frame(rendered, CASES[0]))
    assert with_top.reason == "boundary + baseboard"
    assert with_top.confidence > 0


def _frame(rendered, case):
    image, gt = rendered[case]
    return image, default_camera(), _poses(gt)[0]


def test_hypotheses_are_ranked_and_the_first_is_the_result(rendered):
    image, cam, cam_pose = _frame(rendered, ("challenge", 45, 2.25))
    hyps = detect_walls(image, cam, cam_pose)
    res = detect_wall(image, cam, cam_pose)
    assert hyps and all(isinstance(h, WallHypothesis) for h in hyps)
    ev = [h.evidence for h in hyps]
    assert ev == sorted(ev, reverse=True)
    assert all(0.0 <= h.confidence <= h.quality <= 1.0 for h in hyps)
    # the result is the first hypothesis, refined; the rest are its alternatives
    assert res.hypotheses[0].reason == hyps[0].reason
    assert len(res.alternatives) == len(hyps) - 1
    yaw_gap = abs(np.angle(np.exp(1j * (res.yaw - hyps[0].yaw))))
    assert np.degrees(yaw_gap) < 1.0 and abs(res.distance - hyps[0].distance) < 0.03
    d = json.loads(json.dumps(res.to_dict()))
    assert d["accepted_because"] == res.reason and len(d["alternatives"]) == len(hyps) - 1
    assert 0 <= d["confidence"] <= 1


def test_no_wall_on_a_floor_card_seen_without_the_wall():
    # the decoy scene's card on the floor in view, the camera pitched down until the
    # wall's foot is out of the image
    for pitch in (30.0, 35.0, 40.0):
        scene = make_scene("decoy", 0, 1.5, 0, seed=3)
        half = np.radians(pitch) / 2
        down = Pose([0, 0, 0], [-np.sin(half), 0, 0, np.cos(half)])
        scene = dataclasses.replace(scene, camera_pose=scene.camera_pose.compose(down))
        image, gt = render_scene(scene)
        if gt["baseboard_visible"]:
            continue
        res = detect_wall(image, scene.camera, scene.camera_pose)
        assert not res, (pitch, res.reason, res.confidence)
        assert detect_walls(image, scene.camera, scene.camera_pose) == []
