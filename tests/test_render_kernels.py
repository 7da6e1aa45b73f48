"""The synthesizer's compiled ray casting (bpcsp/synth/_render_kernels.py) renders
exactly what its numpy reference renders: the same images byte for byte and the same
ground truth, scene builder included (its visibility checks cast rays too)."""

import json

import numpy as np
import pytest

from bpcsp.synth import _render as R
from bpcsp.synth import _render_kernels as K
from bpcsp.synth._scene import Polyhedron, lens_camera, make_scene


@pytest.fixture
def numpy_path():
    yield
    R.USE_KERNELS = True


def _render(flag, scenario, angle, distance, seed, camera=None):
    R.USE_KERNELS = flag
    kw = {} if camera is None else dict(camera=camera)
    img, gt = R.render_scene(make_scene(scenario, angle, distance, 0, seed=seed, **kw))
    return img, json.dumps(gt, sort_keys=True, default=str)


# a room (furniture: many casters, chairs' thin legs, tiles), a taped cover (the tape's
# strip reaches past its own box) and the wide distorting lens at a grazing view
@pytest.mark.parametrize("scenario, angle, distance, seed, lens", [
    ("room-furniture", 45, 1.5, 3, None),
    ("occlusion", 0, 1.25, 7, None),
    ("challenge", 85, 2.25, 2, "wide"),
])
def test_compiled_render_equals_numpy(numpy_path, scenario, angle, distance, seed, lens):
    cam = lens_camera(lens) if lens else None
    img_k, gt_k = _render(True, scenario, angle, distance, seed, cam)
    img_n, gt_n = _render(False, scenario, angle, distance, seed, cam)
    assert img_k.shape == img_n.shape
    assert np.array_equal(img_k, img_n), int(np.any(img_k != img_n, axis=2).sum())
    assert gt_k == gt_n


def _random_box(rng):
    from bpcsp.geometry import Pose
    from scipy.spatial.transform import Rotation

    half = rng.uniform(0.05, 0.5, 3)
    local = Pose(rng.uniform(-1, 1, 3), Rotation.from_rotvec(rng.normal(size=3)).as_quat())
    planes = np.array([[1, 0, 0, half[0]], [-1, 0, 0, half[0]], [0, 1, 0, half[1]],
                       [0, -1, 0, half[1]], [0, 0, 1, half[2]], [0, 0, -1, half[2]]])
    # the box the primitive declares is smaller than its planes along y (a strip's)
    return Polyhedron.from_local("box", "uniform", planes, local, -half * [1, 0.5, 1],
                                 half * [1, 0.5, 1], [0.5, 0.5, 0.5])


def test_poly_hits_equal_numpy_and_bounds_hold_every_vertex(numpy_path):
    rng = np.random.default_rng(5)
    for _ in range(20):
        prim = _random_box(rng)
        O = rng.uniform(-3, 3, 3)
        # rays aimed near the box (half of them hit), some with exact zero components
        DT = prim.center[:, None] + rng.normal(scale=0.4, size=(3, 400)) - O[:, None]
        DT[1:, :40] = 0.0
        OT = prim.center[:, None] + rng.uniform(-3, 3, (3, 400))
        for seg in (False, True):
            R.USE_KERNELS = False
            ref = (R._poly_hit(prim, O, DT, seg), R._poly_hit(prim, OT, DT, seg))
            R.USE_KERNELS = True
            got = (R._poly_hit(prim, O, DT, seg), R._poly_hit(prim, OT, DT, seg))
            for (t0, f0), (t1, f1) in zip(ref, got):
                assert np.array_equal(t0, t1)
                hit = np.isfinite(t0)
                assert np.array_equal(f0[hit], f1[hit])
        # every hit point lies inside the bounds the kernels' box tests use
        lo, hi = R._bounds(prim)
        t, _ = R._poly_hit(prim, O, DT)
        hit = np.isfinite(t)
        assert hit.any()
        X = O[:, None] + t[hit] * DT[:, hit]
        assert np.all((X >= lo[:, None]) & (X <= hi[:, None]))


def test_tile_lists_hold_every_primitive_of_a_tile_in_order():
    boxes = np.array([[0.0, 20.0, 0.0, 5.0], [np.nan] * 4, [33.0, 40.0, 17.0, 40.0],
                      [-9.0, -1.0, 100.0, 200.0]])
    order = np.array([2, 0, 3, 1])
    start, items = K.tile_lists(boxes, order, 3, 3, 16.0)
    lists = [list(items[start[t]:start[t + 1]]) for t in range(9)]
    assert lists[0] == [2, 0]             # box 0 (order 2) and the one everywhere (0)
    assert lists[1] == [2, 0]             # box 0 reaches tile x = 1
    assert lists[5] == [0, 3]             # box 2 spans tiles y = 1, 2 at x = 2
    assert lists[6] == [0, 1]             # box 3, left of the image, clamps to x = 0
    assert lists[8] == [0, 3]             # box 2 at tiles x, y = 2
    assert all(0 in lst for lst in lists)
