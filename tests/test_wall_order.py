"""The wall detector's order / repetition evidence (bpcsp.detectors._wall_order): a wall
hides all the floor behind it, and objects stand in front of walls.

Ground truth by construction (a fake primed line search over seams placed on a floor
grid; candidate lines on the floor of a known camera) and on rendered scenes of the
synthesizer (seeded sweeps: a room with a table, walls without a baseboard, the
protocol's walls seen at 85 degrees, bare floors)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from bpcsp.detectors import WallParams, detect_wall
from bpcsp.detectors import _wall_order as order
from bpcsp.detectors._wall_view import _View
from bpcsp.errors import InputError
from bpcsp.geometry import Pose
from bpcsp.io import parse_camera_pose
from bpcsp.synth import default_camera, make_scene, render_scene

from _walls import sweep, wall_rates

CAM = default_camera()
_TH = np.radians(12.0)
# the protocol's camera height at the origin, looking along +X, pitched 12 degrees down
POSE = Pose.from_rotation([0.0, 0.0, 0.49], Rotation.from_matrix(np.array(
    [[0.0, -np.sin(_TH), np.cos(_TH)], [-1.0, 0.0, 0.0], [0.0, -np.cos(_TH), -np.sin(_TH)]])))
H = 0.49
H_MAX = 0.2


def _fake_sense(lines_rho, half_width=0.012, visible=600.0):
    """A primed line search that supports the primed lines within ``half_width`` of the
    floor lines at ``lines_rho`` (as the real one does within ±search_px)."""
    lines = np.asarray(lines_rho, float)

    def sense(cands):
        out = []
        for _phi, r, _ in cands:
            if lines.size and np.min(np.abs(lines - r)) <= half_width:
                out.append(dict(n_sup=visible * 0.9, frac=0.95, run_px=visible * 0.95,
                                visible_px=visible, s0=-1.0, s1=1.0))
            else:
                out.append(None)
        return out
    return sense


def _family(rho, lines):
    return order.family_behind(np.pi, rho, H, H_MAX, _fake_sense(lines), 60.0, 0.25, 6.0)


@settings(max_examples=40, deadline=None)
@given(w=st.floats(0.08, 0.35), rho=st.floats(0.8, 2.0), phase=st.floats(-0.5, 0.5))
def test_a_seam_of_a_regular_floor_pattern_is_one_of_a_family(w, rho, phase):
    # seams every w on the floor, the candidate one of them: periodic
    lines = rho + w * np.arange(-8, 12)
    fam = _family(rho + 0.002 * phase, lines)
    assert fam["family_periodic"] == 1, fam
    assert abs(fam["family_front_m"] - w) <= 0.02


@settings(max_examples=60, deadline=None)
@given(w=st.floats(0.1, 0.35), rho=st.floats(0.8, 2.0), h=st.floats(0.05, 0.18),
       gap=st.floats(0.2, 0.8))
def test_a_wall_foot_over_a_seamed_floor_with_its_baseboard_top_is_not(w, rho, h, gap):
    # seams in front of the wall every w, the last one gap * w in front of the foot (the
    # last plank cut to fit); behind the foot only the baseboard's top (one line).
    # Lines closer than 5 cm are one seam to the primed search (its resolution): a foot
    # that close to the pattern's grid is on it, and cannot be told by the pattern
    assume(gap * w >= 0.05 and (1 - gap) * w >= 0.05)
    front = rho - gap * w - w * np.arange(0, 8)
    top = rho * H / (H - h)
    fam = _family(rho, np.concatenate([front, [rho, top]]))
    assert fam["family_periodic"] == 0, fam
    assert fam["family_behind"] == 0


def test_lines_on_a_wall_behind_its_foot_are_counted_only_beyond_the_baseboard():
    # a wall's baseboard top (10 cm) is no family; two long seams beyond it are
    rho = 1.5
    top = rho * H / (H - 0.10)
    assert _family(rho, [rho, top])["family_behind"] == 0
    beyond = rho * H / (H - H_MAX) + np.array([0.1, 0.4])
    fam = _family(rho, [rho, *beyond])
    assert fam["family_behind"] == 2 and abs(fam["family_spacing_m"] - 0.3) < 0.02


def _cand(phi, rho, s0, s1):
    return dict(phi=phi, rho=rho, bottom=dict(s0=s0, s1=s1))


def test_a_nearer_bounded_edge_would_hide_a_farther_floor_line_seen_beyond_its_ends():
    view = _View(CAM, POSE)
    near = _cand(np.pi, 1.0, -0.3, 0.3)            # x = 1 m, seen over |y| <= 0.3
    # the farther line x = 2 seen beyond the near one's ends (|y| 0.8-1.4): hidden there
    # by a wall at x = 1, were it one
    beyond, inside = order.hidden_split(view, near, _cand(np.pi, 2.0, 0.8, 1.4))
    assert beyond > 0.9 and inside == 0.0
    # seen right behind the near one's run: inside (no conclusion from geometry alone)
    beyond, inside = order.hidden_split(view, near, _cand(np.pi, 2.0, -0.3, 0.3))
    assert beyond == 0.0 and inside > 0.9
    # a nearer line is never hidden by it
    assert order.hidden_split(view, near, _cand(np.pi, 0.6, 0.8, 1.4)) == (0.0, 0.0)


def test_a_corner_wall_is_in_front_of_the_other_wall_and_hides_nothing():
    view = _View(CAM, POSE)
    main = _cand(np.pi, 2.0, -0.4, 0.4)             # x = 2 m
    # the side wall y = -1 (normal +Y toward the camera), its foot from x = 1 to x = 2:
    # in front of the main wall's plane (a convex room seen from inside)
    side = _cand(np.pi / 2, 1.0, -2.0, -1.0)
    assert order.hidden_split(view, main, side)[0] == 0.0
    assert order.hidden_split(view, side, main)[0] == 0.0


def test_order_params_are_checked():
    with pytest.raises(InputError):
        order.OrderParams(step_m=0.0)
    with pytest.raises(InputError):
        WallParams(order_evidence="yes")
    with pytest.raises(InputError):
        WallParams(min_confidence=-0.1)
    WallParams(min_confidence=0.0)


#: the order evidence and the confidence floor off (and the later abstentions on the
#: bound line, detectors/_farther_foot.py and _edge_foot.py, rooms5)
OFF = replace(WallParams(), order_evidence=False, min_confidence=0.0,
              farther_evidence=False, edge_foot=False)


_sweep, _rates = sweep, wall_rates


@pytest.fixture(scope="module")
def furniture():
    return _sweep("room-furniture", (0, 45), (1.5, 2.0), (0, 1, 2))


@pytest.mark.slow
def test_a_room_with_a_table_gets_the_true_wall_or_none_more_often(furniture):
    # tables, chairs and boxes in front of the wall (12 images, seeds 0-2): with the
    # order evidence and the confidence floor at most 5 wrong walls (4 when written)
    # and fewer than without them (6); every demotion and rejection has its reason
    n, ok, wrong, _, res = _rates(furniture, WallParams())
    _, ok_off, wrong_off, _, _ = _rates(furniture, OFF)
    assert n == len(furniture)
    assert wrong <= 5 and wrong < wrong_off, (wrong, wrong_off)
    assert ok >= ok_off - 1, (ok, ok_off)
    rejected = [x for r in res for x in r.to_dict()["rejected"]]
    assert rejected and all(isinstance(x["reason"], str) and x["reason"] for x in rejected)


def test_walls_without_baseboard_stay_within_2cm_and_1deg():
    # no baseboard (8 images, seeds 0-1 at 0/45 degrees): within 2 cm / 1 degree in at
    # least 7 (7 when written), as many as without the order evidence, none wrong
    data = _sweep("wall-nobase", (0, 45), (1.5, 2.0), (0, 1))
    n, ok, wrong, _, _ = _rates(data, WallParams())
    _, ok_off, _, _, _ = _rates(data, OFF)
    assert n >= 6 and ok >= 7 and ok >= ok_off and wrong == 0, (n, ok, ok_off, wrong)


def test_the_protocols_walls_seen_along_at_85_degrees_are_kept():
    # at 85 degrees the wall's own lines run along its foot like a floor's seams: the
    # order evidence abstains there (6 images; 5 within tolerance when written)
    data = _sweep("easy", (85,), (1.5, 2.0, 2.25), (0, 1))
    _, ok, _, _, _ = _rates(data, WallParams())
    _, ok_off, _, _, _ = _rates(data, OFF)
    assert ok >= 5 and ok >= ok_off, (ok, ok_off)


@pytest.mark.slow
def test_bare_wood_floors_and_cards_on_tiles_get_no_more_walls_and_seams_are_named():
    # 18 wall-less floors (wood planks; a card on tiles): at most 45 % get a wall (8 of
    # 18 when written, 7 without the order evidence: the rejected seam is replaced by
    # the next one); the plank seams the periodicity test turns down say so
    data = _sweep("nowall-floor", (0, 45, 85), (1.75,), (0, 1, 2)) + \
        _sweep("nowall-card", (0, 45, 85), (1.75,), (0, 1, 2))
    _, _, _, false, res = _rates(data, WallParams())
    assert false <= 8, false
    reasons = [x["reason"] for r in res for x in r.to_dict()["rejected"]]
    assert any("regular family of parallel floor seams" in s for s in reasons), reasons


@settings(max_examples=60, deadline=None)
@given(h0=st.floats(0.0, 0.15), h1=st.floats(0.0, 0.15), rho=st.floats(1.0, 2.5),
       run=st.floats(0.15, 0.6))
def test_a_walls_own_baseboard_line_fitted_a_few_degrees_off_is_the_same_wall(h0, h1, rho,
                                                                               run):
    """A short or low-resolution run's fitted direction is a few degrees off: a floor
    line through the wall's baseboard band at both ends of its run (where the top edge
    at heights h0 and h1 is seen as a floor line) is that wall's own and must not halve
    its confidence as a competitor; the same line 1 m farther, or turned 15°, is not.
    Built in the floor plane through those two points: the truth is by construction."""
    from bpcsp.detectors._wall_view import _line_points
    from bpcsp.detectors._wall_verdicts import _same_wall
    view = _View(CAM, POSE)
    p = WallParams()
    phi, s0, s1 = np.pi, -0.5 * run, 0.5 * run
    a = {"phi": phi, "rho": rho, "bottom": {"s0": s0, "s1": s1}}
    # the top edge at height h seen from the camera as a floor line: rho H / (H - h)
    q0 = _line_points(view, phi, rho * H / (H - h0), s0)[:2]
    q1 = _line_points(view, phi, rho * H / (H - h1), s1)[:2]
    t = (q1 - q0) / np.linalg.norm(q1 - q0)
    nb = np.array([t[1], -t[0]])
    if nb @ (view.c2 - q0) < 0:
        nb = -nb
    phib = float(np.arctan2(nb[1], nb[0]))
    rhob = float((view.c2 - q0) @ nb)
    turn = abs(np.degrees(np.angle(np.exp(1j * (phib - phi)))))
    b = {"phi": phib, "rho": rhob}
    assert _same_wall(a, b, view, p) == (turn <= 10.0)
    behind = rho * p.max_baseboard_height / (H - p.max_baseboard_height)
    assert not _same_wall(a, dict(b, rho=rhob + 1.0 + behind), view, p)
    assert not _same_wall(a, dict(b, phi=phi + np.radians(15.0)), view, p)


def test_a_float16_colour_frame_is_read_like_its_float32_copy():
    """cv2.remap takes no float16: the colour tests read such a frame as float32 (it
    raised cv2.error before)."""
    img, gt = render_scene(make_scene("easy", 0.0, 1.75, 0, seed=0))
    cib = parse_camera_pose(gt["camera_pose"])
    f32 = img.astype(np.float32) / 255.0
    a = detect_wall(f32.astype(np.float16), CAM, cib)
    b = detect_wall(f32.astype(np.float16).astype(np.float32), CAM, cib)
    assert a and b
    assert abs(a.distance - b.distance) < 1e-9


def test_the_order_evidence_is_tuned_through_wall_params():
    """OrderParams and the colour tests are reachable from WallParams: a family test
    that needs more lines behind than the frame can show changes nothing on a true
    wall, colour off changes nothing on a gray frame, and both are validated."""
    from bpcsp.detectors import OrderParams
    img, gt = render_scene(make_scene("easy", 45.0, 1.75, 0, seed=0))
    cib = parse_camera_pose(gt["camera_pose"])
    base = detect_wall(img, CAM, cib)
    strict = replace(WallParams(), order=OrderParams(min_family=50), order_colour=False)
    other = detect_wall(img, CAM, cib, params=strict)
    assert base and other
    assert abs(base.distance - other.distance) < 0.01
    with pytest.raises(InputError):
        replace(WallParams(), order=3)
    with pytest.raises(InputError):
        replace(WallParams(), order_colour="no")
