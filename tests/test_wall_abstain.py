"""No wall rather than a wrong one (issue 16, walls): a farther floor line seen above a
candidate's own run (bpcsp.detectors._wall_order.seen_above), and a foot seen over less
floor than a piece of furniture is wide (WallParams.min_bound_run_m).

Ground truth by construction (candidate lines on the floor of a known camera) and on
rendered rooms of the synthesizer (a seeded sweep: the true wall or none, a wrong wall
in at most K of N; the protocol's walls kept)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from bpcsp.detectors import WallParams
from bpcsp.detectors import _wall_order as order
from bpcsp.detectors._wall_view import _View
from bpcsp.errors import InputError
from bpcsp.geometry import Pose
from bpcsp.synth import default_camera

from _walls import sweep, wall_rates

CAM = default_camera()
_TH = np.radians(12.0)
POSE = Pose.from_rotation([0.0, 0.0, 0.49], Rotation.from_matrix(np.array(
    [[0.0, -np.sin(_TH), np.cos(_TH)], [-1.0, 0.0, 0.0], [0.0, -np.cos(_TH), -np.sin(_TH)]])))
H = 0.49


def _cand(phi, rho, s0, s1):
    return dict(phi=phi, rho=rho, bottom=dict(s0=s0, s1=s1))


@pytest.mark.parametrize("rho", [0.6, 1.0, 1.5])
def test_a_floor_line_seen_above_a_short_edge_is_found_and_its_baseboard_top_is_not(rho):
    view = _View(CAM, POSE)
    near = _cand(np.pi, rho, -0.3, 0.3)
    r_far = rho * H / (H - 0.2) + 0.25                 # beyond the tallest baseboard's top
    far = _cand(np.pi, r_far, -0.5, 0.5)               # the wall behind a box, seen over it
    top = _cand(np.pi, rho * H / (H - 0.15), -0.3, 0.3)   # a 15 cm baseboard's top
    turned = _cand(np.pi + np.radians(10), r_far, -0.5, 0.5)
    f, o = order.seen_above(view, near, [near, top, turned, far], H, 0.2, 0.5)
    assert o is far and f > 0.5
    # the baseboard's top, a line turned 10 degrees, the candidate itself: nothing
    assert order.seen_above(view, near, [near, top, turned], H, 0.2, 0.5) == (0.0, None)
    # a farther line seen only beyond the candidate's ends is hidden_split's "beyond"
    side = _cand(np.pi, r_far, 1.5, 2.5)
    assert order.seen_above(view, near, [side], H, 0.2, 0.5) == (0.0, None)


def test_the_new_params_are_checked():
    with pytest.raises(InputError):
        order.OrderParams(min_seen_above=-0.5)
    with pytest.raises(InputError):
        WallParams(min_bound_run_m=-1.0)
    WallParams(min_bound_run_m=0.0)


#: the two rules off
OFF = replace(WallParams(), min_bound_run_m=0.0,
              order=replace(WallParams().order, min_seen_above=0.0))


@pytest.fixture(scope="module")
def rooms():
    # seeds 60-61: not among the data sets the rules were tuned on (seeds 3, 5, 21-48)
    return (sweep("room-furniture", (0, 45), (1.5, 2.0), (60, 61))
            + sweep("room-clutter", (0, 45), (1.5, 2.0), (60, 61))
            + sweep("room", (0, 45), (1.5, 2.0), (60, 61)))


@pytest.mark.slow
def test_rooms_get_the_true_wall_or_none(rooms):
    # 24 rooms at 0/45 degrees: a wrong wall in at most 3 (2 when written, 5 with both
    # rules off), fewer than with the rules off, and at most two true walls lost (9
    # true against 11 when written: no wall rather than a doubtful one)
    n, ok, wrong, _, res = wall_rates(rooms, WallParams())
    _, ok_off, wrong_off, _, _ = wall_rates(rooms, OFF)
    assert n == len(rooms)
    assert wrong <= 3 and wrong < wrong_off, (ok, wrong, ok_off, wrong_off)
    assert ok >= ok_off - 2, (ok, ok_off)
    reasons = [r.reason for r in res if not r]
    assert all(isinstance(x, str) and x for x in reasons)


@pytest.mark.slow
def test_the_protocols_walls_are_kept():
    # the prop wall at every angle, near and far (its foot seen shortest at 85): every
    # wall the detector finds with both rules off is still found (11 of 12 when
    # written), and no wrong one more
    data = sweep("easy", (0, 45, 85), (1.5, 2.25), (0, 1))
    n, ok, wrong, _, _ = wall_rates(data, WallParams())
    _, ok_off, wrong_off, _, _ = wall_rates(data, OFF)
    assert n == len(data) and ok >= ok_off >= n - 1 and wrong <= wrong_off, \
        (n, ok, wrong, ok_off, wrong_off)

