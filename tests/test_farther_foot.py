"""The wall's foot is the farthest floor boundary (bpcsp.detectors._farther_foot,
WallParams.farther_evidence): a bound candidate with a farther floor line behind it,
seen where its wall would hide it and not over the wall's colour, is not bound.

Ground truth by construction (primed lines and sensed runs on the floor of a known
camera) and on rendered rooms of the synthesizer (a seeded sweep on seeds the rule was
not tuned on: the true wall or none, a wrong wall in at most K of N, no true wall
lost on the protocol's prop wall)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from bpcsp.detectors import WallParams
from bpcsp.detectors import _farther_foot as far
from bpcsp.detectors import _wall_order as order
from bpcsp.detectors._wall_view import _View, _image_of, _line_points
from bpcsp.errors import InputError
from bpcsp.geometry import Pose
from bpcsp.synth import default_camera

from _walls import sweep, wall_rates

CAM = default_camera()
_TH = np.radians(12.0)
POSE = Pose.from_rotation([0.0, 0.0, 0.49], Rotation.from_matrix(np.array(
    [[0.0, -np.sin(_TH), np.cos(_TH)], [-1.0, 0.0, 0.0], [0.0, -np.cos(_TH), -np.sin(_TH)]])))
H = 0.49


def _cand(phi, rho, s0, s1, n_sup=300.0, visible=600.0):
    return dict(phi=phi, rho=rho, bottom=dict(s0=s0, s1=s1, n_sup=n_sup,
                                              visible_px=visible))


def _image_pos(view, c):
    sm = 0.5 * (c["bottom"]["s0"] + c["bottom"]["s1"])

    def pos(phi, rs):
        uv = view.project(_line_points(view, phi, np.asarray(rs, float), sm, 0.0))
        _, nrm = _image_of(view, phi, c["rho"], np.array([sm]), 0.0)
        return uv @ nrm[0]
    return pos


def test_params_are_checked():
    with pytest.raises(InputError):
        far.FartherParams(reach_m=-1.0)
    with pytest.raises(InputError):
        far.FartherParams(turns_deg=())
    with pytest.raises(InputError):
        far.FartherParams(turns_deg=(0.0, float("nan")))
    with pytest.raises(InputError):
        WallParams(farther=3)
    with pytest.raises(InputError):
        WallParams(farther_evidence=1)
    far.FartherParams(turns_deg=(-1.0, 0.0, 1.0))


@pytest.mark.parametrize("rho", [0.6, 1.0, 1.5])
def test_the_primed_lines_lie_behind_the_tallest_baseboard_top_at_every_turn(rho):
    view = _View(CAM, POSE)
    near = _cand(np.pi, rho, -0.5, 0.5)
    fp = far.FartherParams()
    lines = far.farther_lines(near, H, 0.2, _image_pos(view, near), fp)
    assert lines
    r_top = rho * H / (H - 0.2)
    rs = np.array([x[1] for x in lines])
    assert rs.min() > r_top and rs.max() <= rho + fp.reach_m + 1e-9
    turns = np.degrees(np.array([x[0] for x in lines]) - np.pi)
    assert sorted(set(np.round(turns, 6))) == sorted(set(np.round(fp.turns_deg, 6)))
    # at each turn the lines are at least step_px apart in the image
    for t in fp.turns_deg:
        sel = [x for x in lines if abs(np.degrees(x[0] - np.pi) - t) < 1e-6]
        u = _image_pos(view, near)(sel[0][0], [x[1] for x in sel])
        assert np.all(np.abs(np.diff(u)) >= fp.step_px - 1e-6)
    # a camera no higher than the tallest baseboard: nothing to prime
    assert far.farther_lines(near, 0.2, 0.2, _image_pos(view, near), fp) == []


def test_a_witness_needs_support_the_hidden_region_and_no_wall_colour_between():
    view = _View(CAM, POSE)
    near = _cand(np.pi, 1.0, -0.4, 0.4, n_sup=300.0)
    fp = far.FartherParams()
    r_far = 1.0 * H / (H - 0.2) + 0.3
    lines = [(np.pi, r_far, 0.0), (np.pi, r_far + 0.1, 0.0), (np.pi, r_far + 0.2, 0.0)]
    good = dict(s0=-0.6, s1=0.6, n_sup=320.0, visible_px=600.0)
    weak = dict(s0=-0.6, s1=0.6, n_sup=100.0, visible_px=600.0)       # < half the support
    aside = dict(s0=2.0, s1=3.0, n_sup=400.0, visible_px=600.0)       # not above its run
    floor = lambda *a: None                                            # colours cannot tell
    o, inside = far.farther_witness(view, near, lines, [good, weak, aside], None,
                                    _line_points, order.hidden_split, floor, fp)
    assert o is not None and o["rho"] == pytest.approx(r_far) and inside >= fp.min_inside
    # the strip between has the wall's colour: the farther line is on the wall
    wall = lambda *a: False
    assert far.farther_witness(view, near, lines, [good, weak, aside], None, _line_points,
                               order.hidden_split, wall, fp) == (None, 0.0)
    # only weak or misplaced lines, or a line seen over a tenth of its visible length
    sparse = dict(good, visible_px=5000.0)
    assert far.farther_witness(view, near, lines, [weak, aside, sparse], None,
                               _line_points, order.hidden_split, floor, fp) == (None, 0.0)
    assert far.farther_witness(view, near, lines, [None, None, None], None, _line_points,
                               order.hidden_split, floor, fp) == (None, 0.0)


#: both rules off
OFF = replace(WallParams(), farther_evidence=False, edge_foot=False)


@pytest.fixture(scope="module")
def rooms():
    # seed 64: not among the sets the rules were tuned on (seeds 3, 22, 23); 45 and
    # 85 degrees (the edge-on rule), the four room scenarios, near and far (seed 65
    # too until the CI budget: 32 rooms)
    return [x for sc in ("room", "room-furniture", "room-clutter", "room-plates")
            for x in sweep(sc, (45, 85), (1.75, 2.25), (64,))]


@pytest.mark.slow
def test_rooms_get_the_true_wall_or_none(rooms):
    # 16 rooms (32 with seed 65 when written: 17 true / 6 wrong with the rules, 17 / 7 without; the
    # edge-on rule re-bound or dropped a baseboard's top) on the gray frame; read in
    # colour (walls5's colour retry and floor-on-both-sides test) 16 / 8 with and
    # without: the colour evidence now rejects what the rules caught here, and the
    # rules' gain shows on rooms 96 (measure-wall: 27 -> 23 wrong). No true wall lost,
    # none wrong more.
    n, ok, wrong, _, res = wall_rates(rooms, WallParams())
    _, ok_off, wrong_off, _, _ = wall_rates(rooms, OFF)
    assert n == len(rooms)
    assert wrong <= wrong_off and wrong <= 8 and ok >= ok_off, (ok, wrong, ok_off, wrong_off)
    why = [r.reason for r in res if not r]
    assert all(isinstance(x, str) and x for x in why)


@pytest.mark.slow
def test_the_protocols_walls_are_kept():
    # the prop wall at 0/45/85 degrees, near and far: every wall found with the rules
    # off is found with them, none wrong more
    data = sweep("easy", (0, 45, 85), (1.5, 2.25), (0, 1))
    n, ok, wrong, _, _ = wall_rates(data, WallParams())
    _, ok_off, wrong_off, _, _ = wall_rates(data, OFF)
    assert n == len(data) and ok == ok_off and wrong <= wrong_off, \
        (n, ok, wrong, ok_off, wrong_off)


@pytest.mark.parametrize("kw", [dict(turns_deg=("a",)), dict(turns_deg=()),
                                dict(turns_deg=[0.0]), dict(min_support=1.5),
                                dict(min_visible=0.0), dict(reach_m=-1.0)])
def test_farther_params_are_checked(kw):
    from bpcsp.errors import InputError
    with pytest.raises(InputError) as e:
        far.FartherParams(**kw)
    assert e.value.field == next(iter(kw))
