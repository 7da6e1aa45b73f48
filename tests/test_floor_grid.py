"""The floor's pattern read where it predicts a seam (OrderParams.grid_line_frac): a
plank seam continuing a card's edge at 85 degrees (held walls seed 61) has the planks'
seams at one spacing on both sides of it, the farthest one broken by its blur; a wall's
foot has no seam at the pattern's places behind it.  Ground truth by construction (a
fake primed line search) and one rendered scene of the synthesizer."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from bpcsp.detectors import WallParams
from bpcsp.detectors import _wall_order as order
from bpcsp.errors import InputError
from bpcsp.synth import make_scene, render_scene

from _walls import wall_rates

H, H_MAX = 0.49, 0.2
STRONG, WEAK = 0.95, 0.45          # the supported fraction of a primed line's run


def _sense(lines):
    """A primed line search supporting the primed lines within 1.2 cm of the floor lines
    ``lines`` ({rho: frac} or {rho: (frac, run_m)}), each over ``frac`` of its run of
    ``run_m`` of floor (2 m)."""
    lines = {x: v if isinstance(v, tuple) else (v, 2.0) for x, v in lines.items()}

    def sense(cands):
        out = []
        for _phi, r, _ in cands:
            near = [v for x, v in lines.items() if abs(x - r) <= 0.012]
            if near:
                f, run = max(near)
                out.append(dict(n_sup=200.0, frac=f, run_px=300.0, visible_px=400.0,
                                s0=-0.5 * run, s1=0.5 * run))
            else:
                out.append(None)
        return out
    return sense


def _periodic(rho, lines, op=None):
    return order.family_behind(np.pi, rho, H, H_MAX, _sense(lines), 60.0, 0.25, 6.0,
                               op)["family_periodic"]


@settings(max_examples=40, deadline=None)
@given(w=st.floats(0.12, 0.3), rho=st.floats(0.25, 0.4))
def test_a_weak_seam_where_the_pattern_predicts_it_completes_the_family(w, rho):
    # near the camera's foot (no room for rho - 2w): seams at rho - w, rho, rho + w and
    # a broken one at rho + 2w; without the primed place's weaker support it is no
    # family (two seams behind are needed), with it it is
    assume(rho - 2 * w < 0.05 and rho - w >= 0.07)
    lines = {rho - w: STRONG, rho: STRONG, rho + w: STRONG, rho + 2 * w: WEAK}
    assert _periodic(rho, lines) == 1
    off = order.OrderParams(grid_line_frac=0.6)
    assert _periodic(rho, lines, off) == 0


@settings(max_examples=40, deadline=None)
@given(w=st.floats(0.15, 0.3), rho=st.floats(0.25, 0.4), off=st.floats(0.45, 0.55))
def test_weak_lines_alone_or_off_the_pattern_make_no_family(w, rho, off):
    assume(rho - 2 * w < 0.05 and rho - w >= 0.07)
    # every line behind weak: no strong seam at the pattern's places
    assert _periodic(rho, {rho - w: STRONG, rho: STRONG, rho + w: WEAK,
                           rho + 2 * w: WEAK}) == 0
    # a weak line half way between the pattern's places (a trim on a wall, paint; the
    # places' tolerance is 0.2 w, the primed grid 1 cm)
    assert _periodic(rho, {rho - w: STRONG, rho: STRONG, rho + w: STRONG,
                           rho + (1 + off) * w: WEAK}) == 0


SHORT = (STRONG, 0.2)               # a seam cut short: 0.2 m of floor (0.25 asked)


@settings(max_examples=40, deadline=None)
@given(w=st.floats(0.08, 0.2), rho=st.floats(0.5, 1.5))
def test_seams_cut_short_in_front_where_the_pattern_puts_them_complete_it(w, rho):
    # a card in front of a seam hides the rest of the seams in front: seams 0.2 m long
    # at rho - w and rho - 2w, a full one at rho + w behind: a family; with the rule
    # off, or with a short seam at only one of the two places, none
    lines = {rho - 2 * w: SHORT, rho - w: SHORT, rho: STRONG, rho + w: STRONG}
    assert _periodic(rho, lines) == 1
    assert _periodic(rho, lines, order.OrderParams(grid_run_frac=1.0)) == 0
    assert _periodic(rho, {rho - w: SHORT, rho: STRONG, rho + w: STRONG}) == 0
    # with more seams behind, off the grid beyond rho + w (the no-front rule's case too)
    assert _periodic(rho, {**lines, rho + 2.5 * w: STRONG, rho + 4.1 * w: STRONG}) == 1
    # seams too short (5 cm of floor, under half of min_run_m) are not seams
    tiny = (STRONG, 0.05)
    assert _periodic(rho, {rho - 2 * w: tiny, rho - w: tiny, rho: STRONG,
                           rho + w: STRONG}) == 0


@settings(max_examples=40, deadline=None)
@given(w=st.floats(0.1, 0.3), rho=st.floats(0.8, 2.0), h=st.floats(0.05, 0.18),
       gap=st.floats(0.25, 0.75))
def test_a_walls_foot_off_the_grid_of_short_seams_is_no_family(w, rho, h, gap):
    # short seams in front of a wall (a rug over the floor), the last gap * w in front
    # of the foot, its baseboard top behind: the foot is off their grid (lines closer
    # than 5 cm are one seam to the primed search, as in test_wall_order)
    assume(gap * w >= 0.05 and (1 - gap) * w >= 0.05)
    front = {rho - gap * w - w * i: SHORT for i in range(0, 4)}
    top = rho * H / (H - h)
    assert _periodic(rho, {**front, rho: STRONG, top: STRONG}) == 0


def test_the_parameter_is_checked():
    with pytest.raises(InputError):
        order.OrderParams(grid_line_frac=-0.1)
    with pytest.raises(InputError):
        order.OrderParams(grid_line_frac="0.3")
    with pytest.raises(InputError):
        order.OrderParams(grid_run_frac=0.0)


def test_the_plank_seam_continuing_a_cards_edge_gets_no_wall():
    # held walls seed 61, nowall-card 85 deg 2.25 m: the one bare floor of the seven
    # held wall sets given a wall at main cfa19bc (a plank seam 0.30 m beside the
    # camera, continuing a card's left edge; seams 0.18 m apart on both sides, the
    # one at 0.66 m supported over 0.38-0.47 of its run)
    data = [render_scene(make_scene("nowall-card", 85, 2.25, 0, seed=61))]
    _, _, _, false, res = wall_rates(data, WallParams())
    assert false == 0, [r.reason for r in res]
    reasons = [x["reason"] for r in res for x in r.to_dict()["rejected"]]
    assert any("regular family of parallel floor seams" in s for s in reasons), reasons
    off = replace(WallParams(), order=order.OrderParams(grid_line_frac=0.6))
    _, _, _, false_off, _ = wall_rates(data, off)
    assert false_off == 1


def test_the_plank_seam_continuing_a_cards_edge_beside_short_seams_gets_no_wall():
    # fresh held-out walls seed 7717 (made for floor10), nowall-card 0 deg 1.75 m r01:
    # a plank seam continuing a card's right edge, the next seam its "baseboard top";
    # the seams in front 0.10 m apart but 0.21 m long (the card hides the rest)
    data = [render_scene(make_scene("nowall-card", 0, 1.75, 1, seed=7717))]
    _, _, _, false, res = wall_rates(data, WallParams())
    assert false == 0, [r.reason for r in res]
    off = replace(WallParams(), order=order.OrderParams(grid_run_frac=1.0))
    _, _, _, false_off, _ = wall_rates(data, off)
    assert false_off == 1
