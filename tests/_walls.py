"""Shared helpers of the wall detector's rendered sweeps (test_wall_order,
test_wall_crossing): rendered scenes and their wall rates against ground truth."""

from __future__ import annotations

import numpy as np

from bpcsp.detectors import detect_wall
from bpcsp.evaluate._wall_measure import boundary_in_view, wall_errors
from bpcsp.geometry import Pose
from bpcsp.io import parse_camera_pose
from bpcsp.synth import default_camera, make_scene, render_scene

CAM = default_camera()


def sweep(scenario, angles, distances, seeds):
    """Rendered (image, ground truth) of repeat 0 at every angle, distance and seed."""
    return [render_scene(make_scene(scenario, a, d, 0, seed=s))
            for a in angles for d in distances for s in seeds]


def wall_rates(data, params):
    """(images with the foot in view, walls within 2 cm / 1 degree, wrong walls,
    images without a wall that got one, results)."""
    n = ok = wrong = false = 0
    results = []
    for img, gt in data:
        cam = parse_camera_pose(gt["camera_pose"])
        r = detect_wall(img, CAM, cam, params=params)
        results.append(r)
        if "wall" not in gt:
            false += bool(r)
            continue
        if not boundary_in_view(gt):
            continue
        n += 1
        if r:
            a, d = wall_errors(r.pose, Pose(gt["wall"]["xyz"], gt["wall"]["quat_xyzw"]), cam)
            good = np.degrees(a) <= 1.0 and d <= 0.02
            ok += good
            wrong += not good
    return n, ok, wrong, false, results
