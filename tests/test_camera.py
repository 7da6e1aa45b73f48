"""Camera: construction, projection (single and batch), visibility, rays, solve_pnp."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from bpcsp.errors import InputError
from bpcsp.geometry import Camera, PnPResult, Pose, PoseArray
from bpcsp.model import ObjectModel

K_TEST = np.array([[600.0, 0.0, 320.5], [0.0, 610.0, 240.25], [0.0, 0.0, 1.0]])
#: strong barrel distortion (plumb_bob k1, k2, p1, p2, k3)
DIST_TEST = np.array([-0.25, 0.08, 0.001, -0.0015, -0.01])

#: model frame (X out of the wall, Y right, Z up) -> optical frame (X right, Y down,
#: Z forward) for a plate facing the camera: model X -> -Z, Y -> +X, Z -> -Y
FACING = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, -1.0], [-1.0, 0.0, 0.0]])


def facing_pose(xyz, yaw=0.0, pitch=0.0, roll=0.0) -> Pose:
    """A model pose in camera_optical_frame: facing the camera, then tilted in model axes."""
    tilt = Pose.from_euler(yaw=yaw, pitch=pitch, roll=roll).matrix[:3, :3]
    m = np.eye(4)
    m[:3, :3] = FACING @ tilt
    m[:3, 3] = xyz
    return Pose.from_matrix(m)


@pytest.fixture
def camera() -> Camera:
    return Camera(K_TEST, 640, 480)


@pytest.fixture
def distorted_camera() -> Camera:
    return Camera(K_TEST, 640, 480, dist=DIST_TEST, name="distorted")


@pytest.fixture(scope="module")
def outlet():
    return ObjectModel.load("outlet_cover")


# ---------------------------------------------------------------------------------------
# construction
# ---------------------------------------------------------------------------------------

def test_construct_from_k(camera):
    np.testing.assert_array_equal(camera.K, K_TEST)
    assert (camera.fx, camera.fy) == (600.0, 610.0)
    assert (camera.width, camera.height) == (640, 480)
    np.testing.assert_array_equal(camera.dist, np.zeros(5))
    assert not camera.has_distortion
    np.testing.assert_array_equal(camera.rectification, np.eye(3))
    np.testing.assert_array_equal(camera.projection, np.hstack([K_TEST, np.zeros((3, 1))]))
    assert camera.name == "camera" and camera.distortion_model == "plumb_bob"
    with pytest.raises(ValueError, match="read-only"):
        camera.K[0, 0] = 1.0


def test_empty_dist_means_no_distortion():
    cam = Camera(K_TEST, 640, 480, dist=[])
    np.testing.assert_array_equal(cam.dist, np.zeros(5))


def test_from_fov():
    cam = Camera.from_fov(640, 480, 90.0)
    assert cam.fx == pytest.approx(320.0) and cam.fy == pytest.approx(320.0)
    # the edge of a 90 deg field of view lands half a pixel outside the first/last pixel
    uv = cam.project_points([[1.0, 0.0, 1.0], [-1.0, 0.0, 1.0]])
    np.testing.assert_allclose(uv[:, 0], [639.5, -0.5])
    np.testing.assert_allclose(uv[:, 1], 239.5)


def _k(**changes):
    k = K_TEST.copy()
    for (i, j), v in changes.get("set", {}).items():
        k[i, j] = v
    return k


@pytest.mark.parametrize("kwargs, match", [
    (dict(K=np.eye(3)[:2]), r"camera_matrix: expected a 3x3 matrix, got shape \(2, 3\)"),
    (dict(K=np.eye(4)), r"camera_matrix: expected shape \(\.\.\., 3\)"),
    (dict(K=_k(set={(0, 0): 0.0})), r"camera_matrix: focal lengths must be positive, got fx=0"),
    (dict(K=_k(set={(1, 1): -5.0})), r"camera_matrix: focal lengths must be positive.*fy=-5"),
    (dict(K=_k(set={(2, 2): 2.0})), r"camera_matrix: expected the last row \[0, 0, 1\]"),
    (dict(K=_k(set={(1, 0): 1.0})), r"camera_matrix: expected the last row .*no lower"),
    (dict(K=_k(set={(0, 2): np.nan})), r"camera_matrix: contains NaN"),
    (dict(width=0), r"image_width: expected a positive integer, got 0"),
    (dict(height=480.0), r"image_height: expected a positive integer, got 480.0"),
    (dict(width=True), r"image_width: expected a positive integer, got True"),
    (dict(dist=np.zeros(6)), r"distortion_coefficients: expected 4, 5, 8, 12 or 14 "
                             r"coefficients, got 6"),
    (dict(dist=[0, 0, np.inf, 0, 0]), r"distortion_coefficients: contains NaN or infinity"),
    (dict(rectification=np.eye(2)), r"rectification_matrix: expected shape"),
    (dict(rectification=np.eye(3)[:2]), r"rectification_matrix: expected a 3x3 matrix"),
    (dict(projection=np.eye(3)), r"projection_matrix: expected shape \(\.\.\., 4\)"),
    (dict(projection=np.zeros((2, 4))), r"projection_matrix: expected a 3x4 matrix"),
])
def test_camera_bad_input(kwargs, match):
    args = dict(K=K_TEST, width=640, height=480) | kwargs
    with pytest.raises(InputError, match=match):
        Camera(**args)


# ---------------------------------------------------------------------------------------
# projection
# ---------------------------------------------------------------------------------------

def test_project_points_hand_computed(camera):
    uv = camera.project_points([0.1, -0.2, 2.0])
    np.testing.assert_allclose(uv, [600 * 0.05 + 320.5, 610 * -0.1 + 240.25])
    assert camera.project_points(np.zeros((2, 4, 3)) + [0, 0, 1]).shape == (2, 4, 2)


def test_project_with_skew():
    k = K_TEST.copy()
    k[0, 1] = 3.0
    cam = Camera(k, 640, 480)
    np.testing.assert_allclose(cam.project_points([0.1, -0.2, 2.0]),
                               [600 * 0.05 + 3 * -0.1 + 320.5, 610 * -0.1 + 240.25])


def test_undistorted_projection_matches_opencv(camera):
    import cv2

    rng = np.random.default_rng(3)
    p = np.c_[rng.uniform(-1, 1, (20, 2)), rng.uniform(0.5, 3, 20)]
    uv_cv, _ = cv2.projectPoints(p, np.zeros(3), np.zeros(3), camera.K, np.zeros(5))
    np.testing.assert_allclose(camera.project_points(p), uv_cv.reshape(-1, 2), atol=1e-9)


def test_points_behind_camera_are_nan(camera, distorted_camera):
    pts = np.array([[0, 0, 1.0], [0, 0, -1.0], [0.1, 0.1, 0.0], [0, 0, 1e-4], [0, 0, 2e-3]])
    for cam in (camera, distorted_camera):
        uv = cam.project_points(pts)
        assert np.isnan(uv[[1, 2, 3]]).all()
        assert np.isfinite(uv[[0, 4]]).all()
        assert np.isnan(cam.project_points(-np.ones((3, 3)))).all()


def test_project_pose_and_batch_equals_per_pose(camera, outlet):
    rng = np.random.default_rng(11)
    plist = [facing_pose(rng.uniform([-0.3, -0.2, 0.8], [0.3, 0.2, 2.0]),
                         *rng.uniform(-0.5, 0.5, 3)) for _ in range(7)]
    batch = PoseArray.from_poses(plist)
    uv = camera.project(outlet.points, batch)
    assert uv.shape == (7, 4, 2)
    for i, p in enumerate(plist):
        single = camera.project(outlet.points, p)
        assert single.shape == (4, 2)
        np.testing.assert_allclose(uv[i], single, atol=1e-9)
        np.testing.assert_allclose(single, camera.project_points(p.apply(outlet.points)))


def test_project_batch_with_a_pose_behind(camera, outlet):
    batch = PoseArray.from_poses([facing_pose([0, 0, 1]), facing_pose([0, 0, -1])])
    uv = camera.project(outlet.points, batch)
    assert np.isfinite(uv[0]).all()
    assert np.isnan(uv[1]).all()


def test_projected_outlet_orientation(camera, outlet):
    """Facing the camera, top_left is up-left in the image (model -Y, +Z)."""
    pose = facing_pose([0, 0, 1])
    uv = camera.project(outlet.points, pose)
    names = outlet.point_names
    tl, br = uv[names.index("top_left")], uv[names.index("bottom_right")]
    assert tl[0] < br[0] and tl[1] < br[1]
    depth = pose.apply(outlet.points)[:, 2]
    np.testing.assert_allclose(depth, depth[0])  # the plate is parallel to the image
    width_px = 600 * 0.0762 / depth[0]
    height_px = 610 * 0.12065 / depth[0]
    np.testing.assert_allclose(br - tl, [width_px, height_px], rtol=1e-12)


def test_visible(camera):
    pts = np.array([
        [0, 0, 1],           # centre
        [0, 0, -1],          # behind
        [10, 0, 1],          # far right
        [0, -10, 1],         # far up
        [(-320.5) / 600, (-240.25) / 610, 1.0],  # exactly pixel (0, 0)
        [(639 - 320.5) / 600, (479 - 240.25) / 610, 1.0],  # exactly the last pixel
        [(639.5 - 320.5) / 600, 0, 1.0],  # half a pixel past the right edge
    ])
    np.testing.assert_array_equal(camera.visible(pts),
                                  [True, False, False, False, True, True, False])
    np.testing.assert_array_equal(camera.visible(pts, margin_px=1.0),
                                  [True, False, False, False, True, True, True])
    assert camera.visible(pts.reshape(7, 1, 3)).shape == (7, 1)


# ---------------------------------------------------------------------------------------
# rays
# ---------------------------------------------------------------------------------------

def _scene_points(rng, n=200):
    # spread over (slightly beyond) the whole image
    z = rng.uniform(0.3, 5.0, n)
    return np.c_[rng.uniform(-0.58, 0.58, n) * z, rng.uniform(-0.42, 0.42, n) * z, z]


@pytest.mark.parametrize("which", ["camera", "distorted_camera"])
def test_rays_invert_project(which, request):
    cam = request.getfixturevalue(which)
    rng = np.random.default_rng(5)
    p = _scene_points(rng)
    uv = cam.project_points(p)
    rays = cam.rays(uv)
    np.testing.assert_allclose(np.linalg.norm(rays, axis=-1), 1.0, atol=1e-12)
    np.testing.assert_allclose(rays, p / np.linalg.norm(p, axis=1, keepdims=True), atol=1e-9)
    # and project(rays(uv)) == uv
    np.testing.assert_allclose(cam.project_points(rays), uv, atol=1e-6)
    # arbitrary leading shapes
    assert cam.rays(uv.reshape(4, 50, 2)).shape == (4, 50, 3)


def test_rays_with_skew():
    k = K_TEST.copy()
    k[0, 1] = 2.5
    cam = Camera(k, 640, 480)
    uv = np.random.default_rng(8).uniform(0, 640, (30, 2))
    np.testing.assert_allclose(cam.project_points(cam.rays(uv)), uv, atol=1e-9)


def test_principal_point_ray(camera):
    np.testing.assert_allclose(camera.rays([320.5, 240.25]), [0, 0, 1], atol=1e-15)


@pytest.mark.parametrize("pixels, match", [
    ([1.0, 2.0, 3.0], r"pixels: expected shape \(\.\.\., 2\)"),
    ([[np.nan, 0.0]], r"pixels: contains NaN"),
])
def test_rays_bad_input(camera, pixels, match):
    with pytest.raises(InputError, match=match):
        camera.rays(pixels)


@given(st.floats(-0.6, 0.6), st.floats(-0.45, 0.45), st.floats(0.2, 20.0))
def test_rays_project_property(x, y, z):
    cam = Camera(K_TEST, 640, 480, dist=DIST_TEST)
    p = np.array([x * z, y * z, z])
    ray = cam.rays(cam.project_points(p))
    np.testing.assert_allclose(ray, p / np.linalg.norm(p), atol=1e-9)


# ---------------------------------------------------------------------------------------
# solve_pnp
# ---------------------------------------------------------------------------------------

PNP_POSES = [
    dict(xyz=[0.0, 0.0, 1.0], yaw=0.02, pitch=-0.01),
    dict(xyz=[0.1, -0.05, 0.8], yaw=0.3, pitch=-0.2, roll=0.1),
    dict(xyz=[-0.2, 0.1, 1.5], yaw=-0.5, pitch=0.25, roll=-0.3),
    dict(xyz=[0.05, 0.15, 0.6], yaw=0.6, pitch=0.4, roll=1.0),
]


@pytest.mark.parametrize("method", ["iterative", "ippe", "sqpnp"])
@pytest.mark.parametrize("pose_kw", PNP_POSES)
@pytest.mark.parametrize("which", ["camera", "distorted_camera"])
def test_solve_pnp_recovers_pose(outlet, request, which, method, pose_kw):
    cam = request.getfixturevalue(which)
    truth = facing_pose(**pose_kw)
    uv = cam.project(outlet.points, truth)
    assert np.isfinite(uv).all()
    result = cam.solve_pnp(outlet.points, uv, method=method)
    assert isinstance(result, PnPResult)
    assert result, result.message
    assert result.message == ""
    assert result.pose.distance_to(truth) < 1e-6
    assert result.pose.angle_to(truth) < 1e-6
    assert result.reprojection_error_px < 1e-4  # pixels


@pytest.mark.parametrize("method", ["iterative", "ippe", "sqpnp", "epnp"])
@pytest.mark.parametrize("x0", [0.0, -0.006])
def test_solve_pnp_fronto_parallel(camera, method, x0):
    """A plate exactly facing the camera: the pose, or a falsy result, never garbage.

    ``x0`` puts the plate's plane at or behind the model origin."""
    w, h = 0.0762, 0.12065
    points = np.array([[x0, -w / 2, h / 2], [x0, w / 2, h / 2], [x0, w / 2, -h / 2],
                       [x0, -w / 2, -h / 2]])
    truth = facing_pose([0.0, 0.0, 1.0])
    result = camera.solve_pnp(points, camera.project(points, truth), method=method)
    if method in ("iterative", "sqpnp") or x0 == 0.0:
        assert result, result.message
    if result:
        assert result.pose.distance_to(truth) < 1e-6 and result.pose.angle_to(truth) < 1e-6
    else:  # OpenCV 5's IPPE returns NaN here for a plane off the model origin
        assert result.pose is None and result.message == "solvePnP returned a non-finite pose"


def test_solve_pnp_with_guess(camera, outlet):
    truth = facing_pose([0.1, 0.0, 1.2], yaw=0.4, pitch=0.1)
    uv = camera.project(outlet.points, truth)
    guess = truth @ Pose.from_euler([0.01, -0.01, 0.02], yaw=0.05, roll=-0.03)
    result = camera.solve_pnp(outlet.points, uv, guess=guess)
    assert result
    assert result.pose.distance_to(truth) < 1e-6 and result.pose.angle_to(truth) < 1e-6


def test_solve_pnp_reprojection_error_reflects_noise(camera, outlet):
    rng = np.random.default_rng(2)
    truth = facing_pose([0.0, 0.05, 1.0], yaw=0.2)
    uv = camera.project(outlet.points, truth) + rng.normal(scale=1.0, size=(4, 2))
    result = camera.solve_pnp(outlet.points, uv, method="ippe")
    assert result
    assert 0.0 < result.reprojection_error_px < 3.0
    expected = np.sqrt(np.mean(np.sum((camera.project(outlet.points, result.pose) - uv) ** 2,
                                      -1)))
    assert result.reprojection_error_px == pytest.approx(expected)


def test_solve_pnp_too_few_points_is_falsy(camera, outlet):
    uv = camera.project(outlet.points, facing_pose([0, 0, 1]))
    result = camera.solve_pnp(outlet.points[:3], uv[:3])
    assert not result
    assert result.pose is None
    assert result.reprojection_error_px == np.inf
    assert "need at least 4 correspondences, got 3" in result.message


@pytest.mark.parametrize("obj_slice, img, method, match", [
    (slice(None), np.zeros((3, 2)), "iterative", r"image_points: 4 object points but 3 image"),
    (slice(None), np.zeros((4, 2)), "ransac", r"method: unknown method 'ransac'; expected one"),
    (slice(None), np.full((4, 2), np.nan), "iterative", r"image_points: contains NaN"),
    (slice(None), np.zeros((4, 3)), "iterative", r"image_points: expected shape \(\.\.\., 2\)"),
])
def test_solve_pnp_bad_input(camera, outlet, obj_slice, img, method, match):
    with pytest.raises(InputError, match=match):
        camera.solve_pnp(outlet.points[obj_slice], img, method=method)


def test_solve_pnp_bad_object_points(camera):
    with pytest.raises(InputError, match=r"object_points: expected shape \(\.\.\., 3\)"):
        camera.solve_pnp(np.zeros((4, 2)), np.zeros((4, 2)))
