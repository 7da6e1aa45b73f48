"""The wall a plate votes for (bpcsp.detectors._wall_hypotheses.own_wall, issue 16),
against the renderer's ground truth in room scenes: the primed wall search must not
slide from the wall's foot onto its baseboard's top edge."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from bpcsp.detectors import detect_wall
from bpcsp.detectors._wall_hypotheses import own_wall, plane_offsets
from bpcsp.evaluate._wall_measure import wall_errors
from bpcsp.geometry import Pose
from bpcsp.io import parse_camera_pose
from bpcsp.synth import default_camera, make_scene, render_scene


@settings(max_examples=40, deadline=None)
@given(st.floats(-0.5, 0.5), st.floats(-20.0, 20.0), st.floats(-np.pi, np.pi),
       st.floats(1.0, 4.0), st.floats(-1.0, 1.0))
def test_plane_offsets_of_a_moved_plane(shift, turn_deg, yaw, dist, along):
    # a plane moved by `shift` away from the camera along its normal (toward -X, the
    # wall frame's X points into the room) and turned about the vertical by `turn_deg`
    # through that point: the offsets are (shift, |turn|)
    cam = Pose.from_euler([0.0, 0.0, 0.5], yaw=0.0)
    n = np.array([np.cos(yaw), np.sin(yaw), 0.0])
    t = np.array([-n[1], n[0], 0.0])
    plate = Pose.from_euler(-dist * n + along * t + [0, 0, 0.3], yaw=yaw)
    moved = Pose.from_euler(np.asarray(plate.xyz) - shift * n,
                            yaw=yaw + np.radians(turn_deg))
    d, a = plane_offsets(cam, plate, moved)
    assert a == pytest.approx(abs(turn_deg), abs=1e-6)
    if abs(turn_deg) < 1e-9:
        assert d == pytest.approx(shift, abs=1e-9)


def _room_cases():
    # rooms with a baseboard and the floor line in view, seeded
    out = []
    for scenario in ("room", "room-furniture", "room-plates"):
        for angle in (0, 45):
            for seed in range(2):
                out.append((scenario, angle, 2.0, seed))
    return out


@pytest.mark.slow
def test_own_wall_finds_the_plates_wall_in_rendered_rooms():
    # primed with the true plate's plane 3 cm short (an unbound plate's range error),
    # the wall found is the true one (2 cm, 1 degree) in at least half of the room
    # scenes whose floor line is in view (6 of 11 with seeds 0-1), never less often
    # than the bare primed search, and it never lies behind the plate by more than
    # the window without a baseboard top above it (the slide onto the top edge)
    cam = default_camera()
    n_view = n_own = n_bare = 0
    for scenario, angle, dist, seed in _room_cases():
        img, gt = render_scene(make_scene(scenario, angle, dist, 0, seed=seed))
        if not gt.get("floor_line_visible", True):
            continue
        cib = parse_camera_pose(gt["camera_pose"])
        o = [o for o in gt["objects"] if o["entity"] == "outlet"][0]
        wall = Pose(gt["wall"]["xyz"], gt["wall"]["quat_xyzw"])
        plate = Pose(o["xyz"], o["quat_xyzw"])
        nrm = plate.rotation.as_matrix()[:, 0]
        guess = Pose(np.asarray(plate.xyz) + 0.03 * nrm, o["quat_xyzw"])
        n_view += 1
        for w, tally in ((own_wall(img, cam, cib, guess), "own"),
                         (detect_wall(img, cam, cib, near=guess), "bare")):
            if not w:
                continue
            yaw_err, dist_err = wall_errors(w.pose, wall, cib)
            ok = np.degrees(yaw_err) <= 1.0 and dist_err <= 0.02
            if tally == "own":
                n_own += ok
                d_off, _ = plane_offsets(cib, guess, w.pose)
                assert d_off <= 0.135 or w.details.get("top_fraction", 0.0) > 0, \
                    (scenario, angle, seed, d_off)
            else:
                n_bare += ok
    assert n_view >= 8
    assert n_own >= n_bare, (n_own, n_bare, n_view)
    assert n_own >= 0.5 * n_view, (n_own, n_bare, n_view)
