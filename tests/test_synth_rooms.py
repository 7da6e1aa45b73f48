"""Rooms, wall variants, wall-less floors, the raised switch view and the wide lens of
bpcsp.synth (issues 13 and 16): determinism, ground truth against the rendered pixels,
decoys that score as false positives, and the prop-wall protocol left byte-identical."""

from __future__ import annotations

import hashlib
import json

import cv2
import numpy as np
import pytest

from bpcsp.errors import InputError
from bpcsp.evaluate import score_image
from bpcsp.geometry import Pose
from bpcsp.synth import (ALL_SCENARIOS, NOWALL_SCENARIOS, ROOM_SCENARIOS, WALL_SCENARIOS,
                         ground_truth, lens_camera, make_scene, render_scene, write_dataset)
from bpcsp.synth._render import render_linear

# sha256[:16] of (decoded image bytes, json.dumps(gt, sort_keys=True)) rendered by main's
# code (d290f6b) before the room scenes were added: the protocol must not change.
PROTOCOL_HASHES = {
    ("easy", 0, 1.5, 0): ("ebdf4649acd3dda0", "afbf6e5b941aa22b"),
    ("decoy", 45, 2.0, 1): ("71dae3e80cf8a62b", "f0b2eb362b0189ca"),
    ("low-contrast", 85, 2.25, 2): ("2ff7bdc845e8df4d", "b803d21c8398387d"),
    ("occlusion", 45, 1.75, 0): ("08b3ae55037f7e9d", "d51a5df732938873"),
    ("challenge", 85, 1.5, 3): ("f61ffab917ae44a2", "b2c5da8648f11ed1"),
    ("switch", 0, 2.0, 0): ("cc3f2efef3b11c63", "9a73c3e576d9fd8c"),
}

NEW = ROOM_SCENARIOS + WALL_SCENARIOS + NOWALL_SCENARIOS + ("switch-high",)


def _pose(d):
    return Pose(d["xyz"], d["quat_xyzw"])


def _mask(shape, polygon):
    m = np.zeros(shape, np.uint8)
    cv2.fillPoly(m, [np.round(np.asarray(polygon) * 8).astype(np.int32)], 1, shift=3)
    return m.astype(bool)


@pytest.mark.parametrize("case", list(PROTOCOL_HASHES))
def test_protocol_images_and_ground_truth_are_unchanged(case):
    img, gt = render_scene(make_scene(*case, seed=0))
    hi = hashlib.sha256(np.ascontiguousarray(img).tobytes()).hexdigest()[:16]
    hg = hashlib.sha256(json.dumps(gt, sort_keys=True).encode()).hexdigest()[:16]
    assert (hi, hg) == PROTOCOL_HASHES[case]


def test_new_scenarios_are_selectable():
    for s in NEW:
        assert s in ALL_SCENARIOS


@pytest.mark.parametrize("scenario", ["room", "nowall-card"])
def test_same_seed_same_image_other_seed_other_scene(scenario):
    a, ga = render_scene(make_scene(scenario, 45, 1.75, 2, seed=4))
    b, gb = render_scene(make_scene(scenario, 45, 1.75, 2, seed=4))
    assert np.array_equal(a, b) and json.dumps(ga) == json.dumps(gb)
    c, gc = render_scene(make_scene(scenario, 45, 1.75, 2, seed=5))
    assert not np.array_equal(a, c)


def _outlet_on_its_pixels(scene, gt):
    """Fraction of the projected face outline's pixels that see the outlet plate, and
    of a ring 3-6 px outside it that do not."""
    _, pid = render_linear(scene, supersample=1)
    k = next(i for i, p in enumerate(scene.primitives) if p.name == "outlet")
    rec = next(o for o in gt["objects"] if o["entity"] == "outlet")
    face = np.asarray(rec["face_corners_px"])
    inside = cv2.erode(_mask(pid.shape, face).astype(np.uint8),
                       np.ones((3, 3), np.uint8)).astype(bool)   # off the rasterised rim
    full = _mask(pid.shape, np.asarray(rec["outline_corners_px"])).astype(np.uint8)

    def grown(r):
        disc = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * r + 1, 2 * r + 1))
        return cv2.dilate(full, disc).astype(bool)

    ring = grown(6) & ~grown(3)
    return float(np.mean(pid[inside] == k)), float(np.mean(pid[ring] != k)), rec


@pytest.mark.parametrize("scenario,angle,lens", [
    ("room", 0, "default"), ("room-clutter", 45, "default"), ("room-plates", 45, "default"),
    ("wall-nobase", 45, "wide"), ("wall-darkwall", 0, "wide"), ("room-furniture", 0, "wide")])
def test_projected_outlet_lies_on_the_rendered_plate(scenario, angle, lens):
    scene = make_scene(scenario, angle, 2.0, 1, seed=2, camera=lens_camera(lens))
    gt = json.loads(json.dumps(ground_truth(scene)))
    on, off, rec = _outlet_on_its_pixels(scene, gt)
    vis = rec["visible_fraction"]
    assert on >= 0.97 * vis - 0.03, (on, vis)
    assert off >= 0.95
    # the outlet is 12 in up on the wall plane, and the wall is the main room wall
    wall = _pose(gt["wall"])
    local = wall.inverse().compose(_pose(rec))
    assert abs(local.xyz[2] - 12 * 0.0254) < 1e-9
    assert abs(local.xyz[0] - 0.006) < 1e-9
    main = next(w for w in gt["walls"] if w["name"] == "main")
    assert np.allclose(main["xyz"], gt["wall"]["xyz"]) and main["in_view"]
    assert all(abs(p[2]) < 1e-9 for p in main["floor_line"]["points"])


def test_a_chair_leg_hides_part_of_the_outlet_in_some_furniture_scenes():
    hidden = []
    for r in range(10):
        scene = make_scene("room-furniture", 45, 1.75, r, seed=0)
        if "chair_occluder" in scene.info["occluders"]:
            gt = ground_truth(scene)
            rec = gt["objects"][0]
            assert "chair_occluder" in rec["occluded_by"]
            assert 0.2 < rec["visible_fraction"] < 0.95
            hidden.append(r)
        if len(hidden) == 1:
            break
    assert hidden, "no occluding chair in 10 furniture scenes"


def test_decoy_plates_are_false_positives_and_the_outlet_a_true_positive():
    gt = ground_truth(make_scene("room-plates", 0, 2.0, 0, seed=1))
    outlet = next(o for o in gt["objects"] if o["entity"] == "outlet")
    plates = [d for d in gt["decoys"] if d["kind"] in ("plate", "power_strip")]
    assert plates and {"entity", "model", "xyz", "quat_xyzw", "corners_px"} <= set(plates[0])
    for d in plates:
        assert np.linalg.norm(np.subtract(d["xyz"], outlet["xyz"])) > 0.35
        det = {"entity": "outlet", "frame": "base_link", "xyz": d["xyz"],
               "quat_xyzw": d["quat_xyzw"]}
        s = score_image([det], gt)
        assert not s.tp and s.n_fp == 1
    s = score_image([{"entity": "outlet", "frame": "base_link", "xyz": outlet["xyz"],
                      "quat_xyzw": outlet["quat_xyzw"]}], gt)
    assert s.tp and s.n_fp == 0 and s.strict
    names = {d["entity"] for d in gt["decoys"]}
    assert names & {"decora_switch", "two_gang_switch", "data_jack", "blank_plate"}


@pytest.mark.parametrize("scenario", NOWALL_SCENARIOS)
@pytest.mark.parametrize("lens", ["default", "wide"])
def test_no_wall_scenes_show_only_floor(scenario, lens):
    cam = lens_camera(lens)
    for angle in (0, 85):
        scene = make_scene(scenario, angle, 2.25, 0, seed=3, camera=cam)
        gt = ground_truth(scene)
        assert "wall" not in gt and gt["walls"] == [] and not gt["wall_in_view"]
        assert gt["objects"] == []
        # every border ray reaches the floor inside the room, nowhere near a wall
        c = scene.camera_in_wall
        h, w = cam.height, cam.width
        border = np.concatenate([np.c_[np.arange(w), np.zeros(w)],
                                 np.c_[np.zeros(h), np.arange(h)],
                                 np.c_[np.full(h, w - 1), np.arange(h)]]).astype(float)
        rays = c.rotation.apply(cam.rays(border))
        assert np.all(rays[:, 2] < -0.05)
        hit = np.asarray(c.xyz)[None] + rays * (-c.xyz[2] / rays[:, 2])[:, None]
        (x0, x1), (y0, y1), _ = scene.room
        assert np.all((hit[:, 0] > x0 + 1) & (hit[:, 0] < x1 - 1) & (hit[:, 1] > y0 + 1)
                      & (hit[:, 1] < y1 - 1))
    # the card scene: its poster board is listed and seen
    if scenario == "nowall-card":
        assert {d["kind"] for d in gt["decoys"]} == {"board_floor", "card_floor"}


@pytest.mark.parametrize("scenario", WALL_SCENARIOS)
def test_wall_variants_have_what_their_name_says(scenario):
    for r in range(3):
        scene = make_scene(scenario, 0, 2.0, r, seed=0)
        names = {p.name for p in scene.primitives}
        wall = np.asarray(scene.style["wall"])
        floor = np.asarray(scene.style["floor"]["albedo"])
        if scenario == "wall-nobase":
            assert not any(n.startswith("baseboard") for n in names)
        if scenario == "wall-samecolour":
            bb = next(p for p in scene.primitives if p.name == "baseboard")
            assert np.allclose(bb.albedo, wall, rtol=0.02)
        if scenario == "wall-darkfloor":
            assert wall.mean() > 0.6 and floor.mean() < 0.15
        if scenario == "wall-darkwall":
            assert wall.mean() < 0.2 and floor.mean() > 0.5
        gt = ground_truth(scene)
        assert gt["floor_line_visible"] and gt["wall_in_view"]
        assert gt["baseboard_visible"] == any(n.startswith("baseboard") for n in names)


def test_switch_high_keeps_the_floor_line_out_of_view():
    for angle in (0, 45):
        for d in (1.5, 2.25):
            gt = ground_truth(make_scene("switch-high", angle, d, 0, seed=0))
            assert gt["target"] == "light_switch"
            sw = next(o for o in gt["objects"] if o["entity"] == "light_switch")
            assert sw["visible_fraction"] > 0.95
            assert not gt["floor_line_visible"] and gt["wall_in_view"]
            cam = _pose(gt["camera_pose"])
            assert cam.xyz[2] > 1.0


def test_wide_lens_rays_and_projection_agree():
    cam = lens_camera("wide")
    assert cam.fx == 470 and cam.width == 640 and cam.dist[0] == -0.1
    rng = np.random.default_rng(0)
    pix = rng.uniform([0, 0], [639, 479], (500, 2))
    back = cam.project_points(cam.rays(pix))
    np.testing.assert_allclose(back, pix, atol=1e-6)
    with pytest.raises(InputError, match="unknown lens"):
        lens_camera("fisheye")


def test_write_dataset_with_rooms_and_the_wide_lens(tmp_path):
    man = write_dataset(tmp_path, seed=1, scenarios=("room-clutter", "nowall-floor"),
                        angles=(0,), distances=(2.0,), per_position=1, progress=False,
                        lens="wide")
    lines = [json.loads(x) for x in man.read_text().splitlines()]
    assert [x["scenario"] for x in lines] == ["room-clutter", "nowall-floor"]
    info = (tmp_path / "camera_info.yaml").read_text()
    assert "470" in info and "-0.1" in info
    for x in lines:
        gt = json.loads((tmp_path / x["ground_truth"]).read_text())
        assert gt["target"] == "outlet" and "walls" in gt
        assert cv2.imread(str(tmp_path / x["image"])).shape == (480, 640, 3)
    with pytest.raises(InputError, match="lens"):
        write_dataset(tmp_path, seed=1, scenarios=("room",), angles=(0,), distances=(2.0,),
                      per_position=1, progress=False)
    with pytest.raises(InputError, match="unknown scenario"):
        write_dataset(tmp_path / "x", scenarios=("kitchen",), progress=False)
