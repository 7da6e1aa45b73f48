"""The crossing-line evidence (bpcsp.detectors._wall_crossing): a wall hides the floor
behind its foot, so straight segments along the floor's crossing lines seen just behind
a candidate are floor, not a wall.  Seeded sweeps of the synthesizer's bare floors,
cards and wall variants, and the geometry by construction."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from bpcsp.detectors import WallParams
from bpcsp.detectors import _wall_crossing as cross
from bpcsp.detectors._wall_view import _View
from bpcsp.errors import InputError
from bpcsp.io import parse_camera_pose
from bpcsp.synth import default_camera

from _walls import sweep, wall_rates

CAM = default_camera()
OFF = replace(WallParams(), crossing_evidence=False)
# the light-seam test (_floor_only test 4) off: the crossing evidence's own share
NOSEAM = replace(WallParams(), floor_only=replace(WallParams().floor_only, max_ridge_step=2.0))


_sweep = sweep


def _rates(data, params):
    """(walls within 2 cm / 1 degree of those with the foot in view, images without a
    wall that got one, results)."""
    _, ok, _, false, results = wall_rates(data, params)
    return ok, false, results


class _Grad:
    """A gradient sampler over a synthetic gray image (bpcsp's int16 Sobel of it)."""

    def __init__(self, img, sensor=0.5):
        from bpcsp.detectors._wall_evidence import FloorGradient
        self.fg = FloorGradient(img, 1.0)
        self.sensor = sensor

    def sample(self, xy):
        return self.fg.sample(xy)


def _floor_image(view, lines, shape):
    """A gray frame (128) with dark 1-px floor lines (pairs of floor points) drawn."""
    import cv2
    img = np.full(shape, 128, np.uint8)
    for a, b in lines:
        uv = view.project(np.array([[*a, 0.0], [*b, 0.0]]))
        if np.isfinite(uv).all():
            cv2.line(img, tuple(np.round(uv[0]).astype(int)),
                     tuple(np.round(uv[1]).astype(int)), 60, 1, cv2.LINE_AA)
    return img


@pytest.mark.parametrize("phi_deg, rho, s0, s1", [(180.0, 1.2, -0.6, 0.6),
                                                 (205.0, 1.2, -0.6, 0.6),
                                                 (90.0, 0.3, -2.0, -0.6)])
def test_crossing_seams_behind_a_line_are_found_and_none_on_a_plain_side(phi_deg, rho, s0,
                                                                         s1):
    # by construction: a floor line in front of the camera (square on, turned 25°, and
    # one receding 0.3 m to its side, seen along); floor lines across it (along its
    # normal) drawn behind it only, 0.3 m apart
    cam_pose = parse_camera_pose({"xyz": [0.0, 0.0, 0.5],
                                  "quat_xyzw": [0.5609, -0.5609, 0.4305, -0.4305]})
    view = _View(CAM, cam_pose)
    phi = np.radians(phi_deg)
    n = np.array([np.cos(phi), np.sin(phi)])
    u = np.array([-n[1], n[0]])
    foot0 = view.c2 - rho * n
    across = [(foot0 + s * u - 0.02 * n, foot0 + s * u - 0.4 * n)
              for s in np.arange(s0 + 0.15, s1 - 0.14, 0.3)]
    shape = (CAM.height, CAM.width)
    seams = _Grad(_floor_image(view, across, shape))
    plain = _Grad(np.full(shape, 128, np.uint8))
    m = cross.crossing_behind(view, seams, phi, rho, s0, s1, 1.0)
    assert m["cross_cols"] >= 16
    assert m["cross_behind"] >= 1, m
    assert cross.verdict(m) is not None
    m0 = cross.crossing_behind(view, plain, phi, rho, s0, s1, 1.0)
    assert m0["cross_behind"] == 0 and cross.verdict(m0) is None
    # lines along the candidate behind it (a baseboard's top, a trim) are not read
    along = [(foot0 + s0 * u - d * n, foot0 + s1 * u - d * n) for d in (0.1, 0.2, 0.3)]
    m1 = cross.crossing_behind(view, _Grad(_floor_image(view, along, shape)), phi, rho,
                               s0, s1, 1.0)
    assert m1["cross_behind"] == 0, m1
    # a soft one-sided step along a crossing line (a shadow's edge cast across a
    # baseboard) is not a seam; with thin_line off it is read as one
    import cv2
    sm = m["cross_s"][0]               # where a seam was read: the step along it
    quad = [foot0 + sm * u - 0.02 * n, foot0 + sm * u - 0.4 * n,
            foot0 + s1 * u - 0.4 * n, foot0 + s1 * u - 0.02 * n]
    uvq = view.project(np.array([[*q, 0.0] for q in quad]))
    img = np.full(shape, 128, np.uint8)
    cv2.fillPoly(img, [np.round(uvq).astype(np.int32)], 90, cv2.LINE_AA)
    img = cv2.GaussianBlur(img, (0, 0), 1.5)
    step = _Grad(img)
    assert cross.crossing_behind(view, step, phi, rho, s0, s1, 1.0)["cross_behind"] == 0
    loose = cross.CrossingParams(thin_line=False)
    assert cross.crossing_behind(view, step, phi, rho, s0, s1, 1.0, loose)["cross_behind"] >= 1


def test_crossing_params_are_checked():
    with pytest.raises(InputError):
        cross.CrossingParams(min_run_px=0.0)
    with pytest.raises(InputError):
        WallParams(crossing_evidence="yes")
    with pytest.raises(InputError):
        WallParams(crossing=dict(min_segments=1))
    with pytest.raises(InputError):
        cross.CrossingParams(thin_line=1)
    assert WallParams(crossing=cross.CrossingParams(min_segments=2)).crossing.min_segments == 2


@pytest.fixture(scope="module")
def bare():
    # wood floors to the top of the frame and white cards on tiles, seeds 10-11
    return _sweep("nowall-floor", (0, 45, 85), (1.5, 2.0), (10, 11)) + \
        _sweep("nowall-card", (0, 45, 85), (1.5, 2.0), (10, 11))


def test_bare_floors_and_cards_get_fewer_walls_and_say_why(bare):
    # 24 images without a wall: with the crossing evidence (the light-seam test off) at
    # most 9 get one (9 when written, 10 without it; 0 when the seam test was added);
    # every rejection names its reason.  The light seam alone (crossing off) turns down
    # some of the walls the frames get with both off (its grout lines and plank bevels)
    _, false_on, res = _rates(bare, NOSEAM)
    both_off = replace(NOSEAM, crossing_evidence=False)
    _, false_off, res_off = _rates(bare, both_off)
    assert false_on <= 9 and false_on < false_off, (false_on, false_off)
    reasons = [x["reason"] for r in res for x in r.to_dict()["rejected"]]
    assert any("crossing lines" in s for s in reasons), reasons
    walled = [x for x, r in zip(bare, res_off) if r]
    _, false_seam, res_seam = _rates(walled, OFF)
    assert false_seam < len(walled), (false_seam, len(walled))
    assert any("light seam" in r.reason for r in res_seam if not r), \
        [r.reason for r in res_seam]
    rec = [x for r in res for x in r.to_dict()["rejected"] if "crossing lines" in x["reason"]]
    assert all("cross_behind" in x and x["cross_behind"] >= 1 for x in rec), rec


@pytest.mark.slow
def test_a_room_with_a_table_keeps_its_true_walls():
    # tables and chairs in front of the wall cast shadows across its baseboard (12
    # images, seeds 0-2): as many true walls with the crossing evidence as without
    data = _sweep("room-furniture", (0, 45), (1.5, 2.0), (0, 1, 2))
    ok_on, _, _ = _rates(data, WallParams())
    ok_off, _, _ = _rates(data, OFF)
    assert ok_on >= ok_off, (ok_on, ok_off)


@pytest.mark.slow
def test_walls_without_baseboard_or_in_the_walls_colour_keep_their_foot():
    # the wall variants (no baseboard, one the wall's colour, dark floor, dark wall) at
    # 0/45/85 degrees: as many walls within 2 cm / 1 degree with the evidence as
    # without it, and at least 17 of 24 (21 when written)
    data = []
    for sc in ("wall-nobase", "wall-samecolour", "wall-darkfloor", "wall-darkwall"):
        data += _sweep(sc, (0, 45, 85), (1.5, 2.0), (3,))
    ok_on, _, _ = _rates(data, WallParams())
    ok_off, _, _ = _rates(data, OFF)
    assert ok_on >= ok_off and ok_on >= 17, (ok_on, ok_off)


# --- the floor's grid behind a line near the image's bottom (OrderParams.min_grid_behind)

from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from bpcsp.detectors import _wall_order as order  # noqa: E402

_H, _H_MAX = 0.49, 0.2


def _fake_sense(lines_rho, half_width=0.012, visible=600.0):
    lines = np.asarray(lines_rho, float)

    def sense(cands):
        return [dict(n_sup=visible * 0.9, frac=0.95, run_px=visible * 0.95,
                     visible_px=visible, s0=-1.0, s1=1.0)
                if lines.size and np.min(np.abs(lines - r)) <= half_width else None
                for _phi, r, _ in cands]
    return sense


def _family(rho, lines, op=None):
    return order.family_behind(np.pi, rho, _H, _H_MAX, _fake_sense(lines), 60.0, 0.25,
                               6.0, op)


def test_a_seam_with_only_its_floors_grid_behind_it_is_one_of_a_family():
    # seeded sweep: the floor in front out of view (no seam there), seams at rho + k w
    # behind.  The rule reads the floor behind between the tallest baseboard's top and
    # max_height_frac of the camera's height on the candidate's plane, on lines primed
    # every step_m (1 cm); with three seams there it calls the candidate one of a grid
    # -- but not always: extrapolated from farther seams the quantised spacing can miss
    # the candidate by more than period_tol (hypothesis found w = 0.082-0.094 m at rho
    # 0.3-1 m; docs/wall_evidence.md).  Measured when written: 410 of 411 draws.
    op = order.OrderParams()
    rng = np.random.default_rng(0)
    n = hits = 0
    for w, rho in zip(rng.uniform(0.08, 0.3, 400), rng.uniform(0.3, 1.5, 400)):
        lines = rho + w * np.arange(0, 10)
        lines = lines[lines <= rho + 1.4]
        r0 = rho * _H / (_H - _H_MAX) + 2 * op.step_m
        r1 = min(rho + op.reach_m, rho * _H / (_H - op.max_height_frac * _H), 6.0)
        if np.sum((lines >= r0 + 0.015) & (lines <= r1 - 0.015)) < 3:
            continue
        n += 1
        fam = _family(rho, lines)
        hits += fam["family_periodic"] == 1 and abs(fam["family_grid_m"] - w) <= 0.02
        # with the rule asking for two seams behind (not three) no grid is named
        assert "family_grid_m" not in _family(rho, lines,
                                              order.OrderParams(min_grid_behind=2))
    assert n >= 200 and hits >= 0.97 * n, (hits, n)


@settings(max_examples=60, deadline=None)
@given(rho=st.floats(0.3, 2.0), h=st.floats(0.05, 0.18), h2=st.floats(0.2, 0.4))
def test_a_wall_foot_with_its_baseboard_top_and_a_trim_behind_it_is_not(rho, h, h2):
    # no floor seam in front in view; behind the foot its baseboard's top and one more
    # line on the wall (a trim, a plate's edge): not a floor grid
    lines = [rho, rho * _H / (_H - h), rho * _H / (_H - h2)]
    fam = _family(rho, lines)
    assert fam["family_periodic"] == 0, fam
