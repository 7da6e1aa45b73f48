"""Pose and PoseArray: conventions, algebraic properties, batch == element-wise, bad input."""

import cv2
import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from bpcsp.errors import InputError
from bpcsp.geometry import Pose, PoseArray

ATOL = 1e-9

# ---------------------------------------------------------------------------------------
# strategies and helpers
# ---------------------------------------------------------------------------------------

_coord = st.floats(-5.0, 5.0, allow_nan=False, allow_infinity=False)
xyzs = st.tuples(_coord, _coord, _coord).map(np.array)
quats = (st.tuples(*[st.floats(-1.0, 1.0, allow_nan=False)] * 4)
         .map(np.array)
         .filter(lambda q: np.linalg.norm(q) > 0.1)
         .map(lambda q: q / np.linalg.norm(q)))
poses = st.builds(Pose, xyzs, quats)
pose_lists = st.lists(poses, min_size=1, max_size=6)
points = st.lists(xyzs, min_size=1, max_size=5).map(np.array)

# Euler angles away from gimbal lock (|pitch| < 85 deg) and from the +-pi wrap of yaw/roll
_MARGIN = 1e-3
yaws = st.floats(-np.pi + _MARGIN, np.pi - _MARGIN)
pitches = st.floats(-np.radians(85), np.radians(85))
rolls = st.floats(-np.pi + _MARGIN, np.pi - _MARGIN)
rvecs = st.tuples(*[st.floats(-3.0, 3.0, allow_nan=False)] * 3).map(np.array)


def rot_x(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def rot_y(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def rot_z(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def quat_to_matrix(q):
    """Hand-written (x, y, z, w) unit quaternion -> rotation matrix."""
    x, y, z, w = q
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


def wrap(a):
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


def same_rotation_quat(q1, q2, atol=1e-9):
    """Quaternions equal up to sign."""
    q1, q2 = np.asarray(q1), np.asarray(q2)
    return np.allclose(q1, q2, atol=atol) or np.allclose(q1, -q2, atol=atol)


def assert_pose_close(a: Pose, b: Pose, atol=ATOL):
    assert a.distance_to(b) <= atol, (a, b)
    assert a.angle_to(b) <= atol, (a, b)
    np.testing.assert_allclose(a.matrix, b.matrix, atol=atol)


def assert_batch_close(batch: PoseArray, singles, atol=ATOL):
    singles = list(singles)
    assert len(batch) == len(singles)
    for i, p in enumerate(singles):
        assert_pose_close(batch[i], p, atol)


# ---------------------------------------------------------------------------------------
# conventions (hand-computed)
# ---------------------------------------------------------------------------------------

def test_identity_and_defaults():
    p = Pose.identity()
    np.testing.assert_array_equal(p.matrix, np.eye(4))
    np.testing.assert_array_equal(Pose([1, 2, 3]).quat_xyzw, [0, 0, 0, 1])


@pytest.mark.parametrize("yaw, pitch, roll, point, expected", [
    (np.pi / 2, 0, 0, [1, 0, 0], [0, 1, 0]),      # yaw about +Z
    (0, np.pi / 2, 0, [1, 0, 0], [0, 0, -1]),     # pitch about +Y: X tips down
    (0, 0, np.pi / 2, [0, 1, 0], [0, 0, 1]),      # roll about +X
    (np.pi / 2, 0, np.pi / 2, [0, 0, 1], [1, 0, 0]),  # Rz(yaw) @ Rx(roll), not Rx @ Rz
])
def test_euler_convention(yaw, pitch, roll, point, expected):
    p = Pose.from_euler([0, 0, 0], yaw=yaw, pitch=pitch, roll=roll)
    np.testing.assert_allclose(p.apply(point), expected, atol=1e-12)


def test_docstring_example():
    p = Pose.from_euler([1, 0, 0], yaw=np.pi / 2)
    np.testing.assert_allclose(p.apply([1, 0, 0]), [1, 1, 0], atol=1e-12)


def test_quaternion_order_is_xyzw():
    # 90 deg about +Z: (x, y, z, w) = (0, 0, sin 45, cos 45)
    s = np.sqrt(0.5)
    p = Pose([0, 0, 0], [0, 0, s, s])
    np.testing.assert_allclose(p.euler, [np.pi / 2, 0, 0], atol=1e-12)
    np.testing.assert_allclose(p.rpy, [0, 0, np.pi / 2], atol=1e-12)


def test_near_unit_quaternion_is_normalised():
    p = Pose([0, 0, 0], [0, 0, 0, 1.0005])
    np.testing.assert_allclose(p.quat_xyzw, [0, 0, 0, 1])


def test_arrays_are_read_only_copies():
    xyz = np.array([1.0, 2.0, 3.0])
    p = Pose(xyz)
    xyz[0] = 99
    assert p.xyz[0] == 1.0
    with pytest.raises(ValueError, match="read-only"):
        p.xyz[0] = 5.0
    batch = PoseArray([[0, 0, 0]], [[0, 0, 0, 1]])
    with pytest.raises(ValueError, match="read-only"):
        batch.xyz[0, 0] = 5.0


# ---------------------------------------------------------------------------------------
# round trips
# ---------------------------------------------------------------------------------------

@given(yaws, pitches, rolls, xyzs)
def test_euler_matches_hand_written_matrix_and_round_trips(yaw, pitch, roll, xyz):
    p = Pose.from_euler(xyz, yaw=yaw, pitch=pitch, roll=roll)
    expected = rot_z(yaw) @ rot_y(pitch) @ rot_x(roll)
    np.testing.assert_allclose(p.matrix[:3, :3], expected, atol=1e-12)
    np.testing.assert_allclose(p.matrix[:3, 3], xyz, atol=0)
    # euler -> quaternion -> euler
    np.testing.assert_allclose(wrap(p.euler - [yaw, pitch, roll]), 0, atol=1e-9)
    np.testing.assert_allclose(p.rpy, p.euler[::-1])
    # matrix -> euler
    m = np.eye(4)
    m[:3, :3] = expected
    np.testing.assert_allclose(wrap(Pose.from_matrix(m).euler - [yaw, pitch, roll]), 0,
                               atol=1e-9)
    # quaternion -> matrix by the hand formula
    np.testing.assert_allclose(quat_to_matrix(p.quat_xyzw), expected, atol=1e-12)


@given(poses)
def test_quaternion_matrix_round_trip(p):
    np.testing.assert_allclose(p.matrix[:3, :3], quat_to_matrix(p.quat_xyzw), atol=1e-12)
    np.testing.assert_allclose(p.matrix[3], [0, 0, 0, 1])
    back = Pose.from_matrix(p.matrix)
    assert same_rotation_quat(back.quat_xyzw, p.quat_xyzw)
    assert_pose_close(back, p)


@given(poses)
def test_quaternion_sign_does_not_matter(p):
    neg = Pose(p.xyz, -p.quat_xyzw)
    assert neg.allclose(p)
    np.testing.assert_allclose(neg.matrix, p.matrix, atol=1e-12)


@given(poses)
def test_euler_of_random_quaternion_rebuilds_it(p):
    pitch = -np.arcsin(np.clip(p.matrix[2, 0], -1, 1))
    if abs(pitch) > np.radians(89):  # gimbal lock: scipy warns, angles not unique
        return
    yaw, pitch, roll = p.euler
    assert_pose_close(Pose.from_euler(p.xyz, yaw=yaw, pitch=pitch, roll=roll), p)


@given(rvecs, xyzs)
def test_rvec_agrees_with_cv2_rodrigues(rvec, tvec):
    p = Pose.from_rvec_tvec(rvec, tvec)
    r_cv, _ = cv2.Rodrigues(rvec.reshape(3, 1))
    np.testing.assert_allclose(p.matrix[:3, :3], r_cv, atol=1e-9)
    # matrix -> rvec through OpenCV and through Pose give the same rotation
    # (OpenCV's matrix -> rvec returns zero for angles below 1e-5 rad)
    rvec_cv, _ = cv2.Rodrigues(p.matrix[:3, :3])
    angle = p.angle_to(Pose.identity())
    assert_pose_close(Pose.from_rvec_tvec(rvec_cv, tvec), p,
                      atol=1e-7 if angle > 1e-4 else 1.1e-5)
    r_from_pose_rvec, _ = cv2.Rodrigues(p.rvec.reshape(3, 1))
    np.testing.assert_allclose(r_from_pose_rvec, p.matrix[:3, :3], atol=1e-9)
    np.testing.assert_array_equal(p.tvec, tvec)


@given(poses)
def test_from_rvec_tvec_round_trip(p):
    assert_pose_close(Pose.from_rvec_tvec(p.rvec, p.tvec), p)
    # OpenCV hands out (3, 1) column vectors
    assert_pose_close(Pose.from_rvec_tvec(p.rvec.reshape(3, 1), p.tvec.reshape(3, 1)), p)
    assert np.linalg.norm(p.rvec) <= np.pi + 1e-12


@given(poses)
def test_to_dict_round_trip(p):
    d = p.to_dict()
    assert set(d) == {"xyz", "quat_xyzw"}
    assert Pose(**d) == p


# ---------------------------------------------------------------------------------------
# algebra
# ---------------------------------------------------------------------------------------

@given(poses)
def test_compose_with_inverse_is_identity(p):
    assert_pose_close(p.compose(p.inverse()), Pose.identity())
    assert_pose_close(p.inverse().compose(p), Pose.identity())
    assert_pose_close(p.inverse().inverse(), p)
    np.testing.assert_allclose(p.inverse().matrix, np.linalg.inv(p.matrix), atol=1e-9)


@given(poses, poses, poses)
def test_compose_is_associative(a, b, c):
    assert_pose_close(a.compose(b).compose(c), a.compose(b.compose(c)))
    assert_pose_close(a @ b @ c, a.compose(b.compose(c)))


@given(poses, poses, points)
def test_apply_of_compose_is_apply_of_apply(a, b, pts):
    np.testing.assert_allclose((a @ b).apply(pts), a.apply(b.apply(pts)), atol=1e-9)
    np.testing.assert_allclose((a @ b).matrix, a.matrix @ b.matrix, atol=1e-9)
    homog = np.c_[pts, np.ones(len(pts))]
    np.testing.assert_allclose(a.apply(pts), (homog @ a.matrix.T)[:, :3], atol=1e-9)


@given(poses, points)
def test_inverse_undoes_apply(p, pts):
    np.testing.assert_allclose(p.inverse().apply(p.apply(pts)), pts, atol=1e-9)


@given(poses, poses)
def test_between(a, b):
    d = a.between(b)
    assert_pose_close(d, a.inverse() @ b)
    assert_pose_close(a @ d, b)
    assert_pose_close(a.between(a), Pose.identity())
    assert_pose_close(b.between(a), d.inverse())


@given(poses, poses)
def test_angle_and_distance(a, b):
    r_rel = a.matrix[:3, :3].T @ b.matrix[:3, :3]
    expected = np.arccos(np.clip((np.trace(r_rel) - 1) / 2, -1, 1))
    assert a.angle_to(b) == pytest.approx(expected, abs=1e-6)
    assert a.distance_to(b) == pytest.approx(np.linalg.norm(a.xyz - b.xyz))
    assert a.angle_to(b) == pytest.approx(b.angle_to(a), abs=1e-9)


def test_allclose_tolerance():
    a = Pose([0, 0, 0])
    assert a.allclose(Pose([1e-10, 0, 0]))
    assert not a.allclose(Pose([1e-6, 0, 0]))
    assert not a.allclose(Pose.from_euler(yaw=1e-6))
    assert a.allclose(Pose.from_euler(yaw=1e-6), atol=1e-5)


# ---------------------------------------------------------------------------------------
# PoseArray == element-wise Pose
# ---------------------------------------------------------------------------------------

def batch_of(pose_list):
    return PoseArray.from_poses(pose_list)


@given(pose_lists)
def test_batch_construction_and_views(plist):
    batch = batch_of(plist)
    assert len(batch) == len(plist)
    assert [b == p for b, p in zip(batch, plist)] == [True] * len(plist)
    np.testing.assert_allclose(batch.matrices, np.array([p.matrix for p in plist]), atol=1e-12)
    np.testing.assert_allclose(batch.rotation_matrices,
                               np.array([p.matrix[:3, :3] for p in plist]), atol=1e-12)
    np.testing.assert_allclose(batch.rvecs, np.array([p.rvec for p in plist]), atol=1e-12)
    np.testing.assert_array_equal(batch.tvecs, np.array([p.tvec for p in plist]))
    assert_batch_close(PoseArray.from_matrices(batch.matrices), plist)
    assert_batch_close(PoseArray.from_rvecs_tvecs(batch.rvecs, batch.tvecs), plist)
    assert_batch_close(PoseArray(batch.xyz, batch.quat_xyzw), plist)


@given(pose_lists, st.data())
def test_batch_compose(plist, data):
    others = data.draw(st.lists(poses, min_size=len(plist), max_size=len(plist)))
    single = data.draw(poses)
    a, b = batch_of(plist), batch_of(others)
    assert_batch_close(a.compose(b), [p @ q for p, q in zip(plist, others)])
    assert_batch_close(a @ b, [p @ q for p, q in zip(plist, others)])
    assert_batch_close(a.compose(single), [p @ single for p in plist])
    assert_batch_close(single.compose(a), [single @ p for p in plist])
    assert_batch_close(single @ a, [single @ p for p in plist])  # __rmatmul__


@given(pose_lists)
def test_batch_inverse(plist):
    batch = batch_of(plist)
    assert_batch_close(batch.inverse(), [p.inverse() for p in plist])
    assert_batch_close(batch.compose(batch.inverse()), [Pose.identity()] * len(plist))


@given(pose_lists, points)
def test_batch_apply(plist, pts):
    batch = batch_of(plist)
    out = batch.apply(pts)
    assert out.shape == (len(plist), len(pts), 3)
    for i, p in enumerate(plist):
        np.testing.assert_allclose(out[i], p.apply(pts), atol=1e-9)
    # (N, P, 3): each pose maps its own points
    own = np.stack([pts + i for i in range(len(plist))])
    out_own = batch.apply(own)
    for i, p in enumerate(plist):
        np.testing.assert_allclose(out_own[i], p.apply(own[i]), atol=1e-9)


@given(pose_lists, poses)
def test_batch_angles_to(plist, other):
    batch = batch_of(plist)
    np.testing.assert_allclose(batch.angles_to(other), [p.angle_to(other) for p in plist],
                               atol=1e-9)
    np.testing.assert_allclose(batch.angles_to(batch), 0, atol=1e-7)


@given(st.lists(st.tuples(yaws, pitches, rolls, xyzs), min_size=1, max_size=6))
def test_batch_euler(rows):
    ypr = np.array([r[:3] for r in rows])
    xyz = np.array([r[3] for r in rows])
    batch = PoseArray.from_euler(xyz, ypr[:, 0], ypr[:, 1], ypr[:, 2])
    singles = [Pose.from_euler(t, yaw=y, pitch=p, roll=r) for (y, p, r, t) in rows]
    assert_batch_close(batch, singles)
    np.testing.assert_allclose(wrap(batch.euler - ypr), 0, atol=1e-9)
    np.testing.assert_allclose(batch.euler, np.array([p.euler for p in singles]), atol=1e-12)
    np.testing.assert_allclose(batch.rpy, batch.euler[:, ::-1])


def test_batch_euler_broadcasts_scalars():
    xyz = np.zeros((3, 3))
    batch = PoseArray.from_euler(xyz, [0.1, 0.2, 0.3], pitch=0.5)
    np.testing.assert_allclose(batch.euler, [[0.1, 0.5, 0], [0.2, 0.5, 0], [0.3, 0.5, 0]],
                               atol=1e-12)
    batch = PoseArray.from_euler(xyz, 0.4)
    np.testing.assert_allclose(batch.euler[:, 0], 0.4)


def test_batch_indexing_and_concatenate():
    rng = np.random.default_rng(7)
    xyz = rng.normal(size=(5, 3))
    q = rng.normal(size=(5, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    batch = PoseArray(xyz, q)
    assert isinstance(batch[2], Pose)
    assert batch[2] == Pose(xyz[2], q[2])
    assert batch[np.int64(-1)] == Pose(xyz[4], q[4])
    sub = batch[np.array([True, False, True, False, False])]
    assert isinstance(sub, PoseArray) and len(sub) == 2
    assert sub[1] == batch[2]
    assert len(batch[1:4]) == 3
    cat = PoseArray.concatenate([batch[:2], PoseArray.empty(), batch[2:]])
    np.testing.assert_array_equal(cat.xyz, batch.xyz)
    np.testing.assert_array_equal(cat.quat_xyzw, batch.quat_xyzw)
    assert_batch_close(PoseArray.from_pose(batch[0], 3), [batch[0]] * 3)
    # elements and sub-batches are read-only copies (they skip the second check)
    one, part = batch[1], batch[[0, 3]]
    for arr in (one.xyz, one.quat_xyzw, part.xyz, part.quat_xyzw):
        assert not arr.flags.writeable
    assert part.xyz.shape == (2, 3) and part.quat_xyzw.shape == (2, 4)
    assert batch[[]].xyz.shape == (0, 3)


def test_empty_batch():
    e = PoseArray.empty()
    assert len(e) == 0
    assert len(PoseArray.from_poses([])) == 0
    assert len(PoseArray.concatenate([])) == 0
    assert len(e.inverse()) == 0
    assert len(e.compose(Pose.identity())) == 0
    assert e.apply(np.zeros((2, 3))).shape == (0, 2, 3)
    assert e.matrices.shape == (0, 4, 4)
    assert e.euler.shape == (0, 3)
    assert e.rvecs.shape == (0, 3)
    assert e.angles_to(Pose.identity()).shape == (0,)
    assert len(PoseArray.from_euler(np.zeros((0, 3)), 0.0)) == 0


def test_single_pose_batch_keeps_shapes():
    batch = PoseArray([1, 2, 3], [0, 0, 0, 1])
    assert len(batch) == 1
    assert batch.matrices.shape == (1, 4, 4)
    assert batch.euler.shape == (1, 3)
    assert batch.apply([[0, 0, 0]]).shape == (1, 1, 3)
    assert len(batch.compose(batch)) == 1
    assert len(batch.inverse()) == 1


# ---------------------------------------------------------------------------------------
# bad input: InputError naming the field
# ---------------------------------------------------------------------------------------

NAN = float("nan")
INF = float("inf")


@pytest.mark.parametrize("xyz, quat, match", [
    ([0, 0, 0], [0, 0, 0, 0], r"quat_xyzw: expected a unit quaternion .*norm 0\b"),
    ([0, 0, 0], [0, 0, 0, 2], r"quat_xyzw: expected a unit quaternion .*norm 2\b"),
    ([0, 0, 0], [0.5, 0.5, 0.5, 0.4], r"quat_xyzw: expected a unit quaternion"),
    ([0, 0, 0], [NAN, 0, 0, 1], r"quat_xyzw: contains NaN or infinity"),
    ([0, 0, 0], [0, 0, 1], r"quat_xyzw: expected shape \(\.\.\., 4\), got \(3,\)"),
    ([0, 0, 0], [[0, 0, 0, 1], [0, 0, 0, 1]], r"quat_xyzw: expected shape \(4,\)"),
    ([0, 0, 0], "abc", r"quat_xyzw: expected numbers"),
    ([NAN, 0, 0], [0, 0, 0, 1], r"xyz: contains NaN or infinity"),
    ([0, INF, 0], [0, 0, 0, 1], r"xyz: contains NaN or infinity"),
    ([1, 2], [0, 0, 0, 1], r"xyz: expected shape \(\.\.\., 3\), got \(2,\)"),
    ([[1, 2, 3]], [0, 0, 0, 1], r"xyz: expected shape \(3,\), got \(1, 3\)"),
    (5.0, [0, 0, 0, 1], r"xyz: expected shape"),
    ("abc", [0, 0, 0, 1], r"xyz: expected numbers"),
])
def test_pose_bad_input(xyz, quat, match):
    with pytest.raises(InputError, match=match):
        Pose(xyz, quat)


def _scaled():
    m = np.eye(4)
    m[:3, :3] *= 2
    return m


def _reflection():
    m = np.eye(4)
    m[2, 2] = -1
    return m


def _nan_matrix():
    m = np.eye(4)
    m[0, 3] = NAN
    return m


@pytest.mark.parametrize("matrix, match", [
    (np.eye(3), r"matrix: expected shape \(\.\.\., 4\)"),
    (np.eye(4)[:3], r"matrix: expected shape \(4, 4\), got \(3, 4\)"),
    (_scaled(), r"matrix: rotation block is not a proper rotation"),
    (_reflection(), r"matrix: rotation block is not a proper rotation"),
    (_nan_matrix(), r"matrix: contains NaN or infinity"),
])
def test_from_matrix_bad_input(matrix, match):
    with pytest.raises(InputError, match=match):
        Pose.from_matrix(matrix)


@pytest.mark.parametrize("rvec, tvec, match", [
    ([1, 2], [0, 0, 0], r"rvec: expected shape"),
    ([NAN, 0, 0], [0, 0, 0], r"rvec: contains NaN"),
    ([0, 0, 0], [0, 0, 0, 1], r"tvec: expected shape"),
    ([0, 0, 0], [0, INF, 0], r"tvec: contains NaN"),
])
def test_from_rvec_tvec_bad_input(rvec, tvec, match):
    with pytest.raises(InputError, match=match):
        Pose.from_rvec_tvec(rvec, tvec)


def _unit_quats(n):
    return np.tile([0.0, 0.0, 0.0, 1.0], (n, 1))


@pytest.mark.parametrize("xyz, quat, match", [
    (np.zeros((2, 3)), _unit_quats(3), r"PoseArray: 2 translations but 3 quaternions"),
    (np.zeros((2, 2)), _unit_quats(2), r"xyz: expected shape \(\.\.\., 3\)"),
    (np.zeros((2, 3)), np.zeros((2, 3)), r"quat_xyzw: expected shape \(\.\.\., 4\)"),
    (np.zeros((2, 3)), np.array([[0, 0, 0, 1], [0, 0, 0, 0]]), r"quat_xyzw: .*norm 0\b"),
    (np.array([[0, 0, 0], [0, NAN, 0]]), _unit_quats(2), r"xyz: contains NaN"),
])
def test_pose_array_bad_input(xyz, quat, match):
    with pytest.raises(InputError, match=match):
        PoseArray(xyz, quat)


def test_pose_array_bad_operations():
    a = PoseArray.from_pose(Pose.identity(), 2)
    b = PoseArray.from_pose(Pose.identity(), 3)
    with pytest.raises(InputError, match=r"PoseArray.compose: cannot compose 2 poses with 3"):
        a.compose(b)
    with pytest.raises(InputError, match=r"points: expected \(P, 3\) or \(2, P, 3\)"):
        a.apply(np.zeros((3, 4, 3)))
    with pytest.raises(InputError, match=r"points: expected shape \(\.\.\., 3\)"):
        a.apply(np.zeros((4, 2)))
    with pytest.raises(InputError, match=r"rvecs: contains NaN"):
        PoseArray.from_rvecs_tvecs([[NAN, 0, 0]], [[0, 0, 0]])


@pytest.mark.parametrize("pts, match", [
    ([[0, 0, NAN]], r"points: contains NaN or infinity"),
    ([[0, 0]], r"points: expected shape \(\.\.\., 3\), got \(1, 2\)"),
    ("xyz", r"points: expected"),
])
def test_apply_bad_points(pts, match):
    with pytest.raises(InputError, match=match):
        Pose.identity().apply(pts)
