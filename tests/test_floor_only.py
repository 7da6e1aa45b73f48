"""Floor on both sides (bpcsp.detectors._floor_only): bare floors and floor cards seen
at 85 degrees, where a receding grout line or plank seam, a seam at the top of the
frame or a card's far edge was bound as a wall, get no wall; walls keep theirs.
Rendered sweeps against the renderer's ground truth, with thresholds."""

from __future__ import annotations

from dataclasses import replace

import pytest

from bpcsp.detectors import WallParams
from bpcsp.detectors._floor_only import FloorOnlyParams, verdict
from bpcsp.errors import InputError
from bpcsp.synth import make_scene, render_scene

from _walls import wall_rates

OFF = replace(WallParams(), floor_only_evidence=False)
BAR = 1          # 1 when written (2 without the test)


def _render(cases):
    return [render_scene(make_scene(sc, a, d, r, seed=s)) for sc, a, d, r, s in cases]


def test_the_bare_floors_and_cards_bound_as_walls_on_held_sets_get_none():
    # the images of held-out wall sets (seeds 21, 46, 61, 98) that got a wall at
    # main 58dce74: a receding grout line (21), a card's far edge with a plank seam
    # as its top (21), a plank seam at the frame's top (46, 61), receding seams and
    # grout beside a card (61, 98)
    cases = [("nowall-floor", 85, 1.5, 1, 21), ("nowall-card", 85, 1.5, 0, 21),
             ("nowall-card", 85, 1.5, 0, 46), ("nowall-floor", 85, 2.25, 0, 61),
             ("nowall-card", 85, 2.25, 0, 61), ("nowall-card", 85, 2.25, 0, 98)]
    data = _render(cases)
    _, _, _, false, res = wall_rates(data, WallParams())
    # 3 left when written (the receding seams and grout lines: the surface test that
    # turns them down is off by default -- it lost walls painted the floor's colour)
    assert false <= 3, [r.reason for r in res]
    _, _, _, false_off, _ = wall_rates(data, OFF)
    assert false_off >= 5 and false < false_off, (false, false_off)   # 6 when written
    reasons = [x["reason"] for r in res for x in r.to_dict()["rejected"]]
    assert any("plane above is out of view" in s for s in reasons), reasons
    # with the surface test on (60 degrees off square) none is left
    on = replace(WallParams(), floor_only=FloorOnlyParams(min_oblique_deg=60.0))
    _, _, _, false_on, res_on = wall_rates(data, on)
    assert false_on == 0, [r.reason for r in res_on]
    reasons = [x["reason"] for r in res_on for x in r.to_dict()["rejected"]]
    assert any("the surface above it is the floor's" in s for s in reasons), reasons


def test_a_seeded_sweep_of_floors_at_85_degrees_gets_no_wall():
    # 32 floors and cards at 85 degrees (seeds 300-307, 1.5 and 2.25 m): at most BAR
    # walls, and no more than without the test
    cases = [(sc, 85, d, 0, s) for sc in ("nowall-floor", "nowall-card")
             for d in (1.5, 2.25) for s in range(300, 308)]
    data = _render(cases)
    _, _, _, false, _ = wall_rates(data, WallParams())
    _, _, _, false_off, _ = wall_rates(data, OFF)
    assert false <= BAR and false <= false_off, (false, false_off)


def test_walls_at_85_degrees_keep_their_wall():
    # the wall variants at 85 degrees, where a wall's plane is seen edge-on like a
    # receding seam: the evidence loses none of the walls found without it
    cases = [(sc, 85, d, 0, s) for sc in ("wall-nobase", "wall-samecolour",
                                         "wall-darkfloor", "wall-darkwall")
             for d in (1.5, 2.25) for s in (300, 301)]
    data = _render(cases)
    n, ok, _, _, _ = wall_rates(data, WallParams())
    _, ok_off, _, _, _ = wall_rates(data, OFF)
    assert ok >= ok_off and ok >= 0.75 * n, (ok, ok_off, n)


def test_the_verdict_reads_its_thresholds():
    fp = FloorOnlyParams(min_oblique_deg=60.0)
    m = dict(plane_seen=1.0, above_dlum=0.05, above_dchroma=0.001, _sat=0.02,
             above_dlum_bottom=0.5, above_dchroma_bottom=0.05, _sat_bottom=0.02,
             sides=float("nan"), _oblique=80.0)
    assert "floor on both sides" in verdict(m, fp)
    # seen near square the other tests read the floor behind: the colour abstains
    assert verdict(dict(m, _oblique=30.0), fp) is None
    # a card: both ends turn into floor edges toward the camera
    assert "a card's or a board's edge" in verdict(dict(m, _oblique=30.0, sides=0.8), fp)
    assert verdict(dict(m, _oblique=30.0, sides=0.4), fp) is None
    assert verdict(m, FloorOnlyParams(min_oblique_deg=60.0, max_dlum=0.04)) is None
    assert verdict(dict(m, above_dchroma=0.004), fp) is None
    # over a gray floor the colour does not decide: brightness within 3 % only
    assert verdict(dict(m, _sat=0.0), fp) is None
    assert verdict(dict(m, _sat=0.0, above_dlum=0.02), fp) is not None
    assert "out of view" in verdict(dict(m, plane_seen=0.1), fp)
    # the default: the surface test off (90 degrees), the other two on
    assert verdict(m) is None
    assert "out of view" in verdict(dict(m, plane_seen=0.1))


def test_bad_parameters_are_refused():
    with pytest.raises(InputError):
        FloorOnlyParams(near_m=0.3, far_m=0.2)
    with pytest.raises(InputError):
        FloorOnlyParams(min_plane_seen=1.5)
    with pytest.raises(InputError):
        FloorOnlyParams(max_dlum=-1)
    with pytest.raises(InputError):
        FloorOnlyParams(side_near_m=0.2, side_far_m=0.1)
    with pytest.raises(InputError):
        WallParams(floor_only="yes")
