"""Cameras other than the protocol's: another resolution and field of view, and strong
radial distortion (the pipeline projects through the camera model everywhere; the exact
Jacobian falls back to differences under distortion).  Ground truth from the renderer."""

from __future__ import annotations

import numpy as np
import pytest

from bpcsp.geometry import Camera
from bpcsp.detectors import Detector
from bpcsp.io import parse_camera_pose
from bpcsp.search import search
from bpcsp.synth import make_scene, render_scene


def _cameras():
    wide = Camera.from_fov(640, 480, 75.0)
    return {
        "800x600, 50 deg": Camera.from_fov(800, 600, 50.0),
        "640x480, 75 deg, k1=-0.25": Camera(K=wide.K, width=640, height=480,
                                            dist=np.array([-0.25, 0.08, 0.0, 0.0, 0.0])),
    }


@pytest.mark.parametrize("name", list(_cameras()))
@pytest.mark.parametrize("angle", [0, 45])
def test_outlet_found_with_other_cameras(name, angle):
    cam = _cameras()[name]
    img, gt = render_scene(make_scene("decoy", angle, 1.75, 0, seed=3, camera=cam))
    cib = parse_camera_pose(gt["camera_pose"])
    truth = np.array(next(o["xyz"] for o in gt["objects"] if o["entity"] == "outlet"))
    # unbound priming: found, within the range bias of a ~30 px plate
    flat = Detector("outlet", cam, cib).detect(img).detections
    assert len(flat) == 1
    assert np.linalg.norm(flat[0].pose_base.xyz - truth) < 0.06
    # wall first: the baseboard line pins the range
    res = search(img, cam, cib)
    assert res.wall
    found = res.results["outlet"].detections
    assert len(found) == 1
    assert np.linalg.norm(found[0].pose_base.xyz - truth) < 0.01
