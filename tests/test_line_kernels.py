"""The line sensor's compiled visible outline (detectors/_line_kernels.py) against the
numpy expressions of _line_sensing._visible_segments: the same segments, owners and
edges for poses along lines seen square on, obliquely, edge-on and partly behind the
camera."""

from __future__ import annotations

import numpy as np
import pytest

from _scenes import camera_pose, thesis_camera
from bpcsp.detectors import _line_sensing as LS
from bpcsp.model import ObjectModel


@pytest.mark.parametrize("yaw_deg", [180.0, 135.0, 95.0, 90.5, 60.0, -120.0])
@pytest.mark.parametrize("model", ["outlet_cover", "switch_plate"])
def test_visible_segments_equal_numpy(yaw_deg, model):
    cam, cib = thesis_camera(), camera_pose()
    m = ObjectModel.load(model)
    proj = LS._LineProjector(cam, cib, np.radians(yaw_deg))
    rng = np.random.default_rng(int(yaw_deg * 10) % 997)
    xyz = np.c_[rng.uniform(-0.5, 3.0, 60), rng.uniform(-2.0, 2.0, 60), np.full(60, 0.3)]
    out = []
    for ref in (True, False):
        old = LS._REFERENCE
        LS._REFERENCE = ref
        try:
            with np.errstate(all="ignore"):
                import warnings
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore", RuntimeWarning)
                    out.append(LS._visible_segments(m, proj, xyz))
        finally:
            LS._REFERENCE = old
    (r1, r2, ro, re), (k1, k2, ko, ke) = out
    assert len(k1) > 0
    for a, b in ((r1, k1), (r2, k2), (ro, ko), (re, ke)):
        assert a.dtype == b.dtype
        np.testing.assert_array_equal(a, b)
