"""What an outlet no wall holds must still show (issue 16 item 3; bpcsp.detectors.
_unbound_rules): its score, and no better plate its wall would hide -- the geometry
against hand-made poses, and a seeded sweep of rendered rooms against the ground truth."""

from __future__ import annotations

from dataclasses import replace

import pytest
from scipy.spatial.transform import Rotation

from bpcsp.detectors import Detector, HierarchyParams
from bpcsp.detectors._unbound_rules import unbound_verdicts
from bpcsp.evaluate import score_image
from bpcsp.geometry import Pose
from bpcsp.io import parse_camera_pose
from bpcsp.synth import default_camera, make_scene, render_scene


class _Plate:
    """What the rules read of a detection (hashable by identity, as Detection is)."""

    def __init__(self, pose_base, score):
        self.pose_base, self.score = pose_base, score


def _plate(x, y, yaw_deg, score):
    """A plate at (x, y, 12 in) in base_link whose wall normal (+X) has ``yaw_deg``."""
    q = Rotation.from_euler("z", yaw_deg, degrees=True).as_quat()
    return _Plate(Pose([x, y, 0.3048], q), score)


HP = HierarchyParams()


def test_a_plate_whose_wall_would_hide_a_better_one_is_rejected():
    # the cover 2 m ahead on a wall seen at 45 degrees (normal yaw 135); a sliver 0.42
    # m in front of that wall, turned 90 degrees to it (normal yaw 225, facing the
    # camera at the origin): its wall, continued to the corner with the cover's,
    # crosses the line of sight to the cover
    cover = _plate(2.0, 0.0, 135.0, 0.56)
    sliver = _plate(1.5, 0.1, 225.0, 0.50)
    out = unbound_verdicts([cover, sliver], HP)
    assert list(out) == [sliver]
    assert "its wall would hide the better one" in out[sliver]
    assert "turned 90 deg" in out[sliver]
    # the better one is kept whatever the order given; the weaker loses, also when
    # it is the one hidden
    assert list(unbound_verdicts([sliver, cover], HP)) == [sliver]
    weak_cover = _plate(2.0, 0.0, 135.0, 0.40)
    out = unbound_verdicts([weak_cover, sliver], HP)
    assert list(out) == [weak_cover] and "would hide this one" in out[weak_cover]
    # not within 0.25 m of the cover's wall: a plate on the same wall, a shade off
    assert unbound_verdicts([cover, _plate(1.9, 0.1, 225.0, 0.5)], HP) == {}


def test_a_plate_in_front_of_a_better_one_whose_walls_meet_off_square_is_rejected():
    # rooms 96 (seed 3) room 45 deg 1.75 m r01: the cover found unbound (score 0.56,
    # normal yaw 125) and a sliver on a chair's back leg 0.33 m in front of its wall
    # (score 0.50, normal yaw -94): neither hides the other (the cover 8 cm in front
    # of the sliver's plane), but their walls would meet at a 40-degree corner
    cover = _plate(1.939, 0.019, 125.5, 0.56)
    sliver = _plate(1.535, 0.132, -94.0, 0.50)
    out = unbound_verdicts([cover, sliver], HP)
    assert list(out) == [sliver] and "40 deg corner" in out[sliver]
    # a square corner is a room's: a plate on the side wall 0.4 m in front of the
    # cover's wall, the corner 0.3 m along that wall from the cover, is kept
    assert unbound_verdicts([cover, _plate(1.95, 0.517, -144.5, 0.50)], HP) == {}


@pytest.mark.parametrize("turn", [0.0, 20.0])
def test_parallel_or_near_parallel_plates_and_a_corner_are_not_contradictions(turn):
    # a plate in front of a better one but (near) parallel to it: a box face or an
    # alcove, no corner argument -- kept by this rule
    cover = _plate(2.0, 0.0, 180.0, 0.9)
    assert unbound_verdicts([cover, _plate(1.5, 0.4, 180.0 + turn, 0.6)], HP) == {}
    # two plates on the two walls of a corner (the side wall at y = 1 m, normal -Y,
    # its plate 0.6 m in front of the main wall): each is in front of the other's
    # plane, neither hides the other
    side = _plate(1.4, 1.0, -90.0, 0.6)
    assert unbound_verdicts([cover, side], HP) == {}


def test_an_unbound_plate_needs_the_minimum_score():
    weak, ok = _plate(2.0, 0.0, 180.0, 0.25), _plate(2.0, 0.8, 180.0, 0.31)
    out = unbound_verdicts([weak, ok], HP)
    assert list(out) == [weak] and "0.25 < 0.3" in out[weak]
    off = replace(HP, min_unbound_score=None, front_of_better_m=None)
    assert unbound_verdicts([weak, ok], off) == {}


#: rooms (scenario, angle, distance, repeat, seed) where the search kept a false
#: outlet no wall held before the rules (a chair leg's sliver 0.38 m in front of the
#: cover turned 131 deg, seed 3; a fit 1.25 m in front of the wall, score 0.25, seed
#: 137; a fit of score 0.25 on the wall its own plane primed, 116 deg off the true
#: one, seed 137) and rooms whose cover is found unbound (scores 0.48-1.0)
ROOMS = [("room", 45, 1.75, 1, 3), ("room-furniture", 0, 1.75, 0, 137),
         ("room-furniture", 45, 2.25, 0, 137),
         ("room", 0, 1.75, 0, 3), ("room-plates", 0, 1.75, 0, 3),
         ("room-clutter", 0, 1.5, 0, 137)]


def _sweep(hp):
    cam = default_camera()
    tp = fp = 0
    for scenario, angle, dist, rep, seed in ROOMS:
        img, gt = render_scene(make_scene(scenario, angle, dist, rep, seed=seed))
        det = Detector("outlet", cam, parse_camera_pose(gt["camera_pose"]))
        det.hierarchy = hp
        res = det.detect(img)
        s = score_image([d.to_dict() for d in res.detections], gt)
        tp, fp = tp + s.tp, fp + (s.n_fp > 0)
    return tp, fp


@pytest.mark.slow
def test_rooms_lose_their_unbound_false_outlets_and_keep_their_covers():
    # seeded sweep against the ground truth: without the rules at least 2 of the 6
    # rendered images have a false outlet (3 of the stored set's PNGs); with them none,
    # and no cover is lost
    off = replace(HP, min_unbound_score=None, front_of_better_m=None)
    tp_off, fp_off = _sweep(off)
    tp, fp = _sweep(HP)
    assert (fp_off >= 2, fp, tp >= tp_off) == (True, 0, True), (tp_off, fp_off, tp, fp)
