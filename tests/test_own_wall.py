"""A target votes for the wall it lies on (issue 16): the primed wall search
``detect_wall(near=...)``, ``floor_past``, the fallback "own-wall" and the hierarchy's
joint evidence, against the renderer's ground truth."""

from __future__ import annotations

import numpy as np
import pytest

from _scenes import textured_floor_image
from bpcsp.detectors import Detector, detect_wall, floor_past
from bpcsp.detectors.priming import _joint_evidence
from bpcsp.engine import SenseResult
from bpcsp.evaluate import score_image
from bpcsp.evaluate._wall_measure import wall_errors
from bpcsp.features import OrientedEdges
from bpcsp.geometry import Pose
from bpcsp.io import parse_camera_pose
from bpcsp.synth import default_camera, make_scene, render_scene


def _truth(gt):
    o = [o for o in gt["objects"] if o["entity"] == "outlet"][0]
    wall = Pose(gt["wall"]["xyz"], gt["wall"]["quat_xyzw"])
    return Pose(o["xyz"], o["quat_xyzw"]), wall


@pytest.mark.parametrize("angle", [0, 45])
def test_wall_search_primed_by_a_plate_finds_its_wall(angle):
    # a plate found on the unbound pose space is a few centimetres short in range: the
    # wall detector primed with its plane (4 cm in front of the true one, 2 degrees
    # off) finds the true wall from the floor line under it, seeds 0..2
    cam = default_camera()
    for seed in range(3):
        img, gt = render_scene(make_scene("easy", angle, 1.75, 0, seed=seed))
        cib = parse_camera_pose(gt["camera_pose"])
        outlet, wall = _truth(gt)
        n = outlet.rotation.as_matrix()[:, 0]
        guess = Pose.from_euler(np.asarray(outlet.xyz) + 0.04 * n,
                                yaw=outlet.rpy[2] + np.radians(2.0))
        w = detect_wall(img, cam, cib, near=guess)
        assert w, (seed, w.reason)
        yaw_err, dist_err = wall_errors(w.pose, wall, cib)
        assert np.degrees(yaw_err) < 1.0 and dist_err < 0.02, (seed, yaw_err, dist_err)


def test_floor_past_tells_a_wall_from_floor_in_the_air():
    cam = default_camera()
    _, gt = render_scene(make_scene("easy", 0, 1.75, 0, seed=0))
    cib = parse_camera_pose(gt["camera_pose"])
    c = np.asarray(cib.xyz)
    img = textured_floor_image(cam, cib, c[0] + 2.0)
    on_wall = Pose.from_euler([c[0] + 2.0, c[1], 0.3], yaw=np.pi)
    in_air = Pose.from_euler([c[0] + 1.0, c[1], 0.3], yaw=np.pi)
    assert floor_past(img, cam, cib, on_wall) is False
    assert floor_past(img, cam, cib, in_air) is True
    # a featureless image says nothing
    flat = np.full((cam.height, cam.width), 128, np.uint8)
    assert floor_past(flat, cam, cib, in_air) is None


def _sweep(fallback, cases):
    cam = default_camera()
    tp = fp = 0
    for case in cases:
        img, gt = render_scene(make_scene(*case, seed=3))
        cib = parse_camera_pose(gt["camera_pose"])
        res = Detector("outlet", cam, cib, fallback=fallback).detect(img)
        s = score_image([d.to_dict() for d in res.detections], gt)
        tp += s.tp
        fp += s.n_fp > 0
    return tp, fp


@pytest.mark.slow
def test_own_wall_vote_in_rooms_finds_more_and_no_more_false_outlets():
    # rooms where the wall detector binds a table's or a box's edge: the outlet is not
    # on that line, the unbound search finds it, and it is kept on the wall found under
    # it.  Measured on 96 room images when it was added: TP 33% -> 43%, FP 10% -> 9%
    # of images; on these 8, seed 3: see the assertion
    cases = [("room-furniture", 0, 1.75, 1), ("room-furniture", 0, 2.0, 1),
             ("room-furniture", 45, 1.5, 0), ("room-clutter", 45, 1.75, 1),
             ("room-plates", 0, 2.0, 1), ("room-plates", 0, 2.25, 1),
             ("room-plates", 45, 1.5, 0), ("room-plates", 45, 1.75, 0)]
    tp_line, fp_line = _sweep("no-wall", cases)
    tp_own, fp_own = _sweep("own-wall", cases)
    # 4 -> 8 when written; since the wall detector abstains on short and overlooked
    # feet (docs/wall_evidence.md, rooms4) one of these rooms binds no wall and the
    # search without the vote finds it too: 5 -> 8; since a bound wall with a farther
    # floor boundary behind it is not bound (detectors/_farther_foot.py, rooms5) a second
    # one (room-furniture 0 deg 2.0 m: a table's edge 36 cm in front) does: 6 -> 8; since
    # a wall's foot whose edge runs out of range is a candidate (walls7,
    # WallParams.clip_far_edges) a third one is found without the vote: 7 -> 8
    assert tp_own >= 8 and tp_own >= tp_line + 1, (tp_line, tp_own)
    assert fp_own <= fp_line, (fp_line, fp_own)


class _Wall:
    confidence = 0.3


class _Det:
    def __init__(self, score):
        self.score, self.valid, self.reason = score, True, ""


def test_joint_evidence_rejects_a_weak_fit_on_a_weak_wall():
    weak, strong = _Det(0.2), _Det(0.9)
    res = SenseResult([weak, strong], [], {}, {}, OrientedEdges.empty(640))
    _joint_evidence(res, 0.1, _Wall.confidence)
    assert res.detections == [strong]
    assert res.rejected == [weak] and not weak.valid
    assert "joint evidence: score 0.20 x wall confidence 0.30 = 0.060 < 0.1" == weak.reason


def test_the_cli_offers_the_detector_s_fallbacks():
    # the parser spells the choices out (it is built without importing the detectors)
    import argparse

    from bpcsp.cli._common import add_fallback_arg
    from bpcsp.detectors import FALLBACKS

    ap = argparse.ArgumentParser()
    add_fallback_arg(ap)
    action = [a for a in ap._actions if a.dest == "fallback"][0]
    assert tuple(action.choices) == FALLBACKS and action.default == "own-wall"


def test_own_wall_vote_keeps_its_rejections_and_reports_the_wall_it_found():
    # a room where the wall found is a table's edge and the outlet is found on its own
    # wall: the result says so, and every candidate the vote dropped is in `rejected`
    # with an on_wall reason or another check's
    cam = default_camera()
    img, gt = render_scene(make_scene("room-furniture", 0, 2.0, 1, seed=3))
    cib = parse_camera_pose(gt["camera_pose"])
    det = Detector("outlet", cam, cib)
    res = det.detect(img)
    assert res.counts.get("fallback") == "own wall" and res.counts["wall_from_target"]
    assert "no_wall" not in res.counts
    assert score_image([d.to_dict() for d in res.detections], gt).tp
    assert res.counts["backprojections_on_wall"] > 0 and res.counts["backprojections"] > 1000
    assert res.counts["accepted"] == len(res.detections)
    assert res.counts["rejected"] == len(res.rejected)
    assert all(not r.valid and r.reason for r in res.rejected)
    assert det.line_detector is not None


def test_joint_evidence_rejects_nan():
    nan = _Det(float("nan"))
    res = SenseResult([nan], [], {}, {}, OrientedEdges.empty(640))
    _joint_evidence(res, 0.1, 0.9)
    assert res.detections == [] and res.rejected == [nan]
