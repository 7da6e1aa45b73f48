"""TfBuffer: stamped lookups against composing Pose objects directly."""

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation, Slerp

from bpcsp.errors import FrameLookupError, InputError
from bpcsp.geometry import Pose, TfBuffer, slerp_quaternions

finite = st.floats(-5, 5, allow_nan=False)
xyz = st.tuples(finite, finite, finite)
quat = st.tuples(*[st.floats(-1, 1, allow_nan=False)] * 4).filter(
    lambda q: np.linalg.norm(q) > 0.2).map(lambda q: np.array(q) / np.linalg.norm(q))
poses = st.builds(Pose, xyz, quat)


def _chain_buffer(samples, static_cam):
    """odom -> base_link (stamped samples) -> camera_link (static) -> optical (static)."""
    tf = TfBuffer(cache_s=math.inf)
    for t, p in samples:
        tf.set_transform("odom", "base_link", t, p)
    tf.set_transform("base_link", "camera_link", 0.0, static_cam, static=True)
    tf.set_transform("camera_link", "camera_optical_frame", 0.0,
                     Pose.from_euler(yaw=-np.pi / 2, roll=-np.pi / 2), static=True)
    return tf


@given(st.lists(poses, min_size=2, max_size=6), poses)
def test_lookup_at_sample_stamps_equals_composing_poses(base_poses, cam):
    samples = [(0.1 * i, p) for i, p in enumerate(base_poses)]
    tf = _chain_buffer(samples, cam)
    optical = Pose.from_euler(yaw=-np.pi / 2, roll=-np.pi / 2)
    for t, p in samples:
        # the edge itself: the sample, bit for bit
        assert tf.lookup("odom", "base_link", t) == p
        want = p.compose(cam).compose(optical)
        got = tf.lookup("odom", "camera_optical_frame", t)
        assert got.allclose(want, atol=1e-9)
        # the reverse direction is the inverse
        assert tf.lookup("camera_optical_frame", "odom", t).allclose(want.inverse(), atol=1e-8)
        # between two leaves of one parent
        assert tf.lookup("camera_link", "odom", t).allclose(
            p.compose(cam).inverse(), atol=1e-8)


@given(poses, poses, st.floats(0, 1))
def test_interpolation_is_lerp_and_slerp(p0, p1, a):
    tf = TfBuffer()
    tf.set_transform("odom", "base_link", 2.0, p0)
    tf.set_transform("odom", "base_link", 3.0, p1)
    got = tf.lookup("odom", "base_link", 2.0 + a)
    np.testing.assert_allclose(got.xyz, (1 - a) * p0.xyz + a * p1.xyz, atol=1e-9)
    ref = Slerp([0.0, 1.0], Rotation.from_quat([p0.quat_xyzw, p1.quat_xyzw]))([a])[0]
    assert (ref.inv() * got.rotation).magnitude() < 1e-6


@given(st.lists(poses, min_size=2, max_size=5), st.lists(st.floats(0, 0.4), min_size=1,
                                                          max_size=8))
def test_lookup_many_equals_single_lookups(base_poses, stamps):
    samples = [(0.1 * i, p) for i, p in enumerate(base_poses)]
    tf = _chain_buffer(samples, Pose([0.1, 0, 0.5]))
    stamps = [min(s, 0.1 * (len(base_poses) - 1)) for s in stamps]
    batch = tf.lookup_many("odom", "camera_optical_frame", stamps)
    for s, p in zip(stamps, batch):
        assert p.allclose(tf.lookup("odom", "camera_optical_frame", s), atol=1e-12)


def test_static_transforms_hold_at_all_times():
    tf = TfBuffer()
    tf.set_transform("base_link", "camera_link", 5.0, Pose([0, 0, 0.5]), static=True)
    for t in (-1e6, 0.0, 5.0, 1e9):
        assert tf.lookup("base_link", "camera_link", t) == Pose([0, 0, 0.5])
    assert tf.lookup("camera_link", "camera_link", 3.0) == Pose.identity()


def test_extrapolation_within_tolerance_holds_the_nearest_sample():
    tf = TfBuffer(extrapolation_s=0.05)
    tf.set_transform("odom", "base_link", 1.0, Pose([1.0, 0, 0]))
    tf.set_transform("odom", "base_link", 2.0, Pose([2.0, 0, 0]))
    assert tf.lookup("odom", "base_link", 2.04).xyz[0] == 2.0
    assert tf.lookup("odom", "base_link", 0.96).xyz[0] == 1.0
    with pytest.raises(FrameLookupError, match=r"extrapolation: lookup at t=2\.100000 s of "
                       r"'odom' -> 'base_link' is 0\.100 s after the last sample"):
        tf.lookup("odom", "base_link", 2.1)
    with pytest.raises(FrameLookupError, match="before the first sample"):
        tf.lookup("odom", "base_link", 0.5)
    assert tf.lookup("odom", "base_link", 2.1, tolerance_s=0.2).xyz[0] == 2.0
    assert not tf.can_transform("odom", "base_link", 3.0)


def test_one_sample_edge_is_valid_only_near_its_stamp():
    tf = TfBuffer()
    tf.set_transform("odom", "base_link", 1.0, Pose([1.0, 0, 0]))
    assert tf.lookup("odom", "base_link", 1.01).xyz[0] == 1.0
    with pytest.raises(FrameLookupError, match="extrapolation"):
        tf.lookup("odom", "base_link", 1.5)


def test_disconnected_and_unknown_frames():
    tf = TfBuffer()
    tf.set_transform("odom", "base_link", 0.0, Pose.identity())
    tf.set_transform("camera_link", "camera_optical_frame", 0.0, Pose.identity(), static=True)
    with pytest.raises(FrameLookupError, match=r"'odom' and 'camera_optical_frame' are not "
                       r"connected: 'camera_optical_frame' leads to root 'camera_link', "
                       r"'odom' to root 'odom'"):
        tf.lookup("odom", "camera_optical_frame", 0.0)
    with pytest.raises(FrameLookupError, match=r"unknown frame 'map'; known frames: base_link, "
                       r"camera_link, camera_optical_frame, odom"):
        tf.lookup("map", "base_link", 0.0)


def test_tree_errors_are_input_errors():
    tf = TfBuffer()
    tf.set_transform("odom", "base_link", 0.0, Pose.identity())
    with pytest.raises(InputError, match="already has parent 'odom'"):
        tf.set_transform("map", "base_link", 0.0, Pose.identity())
    with pytest.raises(InputError, match="would close a cycle"):
        tf.set_transform("base_link", "odom", 0.0, Pose.identity())
    with pytest.raises(InputError, match="already dynamic"):
        tf.set_transform("odom", "base_link", 0.0, Pose.identity(), static=True)
    with pytest.raises(InputError, match="expected a Pose"):
        tf.set_transform("odom", "x", 0.0, [0, 0, 0])
    with pytest.raises(InputError, match="non-negative number of seconds"):
        TfBuffer(cache_s=-1)


def test_cache_drops_old_samples_but_keeps_the_window():
    tf = TfBuffer(cache_s=1.0)
    for i in range(50):
        tf.set_transform("odom", "base_link", 0.1 * i, Pose([0.1 * i, 0, 0]))
    lo, hi = tf.time_range("base_link")
    assert hi == pytest.approx(4.9) and 3.79 <= lo <= 3.91
    assert tf.lookup("odom", "base_link", 4.0).xyz[0] == pytest.approx(4.0)
    with pytest.raises(FrameLookupError, match="extrapolation"):
        tf.lookup("odom", "base_link", 1.0)


def test_out_of_order_inserts_and_latest_time():
    tf = TfBuffer()
    for t in (0.3, 0.1, 0.2, 0.0):
        tf.set_transform("odom", "base_link", t, Pose([t, 0, 0]))
    tf.set_transform("base_link", "camera_link", 0.0, Pose([0, 0, 1]))
    tf.set_transform("base_link", "camera_link", 0.25, Pose([0, 0, 1]))
    assert tf.lookup("odom", "base_link", 0.15).xyz[0] == pytest.approx(0.15)
    assert tf.latest_common_time("odom", "camera_link") == 0.25
    assert tf.lookup("odom", "camera_link").xyz == pytest.approx([0.25, 0, 1])


def test_slerp_endpoints_exact_and_shorter_arc():
    q0 = Rotation.from_euler("z", 10, degrees=True).as_quat()
    q1 = -Rotation.from_euler("z", 30, degrees=True).as_quat()   # same rotation, far sign
    out = slerp_quaternions(np.array([q0, q0]), np.array([q1, q1]), np.array([0.0, 0.5]))
    assert np.array_equal(out[0], q0)
    assert Rotation.from_quat(out[1]).as_euler("zyx", degrees=True)[0] == pytest.approx(20)
