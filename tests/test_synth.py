"""Scene synthesizer (bpcsp.synth): ground truth, determinism, contrast, data set files."""

import json

import cv2
import numpy as np

from bpcsp.io import read_camera_info
import pytest

from bpcsp.errors import InputError
from bpcsp.geometry import Camera, Pose
from bpcsp.model import ObjectModel
from bpcsp.synth import ground_truth, make_scene, render_scene, write_dataset
from bpcsp.synth._render import _camera_effects, render_linear

from bpcsp.units import INCH
IN = INCH


def _pose(d):
    return Pose(d["xyz"], d["quat_xyzw"])


@pytest.fixture(scope="module")
def renders():
    """A few full renders shared by the tests (each costs about half a second)."""
    out = {}
    for key in [("easy", 0.0, 1.5, 0), ("low-contrast", 0.0, 1.5, 0)]:
        out[key] = render_scene(make_scene(*key, seed=0))
    return out


@pytest.mark.parametrize("scenario,angle,distance", [
    ("easy", 45, 2.0), ("challenge", 85, 1.5), ("decoy", 0, 2.25), ("switch", 45, 1.75)])
def test_corners_are_the_projected_model_at_the_ground_truth_pose(scenario, angle, distance):
    scene = make_scene(scenario, angle, distance, 3, seed=5)
    gt = json.loads(json.dumps(ground_truth(scene)))      # through JSON, as on disk
    camera = Camera.from_fov(640, 480, 60)
    cam = _pose(gt["camera_pose"])
    assert gt["camera_pose"]["parent"] == "base_link"
    assert gt["camera_pose"]["child"] == "camera_optical_frame"
    models = {"outlet": ObjectModel.load("outlet_cover"),
              "light_switch": ObjectModel.load("switch_plate")}
    for obj in gt["objects"]:
        uv = camera.project(models[obj["entity"]].points, cam.inverse().compose(_pose(obj)))
        np.testing.assert_allclose(obj["corners_px"], uv, atol=1e-6)
        assert np.all(np.isfinite(uv))
        assert np.all((uv >= 0) & (uv <= [639, 479])), "object must be in the image"
    for dec in gt["decoys"]:
        uv = camera.project(models["outlet"].points, cam.inverse().compose(_pose(dec)))
        np.testing.assert_allclose(dec["corners_px"], uv, atol=1e-6)
    if scenario in ("decoy", "challenge"):
        assert gt["decoys"] and {d["kind"] for d in gt["decoys"]} >= {"card_wall",
                                                                    "card_floor"}
    assert gt["target"] == ("light_switch" if scenario == "switch" else "outlet")


@pytest.mark.parametrize("angle", [0, 45, 85])
def test_outlet_is_12_in_above_the_floor_on_the_wall_plane(angle):
    scene = make_scene("occlusion", angle, 1.75, 1, seed=2)
    gt = ground_truth(scene)
    wall = _pose(gt["wall"])
    normal = wall.rotation.apply([1.0, 0.0, 0.0])
    assert abs(wall.xyz[2]) < 1e-12 and abs(normal[2]) < 1e-12   # stands on the floor
    outlet = next(o for o in gt["objects"] if o["entity"] == "outlet")
    xyz = np.array(outlet["xyz"])
    assert xyz[2] == pytest.approx(12 * IN, abs=1e-9)
    # the front face stands `thickness` out of the wall; the back face is on the plane
    assert (xyz - wall.xyz) @ normal == pytest.approx(0.006, abs=1e-9)
    # same orientation as the wall; roll and pitch zero in base_link
    assert _pose(outlet).angle_to(wall) < 1e-9
    assert outlet["rpy"][0] == pytest.approx(0, abs=1e-9)
    assert outlet["rpy"][1] == pytest.approx(0, abs=1e-9)
    # the camera: 0.5 m up (within the elevator jitter), about distance_m away
    cam = _pose(gt["camera_pose"])
    assert cam.xyz[2] == pytest.approx(0.5, abs=0.008)
    assert outlet["horizontal_distance_m"] == pytest.approx(1.75, abs=0.03)


def test_occlusion_tape_hides_the_top_and_right_edges():
    gt = ground_truth(make_scene("occlusion", 0, 2.0, 0, seed=0))
    top, right, bottom, left = gt["objects"][0]["edges_visible_fraction"]
    assert top < 0.2 and right < 0.2
    assert bottom > 0.9 and left > 0.9
    assert 0.2 < gt["objects"][0]["visible_fraction"] < 0.8
    easy = ground_truth(make_scene("easy", 0, 2.0, 0, seed=0))
    assert easy["objects"][0]["edges_visible_fraction"] == [1.0, 1.0, 1.0, 1.0]
    assert easy["objects"][0]["visible_fraction"] == 1.0
    assert easy["baseboard_visible"]


def test_same_seed_same_pixels_other_seed_other_noise(renders):
    img, gt = renders[("easy", 0.0, 1.5, 0)]
    assert img.shape == (480, 640, 3) and img.dtype == np.uint8
    again, gt2 = render_scene(make_scene("easy", 0.0, 1.5, 0, seed=0))
    assert np.array_equal(img, again)
    assert json.dumps(gt) == json.dumps(gt2)
    other, _ = render_scene(make_scene("easy", 0.0, 1.5, 0, seed=1))
    assert not np.array_equal(img, other)
    # the same scene with another noise draw: differences look like sensor noise
    scene = make_scene("easy", 0.0, 1.5, 0, seed=0)
    rad, _ = render_linear(scene)
    a = _camera_effects(scene, rad).astype(float)
    scene.render["noise_seed"] += 1
    b = _camera_effects(scene, rad).astype(float)
    noise = (a - b).std() / np.sqrt(2)
    assert 2.0 <= noise <= 3.5, noise


def _mask(shape, polygon):
    m = np.zeros(shape, np.uint8)
    cv2.fillPoly(m, [np.round(np.asarray(polygon) * 16).astype(np.int32)], 1,
                 lineType=cv2.LINE_8, shift=4)
    return m.astype(bool)


def _cover_and_wall_gray(img, gt):
    """Mean gray level of the cover's flat face above its upper socket, and of the wall
    beside the cover (1.5-2.5 in left and right of its outline)."""
    gray = cv2.cvtColor(img, cv2.COLOR_BGR2GRAY).astype(float)
    camera = Camera.from_fov(640, 480, 60)
    obj = gt["objects"][0]
    to_cam = _pose(gt["camera_pose"]).inverse().compose(_pose(obj))

    def region(y0, y1, z0, z1, x=0.0):
        q = np.array([[x, y0, z1], [x, y1, z1], [x, y1, z0], [x, y0, z0]]) * [1, IN, IN]
        return _mask(gray.shape, camera.project(q, to_cam))

    face = region(-1.1, 1.1, 1.45, 2.05)
    wall = region(-4.0, -3.0, -1.0, 1.0, x=-0.006) | region(3.0, 4.0, -1.0, 1.0, x=-0.006)
    assert face.sum() > 30 and wall.sum() > 60
    return gray[face].mean(), gray[wall].mean()


def test_white_cover_is_within_a_few_gray_levels_of_the_wall(renders):
    cover, wall = _cover_and_wall_gray(*renders[("low-contrast", 0.0, 1.5, 0)])
    assert abs(cover - wall) < 10, (cover, wall)
    cover_g, wall_g = _cover_and_wall_gray(*renders[("easy", 0.0, 1.5, 0)])
    assert abs(cover_g - wall_g) > 30, (cover_g, wall_g)


def test_write_dataset_manifest_resolves_and_reruns_identically(tmp_path):
    out = tmp_path / "ds"
    kw = dict(seed=3, scenarios=("easy", "challenge"), angles=(45,), distances=(2.0,),
              per_position=1, families=("switch",), progress=False)
    manifest = write_dataset(out, **kw)
    assert manifest == out / "manifest.jsonl"
    lines = [json.loads(x) for x in manifest.read_text().splitlines()]
    assert [x["scenario"] for x in lines] == ["easy", "challenge", "switch"]
    assert [x["target"] for x in lines] == ["outlet", "outlet", "light_switch"]
    assert (out / "camera_info.yaml").is_file() and (out / "dataset.json").is_file()
    cam = read_camera_info(out / "camera_info.yaml")
    assert cam.width == 640 and cam.height == 480
    before = {}
    for x in lines:
        for key in ("image", "camera_info", "ground_truth"):
            assert (out / x[key]).is_file(), x[key]
        img = cv2.imread(str(out / x["image"]), cv2.IMREAD_UNCHANGED)
        assert img.shape == (480, 640, 3)
        gt = json.loads((out / x["ground_truth"]).read_text())
        assert gt["image"] == x["image"] and gt["camera_pose"] == x["camera_pose"]
        assert (out / gt["camera_info"]).is_file()
        assert gt["scenario"] == x["scenario"] and gt["seed"] == 3
        before[x["image"]] = (out / x["image"]).read_bytes()
    # a subset renders the same pixels as the whole (per-image generators)
    one, _ = render_scene(make_scene("challenge", 45, 2.0, 0, seed=3))
    assert np.array_equal(one, cv2.imread(str(out / lines[1]["image"])))
    # rerun: nothing re-rendered, files unchanged, manifest identical
    text = manifest.read_text()
    (out / lines[0]["image"]).touch()
    write_dataset(out, **kw)
    assert manifest.read_text() == text
    for rel, data in before.items():
        assert (out / rel).read_bytes() == data
    with pytest.raises(InputError, match="seed"):
        write_dataset(out, **{**kw, "seed": 4})


def test_bad_arguments_are_rejected():
    with pytest.raises(InputError, match="scenario"):
        make_scene("nope", 0, 2.0)
    with pytest.raises(InputError, match="seed"):
        make_scene("easy", 0, 2.0, seed=-1)
    with pytest.raises(InputError, match="angle"):
        make_scene("easy", 95, 2.0)
