"""The socket-pitch test's template cache (bpcsp.detectors._pitch_templates): the cached
templates are the arrays built in place, socket_pitch's answers are the same with a cold
and a warm cache on rendered covers and data jacks at several distances (several kernel
widths), and a change of any input builds new templates."""

from __future__ import annotations

import numpy as np
import pytest

from _plates import swapped
from bpcsp.detectors import _pitch_templates as pt
from bpcsp.detectors import get_target
from bpcsp.detectors._socket_pitch import socket_pitch
from bpcsp.geometry import Pose
from bpcsp.io import parse_camera_pose
from bpcsp.synth import default_camera, make_scene, render_scene

CAM = default_camera()
MODEL = get_target("outlet").model


def _inputs(k=2, scales=(0.7, 0.9, 1.0, 1.1)):
    z = np.arange(-0.04, 0.04 + 1e-9, 0.0005)
    shifts = np.arange(-0.012, 0.012 + 1e-9, 0.001)
    kern = np.exp(-0.5 * (np.arange(-3 * k, 3 * k + 1) / k) ** 2)
    kern /= kern.sum()
    return (z, shifts, np.asarray(scales, float), np.array([-0.019, 0.019]),
            np.array([0.009, 0.009]), kern, np.abs(z) <= 0.04 / 1.45)


def test_cached_equals_built():
    pt._CACHE.clear()
    args = _inputs()
    a, aa = pt.centred_templates(*args)
    a2, aa2 = pt._build(*args)
    np.testing.assert_array_equal(a, a2)
    np.testing.assert_array_equal(aa, aa2)
    assert not a.flags.writeable and not aa.flags.writeable
    # a warm call returns the same arrays; any other input new ones
    assert pt.centred_templates(*args)[0] is a
    assert pt.centred_templates(*_inputs(k=3))[0] is not a
    assert pt.centred_templates(*_inputs(scales=(0.7, 0.9, 1.0, 1.15)))[0] is not a
    assert a.shape == (4 * len(args[1]), int(args[6].sum()))
    # each row a centred template: zero mean, not all zero where an opening lies
    np.testing.assert_allclose(a.mean(1), 0.0, atol=1e-12)
    assert np.all(aa > 0)


def test_cache_is_bounded():
    pt._CACHE.clear()
    for k in range(1, pt._CACHE_SIZE + 10):
        pt.centred_templates(*_inputs(k=k))
    assert len(pt._CACHE) == pt._CACHE_SIZE


def _pose(rec):
    return Pose(rec["xyz"], rec["quat_xyzw"])


@pytest.mark.parametrize("distance", [1.5, 2.0, 2.25])
def test_socket_pitch_same_cold_and_warm(distance):
    out = []
    for case in ("cover", "jack"):
        if case == "jack":
            img, gt = render_scene(swapped("data_jack", 0, 1, "room", distance))
            pose = _pose(gt["objects"][0])
        else:
            img, gt = render_scene(make_scene("room", 45, distance, 0, seed=2))
            pose = _pose([o for o in gt["objects"] if o["entity"] == "outlet"][0])
        cib = parse_camera_pose(gt["camera_pose"])
        pt._CACHE.clear()
        cold = socket_pitch(img, MODEL, CAM, cib, pose)
        warm = socket_pitch(img, MODEL, CAM, cib, pose)
        assert cold is not None
        assert len(pt._CACHE) >= 1
        assert cold == warm            # every value the same float
        out.append(cold)
    # the cover's openings at about the model's scale, the jack's smaller
    assert out[0][0] > out[1][0]
