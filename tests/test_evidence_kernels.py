"""The wall evidence's speed-ups against their references: the compiled profile map
(bpcsp.detectors._evidence_kernels) against the numpy one, and the strip-wise
FloorGradient against the whole frame's (bit for bit)."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import bpcsp.detectors._wall_evidence as ev
from bpcsp.detectors._evidence_kernels import anisotropy_dirs, profile_map
from bpcsp.detectors._wall_view import _View
from bpcsp.geometry import Pose
from bpcsp.synth import default_camera


def _camera():
    return default_camera()                           # 640 x 480, no distortion


def _pose(rng):
    # the protocol's camera (0.3-1.2 m high, looking along +X) pitched 5-30 degrees
    # down and yawed by up to 0.4 rad
    th, yaw = np.radians(rng.uniform(5.0, 30.0)), rng.uniform(-0.4, 0.4)
    look = np.array([[0.0, -np.sin(th), np.cos(th)], [-1.0, 0.0, 0.0],
                     [0.0, -np.cos(th), -np.sin(th)]])
    return Pose.from_rotation([0.0, 0.0, rng.uniform(0.3, 1.2)],
                              Rotation.from_euler("z", yaw) * Rotation.from_matrix(look))


@pytest.mark.parametrize("seed", range(12))
def test_the_compiled_profile_map_is_the_numpy_one(seed):
    rng = np.random.default_rng(seed)
    view = _View(_camera(), _pose(rng))
    phi = np.pi + rng.uniform(-0.5, 0.5)
    rho = rng.uniform(0.5, 3.0)
    n = np.array([np.cos(phi), np.sin(phi)])
    u = np.array([-n[1], n[0]])
    foot0 = view.c2 - rho * n
    s = np.linspace(-rng.uniform(0.2, 2.0), rng.uniform(0.2, 2.0), int(rng.integers(64, 320)))
    turns = np.radians(np.arange(-6.0, 6.0 + 1e-9, 3.0))
    r = np.cos(turns)[:, None] * n + np.sin(turns)[:, None] * u
    if seed % 2:
        r = -r[:1]                                   # behind the line, one direction
    d = np.linspace(0.03, rng.uniform(0.1, 1.2), 8)
    q0, ok0 = ev._profile_map(view, foot0, u, r, s, d, 3.0)
    q1, ok1 = profile_map(foot0, u, np.ascontiguousarray(r), s, d, view.C, view.R,
                          *view._pinhole, 640.0, 480.0, 3.0, ev._MIN_SEP_PX, ev._MIN_DEPTH)
    assert ok0.any()
    assert (ok0 == ok1).mean() > 0.999                # masks equal but at rounding ties
    both = ok0 & ok1
    sel = both.reshape(-1, len(s))
    np.testing.assert_allclose(q1[sel], q0[sel], rtol=0, atol=1e-3)
    assert (q1[~ok1.reshape(-1, len(s))] == -10).all()


def _frame(seed):
    rng = np.random.default_rng(seed)
    img = rng.normal(128, 30, (480, 640))
    img = cv2.GaussianBlur(img, (0, 0), rng.uniform(0.5, 3.0)) + rng.normal(0, 4, img.shape)
    return np.clip(img, 0, 255).astype(np.uint8)


@pytest.mark.parametrize("seed", range(6))
def test_the_strip_wise_floor_gradient_is_the_whole_frames(seed):
    gray = _frame(seed)
    whole = ev.FloorGradient(gray, 1.0)                # eager (no sensor given)
    lazy = ev.FloorGradient(gray, 1.0, sensor=3.0)
    rng = np.random.default_rng(100 + seed)
    # a few samplings of random row ranges, then everything
    for _ in range(4):
        y0 = int(rng.integers(0, 470))
        xy = np.stack([rng.uniform(0, 639, 500), rng.uniform(y0, min(479, y0 + 90), 500)], -1)
        np.testing.assert_array_equal(lazy.sample(xy), whole.sample(xy))
        q = np.ascontiguousarray(xy.reshape(1, -1, 2), np.float32)
        a = cv2.remap(lazy.smooth_at(q), q, None, cv2.INTER_LINEAR)
        b = cv2.remap(whole.smooth, q, None, cv2.INTER_LINEAR)
        np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(lazy.smooth, whole.smooth)
    np.testing.assert_array_equal(lazy.gx, whole.gx)
    np.testing.assert_array_equal(lazy.gy, whole.gy)


def test_a_strip_is_computed_once():
    gray = _frame(7)
    lazy = ev.FloorGradient(gray, 1.0, sensor=3.0)
    lazy.ensure_rows(100, 140)
    done = lazy._done.copy()
    assert done.sum() == 2 and done[3] and done[4]     # rows 96-159 (strips of 32)
    lazy._smooth[100, 0] = -1.0                        # a computed strip is not redone
    lazy.ensure_rows(110, 120)
    assert lazy._smooth[100, 0] == -1.0


@pytest.mark.parametrize("seed", range(8))
def test_the_compiled_anisotropy_geometry_is_the_numpy_one(seed):
    rng = np.random.default_rng(50 + seed)
    view = _View(_camera(), _pose(rng))
    phi = np.pi + rng.uniform(-0.6, 0.6)
    rho = rng.uniform(0.5, 3.0)
    n = np.array([np.cos(phi), np.sin(phi)])
    u = np.array([-n[1], n[0]])
    s = np.linspace(-1.0, 1.0, 48)
    d = np.linspace(-1.2, 0.35, 10)                  # behind and in front of the line
    fxy = view.c2 - rho * n + s[None, :, None] * u + d[:, None, None] * n
    apart = np.sin(np.radians(20.0))
    uv0, dn0, ok0 = ev._anisotropy_dirs(view, fxy, n, apart)
    uv1, dn1, ok1 = anisotropy_dirs(fxy.reshape(-1, 2), n, view.C, view.R, *view._pinhole,
                                    640.0, 480.0, apart, ev._MIN_DEPTH)
    assert ok0.any()
    assert (ok0 == ok1).mean() > 0.999
    both = ok0 & ok1
    np.testing.assert_allclose(uv1[both], uv0[both], rtol=0, atol=1e-9)
    np.testing.assert_allclose(dn1[both], dn0[both], rtol=0, atol=1e-9)


@pytest.mark.parametrize("rows", [(150, 400), (0, 300), (200, 480), (0, 480), (230, 245)])
def test_the_floor_gradient_from_the_wall_band_is_the_whole_frames(rows):
    from bpcsp.detectors._wall_view import _Band

    gray = _frame(11)
    whole = ev.FloorGradient(gray, 1.0)
    band = _Band(gray, rows[0], rows[1], 1.0)
    lazy = ev.FloorGradient(gray, 1.0, sensor=band.sensor, band=band)
    assert lazy._band is not None or rows == (230, 245)
    xy = np.stack([np.linspace(3, 630, 700), np.linspace(100, 420, 700)], -1)
    np.testing.assert_array_equal(lazy.sample(xy), whole.sample(xy))
    np.testing.assert_array_equal(lazy.smooth, whole.smooth)
    np.testing.assert_array_equal(lazy.gx, whole.gx)
    np.testing.assert_array_equal(lazy.gy, whole.gy)


@pytest.mark.parametrize("seed", range(5))
def test_the_slits_blurred_rows_are_the_whole_frames(seed):
    from bpcsp.detectors._line_partial import _blurred_rows

    gray = _frame(20 + seed)
    rng = np.random.default_rng(seed)
    y0 = rng.uniform(-5, 470)
    uv = np.stack([rng.uniform(-3, 642, (4, 121)), y0 + rng.uniform(0, 40, (4, 121))], -1)
    full = cv2.GaussianBlur(gray.astype(np.float32), (0, 0), 0.7)
    lazy = _blurred_rows(gray, 0.7, uv)
    for shift in (0.0, -3.0, 3.0):
        u = uv + np.array([shift, 0.0])
        mx = np.ascontiguousarray(u[..., 0], np.float32)
        my = np.ascontiguousarray(u[..., 1], np.float32)
        a = cv2.remap(lazy, mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
        b = cv2.remap(full, mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
        np.testing.assert_array_equal(a, b)
    bad = uv.copy()
    bad[0, 0, 1] = np.nan                              # not finite: the whole frame
    np.testing.assert_array_equal(_blurred_rows(gray, 0.7, bad), full)
