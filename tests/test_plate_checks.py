"""In a room only the outlet is an outlet (issue 16, items 3-5): the plate check (the
model's sockets measured near every fit, edge on their dark slits) and the
wall-mounted constraint, against the renderer's ground truth."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from _plates import swapped
from _scenes import textured_floor_image
from bpcsp.constraints import WallMounted
from bpcsp.detectors import Detector, get_target
from bpcsp.detectors._plate_check import PlateCheckParams, check_plates
from bpcsp.geometry import Pose
from bpcsp.io import parse_camera_pose
from bpcsp.synth import default_camera, make_scene, render_scene

CAM = default_camera()


def _outlet_model():
    return get_target("outlet").model


def _pose(rec):
    return Pose(rec["xyz"], rec["quat_xyzw"])


@pytest.mark.parametrize("kind", ["data_jack", "blank_plate", "decora_switch"])
def test_a_plate_in_place_of_the_cover_is_never_reported_and_the_check_is_named(kind):
    # the default method on rooms whose cover is another plate at 12 in: nothing is
    # reported there, and what was fitted to the plate is rejected by a named check
    named = tried = 0
    for seed, angle in ((0, 0), (0, 45), (1, 0), (1, 45)):
        img, gt = render_scene(swapped(kind, angle, seed))
        cib = parse_camera_pose(gt["camera_pose"])
        res = Detector("outlet", CAM, cib).detect(img)
        here = np.asarray(gt["objects"][0]["xyz"], float)
        near = [d for d in res.detections
                if np.linalg.norm(np.asarray(d.pose_base.xyz) - here) < 0.1]
        assert not near, (kind, seed, angle, [d.pose_base for d in near])
        rej = [d.reason for d in res.rejected
               if np.linalg.norm(np.asarray(d.pose_base.xyz) - here) < 0.05]
        if rej:
            tried += 1
            named += any(r.startswith("inner_features:") for r in rej)
    assert tried >= 2 and named >= tried - 1, (kind, named, tried)


def _inside(corners, margin=4.0):
    c = np.asarray(corners, float)
    return bool(np.all(np.isfinite(c)) and c.min() >= margin and
                c[:, 0].max() <= CAM.width - 1 - margin and
                c[:, 1].max() <= CAM.height - 1 - margin)


def _room_items(scenarios, seeds, angles):
    """(name, angle, ok) for the cover and every decoy plate of the rendered rooms,
    ok = the plate check at its true pose passes."""
    model = _outlet_model()
    out = []
    for scen in scenarios:
        for seed in seeds:
            for angle in angles:
                img, gt = render_scene(make_scene(scen, angle, 1.75, seed % 2, seed=seed))
                cib = parse_camera_pose(gt["camera_pose"])
                items = [("outlet" + ("-occluded" if gt["room"]["occluders"] else ""),
                          o) for o in gt["objects"] if o["entity"] == "outlet"]
                items += [(d["entity"], d) for d in gt.get("decoys", [])
                          if d.get("kind") == "plate" and _inside(d["corners_px"])]
                for (name, rec), why in zip(items, check_plates(
                        img, model, CAM, cib, [_pose(r) for _, r in items])):
                    out.append((name, angle, why))
    return out


def test_true_covers_pass_at_their_pose_and_other_plates_fail():
    # at the renderer's true poses, plates fully in the image: the covers (white,
    # ivory, green) pass; blank plates fail, and data jacks seen square on.  (Data
    # jacks at 45 degrees mostly pass: foreshortened, their openings look like
    # sockets -- measured 2 of 8 fail, seeds 0-3; docs/plate_checks.md.)
    items = _room_items(("room-plates", "room-clutter"), (0, 1, 2), (0, 45))
    covers = [why for name, _, why in items if name.startswith("outlet")]
    assert len(covers) >= 8 and all(w is None for w in covers), covers
    blank = [why for name, _, why in items if name in ("blank_plate", "decora_switch")]
    assert len(blank) >= 5 and sum(w is not None for w in blank) >= len(blank) - 1, blank
    jacks = [why for name, angle, why in items if name == "data_jack" and angle == 0]
    assert len(jacks) >= 2 and sum(w is not None for w in jacks) >= 0.75 * len(jacks), jacks
    failed = [w for _, _, w in items if w is not None]
    assert all(w.startswith("inner_features:") for w in failed), failed


def test_a_chair_leg_across_the_cover_does_not_fail_it():
    # room-furniture scenes with a chair leg across the outlet (12-50 % of the plate
    # hidden): the check at the true pose passes (one socket's flats and an arc
    # suffice), seeded sweep
    got = []
    for seed in range(3):
        for angle in (0, 45):
            for r in range(4):
                sc = make_scene("room-furniture", angle, 1.75, r, seed=seed)
                if not sc.info["occluders"]:
                    continue                 # (known before rendering: not rendered)
                img, gt = render_scene(sc)
                assert gt["room"]["occluders"]
                o = [o for o in gt["objects"] if o["entity"] == "outlet"][0]
                cib = parse_camera_pose(gt["camera_pose"])
                got.append(check_plates(img, _outlet_model(), CAM, cib, [_pose(o)])[0])
                if len(got) >= 6:
                    break
            if len(got) >= 6:
                break
        if len(got) >= 6:
            break
    assert len(got) >= 4
    assert sum(w is None for w in got) >= len(got) - 1, got


@pytest.mark.parametrize("scenario", ["occlusion", "challenge"])
def test_taped_protocol_covers_pass_at_every_angle(scenario):
    # the protocol's tape over a socket or a corner: at the true pose the check passes
    # at 0, 45 and 85 degrees (edge on: the dark slit of the socket left), seeds 0-2
    ok, n = 0, 0
    for seed in range(3):
        for angle in (0, 45, 85):
            img, gt = render_scene(make_scene(scenario, angle, 1.75, 0, seed=seed))
            o = [o for o in gt["objects"] if o["entity"] == "outlet"][0]
            cib = parse_camera_pose(gt["camera_pose"])
            ok += check_plates(img, _outlet_model(), CAM, cib, [_pose(o)])[0] is None
            n += 1
    assert ok >= n - 1, (ok, n)


def test_taped_covers_are_still_found_by_the_default_method():
    # end to end with the check on: the protocol's occlusion scenario (tape across the
    # cover) at 0 and 45 degrees, seeds 0-2: found within 2 cm in every image
    from bpcsp.evaluate import score_image

    for seed in range(3):
        for angle in (0, 45):
            img, gt = render_scene(make_scene("occlusion", angle, 2.0, 0, seed=seed))
            cib = parse_camera_pose(gt["camera_pose"])
            res = Detector("outlet", CAM, cib).detect(img)
            s = score_image([d.to_dict() for d in res.detections], gt)
            assert s.tp and s.trans_err < 0.02 and s.n_fp == 0, (seed, angle, s)


def test_a_model_without_inner_features_is_not_checked():
    model = dataclasses.replace(_outlet_model(), inner_features=())
    img = np.full((CAM.height, CAM.width), 128, np.uint8)
    cib = parse_camera_pose({"xyz": [0, 0, 0.5], "quat_xyzw": [0.5, -0.5, 0.5, -0.5]})
    assert check_plates(img, model, CAM, cib, [Pose([2.0, 0, 0.3], [0, 0, 1, 0])]) == [None]


def test_a_featureless_face_fails_with_the_count_in_the_reason():
    # a plain rectangle where a cover should be (a box's face): the sockets are
    # measurable and not there
    img, gt = render_scene(swapped("blank_plate", 0, 0))
    o = gt["objects"][0]
    cib = parse_camera_pose(gt["camera_pose"])
    why = check_plates(img, _outlet_model(), CAM, cib, [_pose(o)])[0]
    assert why is not None and why.startswith("inner_features: 0 of 2 seen"), why
    # the window matters: a true cover 8 mm off its fit still passes, not at 0 mm window
    img, gt = render_scene(make_scene("easy", 0, 1.75, 0, seed=0))
    o = [o for o in gt["objects"] if o["entity"] == "outlet"][0]
    cib = parse_camera_pose(gt["camera_pose"])
    off = Pose(np.asarray(o["xyz"]) + [0, 0.008, 0.008], o["quat_xyzw"])
    assert check_plates(img, _outlet_model(), CAM, cib, [off])[0] is None
    # (the centre-line profile, which searches its own +-12 mm, off: it confirms both)
    tight = PlateCheckParams(window_m=0.0, pitch_confirm=False)
    assert check_plates(img, _outlet_model(), CAM, cib, [off], tight)[0] is not None


# --- the wall-mounted constraint --------------------------------------------------------
def _facing_camera(x):
    return Pose.from_euler([x, 0.0, 0.3048], yaw=np.pi)


def test_wall_mounted_rejects_a_plate_in_the_air_over_floor_texture():
    _, gt = render_scene(make_scene("easy", 0, 2.0, 0, seed=0))
    cib = parse_camera_pose(gt["camera_pose"])
    img = textured_floor_image(CAM, cib, 2.2)
    check = WallMounted()
    on_wall, in_air = check.check(img, CAM, cib, [_facing_camera(2.2),
                                                  _facing_camera(1.5)])
    assert on_wall is None
    assert in_air is not None and in_air.startswith("wall_mounted:") and "air" in in_air
    # a plain floor says nothing: undetermined, passes
    plain = np.where(img > 0, 150, 150).astype(np.uint8)
    assert check.check(plain, CAM, cib, [_facing_camera(1.5)]) == [None]


def test_wall_mounted_rejects_a_plate_behind_the_wall_seen():
    cib = parse_camera_pose({"xyz": [0.15, 0, 0.5], "quat_xyzw": [0.5, -0.5, 0.5, -0.5]})
    wall = Pose.from_euler([2.0, 0.0, 0.0], yaw=np.pi)       # X into the room
    img = np.full((CAM.height, CAM.width), 150, np.uint8)
    got = WallMounted().check(img, CAM, cib, [_facing_camera(2.0), _facing_camera(2.3),
                                              _facing_camera(1.97)], wall=wall)
    assert got[0] is None and got[2] is None
    assert got[1] is not None and "0.30 m behind the wall seen" in got[1]


def test_plates_at_other_heights_and_the_power_strip_are_never_reported():
    # room-plates and room-clutter scenes (data jacks at 12 and 18 in, blank plates,
    # decora and 2-gang switches at 48 in, the power strip on the floor): no outlet is
    # reported within 10 cm of any of them, and every candidate fitted to one (within
    # 5 cm) was rejected with its reason in the record
    seen = 0
    for scen, seed, angle in (("room-plates", 0, 0), ("room-plates", 0, 45),
                              ("room-plates", 1, 0), ("room-clutter", 0, 0),
                              ("room-clutter", 1, 45), ("room-clutter", 2, 0)):
        img, gt = render_scene(make_scene(scen, angle, 1.75, 0, seed=seed))
        cib = parse_camera_pose(gt["camera_pose"])
        res = Detector("outlet", CAM, cib).detect(img)
        for dec in gt.get("decoys", []):
            if dec.get("kind") not in ("plate", "power_strip"):
                continue
            at = np.asarray(dec["xyz"], float)
            dist = lambda d: np.linalg.norm(np.asarray(d.pose_base.xyz) - at)  # noqa: E731
            assert not [d for d in res.detections if dist(d) < 0.1], (scen, seed, angle, dec)
            for d in res.rejected:
                if dist(d) < 0.05:
                    seen += 1
                    assert d.reason and ":" in d.reason, d.reason
                    assert rejected_named(d.reason), d.reason
    assert seen >= 1


def rejected_named(reason: str) -> bool:
    """The reason names the constraint or check that rejected the candidate."""
    return reason.split(":")[0].split(" ")[0] in (
        "inner_features", "wall_mounted", "height_above(floor)", "upright", "on_wall",
        "outline", "joint", "score", "support", "size", "in_view(camera)", "shape",
        "top-down", "range", "faces(camera)", "on(wall)", "top-down pair")


def test_a_white_cover_edge_on_on_a_dark_wall_passes_only_with_the_dark_wall_rule():
    # edge on, a white cover's sockets are darker than its face but lighter than a dark
    # wall beside the sliver: the lateral reference says nothing there (seeds 0-3,
    # wall-darkwall at 85 degrees, every distance's first repeat at the true pose)
    ok, ok_without, n = 0, 0, 0
    without = dataclasses.replace(PlateCheckParams(), dark_wall_sigma=None)
    for seed, dist in ((0, 1.5), (1, 1.75), (2, 2.0), (3, 2.25)):
        img, gt = render_scene(make_scene("wall-darkwall", 85, dist, 0, seed=seed))
        o = [o for o in gt["objects"] if o["entity"] == "outlet"][0]
        cib = parse_camera_pose(gt["camera_pose"])
        ok += check_plates(img, _outlet_model(), CAM, cib, [_pose(o)])[0] is None
        ok_without += check_plates(img, _outlet_model(), CAM, cib, [_pose(o)],
                                   without)[0] is None
        n += 1
    assert ok >= n - 1 and ok_without <= n // 2, (ok, ok_without, n)


@pytest.mark.slow
def test_a_small_data_jack_is_not_a_duplex_cover_its_openings_are_too_narrow():
    # a data jack (two 0.58 in keystone openings) at the cover's place, seen at 45
    # degrees from 2-2.25 m (plates 12-16 px wide, where a socket is judged on its
    # darkness): its openings are dark like the sockets, but not 10 mm either side of
    # their centre, where a duplex face (1.35 in wide) still is.  Seeded sweep against
    # the renderer (seeds 0-2, 12 rooms; 0-5 until the CI budget): 12 of 12 jacks
    # rejected, 8 of 12 covers in the same rooms passed when cut to seeds 0-2
    jacks = covers = n = 0
    named = True
    for seed in range(3):
        for distance in (2.0, 2.25):
            for scenario in ("room", "room-plates"):
                img, gt = render_scene(swapped("data_jack", 45, seed, scenario, distance))
                cib = parse_camera_pose(gt["camera_pose"])
                why = check_plates(img, _outlet_model(), CAM, cib, [_pose(gt["objects"][0])])[0]
                jacks += why is not None
                named &= why is None or why.startswith("inner_features: 0 of 2 seen") \
                    or (why.startswith("inner_features: openings") and "data jack" in why)
                img, gt = render_scene(make_scene(scenario, 45, distance, 0, seed=seed))
                cib = parse_camera_pose(gt["camera_pose"])
                covers += check_plates(img, _outlet_model(), CAM, cib,
                                       [_pose(gt["objects"][0])])[0] is None
                n += 1
    assert named
    assert jacks >= 8 and covers >= 7, (jacks, covers, n)


def test_edge_on_a_data_jack_fails_by_its_openings_extent_and_covers_pass():
    # seen edge on (85 degrees) a data jack's openings are dark slits like a cover's
    # sockets; their extent along the plate's height (0.7 of the cover's) is what
    # tells them apart.  At the renderer's true poses of seeded rooms: no cover is
    # rejected by it, and it rejects jacks the slit and the ends passed
    model = _outlet_model()
    off = PlateCheckParams(pitch_edge_on=None)
    covers, jacks, jacks_off = [], [], []
    for scen in ("room-plates", "room-clutter"):
        for seed in range(4):
            for dist in (1.5, 1.75, 2.0):
                img, gt = render_scene(make_scene(scen, 85.0, dist, seed % 2, seed=seed))
                cib = parse_camera_pose(gt["camera_pose"])
                items = [("outlet", o) for o in gt["objects"] if o["entity"] == "outlet"
                         and not gt["room"]["occluders"] and _inside(o["corners_px"])]
                items += [("data_jack", d) for d in gt.get("decoys", [])
                          if d.get("model") == "data_jack" and _inside(d["corners_px"])]
                poses = [_pose(r) for _, r in items]
                for (name, _), why, why_off in zip(
                        items, check_plates(img, model, CAM, cib, poses),
                        check_plates(img, model, CAM, cib, poses, off)):
                    if name == "outlet":
                        covers.append((why, why_off))
                    else:
                        jacks.append(why)
                        jacks_off.append(why_off)
    # the test adds no rejection of a cover
    assert len(covers) >= 10, len(covers)
    assert all(w is None or w_off is not None for w, w_off in covers), covers
    # and rejects jacks that passed without it, by name
    new = [w for w, w_off in zip(jacks, jacks_off) if w is not None and w_off is None]
    assert len(jacks) >= 8 and len(new) >= 2, (len(jacks), jacks)
    assert all("a data jack's" in w for w in new), new
