"""A fit whose edges continue past its corners, on a bound wall, is moved to where its
sockets show (issue 16, item 5; HierarchyParams.occluder_reach,
_plate_check.sockets_along_wall): an occluder's or a cast shadow's edge stands in for
the plate's own and pulls the fit along the wall; the plate's sockets place it.
Against the renderer's ground truth, seeded sweeps with thresholds."""

from __future__ import annotations

import numpy as np
import pytest

from _plates import swapped
from bpcsp.detectors import get_target
from bpcsp.detectors._plate_check import sockets_along_wall
from bpcsp.geometry import Pose
from bpcsp.io import parse_camera_pose
from bpcsp.synth import default_camera, make_scene, render_scene

CAM = default_camera()
MODEL = get_target("outlet").model
REACH = 0.5 * 2 * float(np.max(np.abs(MODEL.points[:, 1])))     # half the plate's width


def _pose(rec, along_m=0.0):
    yaw = float(rec["rpy"][2])
    x = np.asarray(rec["xyz"], float) + along_m * np.array([-np.sin(yaw), np.cos(yaw), 0])
    return Pose(x, rec["quat_xyzw"])


def _half_hidden(n, angles=(0, 45)):
    """(image, ground truth) of the first ``n`` rendered room-furniture scenes with a
    chair leg across the cover (12-50 % of it hidden), seeds 0.., 1.75 / 2.0 m."""
    out = []
    for seed in range(6):
        for angle in angles:
            for dist in (1.75, 2.0):
                for r in range(3):
                    sc = make_scene("room-furniture", angle, dist, r, seed=seed)
                    if not (sc.info or {}).get("occluders"):
                        continue              # no leg across the cover: not rendered
                    img, gt = render_scene(sc)
                    if gt["room"]["occluders"]:
                        out.append((img, gt))
                    if len(out) >= n:
                        return out
    return out


@pytest.fixture(scope="module")
def half_hidden():
    return _half_hidden(8)


@pytest.mark.parametrize("offset_m", [-0.03, 0.03])
def test_a_half_hidden_covers_fit_pulled_along_the_wall_goes_back_to_its_sockets(
        half_hidden, offset_m):
    # a fit 3 cm along the wall from a half-hidden cover (the pull of a leg's edge):
    # where its sockets show is within 6 mm of the truth in all but two of 8 scenes,
    # and never farther than the fit was
    assert len(half_hidden) >= 6
    near = n = 0
    for img, gt in half_hidden:
        o = [o for o in gt["objects"] if o["entity"] == "outlet"][0]
        cib = parse_camera_pose(gt["camera_pose"])
        hit = sockets_along_wall(img, MODEL, CAM, cib, _pose(o, offset_m), REACH)
        if hit is None or not hit[2]:
            continue
        n += 1
        err = float(np.linalg.norm(hit[0] - np.asarray(o["xyz"], float)))
        assert err < abs(offset_m) + 0.006, (gt["image"], err)
        near += err < 0.006
    assert n >= len(half_hidden) - 2 and near >= n - 1, (near, n, len(half_hidden))


@pytest.mark.parametrize("kind", ["blank_plate", "decora_switch"])
def test_no_socket_of_a_blank_or_decora_plate_is_found_along_the_wall(kind):
    # the move needs a socket seen: another plate at the cover's place shows none
    # within half a plate width (seeds 0-1, 0 and 45 degrees), so a fit on it stays
    # rejected
    for seed, angle in ((0, 0), (0, 45), (1, 0), (1, 45)):
        img, gt = render_scene(swapped(kind, angle, seed))
        cib = parse_camera_pose(gt["camera_pose"])
        o = gt["objects"][0]
        hit = sockets_along_wall(img, MODEL, CAM, cib, _pose(o, 0.02), REACH)
        assert hit is None or hit[2] == 0, (kind, seed, angle, hit)


def test_edge_on_views_are_not_searched():
    img, gt = render_scene(make_scene("room", 85, 1.75, 0, seed=0))
    cib = parse_camera_pose(gt["camera_pose"])
    o = gt["objects"][0]
    assert sockets_along_wall(img, MODEL, CAM, cib, _pose(o), REACH) is None


def test_a_cover_at_a_cast_shadows_edge_is_found_on_its_true_wall_only_with_the_reach():
    # rooms 96 (seed 3), white cover at 45 degrees and 2 m whose lower left lies in a
    # box's cast shadow: the shadow's edge continues two of the fit's edges and pulls it
    # 3.8 cm along the wall; with the renderer's wall given, the fit moved to its
    # sockets is the cover (within 1 cm), without the reach nothing is reported
    from dataclasses import replace

    from bpcsp.detectors import Detector, HierarchyParams
    from bpcsp.evaluate import score_image
    from bpcsp.evaluate._wall_oracle import _true_wall

    img, gt = render_scene(make_scene("room", 45, 2.0, 0, seed=3))
    cib = parse_camera_pose(gt["camera_pose"])
    wall = _true_wall(gt, cib, "test")
    got = {}
    for reach in (0.5, None):
        hp = replace(HierarchyParams(), occluder_reach=reach)
        res = Detector("outlet", CAM, cib, hierarchy=hp).detect(img, wall=wall)
        got[reach] = score_image([d.to_dict() for d in res.detections], gt)
    assert got[0.5].tp and got[0.5].trans_err < 0.01 and got[0.5].n_fp == 0, got[0.5]
    assert not got[None].tp, got[None]
