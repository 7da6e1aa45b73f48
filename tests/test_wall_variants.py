"""Walls without a baseboard seen nearly edge-on (issue 13 items 2 and 4): the
baseboard's top edge is evidence, not a requirement, and a "top" found in a bare
wall's shading ramp must not move the plane behind its foot.

Seen at 85° a plane error of e puts the outlet e / tan(5°) ~ 11 e along the wall, so
the plane must be within a few millimetres, not the 2 cm of the wall measure.  Seeded
rendered sweeps (seeds 301, 302; not the tuning sets 5 and 21) with success bars.
"""

from __future__ import annotations

import numpy as np
import pytest

from bpcsp.detectors import WallParams, detect_wall
from bpcsp.detectors import _wall_top, _wall_view
from bpcsp.evaluate._wall_measure import wall_errors
from bpcsp.geometry import Pose
from bpcsp.io import parse_camera_pose

from _walls import CAM, sweep

DISTANCES = (1.5, 1.75, 2.0, 2.25)
SEEDS = (301, 302)


def _plane_errors(data, params=None):
    """[(baseboard height of the truth, reason or None, yaw error deg, plane error m)]."""
    out = []
    for img, gt in data:
        cam = parse_camera_pose(gt["camera_pose"])
        r = detect_wall(img, CAM, cam, params=params)
        bb = [w for w in gt["walls"] if w["name"] == "main"][0]["floor_line"][
            "baseboard_height_m"]
        if not r:
            out.append((bb, None, np.nan, np.nan))
            continue
        a, d = wall_errors(r.pose, Pose(gt["wall"]["xyz"], gt["wall"]["quat_xyzw"]), cam)
        out.append((bb, r.reason, float(np.degrees(a)), float(d)))
    return out


@pytest.fixture(scope="module")
def nobase85():
    return sweep("wall-nobase", (85.0,), DISTANCES, SEEDS)


def test_bare_wall_edge_on_no_fake_top(nobase85):
    """A wall without a baseboard at 85°: no baseboard top is reported, and the plane is
    the foot's (within 5 mm) in at least 5 of the 8 renders (7 of 8 found, 6 within
    5 mm when written; with the prominence test off three got a "top" and 14 mm)."""
    rows = _plane_errors(nobase85)
    assert not [r for r in rows if r[1] == "boundary + baseboard"], rows
    good = [r for r in rows if r[1] is not None and r[3] <= 0.005 and r[2] <= 1.0]
    assert len(good) >= 5, rows


def test_prominence_off_restores_the_fake_top(nobase85):
    """The same renders with ``min_top_prominence=0``: the vote alone finds a "top" on
    at least one of them (three when written) -- the sweep does exercise the test."""
    rows = _plane_errors(nobase85, WallParams(min_top_prominence=0.0))
    assert any(r[1] == "boundary + baseboard" for r in rows), rows


def test_real_tops_edge_on_are_kept():
    """A baseboard painted like the wall at 85°: its top still passes the prominence
    test (the face below it is flat) in at least 6 of the 8 renders."""
    data = sweep("wall-samecolour", (85.0,), DISTANCES, SEEDS)
    rows = _plane_errors(data)
    kept = [r for r in rows if r[1] == "boundary + baseboard"]
    assert len(kept) >= 6, rows


def test_face_prominence_step_vs_ramp():
    """:func:`_wall_top._face_prominence` on a drawn image: a step (a flat face below the top)
    stands out by about its contrast, a linear ramp by about nothing."""
    from bpcsp.synth import default_camera
    cam = default_camera()
    pose = Pose([0.0, 0.0, 0.5], [0.5, -0.5, 0.5, -0.5])      # level, looking along +X
    view = _wall_view._View(cam, pose)
    phi, rho, h = np.pi, 2.0, 0.1                            # a wall 2 m ahead
    s = np.linspace(-0.5, 0.5, 9)
    v_top = float(np.median(_wall_view._image_of(view, phi, rho, s, h)[0][:, 1]))
    v_bot = float(np.median(_wall_view._image_of(view, phi, rho, s, 0.0)[0][:, 1]))
    assert v_bot - v_top > 8                                   # a face wide enough
    rows = np.arange(cam.height, dtype=float)[:, None] * np.ones((1, cam.width))
    step = np.where(rows < v_top, 200.0, 120.0)
    ramp = np.clip(120.0 + 40.0 * (v_bot - rows) / (v_bot - v_top), 0, 255)
    ramp = np.where(rows < v_top - 30, ramp[int(v_top) - 30], ramp)
    out = {}
    for name, img in (("step", step), ("ramp", ramp)):
        band = _wall_view._Band(img.astype(np.uint8), 0, cam.height, 1.0)
        out[name] = _wall_top._face_prominence(view, band, phi, rho, h, 1.0, -0.5, 0.5)
        if not np.isfinite(out[name]):
            out[name] = _wall_top._face_prominence(view, band, phi, rho, h, -1.0, -0.5, 0.5)
    assert abs(out["step"]) > 10 and abs(out["ramp"]) < 0.5 * abs(out["step"]), out
