"""Floor on both sides (bpcsp.detectors._floor_only): bare floors and floor cards seen
at 85 degrees, where a receding grout line or plank seam, a seam at the top of the
frame or a card's far edge was bound as a wall, get no wall; walls keep theirs.
Rendered sweeps against the renderer's ground truth, with thresholds."""

from __future__ import annotations

from dataclasses import replace

import pytest

from bpcsp.detectors import WallParams
import numpy as np

from bpcsp.detectors._floor_only import FloorOnlyParams, ridge_profile, verdict
from bpcsp.errors import InputError
from bpcsp.synth import make_scene, render_scene

from _walls import wall_rates

OFF = replace(WallParams(), floor_only_evidence=False)
BAR = 1          # 1 of 32 when written (2 without it); at most 1 of the 16 kept since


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
    # none left (the light grout lines of seeds 21 and 98 are light seams between like
    # surfaces, test 4; the plank seam continuing a card's edge, seed 61, the last one
    # left until floor10, is one of the floor's seam pattern: tests/test_floor_grid.py)
    assert false == 0, [r.reason for r in res]
    assert sum("light seam between like surfaces" in r.reason for r in res) >= 2, \
        [r.reason for r in res]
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


@pytest.mark.slow
def test_a_seeded_sweep_of_floors_at_85_degrees_gets_no_wall():
    # 16 floors and cards at 85 degrees (seeds 300-303, 1.5 and 2.25 m): at most BAR
    # walls, and no more than without the test
    cases = [(sc, 85, d, 0, s) for sc in ("nowall-floor", "nowall-card")
             for d in (1.5, 2.25) for s in range(300, 304)]
    data = _render(cases)
    _, _, _, false, _ = wall_rates(data, WallParams())
    _, _, _, false_off, _ = wall_rates(data, OFF)
    assert false <= BAR and false <= false_off, (false, false_off)


def test_walls_at_85_degrees_keep_their_wall():
    # the wall variants at 85 degrees, where a wall's plane is seen edge-on like a
    # receding seam: the evidence loses none of the walls found without it
    cases = [(sc, 85, d, 0, s) for sc in ("wall-nobase", "wall-samecolour",
                                         "wall-darkfloor", "wall-darkwall")
             for d in (1.5, 2.25) for s in (300,)]        # (300, 301) until the CI budget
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
    with pytest.raises(InputError):
        FloorOnlyParams(ridge_centre_px=4.0, ridge_near_px=3.0)
    with pytest.raises(InputError):
        FloorOnlyParams(ridge_near_px=5.0, ridge_far_px=4.0)


@pytest.mark.parametrize("kw", [dict(ridge_centre_px=3.1, ridge_far_px=8.3),
                                dict(ridge_centre_px=0.2, ridge_near_px=0.3,
                                     ridge_far_px=0.4),
                                dict(ridge_centre_px=2.9, ridge_near_px=3.26,
                                     ridge_far_px=9.76)])
def test_the_ridge_profile_takes_any_valid_window(kw):
    # the window's ends in whole steps: no index past the profile (a step's brightest
    # sample lies at the centre window's edge, its far side read from there)
    fp = FloorOnlyParams(**kw)
    rng = np.random.default_rng(1)
    for kind in ("light", "step", "dark"):
        light, diff = ridge_profile(*_profiles(kind, rng), fp)
        assert np.isfinite(light) and np.isfinite(diff), (kind, light, diff)


def _profiles(kind, rng, n=40, level=150.0, noise=1.5):
    """(sample, uv): n profiles across a vertical image line at x = 50.3 over a frame
    whose intensity across the line is a light line, a step or a dark line."""
    x = np.arange(100, dtype=float)
    c = 50.3
    line = np.exp(-0.5 * ((x - c) / 0.9) ** 2)
    if kind == "light":
        row = level * (1 + 0.08 * line)
    elif kind == "dark":
        row = level * (1 - 0.10 * line) + np.where(x > c, 0.02 * level, 0.0)
    elif kind == "step":
        row = level + 0.15 * level * 0.5 * (1 + np.tanh((x - c) / 1.2))
    else:
        row = np.full_like(x, level)
    img = np.tile(row, (120, 1)) + rng.normal(0, noise, (120, 100))
    img = img.astype(np.float32)

    def sample(q):
        import cv2
        return cv2.remap(img, q[..., 0], q[..., 1], cv2.INTER_LINEAR,
                         borderMode=cv2.BORDER_CONSTANT, borderValue=float("nan"))

    # the candidate off the line by up to 2 px (a line known to a few pixels)
    off = rng.uniform(-2, 2)
    uv = np.stack([np.full(n, c + off), np.linspace(10, 110, n)], 1)
    return sample, uv


@pytest.mark.parametrize("seed", range(8))
def test_a_light_line_between_like_sides_is_told_from_a_step_and_a_dark_line(seed):
    rng = np.random.default_rng(seed)
    fp = FloorOnlyParams()
    light, diff = ridge_profile(*_profiles("light", rng))
    assert light >= fp.min_light_ridge and diff <= fp.max_ridge_step, (light, diff)
    for kind in ("step", "dark", "flat"):
        light, diff = ridge_profile(*_profiles(kind, rng))
        assert not (light >= fp.min_light_ridge and diff <= fp.max_ridge_step), \
            (kind, light, diff)
        if kind == "step":
            assert light < 0.01 and diff > 0.1, (light, diff)
        if kind == "dark":
            assert light < 0.01, light          # (its brighter side at most)
    # too few profiles: no verdict
    sample, uv = _profiles("light", rng)
    assert all(np.isnan(ridge_profile(sample, uv[:5])))
