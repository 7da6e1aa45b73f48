"""Inner features (issue 16.4): declared in the model YAML, verified top-down where a fit
predicts them; ground truth from the renderers."""

from __future__ import annotations

import dataclasses

import cv2
import numpy as np
import pytest

from _scenes import INCH, SS, camera_pose, draw_quads, outlet_pose, thesis_camera
from bpcsp.errors import InputError
from bpcsp.features import FrameGradient, feature_boundaries, verify_inner_features
from bpcsp.geometry import Pose
from bpcsp.features import to_gray
from bpcsp.model import ObjectModel
from bpcsp.synth import make_scene, render_scene

OUTLET = ObjectModel.load("outlet_cover")
SWITCH = ObjectModel.load("switch_plate")

BLANK_YAML = """name: blank_plate
rectangle: {width: 2.75 in, height: 4.5 in, at: back}
thickness: 6 mm
appearance: {bevel: 4 mm}
"""
# a decora (rocker) outlet / switch plate: one large rectangular opening
DECORA_YAML = """name: decora_plate
rectangle: {width: 3.13 in, height: 4.88 in, at: back}
thickness: 6 mm
appearance:
  bevel: 4 mm
  toggle: {y: 0 in, z: 0 in, width: 1.31 in, height: 2.63 in}
"""


def test_loader_reads_inner_features_with_units_and_rejects_bad_ones(tmp_path):
    names = [f.name for f in OUTLET.inner_features]
    assert names == ["socket_top", "socket_bottom", "screw"]
    top = OUTLET.inner_features[0]
    assert top.kind == "duplex" and top.polarity == -1
    np.testing.assert_allclose(top.centre, (0.0, 0.78 * INCH))
    np.testing.assert_allclose(top.size, (1.35 * INCH, 1.15 * INCH))
    # what is declared is what bpcsp.synth renders (appearance.sockets, the screw)
    for f, s in zip(OUTLET.inner_features[:2], OUTLET.appearance["sockets"]):
        assert f.centre[1] == pytest.approx(float(s["z"].split()[0]) * INCH)
    assert [f.kind for f in SWITCH.inner_features] == ["segment", "segment", "circle", "circle"]
    plain = ObjectModel.from_dict({"name": "p", "rectangle": {"width": "1 in", "height": "2 in"}})
    assert plain.inner_features == ()
    base = {"name": "p", "units": "in", "rectangle": {"width": 3, "height": 4}}
    for bad, match in [({"kind": "hexagon", "centre": [0, 0], "size": [1, 1]}, "kind"),
                       ({"kind": "circle", "centre": [0], "size": 1}, r"\[y, z\]"),
                       ({"kind": "rectangle", "centre": [0, 0], "size": [1, 0]}, "positive"),
                       ({"kind": "circle", "centre": [0, 0], "size": 1, "polarity": "dim"},
                        "polarity|darker"),
                       ({"kind": "circle", "centre": [0, 0], "size": 1, "colour": 1},
                        "unknown key")]:
        with pytest.raises(InputError, match=match) as err:
            ObjectModel.from_dict({**base, "inner_features": [bad]}, source="m.yaml")
        assert err.value.field.startswith("inner_features[0]")
    f = ObjectModel.from_dict({**base, "inner_features": [
        {"name": "s", "kind": "circle", "centre": [0, 1], "size": "5 mm"}]}).inner_features[0]
    assert f.size == pytest.approx((0.005, 0.005)) and f.centre[1] == pytest.approx(INCH)


def test_boundaries_lie_on_the_declared_shapes():
    a, b, fid, part, inside = feature_boundaries(OUTLET)
    assert np.all(a[:, 0] == 0) and np.all(b[:, 0] == 0)           # on the front face
    for i, f in enumerate(OUTLET.inner_features):
        if f.kind == "segment":
            q = np.concatenate([a[fid == i], b[fid == i]])[:, 1:]
            np.testing.assert_allclose(np.sort(q[:, 1]), f.centre[1] + np.array(
                [-1, 1]) * f.size[1] / 2)
            continue
        q = np.concatenate([a[fid == i], b[fid == i]])[:, 1:] - f.centre
        if f.kind == "duplex":
            r = np.hypot(q[:, 0], q[:, 1])
            on_arc = np.isclose(r, f.size[0] / 2)
            on_flat = np.isclose(np.abs(q[:, 1]), f.size[1] / 2)
            assert np.all(on_arc | on_flat)
            assert set(part[fid == i]) == {0, 1, 2, 3}
        else:
            np.testing.assert_allclose(np.hypot(q[:, 0], q[:, 1]), f.size[0] / 2)


def test_model_without_inner_features_passes_trivially():
    cam, cib = thesis_camera(), camera_pose()
    plain = dataclasses.replace(OUTLET, inner_features=())
    img = np.full((480, 640), 128, np.uint8)
    res = verify_inner_features(img, plain, cam, cib, [outlet_pose(1.5, 0, cib)] * 3)
    assert res.passed.all() and res.reason == ["inner_features: none declared"] * 3


# --- exact flat scenes: a plate with sockets vs a box face, legs and a floor line -------

def _socket_polys(cam, cib, pose, gray):
    """The two receptacle faces of a cover at ``pose``, as filled polygons."""
    a, _, fid, _, _ = feature_boundaries(OUTLET, 32)
    out = []
    for i in (0, 1):
        uv = cam.project(a[fid == i], cib.inverse().compose(pose))
        out.append(((uv + 0.5) * SS - 0.5, gray))
    return out


def _quad_px(cam, cib, pose, size):
    """Supersampled pixel polygon of a rectangle (w, h) in the plane x = 0 of ``pose``."""
    w, h = size
    pts = np.array([[0, -w / 2, h / 2], [0, w / 2, h / 2], [0, w / 2, -h / 2],
                    [0, -w / 2, -h / 2]])
    uv = cam.project(pts, cib.inverse().compose(pose))
    return (uv + 0.5) * SS - 0.5


def _draw_with(cam, cib, quads, polys, seed):
    img = draw_quads(cam, cib, quads, background=180, noise=0.0, seed=seed,
                     sockets=None).astype(np.float32)
    big = cv2.resize(img, (cam.width * SS, cam.height * SS), interpolation=cv2.INTER_NEAREST)
    for poly, gray in polys:
        cv2.fillPoly(big, [np.round(poly * 16).astype(np.int32)], float(gray), shift=4)
    small = cv2.resize(big, (cam.width, cam.height), interpolation=cv2.INTER_AREA)
    small += np.random.default_rng(seed).normal(0, 2.0, small.shape)
    return np.clip(small + 0.5, 0, 255).astype(np.uint8)


@pytest.mark.parametrize("angle, distance", [(0, 1.5), (30, 1.8), (-40, 1.2)])
def test_plate_passes_box_face_and_legs_fail(angle, distance):
    """A cover passes, also behind a chair leg across the right of both receptacle faces
    (occlusion must not make it a miss); a box face of the plate's size, two legs over
    a floor line, and a decora opening fail."""
    cam, cib = thesis_camera(), camera_pose()
    pose = outlet_pose(distance, angle, cib)
    size = (3 * INCH, 4.75 * INCH)
    plate = _draw_with(cam, cib, [(pose, size, 120)], _socket_polys(cam, cib, pose, 90), 1)
    chair = pose.compose(Pose([0.004, 0.75 * INCH, 0]))        # a leg in front, 0.6 in wide
    chair_img = _draw_with(cam, cib, [(pose, size, 120)],
                           _socket_polys(cam, cib, pose, 90) + [
                               (_quad_px(cam, cib, chair, (0.6 * INCH, 8 * INCH)), 40)], 4)
    decora = _draw_with(cam, cib, [(pose, size, 120), (pose.compose(Pose([0.0061, 0, 0])),
                                                        (1.31 * INCH, 2.63 * INCH), 70)], [], 5)
    box = _draw_with(cam, cib, [(pose, size, 120)], [], 2)
    # two dark legs standing on a floor line: a rectangle's outline, nothing inside
    leg = (0.4 * INCH, 4.75 * INCH)
    legs = [(pose.compose(Pose([0, s * 1.3 * INCH, 0])), leg, 60) for s in (-1, 1)]
    floor = [(pose.compose(Pose([0, 0, -2.6 * INCH])), (6 * INCH, 0.5 * INCH), 60)]
    table = _draw_with(cam, cib, legs + floor, [], 3)
    got = {name: verify_inner_features(img, OUTLET, cam, cib, [pose])
           for name, img in (("plate", plate), ("box", box), ("legs", table),
                             ("chair", chair_img), ("decora", decora))}
    assert got["plate"].passed[0] and got["plate"].n_seen[0] == 2, got["plate"].reason
    assert got["chair"].passed[0], got["chair"].reason
    assert not got["decora"].passed[0], got["decora"].reason
    assert not got["box"].passed[0] and got["box"].n_seen[0] == 0, got["box"].reason
    assert not got["legs"].passed[0], got["legs"].reason
    assert got["box"].reason[0].startswith("inner_features: 0 of 2 seen")


# --- rendered scenes (bpcsp.synth) --------------------------------------------------

def _pose(d):
    return Pose(d["xyz"], d["quat_xyzw"])


@pytest.fixture(scope="module")
def plate_models(tmp_path_factory):
    d = tmp_path_factory.mktemp("plates")
    (d / "blank_plate.yaml").write_text(BLANK_YAML)
    (d / "decora_plate.yaml").write_text(DECORA_YAML)
    return str(d / "blank_plate.yaml"), str(d / "decora_plate.yaml")


@pytest.mark.slow
def test_true_covers_pass_blank_and_decora_plates_fail(plate_models):
    """Seeded sweep: easy / decoy / occlusion / low-contrast at 0 and 45 degrees over
    three of the protocol distances, 3 images per cell (24; 48 until the CI budget). A blank plate and a decora
    plate (at 12 in beside the cover) are rendered in each; the cover's true pose
    passes in >= 95 %, the blank's and the decora's poses fail in >= 95 %, and so do
    poses on the bare wall beside the cover and over the baseboard and floor."""
    blank, decora = plate_models
    rows = []
    for scenario in ("easy", "decoy", "occlusion", "low-contrast"):
        for angle in (0, 45):
            for i in range(3):
                dist = (1.5, 1.75, 2.0, 2.25)[i % 4]
                extra = [dict(model=blank, height="12 in", offset=-0.35, decoy=True),
                         dict(model=decora, height="12 in", offset=0.35, decoy=True)]
                scene = make_scene(scenario, angle, dist, i, seed=20 + i, extra_objects=extra)
                img, gt = render_scene(scene)
                cib = _pose(gt["camera_pose"])
                true = _pose(gt["objects"][0])
                by = {d.get("entity"): _pose(d) for d in gt["decoys"]}
                poses = [true, by["blank_plate"], by["decora_plate"],
                         true.compose(Pose([0, 0.12, 0.12])),      # bare wall
                         true.compose(Pose([0, 0.0, -0.2]))]       # baseboard and floor
                res = verify_inner_features(FrameGradient.from_gray(to_gray(img)), OUTLET,
                                            scene.camera, cib, poses)
                rows.append(res.passed)
    rate = np.array(rows, float).mean(0)
    assert rate[0] >= 0.95, rate
    assert np.all(rate[1:] <= 0.05), rate


def test_edge_on_and_out_of_view_features_are_not_required():
    """At 85 degrees the receptacle faces are slivers: not required, the pose passes
    (the outline decides); a pose with its features outside the image likewise."""
    scene = make_scene("easy", 85, 1.75, 0, seed=3)
    img, gt = render_scene(scene)
    cib, true = _pose(gt["camera_pose"]), _pose(gt["objects"][0])
    res = verify_inner_features(to_gray(img), OUTLET, scene.camera, cib,
                                [true, true.compose(Pose([0, 0, 3.0]))])
    assert res.passed.all() and (res.n_required == 0).all(), res.reason
    assert res.reason[0] == "inner_features: none of 3 measurable"


def test_switch_plate_passes_at_its_pose_and_fails_on_bare_wall():
    """The switch family (a plate at 48 in), 0 and 45 degrees over the four distances:
    the toggle opening's long sides are measurable throughout (the 0.28 in screws are
    not); the true pose passes in all 8 images, the bare wall 0.15 m beside the plate
    fails in at least 7."""
    passed, bare = [], []
    for i in range(8):
        scene = make_scene("switch", (0, 45)[i % 2], (1.5, 1.75, 2.0, 2.25)[i // 2], i,
                           seed=60 + i)
        img, gt = render_scene(scene)
        cib = _pose(gt["camera_pose"])
        sw = next(_pose(o) for o in gt["objects"] if o["entity"] == "light_switch")
        res = verify_inner_features(to_gray(img), SWITCH, scene.camera, cib,
                                    [sw, sw.compose(Pose([0, 0.15, 0]))])
        assert res.n_required[0] == 2, res.reason
        passed.append(res.passed[0])
        bare.append(res.passed[1])
    assert all(passed), passed
    assert sum(bare) <= 1, bare


def test_uniform_frame_fails_and_degenerate_poses_are_handled():
    """On a featureless frame a measurable pose fails (0 of 2 seen); a pose behind the
    camera has nothing measurable (passes, the outline decides); no poses: empty."""
    cam, cib = thesis_camera(), camera_pose()
    img = np.full((480, 640), 100, np.uint8)
    res = verify_inner_features(img, OUTLET, cam, cib,
                                [outlet_pose(1.5, 0, cib), Pose([-1.0, 0.0, 0.3])])
    assert res.passed.tolist() == [False, True], res.reason
    assert res.reason[1] == "inner_features: none of 3 measurable"
    assert len(verify_inner_features(img, OUTLET, cam, cib, [])) == 0
    with pytest.raises(InputError, match="FrameGradient or an image"):
        verify_inner_features("frame.png", OUTLET, cam, cib, [outlet_pose(1.5, 0, cib)])
