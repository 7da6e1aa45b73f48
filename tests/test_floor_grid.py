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
    ``lines`` ({rho: frac}), each over ``frac`` of its run."""
    def sense(cands):
        out = []
        for _phi, r, _ in cands:
            near = [f for x, f in lines.items() if abs(x - r) <= 0.012]
            out.append(dict(n_sup=200.0, frac=max(near), run_px=300.0, visible_px=400.0,
                            s0=-1.0, s1=1.0) if near else None)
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


def test_the_parameter_is_checked():
    with pytest.raises(InputError):
        order.OrderParams(grid_line_frac=-0.1)
    with pytest.raises(InputError):
        order.OrderParams(grid_line_frac="0.3")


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
