"""examples/thermostat: a new object defined only in YAML (model + ontology entry), rendered
by the synthesizer's ``extra_objects`` and found by the unchanged pipeline."""

import importlib.util
import json
import sys
from pathlib import Path

import numpy as np
import pytest

from bpcsp.errors import InputError
from bpcsp.geometry import Camera, Pose
from bpcsp.model import ObjectModel
from bpcsp.synth import ground_truth, make_scene

from bpcsp.units import INCH
IN = INCH
EXAMPLE = Path(__file__).resolve().parent.parent / "examples" / "thermostat"


def _load_example():
    spec = importlib.util.spec_from_file_location("detect_thermostat",
                                                  EXAMPLE / "detect_thermostat.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod       # dataclasses look their module up while defining
    spec.loader.exec_module(mod)
    return mod


ex = _load_example()


def _pose(d):
    return Pose(d["xyz"], d["quat_xyzw"])


def test_yaml_files_define_the_thermostat_in_si_units():
    onto = ex.load_ontology()
    assert {"outlet", "light_switch", "thermostat"} <= set(onto.targets())
    kind = onto["thermostat"]
    h = kind.relation("height_above")
    assert h.other == "floor"
    assert h.value == pytest.approx(60 * IN) and h.tolerance == pytest.approx(4 * IN)
    assert kind.relation("on").other == "wall" and kind.relation("faces") is not None
    model = kind.model()          # model: is relative to the ontology file
    assert model.name == "thermostat"
    assert model.size[1:] == pytest.approx([5.5 * IN, 3.5 * IN])
    assert model.thickness == pytest.approx(0.020)
    assert model.points[:, 0] == pytest.approx(np.full(4, -0.020))   # at: back


def test_extra_objects_are_in_the_ground_truth_at_their_pose():
    scene = make_scene("easy", 30, 2.0, 1, seed=4, aim="thermostat",
                       extra_objects=[{"model": ex.MODEL, "entity": "thermostat",
                                       "height": "60 in"},
                                      {"model": ex.MODEL, "entity": "thermostat",
                                       "height": 50 * IN, "offset": 0.35, "decoy": True}],
                       joints={"elevator_joint": 0.9, "arm_joint": "centre"})
    gt = json.loads(json.dumps(ground_truth(scene)))
    assert gt["target"] == "thermostat"
    assert gt["joints"]["elevator_joint"] == pytest.approx(0.9, abs=0.006)
    model = ObjectModel.load(ex.MODEL)
    camera = Camera.from_fov(640, 480, 60)
    cam = _pose(gt["camera_pose"])
    wall = _pose(gt["wall"])
    normal = wall.rotation.apply([1.0, 0.0, 0.0])
    thermo = [o for o in gt["objects"] if o["entity"] == "thermostat"]
    assert len(thermo) == 1 and {o["entity"] for o in gt["objects"]} == {"outlet", "thermostat"}
    t = thermo[0]
    assert t["xyz"][2] == pytest.approx(60 * IN, abs=1e-9)
    assert (np.array(t["xyz"]) - wall.xyz) @ normal == pytest.approx(0.020, abs=1e-9)
    assert t["horizontal_distance_m"] == pytest.approx(2.0, abs=0.03)
    assert t["visible_fraction"] == 1.0
    uv = camera.project(model.points, cam.inverse().compose(_pose(t)))
    np.testing.assert_allclose(t["corners_px"], uv, atol=1e-6)
    assert np.all((uv >= 0) & (uv <= [639, 479]))
    dec = [d for d in gt["decoys"] if d.get("entity") == "thermostat"]
    assert len(dec) == 1 and dec[0]["kind"] == "object" and dec[0]["model"] == "thermostat"
    assert dec[0]["xyz"][2] == pytest.approx(50 * IN, abs=1e-9)
    uv = camera.project(model.points, cam.inverse().compose(_pose(dec[0])))
    np.testing.assert_allclose(dec[0]["corners_px"], uv, atol=1e-6)
    assert np.all((uv >= 0) & (uv <= [639, 479]))


def test_default_scene_is_unchanged_by_empty_extras():
    a = ground_truth(make_scene("switch", 45, 1.75, 2, seed=1))
    b = ground_truth(make_scene("switch", 45, 1.75, 2, seed=1, extra_objects=[]))
    assert json.dumps(a) == json.dumps(b)


@pytest.mark.parametrize("kwargs,field", [
    (dict(extra_objects=[{"model": "switch_plate"}]), "extra_objects[0].height"),
    (dict(extra_objects=[{"model": "switch_plate", "height": 1.2, "colour": 1}]),
     "extra_objects[0].colour"),
    (dict(extra_objects=[{"model": "switch_plate", "height": "3 furlong"}]),
     "extra_objects[0].height"),
    (dict(extra_objects=[{"model": "switch_plate", "height": 1.2, "albedo": [2, 0, 0]}]),
     "extra_objects[0].albedo"),
    (dict(extra_objects=[{"model": "switch_plate", "height": 0.02}]), "extra_objects[0].height"),
    (dict(joints={"elevator_joint": 5.0}), "joints.elevator_joint"),
    (dict(joints={"wrist": 0.1}), "joints.wrist"),
    (dict(aim="thermostat"), "aim"),
])
def test_bad_extra_arguments_name_the_field(kwargs, field):
    with pytest.raises(InputError) as err:
        make_scene("easy", 0, 2.0, 0, **kwargs)
    assert err.value.field == field


@pytest.fixture(scope="module")
def outcomes():
    onto = ex.load_ontology()
    out = {}
    for angle, dist, rep in ex.SCENES[:3]:
        image, gt = ex.render(angle, dist, rep, seed=0)
        out[(angle, dist, rep)] = ex.detect(image, gt, onto)
    return out


@pytest.mark.parametrize("key", ex.SCENES[:3])
def test_thermostat_found_within_5_cm(outcomes, key):
    o = outcomes[key]
    assert o.found is not None, o.result.record()
    assert o.position_error_m <= 0.05, (o.position_error_m, o.result.record())
    assert o.height_m == pytest.approx(o.truth["xyz"][2], abs=0.05)   # the renderer's
    assert o.height_m == pytest.approx(60 * IN, abs=4 * IN)            # the ontology's rule
    # the best-scoring detection is the thermostat
    top = max(o.result.detections, key=lambda d: d.score)
    assert np.linalg.norm(top.pose_base.xyz - np.array(o.truth["xyz"])) <= 0.05


@pytest.mark.parametrize("key", ex.SCENES[:3])
def test_wrong_height_copy_is_rejected_by_the_height_constraint(outcomes, key):
    o = outcomes[key]
    assert o.decoy is not None and o.decoy["xyz"][2] == pytest.approx(50 * IN)
    assert not o.decoy_reported
    dec = np.array(o.decoy["xyz"])
    assert o.result.detections, "the thermostat itself is found (test_thermostat_found...)"
    assert all(np.linalg.norm(d.pose_base.xyz - dec) > 0.3 for d in o.result.detections)
    assert o.decoy_rejections, "no fit on the decoy reached post-validation"
    assert any("height_above" in r for r in o.decoy_rejections), o.decoy_rejections
    assert "height_above" in o.decoy_pose_check


def test_thermostat_over_several_seeds_has_few_extra_detections():
    # a regression guard for the whole pipeline on an object outside the outlet
    # protocol: 12 scenes (3 seeds x the example's 4 views).  Measured: all 12 found,
    # median error 0.8 cm, two extra detections (z-held manifold solve cut to 6
    # iterations: 4 extra; an L2 instead of L1 gradient magnitude: 0.7 cm, one extra)
    onto = ex.load_ontology()
    errors, extra = [], 0
    for seed in range(3):
        for angle, dist, rep in ex.SCENES:
            image, gt = ex.render(angle, dist, rep, seed=seed)
            o = ex.detect(image, gt, onto)
            assert o.found is not None, (seed, angle, dist)
            errors.append(o.position_error_m)
            extra += len(o.result.detections) - 1
    assert np.median(errors) <= 0.012
    assert extra <= 3
