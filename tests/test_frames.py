"""FrameTree: static chains, tf2 lookup order, errors, and the thesis robot's URDF."""

import numpy as np
import pytest

from bpcsp.errors import FrameLookupError, InputError
from bpcsp.geometry import CAMERA_OPTICAL_IN_LINK, ROBOT_URDF, FrameTree, Pose

C15, S15 = np.cos(np.radians(15)), np.sin(np.radians(15))


def random_pose(rng) -> Pose:
    q = rng.normal(size=4)
    return Pose(rng.uniform(-2, 2, 3), q / np.linalg.norm(q))


def assert_pose_close(a: Pose, b: Pose, atol=1e-9):
    np.testing.assert_allclose(a.matrix, b.matrix, atol=atol)


# ---------------------------------------------------------------------------------------
# static trees
# ---------------------------------------------------------------------------------------

@pytest.fixture
def tree():
    """world -> a -> b, world -> c (hand-checkable poses)."""
    t = FrameTree()
    t.set_transform("world", "a", Pose.from_euler([1, 0, 0], yaw=np.pi / 2))
    t.set_transform("a", "b", Pose([0, 2, 0]))
    t.set_transform("world", "c", Pose([0, 0, 3]))
    return t


def test_static_chain_hand_computed(tree):
    # b's origin is 2 m along a's +Y; a is yawed 90 deg so a's +Y is world -X
    b_in_world = tree.lookup("world", "b")
    np.testing.assert_allclose(b_in_world.xyz, [-1, 0, 0], atol=1e-12)
    np.testing.assert_allclose(b_in_world.apply([1, 0, 0]), [-1, 1, 0], atol=1e-12)
    # tf2 order: lookup(target, source) maps source coordinates into target
    # c - b = (1, 0, 3) in world; b's X is world +Y and b's Y is world -X
    c_in_b = tree.lookup("b", "c")
    np.testing.assert_allclose(c_in_b.apply([0, 0, 0]), [0, -1, 3], atol=1e-12)
    assert_pose_close(c_in_b, b_in_world.inverse() @ tree.lookup("world", "c"))


def test_lookup_self_is_identity(tree):
    for f in tree.frames:
        assert_pose_close(tree.lookup(f, f), Pose.identity())


@pytest.mark.parametrize("seed", range(5))
def test_random_tree_lookups_chain_and_invert(seed):
    rng = np.random.default_rng(seed)
    t = FrameTree()
    frames = ["f0"]
    in_root = {"f0": Pose.identity()}
    for i in range(1, 8):
        parent = frames[rng.integers(len(frames))]
        edge = random_pose(rng)
        t.set_transform(parent, f"f{i}", edge)
        in_root[f"f{i}"] = in_root[parent] @ edge
        frames.append(f"f{i}")
    assert t.frames == sorted(frames)
    for _ in range(10):
        a, b, c = rng.choice(frames, 3)
        ab = t.lookup(a, b)
        assert_pose_close(ab, in_root[a].inverse() @ in_root[b])
        assert_pose_close(t.lookup(b, a), ab.inverse())
        assert_pose_close(t.lookup(a, c), ab @ t.lookup(b, c))


def test_parent(tree):
    assert tree.parent("b") == "a"
    assert tree.parent("world") is None
    with pytest.raises(FrameLookupError, match=r"unknown frame 'zz'"):
        tree.parent("zz")


def test_updating_a_transform_changes_lookups(tree):
    before = tree.lookup("c", "b")
    tree.set_transform("a", "b", Pose([0, 5, 0]))
    np.testing.assert_allclose(tree.lookup("world", "b").xyz, [-4, 0, 0], atol=1e-12)
    assert not tree.lookup("c", "b").allclose(before)
    tree.set_transform("world", "a", Pose([0, 0, 0]))  # parent's update propagates
    np.testing.assert_allclose(tree.lookup("world", "b").xyz, [0, 5, 0], atol=1e-12)


@pytest.mark.parametrize("target, source", [("world", "nope"), ("nope", "world")])
def test_unknown_frame_lists_known_frames(tree, target, source):
    with pytest.raises(FrameLookupError, match=r"unknown frame 'nope'; known frames: a, b, c, "
                                               r"world"):
        tree.lookup(target, source)


def test_unknown_frame_in_empty_tree():
    with pytest.raises(FrameLookupError, match=r"unknown frame 'x'; known frames: none"):
        FrameTree().lookup("x", "x")


def test_frame_lookup_error_is_a_lookup_error():
    assert issubclass(FrameLookupError, LookupError)


def test_disconnected_trees(tree):
    tree.set_transform("map", "door", Pose([1, 1, 1]))
    with pytest.raises(FrameLookupError, match=r"'b' and 'door' are not connected "
                                               r"\(roots 'world' and 'map'\)"):
        tree.lookup("b", "door")
    with pytest.raises(FrameLookupError, match="not connected"):
        tree.lookup("map", "world")
    # joining the two trees makes the lookup work
    tree.set_transform("world", "map", Pose([10, 0, 0]))
    np.testing.assert_allclose(tree.lookup("world", "door").xyz, [11, 1, 1])


def test_set_transform_bad_input(tree):
    with pytest.raises(InputError, match=r"child_in_parent: expected a Pose, got ndarray"):
        tree.set_transform("world", "d", np.eye(4))
    with pytest.raises(InputError, match=r"parent: a frame cannot be its own parent \('a'\)"):
        tree.set_transform("a", "a", Pose.identity())
    with pytest.raises(InputError, match=r"child: frame 'b' already has parent 'a'; cannot "
                                         r"also be a child of 'c'"):
        tree.set_transform("c", "b", Pose.identity())
    with pytest.raises(InputError, match=r"child: 'b' -> 'world' would close a cycle"):
        tree.set_transform("b", "world", Pose.identity())
    # the failed edges left the tree unchanged
    assert tree.parent("world") is None
    assert tree.parent("b") == "a"
    np.testing.assert_allclose(tree.lookup("world", "b").xyz, [-1, 0, 0], atol=1e-12)


# ---------------------------------------------------------------------------------------
# camera_optical_frame convention and the thesis robot URDF
# ---------------------------------------------------------------------------------------

#: optical frame (X right, Y down, Z forward) in camera_link (X forward, Y left, Z up):
#: columns are the optical axes expressed in camera_link
OPTICAL_IN_LINK = np.array([[0.0, 0.0, 1.0, 0.0],
                            [-1.0, 0.0, 0.0, 0.0],
                            [0.0, -1.0, 0.0, 0.0],
                            [0.0, 0.0, 0.0, 1.0]])


def test_camera_optical_in_link_by_hand():
    np.testing.assert_allclose(CAMERA_OPTICAL_IN_LINK.matrix, OPTICAL_IN_LINK, atol=1e-12)


@pytest.fixture
def robot():
    return FrameTree.from_urdf()


def expected_optical_in_base(z=0.5):
    """camera_link at (0.1 + 0.05 cos15, 0, z) pitched +15 deg, times OPTICAL_IN_LINK."""
    link = np.array([[C15, 0.0, S15, 0.1 + 0.05 * C15],
                     [0.0, 1.0, 0.0, 0.0],
                     [-S15, 0.0, C15, z],
                     [0.0, 0.0, 0.0, 1.0]])
    optical = np.array([[0.0, -S15, C15, 0.1 + 0.05 * C15],
                        [-1.0, 0.0, 0.0, 0.0],
                        [0.0, -C15, -S15, z],
                        [0.0, 0.0, 0.0, 1.0]])
    np.testing.assert_allclose(link @ OPTICAL_IN_LINK, optical, atol=1e-15)  # the hand work
    return link, optical


def test_urdf_frames_and_joints(robot):
    assert ROBOT_URDF.is_file()
    assert robot.frames == ["arm", "base_link", "camera_link", "camera_optical_frame",
                            "elevator"]
    assert robot.joint_names == ["arm_joint", "camera_mount", "camera_optical_joint",
                                 "elevator_joint"]
    assert robot.parent("camera_optical_frame") == "camera_link"


def test_urdf_camera_pose_hand_computed(robot):
    link, optical = expected_optical_in_base()
    np.testing.assert_allclose(robot.lookup("base_link", "camera_link").matrix, link,
                               atol=1e-9)
    got = robot.lookup("base_link", "camera_optical_frame")
    np.testing.assert_allclose(got.matrix, optical, atol=1e-9)
    assert_pose_close(robot.lookup("camera_optical_frame", "base_link"), got.inverse())
    assert_pose_close(robot.lookup("camera_link", "camera_optical_frame"),
                      CAMERA_OPTICAL_IN_LINK)


def test_urdf_optical_axis_and_height(robot):
    cam = robot.lookup("base_link", "camera_optical_frame")
    z_axis = cam.matrix[:3, :3] @ [0, 0, 1]
    depression = np.degrees(np.arctan2(-z_axis[2], np.hypot(z_axis[0], z_axis[1])))
    assert depression == pytest.approx(15.0, abs=1e-9)
    assert z_axis[0] > 0 and abs(z_axis[1]) < 1e-12  # looking forward
    assert cam.xyz[2] == pytest.approx(0.5, abs=1e-12)
    # image "down" (+Y optical) points mostly down in the world, image right is -Y (right)
    np.testing.assert_allclose(cam.matrix[:3, :3] @ [1, 0, 0], [0, -1, 0], atol=1e-12)
    assert (cam.matrix[:3, :3] @ [0, 1, 0])[2] < -0.9


def test_set_joint_elevator_raises_camera(robot):
    robot.set_joint("elevator_joint", 0.3)
    _, optical = expected_optical_in_base(z=0.8)
    np.testing.assert_allclose(robot.lookup("base_link", "camera_optical_frame").matrix,
                               optical, atol=1e-9)
    assert robot.lookup("base_link", "camera_optical_frame").xyz[2] == pytest.approx(0.8)
    robot.set_joint("elevator_joint", 0.0)
    np.testing.assert_allclose(robot.lookup("base_link", "camera_optical_frame").matrix,
                               expected_optical_in_base()[1], atol=1e-9)


def test_joints_at_construction_equal_set_joint(robot):
    robot.set_joint("elevator_joint", 0.3)
    other = FrameTree.from_urdf(joints={"elevator_joint": 0.3})
    assert_pose_close(other.lookup("base_link", "camera_optical_frame"),
                      robot.lookup("base_link", "camera_optical_frame"))


@pytest.mark.parametrize("theta", [-0.2, 0.1, 0.5])
def test_set_joint_arm_pitches_camera(robot, theta):
    robot.set_joint("arm_joint", theta)
    cam = robot.lookup("base_link", "camera_optical_frame")
    pitch = np.radians(15) + theta
    pivot = np.array([0.1, 0.0, 0.4 + 0.1 + 0.05 * S15])
    expected_xyz = pivot + 0.05 * np.array([np.cos(pitch), 0, -np.sin(pitch)])
    np.testing.assert_allclose(cam.xyz, expected_xyz, atol=1e-9)
    z_axis = cam.matrix[:3, :3] @ [0, 0, 1]
    np.testing.assert_allclose(z_axis, [np.cos(pitch), 0, -np.sin(pitch)], atol=1e-9)


def test_set_joint_clips_to_limits(robot):
    robot.set_joint("elevator_joint", 5.0)  # upper limit 1.2
    assert robot.lookup("base_link", "camera_link").xyz[2] == pytest.approx(0.5 + 1.2)
    assert robot._joint_values["elevator_joint"] == pytest.approx(1.2)


@pytest.mark.parametrize("name, value, match", [
    ("wrist_joint", 0.1, r"joint: unknown joint 'wrist_joint'; joints: arm_joint, "
                         r"camera_mount, camera_optical_joint, elevator_joint"),
    ("elevator_joint", float("nan"), r"joint: joint 'elevator_joint' value must be finite"),
    ("camera_mount", 0.1, r"joint: joint 'camera_mount' is fixed"),
])
def test_set_joint_bad_input(robot, name, value, match):
    with pytest.raises(InputError, match=match):
        robot.set_joint(name, value)


def test_from_urdf_unknown_joint_at_construction():
    with pytest.raises(InputError, match=r"unknown joint 'nope'"):
        FrameTree.from_urdf(joints={"nope": 1.0})


@pytest.mark.parametrize("text, match", [
    (None, r"cannot read URDF"),
    ("this is not xml", r"not a valid URDF"),
    ('<robot name="r"><link name="a"/><joint name="j" type="fixed"><parent link="a"/>'
     '<child link="zz"/></joint></robot>', r"not a valid URDF: .*'zz'"),
])
def test_from_urdf_bad_file(tmp_path, text, match):
    path = tmp_path / "robot.urdf"
    if text is not None:
        path.write_text(text)
    with pytest.raises(InputError, match=rf"robot\.urdf: {match}"):
        FrameTree.from_urdf(path)
