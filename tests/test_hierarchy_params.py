"""HierarchyParams: the wall-first search's rules in one dataclass."""

from __future__ import annotations

from dataclasses import fields, replace

import pytest

from bpcsp.detectors import Detector, HierarchyParams
from bpcsp.errors import InputError
from bpcsp.geometry import Pose
from bpcsp.synth import default_camera


def _detector(**kw):
    return Detector("outlet", default_camera(), Pose.from_euler([0.0, 0.0, 0.5]), **kw)


def test_a_rule_set_on_the_detector_is_refused_not_ignored():
    det = _detector()
    for f in fields(HierarchyParams):
        with pytest.raises(AttributeError, match=f.name):
            setattr(det, f.name, getattr(det.hierarchy, f.name))
    det.hierarchy = replace(det.hierarchy, topdown_rescue=False)
    assert det.hierarchy.topdown_rescue is False


def test_the_detector_takes_its_rules_and_keeps_them_apart():
    mine = HierarchyParams(rerange_sigmas=None, alternatives_last=0)
    a, b = _detector(hierarchy=mine), _detector()
    assert a.hierarchy is mine and a.hierarchy.rerange_sigmas is None
    assert b.hierarchy.rerange_sigmas == 2.0 and b.hierarchy.alternatives_last == 2


@pytest.mark.parametrize("name, value", [("min_joint_evidence", "0.1"),
                                         ("scale_sigma_px", float("nan")),
                                         ("parallel_yaw_deg", (3.0, -1.0)),
                                         ("max_rejected_votes", -2)])
def test_a_bad_rule_names_its_field(name, value):
    with pytest.raises(InputError) as e:
        HierarchyParams(**{name: value})
    assert name in str(e.value) or name in str(getattr(e.value, "field", ""))


def test_a_confident_wall_is_not_moved_by_its_plates_outline():
    """Ground truth from the renderer: a white cover on a dark wall (walls seed 5,
    square on at 1.5 m) bound with a verified baseboard (confidence 0.99).  The cover's
    outline (rim, bevel, shadow) put it 8 cm behind the wall; with no foot found there
    the wall stays (``rerange_keep_confidence``) and the cover is within 2 cm, where
    moving the wall put it 8 cm off."""
    import numpy as np

    from bpcsp.io import parse_camera_pose
    from bpcsp.synth import make_scene, render_scene

    img, gt = render_scene(make_scene("wall-darkwall", 0.0, 1.5, 0, seed=5))
    cam = parse_camera_pose(gt["camera_pose"])
    truth = np.asarray(gt["objects"][0]["xyz"], float)

    def error(hp):
        det = Detector("outlet", default_camera(), cam, hierarchy=hp)
        found = [d for d in det.detect(img).detections if d.entity == "outlet"]
        assert found
        return float(np.linalg.norm(np.asarray(found[0].pose_base.xyz) - truth))

    assert error(HierarchyParams()) < 0.02
    assert error(HierarchyParams(rerange_keep_confidence=None)) > 0.05
