"""A wall's yaw from its horizontal lines where its foot is out of view (issue 13, item
6): geometry against exact projections, and the raised switch camera against the
renderer's ground truth."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from bpcsp.detectors import Detector
from bpcsp.detectors._wall_lines import wall_yaw_from_lines
from bpcsp.geometry import Pose
from bpcsp.io import parse_camera_pose
from bpcsp.synth import default_camera, make_scene, render_scene


def _wrap_deg(a):
    return (np.degrees(a) + 180.0) % 360.0 - 180.0


@settings(max_examples=40, deadline=None)
@given(yaw=st.floats(-50, 50), dist=st.floats(1.2, 3.0), line_z=st.floats(2.0, 2.6),
       lateral=st.floats(-0.3, 0.3))
def test_the_yaw_of_a_projected_ceiling_line_is_recovered(yaw, dist, line_z, lateral):
    cam = default_camera()
    cib = Pose.from_euler([0.15, 0.0, 1.12], yaw=0.0)
    # camera_optical_frame: Z forward, X right, Y down; pitched up 8 degrees
    rot = Pose.from_euler([0, 0, 0], yaw=-np.pi / 2, roll=-np.pi / 2 - np.radians(8))
    cib = Pose(cib.xyz, rot.quat_xyzw)
    wall_yaw = np.pi + np.radians(yaw)                   # normal back at the robot
    plate = Pose.from_euler([0.15 + dist, lateral, 1.22], yaw=wall_yaw)
    along = plate.rotation.as_matrix()[:, 1]
    ends = [np.r_[plate.xyz[:2] + s * along[:2], line_z] for s in (-0.6, 0.6)]
    uv = cam.project(np.array(ends), cib.inverse())
    if not np.all(np.isfinite(uv)) or np.linalg.norm(uv[1] - uv[0]) < 60:
        return
    guess = Pose.from_euler(plate.xyz, yaw=wall_yaw + np.radians(12.0))
    got = wall_yaw_from_lines(uv[:1], uv[1:], cam, cib, guess)
    if got is None:            # a plane too flat or too steep for the line to say
        return
    assert abs(_wrap_deg(got["yaw"] - wall_yaw)) < 0.05
    assert abs(float(got["wall"].xyz[2])) < 1e-9


def test_a_vertical_line_gives_no_yaw():
    # a corner or a casing: its back-projected plane holds the vertical
    cam = default_camera()
    rot = Pose.from_euler([0, 0, 0], yaw=-np.pi / 2, roll=-np.pi / 2)
    cib = Pose([0.15, 0.0, 1.12], rot.quat_xyzw)
    ends = np.array([[2.0, 0.4, 0.6], [2.0, 0.4, 1.8]])
    uv = cam.project(ends, cib.inverse())
    plate = Pose.from_euler([2.0, 0.0, 1.22], yaw=np.pi)
    assert wall_yaw_from_lines(uv[:1], uv[1:], cam, cib, plate) is None


def test_raised_switch_camera_takes_the_wall_from_the_ceiling_line():
    # switch-high at 45 degrees: the floor is out of view, the ceiling line is in it;
    # the plate alone is 4-17 degrees off in yaw, on the ceiling line's wall < 1 degree
    cam = default_camera()
    errs, bound = [], 0
    for dist in (1.5, 1.75, 2.0, 2.25):
        img, gt = render_scene(make_scene("switch-high", 45, dist, 0, seed=8))
        cib = parse_camera_pose(gt["camera_pose"])
        res = Detector("light_switch", cam, cib).detect(img)
        truth = [o for o in gt["objects"] if o["entity"] == "light_switch"][0]
        for d in res.detections:
            if np.linalg.norm(np.subtract(d.pose_base.xyz, truth["xyz"])) < 0.3:
                errs.append(abs(_wrap_deg(d.pose_base.euler[0] - truth["rpy"][2])))
                bound += res.parent == "wall"
    assert len(errs) >= 3 and bound >= 3, (errs, bound)
    assert np.median(errs) < 1.0, errs


def _switch_high_sweep(angle, seed, repeats):
    """(range errors m of true detections, yaw errors deg, false detections, images)
    of the default Detector on switch-high views at ``angle``, every distance."""
    cam = default_camera()
    rng_err, yaw_err, false, n = [], [], 0, 0
    for dist in (1.5, 1.75, 2.0, 2.25):
        for rep in range(repeats):
            img, gt = render_scene(make_scene("switch-high", angle, dist, rep, seed=seed))
            cib = parse_camera_pose(gt["camera_pose"])
            res = Detector("light_switch", cam, cib).detect(img)
            truth = [o for o in gt["objects"] if o["entity"] == "light_switch"][0]
            n += 1
            errs = sorted(((float(np.linalg.norm(np.subtract(d.pose_base.xyz, truth["xyz"]))),
                            d) for d in res.detections if d.entity == "light_switch"),
                          key=lambda t: t[0])
            for k, (e, d) in enumerate(errs):
                if e < 0.3 and k == 0:        # one per image; a second one is false
                    rng_err.append(e)
                    yaw_err.append(abs(_wrap_deg(d.pose_base.euler[0] - truth["rpy"][2])))
                else:
                    false += 1
    return rng_err, yaw_err, false, n


@pytest.mark.slow
def test_raised_switch_square_on_and_oblique_is_found_without_false_ones():
    # the floor out of view: at 45 degrees fits turned onto one side of the plate (a
    # sliver, 80-125 degrees off) and at 0 degrees a sliver beside a square-on plate
    # were false or wrong; the wall lines of any yaw, the rejected fits' votes and a
    # square-on wall find the plate, and re-ranging puts it within centimetres
    for angle in (0, 45):
        rng_err, yaw_err, false, n = _switch_high_sweep(angle, seed=41, repeats=2)
        assert len(rng_err) >= n - 1 and false == 0, (angle, rng_err, false)
        assert max(rng_err) < 0.2, (angle, rng_err)
        if angle == 45:          # on the ceiling line's wall: none turned
            assert max(yaw_err) < 3.0 and np.median(rng_err) < 0.06, (yaw_err, rng_err)


def test_raised_switch_edge_on_reports_no_false_switch():
    # at 85 degrees with no wall in view a fit's range rests on the held height alone
    # (1 m of range per 5 cm of height): such fits were 1.1-1.7 m off; none is reported
    _, _, false, _ = _switch_high_sweep(85, seed=41, repeats=2)
    assert false == 0


def test_draw_a_wall_with_no_foot_in_view(tmp_path, capsys):
    # `bpcsp detect --draw` on a raised view whose wall comes from the ceiling line (no
    # floor line to draw) writes the picture instead of failing on the missing line
    import cv2
    from bpcsp.cli import main
    from bpcsp.io import write_camera_info

    img, gt = render_scene(make_scene("switch-high", 45, 1.75, 1, seed=8))
    cv2.imwrite(str(tmp_path / "f.png"), img)
    write_camera_info(default_camera(), tmp_path / "cam.yaml")
    p = gt["camera_pose"]
    pose = " ".join(map(str, list(p["xyz"]) + list(p["quat_xyzw"])))
    code = main(["detect", str(tmp_path / "f.png"), "--camera", str(tmp_path / "cam.yaml"),
                 "--camera-pose", pose, "--target", "light_switch", "--json",
                 "--draw", str(tmp_path / "out.png")])
    out = capsys.readouterr().out
    assert code == 0
    import json
    rec = json.loads(out)
    assert any(d["entity"] == "wall" for d in rec["detections"])
    assert cv2.imread(str(tmp_path / "out.png")) is not None
