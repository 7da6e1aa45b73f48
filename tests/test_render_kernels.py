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
    """Linear radiance, the primitive image and the ground truth (the scene built with
    the same path: its visibility checks cast rays too)."""
    R.USE_KERNELS = flag
    kw = {} if camera is None else dict(camera=camera)
    scene = make_scene(scenario, angle, distance, 0, seed=seed, **kw)
    rad, pid = R.render_linear(scene)
    return rad, pid, json.dumps(R.ground_truth(scene, pid), sort_keys=True, default=str)


# a room (furniture: many casters, chairs' thin legs, tiles), a taped cover (the tape's
# strip reaches past its own box) and the wide distorting lens at a grazing view
@pytest.mark.parametrize("scenario, angle, distance, seed, lens", [
    ("room-furniture", 45, 1.5, 3, None),
    ("occlusion", 0, 1.25, 7, None),
    ("challenge", 85, 2.25, 2, "wide"),
])
def test_compiled_render_equals_numpy(numpy_path, scenario, angle, distance, seed, lens):
    cam = lens_camera(lens) if lens else None
    rad_k, pid_k, gt_k = _render(True, scenario, angle, distance, seed, cam)
    rad_n, pid_n, gt_n = _render(False, scenario, angle, distance, seed, cam)
    assert rad_k.shape == rad_n.shape
    assert np.array_equal(rad_k, rad_n), int(np.any(rad_k != rad_n, axis=2).sum())
    assert np.array_equal(pid_k, pid_n)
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


def test_rays_parallel_to_a_boxs_faces_hit_as_numpy_does(numpy_path):
    """Axis-aligned boxes and rays with exact zero components: den = 0 on four faces
    (numpy's num / 0 is +-inf or NaN and changes nothing; the kernel must not divide)."""
    from bpcsp.synth._scene import _box

    box = _box("cube", [-0.5, -0.5, -0.5], [0.5, 0.5, 0.5], [0.5, 0.5, 0.5])
    O = np.array([-3.0, 0.0, 0.0])
    DT = np.array([[1.0, 1.0, 1.0, 0.0, 1.0], [0.0, 0.2, 0.0, 1.0, 0.0],
                   [0.0, 0.0, 0.6, 0.0, 0.0]])
    OT = np.array([[-3.0, -3.0, -3.0, 0.0, -3.0], [0.0, 0.0, 0.0, -3.0, 0.7],
                   [0.0, 0.0, 0.0, 0.0, 0.0]])
    for seg in (False, True):
        for origin in (O, OT):
            R.USE_KERNELS = False
            t0, f0 = R._poly_hit(box, origin, DT, seg)
            R.USE_KERNELS = True
            t1, f1 = R._poly_hit(box, origin, DT, seg)
            assert np.array_equal(t0, t1)
            assert np.array_equal(f0[np.isfinite(t0)], f1[np.isfinite(t0)])
    assert R._poly_hit(box, O, DT)[0][0] == 2.5


def test_shadows_equal_numpy_for_points_above_and_casters_reaching_above_the_light(
        numpy_path):
    """The shadow grid's edge cases against the numpy path: lights among and between the
    casters' heights (points above the light, casters reaching above it), 0-5 casters."""
    from bpcsp.synth._scene import _box

    rng = np.random.default_rng(11)
    for n in (0, 1, 2, 5):
        prims = []
        for j in range(n):
            lo = rng.uniform(-1, 1, 3)
            prims.append(_box(f"b{j}", lo, lo + rng.uniform(0.1, 0.6, 3), [0.5] * 3))
        geo = R._Geometry(prims) if n <= 3 else R._RoomGeometry(prims)
        PT = rng.uniform(-1.5, 1.5, (3, 3000))
        for L in (np.array([0.1, 0.2, 0.3]), np.array([0.0, 0.0, 2.5]),
                  np.array([0.3, -0.2, -1.2])):
            dist = np.linalg.norm(PT - L[:, None], axis=0)
            ref = geo.occluded(PT, L, dist) if n else np.zeros(PT.shape[1], bool)
            got = R._compiled_occluded(geo, PT, L)
            assert np.array_equal(ref, got)
            if n == 5:
                assert ref.any() and not ref.all()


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
