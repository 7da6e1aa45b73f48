"""The pose space's compiled walk along a bound wall's line (constraints/_walk_kernel.py)
against the Python walk it replaces: the same kept indices on monotone and non-monotone
ranges, plateaus of the arc and both stopping cases; and the sampler's poses the same
with either."""

from __future__ import annotations

import numpy as np
import pytest

from bpcsp.constraints import _pose_space as PS
from bpcsp.constraints._walk_kernel import walk_line


@pytest.mark.parametrize("seed", range(20))
def test_walk_equals_python(seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(2, 2500))
    steps = rng.exponential(0.3, n - 1) * (rng.random(n - 1) > 0.1)     # some plateaus
    arc = np.r_[0.0, np.cumsum(steps)]
    step_px = float(rng.uniform(0.5, 20.0))
    k_arcs = np.searchsorted(arc, arc + step_px, side="left")
    log_r = np.log(1.0 + np.abs(np.cumsum(rng.normal(0, 0.01, n))) + rng.uniform(0.3, 3))
    log_q = float(np.log(rng.uniform(1.01, 1.3)))
    ref = PS._walk_line(k_arcs.tolist(), log_r.tolist(), log_q)
    got = walk_line(k_arcs, log_r, log_q)
    assert got.tolist() == ref
    assert ref[0] == 0 and ref[-1] == n - 1 and len(ref) >= 2


def test_pose_space_samples_same_with_python_walk():
    """A bound wall's line sampled with the compiled walk and with the Python one."""
    from _scenes import camera_pose, thesis_camera
    from bpcsp.constraints import SceneGraph
    from bpcsp.constraints._ontology import load_ontology
    from bpcsp.geometry import Pose

    cam, cib = thesis_camera(), camera_pose()
    for x, yaw in ((1.5, np.pi), (2.5, np.pi - 0.6), (1.0, np.pi + 0.3)):
        scene = SceneGraph(load_ontology(), cam, cib)
        scene.bind("wall", Pose.from_euler([x, 0.0, 0.0], yaw))
        space = scene.pose_space("outlet")
        old = PS._WALK_COMPILED
        try:
            PS._WALK_COMPILED = True
            a = space.sample()
            PS._WALK_COMPILED = False
            b = space.sample()
        finally:
            PS._WALK_COMPILED = old
        assert len(a) > 3
        np.testing.assert_array_equal(a.xyz, b.xyz)
