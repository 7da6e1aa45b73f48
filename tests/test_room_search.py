"""The hierarchical search when the wall found is wrong (issue 16 item 2, issue 13 items
3-4): the plate's own evidence votes on its wall, against the renderer's ground truth
in rendered rooms (seed 3: the room set of docs/plate_checks.md)."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import assume, given, settings, strategies as st

import bpcsp.detectors.priming as priming
from bpcsp.detectors._attempts import merge_attempt
from bpcsp.detectors import Detector, HierarchyParams, detect_wall
from bpcsp.detectors._plate_check import inner_features_seen
from bpcsp.detectors.wall import WallResult
from bpcsp.evaluate import score_image
from bpcsp.geometry import Pose
from bpcsp.io import output_line, parse_camera_pose
from bpcsp.search import search
from bpcsp.synth import default_camera, make_scene, render_scene

#: room images (scenario, angle, distance, repeat; seed 3) where the first wall is
#: wrong or the cover is occluded, and what each new step of the search did there when
#: it was added: the outline's re-ranging (furniture 45/1.5/0), a chair's rail over
#: the cover (room 45/2.25/1), a cover whose sockets show off every wall found
#: (clutter 0/2.0/1, plates 0/1.75/1), the wall detector's other hypotheses (room
#: 85/1.75/0, plates 85/1.5/0), the frame wall's yaw for the candidate's own wall
#: (furniture 0/2.0/1, clutter 0/2.25/0, plates 0/2.0/1, plates 45/2.0/1)
CASES = [("room-furniture", 45, 1.5, 0), ("room", 45, 2.25, 1),
         ("room-clutter", 0, 2.0, 1), ("room-plates", 0, 1.75, 1),
         ("room", 85, 1.75, 0), ("room-plates", 85, 1.5, 0),
         ("room-furniture", 0, 2.0, 1), ("room-clutter", 0, 2.25, 0),
         ("room-plates", 0, 2.0, 1), ("room-plates", 45, 2.0, 1)]

#: the search's new steps switched off: the search as it was before them
_OFF = dict(rerange_sigmas=None, occluder_inner_seen=None,
            min_seen_unconfirmed_score=None, alternatives_last=0, parallel_yaw_deg=None,
            mirror_below_confidence=None)


def _sweep(cases, **attrs):
    cam = default_camera()
    tp = strict = fp = 0
    for scenario, angle, dist, rep in cases:
        img, gt = render_scene(make_scene(scenario, angle, dist, rep, seed=3))
        det = Detector("outlet", cam, parse_camera_pose(gt["camera_pose"]))
        det.hierarchy = replace(det.hierarchy, **attrs)
        res = det.detect(img)
        s = score_image([d.to_dict() for d in res.detections], gt)
        tp, strict, fp = tp + s.tp, strict + s.strict, fp + (s.n_fp > 0)
    return tp, strict, fp


@pytest.mark.slow
def test_the_plates_evidence_finds_outlets_off_a_wrong_wall():
    # seeded sweep against ground truth: with the plate's votes the search finds the
    # cover in at least 9 of these 10 rooms and within 2 cm / 2 degrees in at least 3
    # (when added: 10 and 4, against 5 and 1 without them; better walls since let the
    # search without votes find 7, so the votes' own gain is held at 2), and no image
    # gains a false outlet
    # (since the wall detector's abstentions, docs/wall_evidence.md rooms4, 8 and 4
    # against 7 and 2: the room-plates 85-degree room at 1.5 m no longer binds a line
    # across the floor 90 degrees off, on which the votes had found the cover; with no
    # wall bound neither search finds it, so the votes' TP gain is held at 1)
    # (since walls read in colour, walls5, and the farther-foot rule, rooms5: 8 and 4
    # against 8 and 2 -- the search without votes finds the eighth cover too, the
    # votes' gain is in the pose: two more within 2 cm / 2 degrees)
    # (since the baseboard-face test, rooms7, 8 and 3 against 8 and 2: the room-plates
    # 45-degree room at 2.0 m no longer binds its baseboard's top 15 cm behind the
    # foot, from which the plate's outline re-ranged the wall onto the true one; with
    # no wall bound the cover is found unbound 1 cm off, so the votes' strict gain is
    # held at 1)
    tp, strict, fp = _sweep(CASES)
    tp0, strict0, fp0 = _sweep(CASES, **_OFF)
    assert tp >= 8 and strict >= 3, (tp, strict)
    assert tp >= tp0 and strict >= strict0 + 1, ((tp0, strict0), (tp, strict))
    assert fp <= fp0, (fp0, fp)


def test_the_record_names_the_walls_considered_and_what_held_the_outlet():
    # a room whose wall found is a box's edge, the outlet found on its own wall: the
    # wall's record lists the frame's hypotheses with their confidence and every wall
    # searched with how many outlets it held
    cam = default_camera()
    img, gt = render_scene(make_scene("room-furniture", 0, 2.0, 1, seed=3))
    # (rooms5's farther-foot rule had left the box's edge unbound in the gray frame;
    # read in colour the frame's wall is a line 23 cm in front of the wall, which that
    # rule does not catch: the frame wall is still wrong, and the record says so)
    res = Detector("outlet", cam, parse_camera_pose(gt["camera_pose"])).detect(img)
    rec = json.loads(json.dumps(output_line("x.png", res)))
    wall = rec["detections"][0]
    assert wall["entity"] == "wall"
    seen = wall["considered"]
    assert seen["chosen_by"] == res.counts.get("fallback") == "own wall"
    assert len(seen["frame"]) >= 1 and all(0.0 <= h["confidence"] <= 1.0
                                           for h in seen["frame"])
    assert seen["searched"][0]["from"] == "frame" and seen["searched"][0]["held"] == 0
    # the candidate's own wall, sought at its own yaw and at the frame wall's: both
    # hold it, and the one the plate scores best on is reported
    held = [w for w in seen["searched"] if w["held"]]
    assert held and all(w["from"].startswith("own wall") for w in held)
    assert any(w["distance_m"] == pytest.approx(wall["distance_m"], abs=1e-3) for w in held)


class _Cand:
    def __init__(self, pose):
        self.pose_base = pose


@settings(max_examples=30, deadline=None)
@given(st.floats(-np.pi, np.pi), st.floats(-60.0, 60.0), st.booleans())
def test_the_candidates_wall_is_sought_at_the_frame_walls_yaw(wall_yaw, turn_deg, flip):
    # a candidate turned by turn_deg from the frame wall: sought at the wall's yaw
    # (facing the candidate's side, whichever way the wall's normal points) when the
    # turn is between 3 and 40 degrees, not at all otherwise (draws kept 0.01 degrees
    # away from the open bounds, where the yaw's round trip through a pose decides)
    assume(min(abs(abs(turn_deg) - b) for b in (3.0, 40.0)) > 0.01)
    got = []

    def fake_own_wall(gray, camera, cib, plate, **kw):
        got.append(plate)
        return WallResult(None, reason="none")

    cam = default_camera()
    det = Detector("outlet", cam, Pose.from_euler([0, 0, 0.5], yaw=0.0))
    yaw_c = wall_yaw + np.radians(turn_deg)
    cand = _Cand(Pose.from_euler([2.0, 0.1, 0.3], yaw=yaw_c))
    wall = WallResult(Pose.from_euler([2.0, 0, 0], yaw=wall_yaw + (np.pi if flip else 0.0)),
                      confidence=0.5)
    orig = priming.own_wall
    priming.own_wall = fake_own_wall
    try:
        out = det._parallel_wall(None, cand, wall, None)
    finally:
        priming.own_wall = orig
    assert out is None
    if 3.0 < abs(turn_deg) < 40.0:
        assert len(got) == 1
        d = (got[0].euler[0] - wall_yaw + np.pi) % (2 * np.pi) - np.pi
        assert abs(d) < 1e-6                   # the wall's yaw, on the candidate's side
        assert np.allclose(got[0].xyz, cand.pose_base.xyz)
    else:
        assert got == []


def test_inner_features_seen_at_a_true_cover_and_not_measured_edge_on():
    # at the true pose of an easy protocol cover both sockets are required and seen;
    # seen at 85 degrees they are not measured this way (the slit test's business)
    cam = default_camera()
    model = Detector("outlet", cam, Pose.from_euler([0, 0, 0.5])).target.model
    for angle, expect in ((0, True), (85, False)):
        img, gt = render_scene(make_scene("easy", angle, 1.75, 0, seed=0))
        cib = parse_camera_pose(gt["camera_pose"])
        o = [o for o in gt["objects"] if o["entity"] == "outlet"][0]
        s = inner_features_seen(img, model, cam, cib, [Pose(o["xyz"], o["quat_xyzw"])])[0]
        if expect:
            assert s is not None and s[0] == 2 and s[1] == 2, s
        else:
            assert s is None


def _per_target(res):
    out = {}
    for t, r in res.results.items():
        w = r.wall
        out[t] = (json.dumps([d.to_dict(parent=r.parent) for d in r.detections]),
                  json.dumps((w.details if w else {}).get("considered"), sort_keys=True))
    return out


def test_each_targets_record_does_not_depend_on_the_target_order():
    # one frame wall serves every target of a search: each target's record of the
    # walls considered is its own, whatever order the targets are searched in, and the
    # caller's wall is not changed by a detector searching on it
    cam = default_camera()
    img, gt = render_scene(make_scene("easy", 0, 1.75, 0, seed=0))
    cib = parse_camera_pose(gt["camera_pose"])
    a = search(img, cam, cib, targets=("wall", "outlet", "light_switch"))
    b = search(img, cam, cib, targets=("wall", "light_switch", "outlet"))
    assert a.wall and _per_target(a) == _per_target(b)
    assert "considered" not in a.wall.details and "from" not in a.wall.details
    recs = a.to_dicts()
    assert recs[0]["entity"] == "wall"
    assert set(recs[0]["considered"]) == {"outlet", "light_switch"}
    assert recs[0]["considered"] == b.to_dicts()[0]["considered"]
    # a detector given the wall
    wall = detect_wall(img, cam, cib)
    before = dict(wall.details)
    res = Detector("outlet", cam, cib).detect(img, wall=wall)
    assert wall.details == before and "considered" not in wall.details
    assert res.wall is not wall and res.wall.details["considered"]["searched"]


def _result(dets=(), rej=(), times=None):
    from bpcsp.engine import SenseResult
    from bpcsp.features import OrientedEdges
    return SenseResult(list(dets), list(rej), {}, dict(times or {}),
                       OrientedEdges.empty(640))


class _Det:
    def __init__(self, score):
        self.score, self.valid, self.reason = score, True, ""


def test_an_attempt_the_vote_lost_stays_in_the_record():
    # the winner keeps the loser's rejected candidates, its fits (rejected, with the
    # reason), its time, and its counts follow
    a, b, c, r1, r2 = _Det(0.9), _Det(0.5), _Det(0.4), _Det(0.1), _Det(0.2)
    win = _result([a], [r1], {"sense": 1.0})
    lose = _result([b, c], [r2], {"sense": 2.0, "verify": 0.5})
    out = merge_attempt(win, lose, "on_wall: lost")
    assert out is win and win.detections == [a]
    assert win.rejected == [r2, r1, b, c]
    assert not b.valid and b.reason == c.reason == "on_wall: lost" and a.valid
    assert win.times_ms == {"sense": 3.0, "verify": 0.5}
    assert win.counts["accepted"] == 1 and win.counts["rejected"] == 4


def test_the_alternatives_searched_last_are_not_those_searched_first():
    # with max_alternatives = 1 the wall loop searched the first alternative: the last
    # resort starts at the second, numbered as the wall detector numbered them
    class _H:
        def __init__(self, dist, k):
            self.pose = Pose.from_euler([dist, 0.0, 0.0], yaw=np.pi)
            self.confidence, self.quality, self.distance = 0.5, 0.5, dist
            self.reason = f"h{k}"

    det = Detector("outlet", default_camera(), Pose.from_euler([0, 0, 0.5]))
    det.hierarchy = replace(det.hierarchy, max_alternatives=1, alternatives_last=5)
    alts = tuple(_H(1.0 + 0.2 * k, k) for k in range(1, 4))
    wall = WallResult(Pose.from_euler([1.0, 0, 0], yaw=np.pi), confidence=0.5,
                      alternatives=alts)
    searched = []

    class _Line:
        primed = None

    def fake_search(gray, h, times):
        searched.append((h.reason, h.details["hypothesis"]))
        return _result(), _Line()

    det._search_on_wall = fake_search
    det._on_alternatives(None, wall, _result(), {})
    assert searched == [("h2 (wall hypothesis 2)", 2), ("h3 (wall hypothesis 3)", 3)]


def test_a_cover_with_both_sockets_seen_is_kept_when_its_own_walls_line_misses_it():
    # two rooms (seed 3) where the unbound search fits the cover, its own wall is found
    # under it, and the line search on that wall does not find it again: with both
    # sockets seen near the fit the candidate is kept (found within the protocol's
    # radius in both, no false outlet); without the rule, neither is found (nor
    # without the line's faint sensor, _line_faint, which finds one of them again on
    # that wall's line: off here, to see the rule's own part)
    cases = [("room", 45, 1.75, 1), ("room-plates", 0, 1.75, 0)]
    tp, _, fp = _sweep(cases)
    assert tp == 2 and fp == 0, (tp, fp)
    ls = HierarchyParams().line_sensing
    no_faint = replace(ls, partial=replace(ls.partial, faint=None))
    tp_off, _, _ = _sweep(cases, min_sockets_for_own_wall=None, line_sensing=no_faint)
    assert tp_off == 0, tp_off
