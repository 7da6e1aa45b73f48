"""The top-down search for a wall's foot (bpcsp.detectors._foot_search; issue 16): yaws
from the room's axes, a batched sweep of floor lines at those yaws, its peaks as new
wall candidates (``WallParams.foot_search``, off by default).

Ground truth by construction (candidate angles around a known axis; a fake primed line
search supporting known floor lines) and from the synthesizer's rooms (a seeded sweep:
the true foot among the sweep's peaks, and the walls bound with the search on)."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bpcsp.detectors import WallParams, detect_wall
from bpcsp.detectors import _foot_search as foot
from bpcsp.detectors import _wall_boundary, _wall_view
from bpcsp.errors import InputError
from bpcsp.evaluate._wall_measure import boundary_in_view, wall_errors
from bpcsp.features import to_gray
from bpcsp.geometry import Pose
from bpcsp.io import parse_camera_pose
from bpcsp.synth import default_camera, make_scene, render_scene

CAM = default_camera()


def _ang(a, b):
    return abs(math.remainder(a - b, 2 * math.pi))


@settings(max_examples=40, deadline=None)
@given(axis=st.floats(-math.pi, math.pi), noise=st.lists(st.floats(-0.8, 0.8), min_size=3,
                                                          max_size=8),
       quarter=st.lists(st.integers(0, 3), min_size=3, max_size=8))
def test_the_yaws_are_the_rooms_axis_and_its_quarter_turns(axis, noise, quarter):
    # lines set along the room's axes (any of the four quarter turns, within 0.8 deg)
    # and a weaker stray line 30 deg off: the axis swept is the supported one, with
    # all four quarter turns
    k = min(len(noise), len(quarter))
    cands = [(axis + q * math.pi / 2 + math.radians(d), 1.0, 100.0)
             for q, d in zip(quarter[:k], noise[:k])]
    cands.append((axis + math.radians(30.0), 1.0, 60.0))
    yaws = foot.candidate_yaws(cands, foot.FootParams())
    assert len(yaws) == 4
    for q in range(4):
        assert min(_ang(y, axis + q * math.pi / 2) for y in yaws) < math.radians(0.9)


def _fake_sense(lines, visible=600.0, phi0=math.pi):
    """A primed line search supporting the floor lines {rho: supported fraction} at yaw
    ``phi0`` within 1.2 cm (as the real one does within its search window)."""
    def sense(cands):
        out = []
        for phi, r, _ in cands:
            near = [f for rho, f in lines.items() if abs(rho - r) <= 0.012
                    and _ang(phi, phi0) < math.radians(0.5)]
            out.append(dict(n_sup=visible * max(near), visible_px=visible, frac=0.9,
                            run_px=visible, s0=-1.0, s1=1.0) if near else None)
        return out
    return sense


def _offsets(phi, rs):
    # 40 px per metre of floor, seen at 5 points along each line
    rs = np.asarray(rs, float)
    uv = np.zeros((len(rs), 5, 2))
    uv[..., 0] = np.linspace(0, 600, 5)[None, :]
    uv[..., 1] = 40.0 * rs[:, None]
    return uv


def test_the_sweep_finds_the_foot_behind_a_box_edge_and_not_the_known_lines():
    # a box's front edge at 1.0 m is a candidate; the foot at 1.8 m (seen in pieces,
    # 45 % of its length) and a faint seam at 0.6 m (20 %, below min_visible_frac) are
    # not: the foot is the one new line
    cands = [(math.pi, 1.0, 300.0)]
    sense = _fake_sense({1.0: 0.9, 1.8: 0.45, 0.6: 0.2})
    new, peaks = foot.foot_lines(cands, sense, _offsets, 3.0, foot.FootParams())
    assert len(new) == 1 and abs(new[0][1] - 1.8) <= 0.015 and _ang(new[0][0], math.pi) < 1e-6
    assert any(abs(pk[1] - 1.0) <= 0.015 for pk in peaks)        # the box edge: a peak
    assert not any(abs(pk[1] - 0.6) <= 0.015 for pk in peaks)    # too little of it seen
    # only lines behind every candidate at their yaw (behind_only)
    sense = _fake_sense({1.0: 0.9, 1.8: 0.45, 0.7: 0.5})
    new, _ = foot.foot_lines(cands, sense, _offsets, 3.0, foot.FootParams())
    assert sorted(round(r, 1) for _, r, _ in new) == [0.7, 1.8]
    new, _ = foot.foot_lines(cands, sense, _offsets, 3.0, foot.FootParams(behind_only=True))
    assert [round(r, 1) for _, r, _ in new] == [1.8]


def test_foot_params_are_checked_and_the_search_is_off_by_default():
    assert WallParams().foot_search is False
    with pytest.raises(InputError):
        WallParams(foot="wide")
    with pytest.raises(InputError):
        WallParams(foot_search="yes")
    WallParams(foot=foot.FootParams(max_new=2), foot_search=True)
    # the protocol's wall: found with the search on as without it, and the record says
    # what the sweep did (only then: the default record is unchanged)
    img, gt = render_scene(make_scene("easy", 0.0, 1.75, 0, seed=0))
    cam_pose = parse_camera_pose(gt["camera_pose"])
    off = detect_wall(img, CAM, cam_pose)
    on = detect_wall(img, CAM, cam_pose, params=replace(WallParams(), foot_search=True))
    assert off and on and "foot_search" not in off.details
    assert set(on.details["foot_search"]) == {"peaks", "added"}
    truth = Pose(gt["wall"]["xyz"], gt["wall"]["quat_xyzw"])
    for r in (off, on):
        a, d = wall_errors(r.pose, truth, cam_pose)
        assert np.degrees(a) <= 1.0 and d <= 0.02


def _true_foot(gt, view):
    phi, rho, _ = _wall_view._plane_floor_line(view, Pose(gt["wall"]["xyz"], gt["wall"]["quat_xyzw"]))
    return phi, rho - (0.015 if gt.get("baseboard_visible", True) else 0.0)


def _is(line, truth):
    return _ang(line[0], truth[0]) < math.radians(1.5) and abs(line[1] - truth[1]) < 0.04


@pytest.fixture(scope="module")
def rooms():
    out = []
    for scenario in ("room", "room-furniture"):
        for angle in (0.0, 45.0):
            for dist in (1.5, 2.0):
                for seed in (0, 1):
                    img, gt = render_scene(make_scene(scenario, angle, dist, 0, seed=seed))
                    if "wall" in gt and boundary_in_view(gt):
                        out.append((img, gt))
    return out


@pytest.mark.slow
def test_the_sweep_senses_the_true_foot_in_rendered_rooms(rooms):
    # 16 rooms (room, room-furniture; 0/45 deg; 1.5/2 m; seeds 0-1; 0-2 until the CI
    # budget): the true foot is a peak of the sweep in at least 3 (4 when cut; 6 of
    # 24 when written; the band's long edges have it in
    # 9), and with the sweep's new lines it is a candidate at least as often
    p = replace(WallParams(), foot_search=True)
    n_peak = n_cand = n_union = 0
    for img, gt in rooms:
        cam_pose = parse_camera_pose(gt["camera_pose"])
        view = _wall_view._View(CAM, cam_pose)
        rows, _ = _wall_view._band_rows_cached(view, cam_pose, p)
        band = _wall_view._Band(to_gray(img), rows[0], rows[1], p.blur_sigma)
        thr = max(p.min_gradient, p.noise_factor * band.noise)
        cands = _wall_boundary._candidates(*_wall_boundary._candidate_edges(band, p), view, p)
        new, peaks = _wall_boundary._foot_candidates(view, band, thr, cands, p, with_peaks=True)
        truth = _true_foot(gt, view)
        n_peak += any(_is(pk, truth) for pk in peaks)
        n_cand += any(_is(c, truth) for c in cands)
        n_union += any(_is(c, truth) for c in cands + new)
    assert len(rooms) == 16
    assert n_peak >= 3, (n_peak, n_cand, n_union)
    assert n_union >= n_cand, (n_union, n_cand)


@pytest.mark.slow
def test_with_the_foot_search_rooms_get_no_more_wrong_walls(rooms):
    # the end-to-end bar for an opt-in search: with it on, at most one wrong wall more
    # and at most one true wall fewer than without (24 rooms; written: see the docs)
    def rates(params):
        ok = wrong = 0
        for img, gt in rooms:
            cam_pose = parse_camera_pose(gt["camera_pose"])
            r = detect_wall(img, CAM, cam_pose, params=params)
            if r:
                a, d = wall_errors(r.pose, Pose(gt["wall"]["xyz"], gt["wall"]["quat_xyzw"]),
                                   cam_pose)
                good = np.degrees(a) <= 1.0 and d <= 0.02
                ok += good
                wrong += not good
        return ok, wrong
    ok_off, wrong_off = rates(WallParams())
    ok_on, wrong_on = rates(replace(WallParams(), foot_search=True))
    assert wrong_on <= wrong_off + 1 and ok_on >= ok_off - 1, (ok_on, wrong_on, ok_off, wrong_off)
