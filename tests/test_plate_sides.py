"""A cover half hidden by a chair on the true wall: its visible side's openings, the
faint sensor's scan at the candidate's own scale, and the face's margins
(``_socket_pitch.margins_dark``) measured or undetermined -- never silently "bounded"
(issue 16, item 5; docs/plate_checks.md, "Plates7").  Ground truth from the renderer."""

from __future__ import annotations

import numpy as np
import pytest

from bpcsp.detectors import Detector, get_target
from bpcsp.detectors._line_faint import _bounded_openings
from bpcsp.detectors._socket_pitch import (SocketPitchParams, confirming_columns,
                                           margins_dark, pitch_confirms_visible)
from bpcsp.evaluate._wall_oracle import _true_wall
from bpcsp.geometry import Pose
from bpcsp.io import parse_camera_pose
from bpcsp.synth import default_camera, make_scene, render_scene

CAM = default_camera()
MODEL = get_target("outlet").model


def _cover(scenario, angle, distance, repeat, seed=3):
    img, gt = render_scene(make_scene(scenario, angle, distance, repeat, seed=seed))
    o = gt["objects"][0]
    return img, gt, parse_camera_pose(gt["camera_pose"]), Pose(o["xyz"], o["quat_xyzw"])


# covers half hidden by a chair (rooms 96, synth --seed 3): a white one behind a slat at
# 45 degrees and 1.75 m (its visible side 1.95 px from the centre line, and the faint
# sensor scanned its sockets every 12 mm: the step measured at the line's first pose,
# 1.6 m farther), and a white one half hidden at 2.25 m (found 2.4 cm off once the scan
# was fine, by the first confirming pose of the scan: the one nearest the outline now)
HALF_HIDDEN = [("room", 45, 1.75, 0), ("room-furniture", 45, 2.25, 0)]


@pytest.mark.parametrize("scenario,angle,distance,repeat", HALF_HIDDEN)
def test_a_half_hidden_cover_is_found_within_2_cm_on_the_true_wall(scenario, angle,
                                                                  distance, repeat):
    img, gt, cib, pose = _cover(scenario, angle, distance, repeat)
    assert gt["objects"][0]["occluded_by"], "not a half-hidden cover"
    res = Detector("outlet", CAM, cib).detect(img, wall=_true_wall(gt, cib, "test"))
    err = [np.linalg.norm(np.asarray(d.pose_base.xyz) - np.asarray(pose.xyz))
           for d in res.detections]
    assert err and min(err) < 0.02, (err, [d.reason for d in res.rejected][:5])


def test_the_visible_side_is_moved_out_to_where_it_is_resolvable():
    # the slat-hidden cover at 45 degrees: its sides' middle columns (0.25 of the
    # openings' width) lie 1.95 px from the centre line; moved out to 2 px, the visible
    # side shows both openings at the model's extent
    img, _, cib, pose = _cover("room", 45, 1.75, 0)
    assert pitch_confirms_visible(img, MODEL, CAM, cib, pose)
    cols = [q.columns for q in confirming_columns(img, MODEL, CAM, cib, pose)]
    assert cols and all(max(abs(c) for c in cc) <= 0.35 + 1e-9 for cc in cols), cols


def test_margins_are_undetermined_off_the_frame_and_then_bound_nothing():
    # the cover's lower half cut off by the frame's border: its margins cannot be
    # measured -- None, not "the face's" -- and the wide scan refuses the pose
    img, _, cib, pose = _cover("room-plates", 0, 1.5, 0, seed=0)
    cols = list(confirming_columns(img, MODEL, CAM, cib, pose))
    assert cols, "the cover's openings do not confirm: not this test's case"
    assert all(margins_dark(img, MODEL, CAM, cib, pose, q) is False for q in cols)
    assert _bounded_openings(img, MODEL, CAM, cib, pose, SocketPitchParams())
    uv = CAM.project_points(cib.inverse().apply(np.asarray(pose.xyz, float)[None]))[0]
    cut = np.ascontiguousarray(img[:int(uv[1]) + 3])          # the border below the centre
    assert all(margins_dark(cut, MODEL, CAM, cib, pose, q) is None for q in cols)
    assert not _bounded_openings(cut, MODEL, CAM, cib, pose, SocketPitchParams())


@pytest.mark.parametrize("dz", [-0.008, 0.008])
def test_margins_move_with_the_openings_a_fit_off_in_height_reads_its_cover(dz):
    # a fit 8 mm too high or too low: the openings' profile finds them shifted, and the
    # margins are read on the cover's face (the pattern's frame), not on the wall or
    # the bevel past its edge; a floor painted across below the lower opening is dark
    n = 0
    for seed in (0, 1, 2):
        img, gt, cib, pose = _cover("room-plates", 0, 1.5, 0, seed=seed)
        off = Pose(np.asarray(pose.xyz, float) + [0, 0, dz], pose.quat_xyzw)
        cols = list(confirming_columns(img, MODEL, CAM, cib, off))
        if not cols:
            continue
        n += 1
        assert all(margins_dark(img, MODEL, CAM, cib, off, q) is False for q in cols), seed
        R = pose.rotation.as_matrix()
        pts = np.stack([np.asarray(pose.xyz) - 0.036 * R[:, 2],
                        np.asarray(pose.xyz) - 0.08 * R[:, 2]])
        uv = CAM.project_points(cib.inverse().apply(pts))
        y0, y1 = int(np.ceil(uv[0][1])), int(np.ceil(uv[1][1]))
        dark = img.copy()
        dark[y0:y1] = (dark[y0:y1] * 0.55).astype(np.uint8)
        # the same openings' columns with the margins below them darkened
        assert all(margins_dark(dark, MODEL, CAM, cib, off, q) is True for q in cols), seed
    assert n >= 2, n


#: every room and room-furniture scene of seeds 300-305 at 0 and 45 degrees (distance
#: 1.5 + 0.25 (seed % 4) m, repeat seed % 2; not tuned on) whose cover a chair hides
#: to a visible 0.4-0.6: (seed, scenario, angle)
SWEEP = [(301, "room-furniture", 0), (302, "room-furniture", 0), (302, "room", 0),
         (303, "room-furniture", 0), (303, "room-furniture", 45), (303, "room", 45),
         (304, "room-furniture", 0), (305, "room-furniture", 45)]


@pytest.mark.slow
def test_half_hidden_covers_over_seeded_rooms_are_found_on_the_true_wall():
    # the true wall given: measured 5 of 8 within 5 cm (4 within 2 cm), as on main --
    # the fixes above reach other images; this pins the rate against regressions
    found = 0
    for seed, scen, angle in SWEEP:
        img, gt = render_scene(make_scene(scen, angle, 1.5 + 0.25 * (seed % 4), seed % 2,
                                          seed=seed))
        o = gt["objects"][0]
        assert o.get("occluded_by") and 0.4 <= o["visible_fraction"] <= 0.6, (seed, scen)
        cib = parse_camera_pose(gt["camera_pose"])
        res = Detector("outlet", CAM, cib).detect(img, wall=_true_wall(gt, cib, "t"))
        found += any(np.linalg.norm(np.asarray(d.pose_base.xyz) - np.asarray(o["xyz"]))
                     < 0.05 for d in res.detections)
    assert found >= 5, found
