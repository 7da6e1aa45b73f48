"""The wall detector's cheaper kernels against the reference computations they replace.

Each fast path in bpcsp.detectors.wall (inline pinhole projection, one-partition
percentiles, one-sort segment medians, the (N, N) collinear grouping, the in-place band
image, the one-row remap, the direct yaw quaternion, the pose cache of the band rows)
must give the values of the numpy / OpenCV / scipy code it replaced: compared here
exactly (or, for the grouping's TLS lines, to 1e-12) on seeded and property-based
inputs.
"""

from __future__ import annotations

import json
import math

import cv2
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from bpcsp.features import sample_image
from bpcsp.geometry import Camera, Pose
from bpcsp.synth import default_camera, make_scene, render_scene
from bpcsp.detectors import wall as W
from bpcsp.detectors import _wall_boundary, _wall_view


def _view(camera=None, z=0.5, pitch_deg=20.0, yaw_deg=10.0):
    camera = camera or default_camera()
    # optical frame looking along base X, pitched down
    base_from_opt = np.array([[0, 0, 1], [-1, 0, 0], [0, -1, 0]], float)
    p, y = np.radians(pitch_deg), np.radians(yaw_deg)
    ry = np.array([[np.cos(p), 0, np.sin(p)], [0, 1, 0], [-np.sin(p), 0, np.cos(p)]])
    rz = np.array([[np.cos(y), -np.sin(y), 0], [np.sin(y), np.cos(y), 0], [0, 0, 1]])
    from scipy.spatial.transform import Rotation
    q = Rotation.from_matrix(rz @ ry @ base_from_opt).as_quat()
    return _wall_view._View(camera, Pose([0.1, -0.2, z], q))


@pytest.mark.parametrize("skew", [0.0, 0.7])
def test_view_projection_is_the_cameras(skew):
    K = np.array([[554.3, skew, 319.5], [0.0, 551.0, 239.5], [0.0, 0.0, 1.0]])
    cam = Camera(K, 640, 480)
    view = _view(cam)
    rng = np.random.default_rng(0)
    pts = rng.uniform([-1, -3, -0.5], [6, 3, 1.5], (500, 3))
    pts[:10] = view.C + np.array([-0.5, 0.0, 0.0]) * np.arange(10)[:, None] * 0.1  # behind
    q = view.to_cam(pts)
    assert (q[:, 2] <= _wall_view._MIN_DEPTH).any() and (q[:, 2] > _wall_view._MIN_DEPTH).any()
    np.testing.assert_array_equal(view.project(pts), cam.project_points(q))
    np.testing.assert_array_equal(view.project(pts.reshape(25, 20, 3)),
                                  cam.project_points(q.reshape(25, 20, 3)))


def test_view_projection_with_distortion_is_opencvs():
    K = np.array([[470.0, 0.0, 319.5], [0.0, 470.0, 239.5], [0.0, 0.0, 1.0]])
    cam = Camera(K, 640, 480, dist=np.array([-0.1, 0.0, 0.0, 0.0, 0.0]))
    view = _view(cam)
    pts = np.random.default_rng(1).uniform([0.5, -3, -0.5], [6, 3, 1.5], (200, 3))
    np.testing.assert_array_equal(view.project(pts), cam.project_points(view.to_cam(pts)))


@settings(max_examples=200, deadline=None)
@given(arrays(np.float32, st.integers(2, 3000),
              elements=st.floats(0, 500, width=32, allow_nan=False)))
def test_percentiles_are_numpys(a):
    got = _wall_view._percentiles(a, (10, 50))
    ref = np.percentile(a, [10, 50])
    assert got == [float(ref[0]), float(ref[1])]


@settings(max_examples=200, deadline=None)
@given(st.lists(st.integers(1, 40), min_size=1, max_size=12), st.integers(0, 2 ** 31),
       st.sampled_from([np.float32, np.float64]))
def test_segment_medians_are_numpys(sizes, seed, dtype):
    rng = np.random.default_rng(seed)
    x = (rng.normal(size=sum(sizes)) * 30).astype(dtype)
    if seed % 2:
        x = np.round(x)                      # ties
    ref = [np.median(s) for s in np.split(x, np.cumsum(sizes)[:-1])]
    got = _wall_boundary._segment_medians(x, sizes)
    assert [float(v) for v in got] == [float(v) for v in ref]


def _candidates_reference(p1, p2, L, view, p):
    """The grouping as it was: one seed at a time, per-seed numpy (the reference)."""
    keep = L >= p.min_edge_px
    p1, p2, L = p1[keep], p2[keep], L[keep]
    if len(p1) == 0:
        return []
    f12, ok12 = view.floor_points(np.stack([p1, p2]), p.max_range)
    ok = ok12[0] & ok12[1]
    p1, p2, L, f1, f2 = p1[ok], p2[ok], L[ok], f12[0][ok], f12[1][ok]
    if len(p1) == 0:
        return []
    d = p2 - p1
    u = d / np.maximum(L, 1e-9)[:, None]
    ang = np.mod(np.arctan2(d[:, 1], d[:, 0]), np.pi)
    used = np.zeros(len(p1), bool)
    cos_tol = np.cos(np.radians(p.collinear_deg))
    cands = []
    for i in np.argsort(-L):
        if used[i]:
            continue
        nrm = np.array([-u[i, 1], u[i, 0]])
        e1 = (p1 - p1[i]) @ nrm
        e2 = (p2 - p1[i]) @ nrm
        da = np.abs(ang - ang[i])
        da = np.minimum(da, np.pi - da)
        mem = (np.abs(e1) <= p.collinear_px) & (np.abs(e2) <= p.collinear_px) & \
            (np.cos(da) >= cos_tol) & ~used
        mem[i] = True
        used |= mem
        fq = np.concatenate([f1[mem], f2[mem]])
        fw = np.concatenate([L[mem], L[mem]])
        fc = (fw[:, None] * fq).sum(0) / fw.sum()
        fcov = np.einsum("n,ni,nj->ij", fw, fq - fc, fq - fc)
        n2 = _wall_view._minor_axis(fcov)
        rho = float(n2 @ (view.c2 - fc))
        if rho < 0:
            n2, rho = -n2, -rho
        if rho < p.min_distance:
            continue
        cands.append((float(np.arctan2(n2[1], n2[0])), rho, float(L[mem].sum())))
    cands.sort(key=lambda c: -c[2])
    out = []
    for c in cands:
        if any(abs(np.angle(np.exp(1j * (c[0] - o[0])))) < np.radians(0.5)
               and abs(c[1] - o[1]) < 0.005 for o in out):
            continue
        out.append(c)
        if len(out) == p.max_candidates:
            break
    return out


@pytest.mark.parametrize("seed", range(12))
def test_candidate_grouping_is_the_per_seed_loops(seed):
    """Edges on a half-pixel grid (as the downscaled band's are) hit the collinear_px
    limit exactly; collinear families make real groups."""
    rng = np.random.default_rng(seed)
    view = _view(pitch_deg=25.0)
    p = W.WallParams()
    n_lines = 6
    p1, p2 = [], []
    for _ in range(n_lines):
        y = rng.uniform(300, 470)
        slope = rng.uniform(-0.3, 0.3)
        for _ in range(rng.integers(1, 6)):
            x0 = rng.uniform(0, 560)
            x1 = x0 + rng.uniform(10, 80)
            off = rng.choice([0.0, 0.5, 1.0, 2.0, 2.5, -2.0])
            p1.append([x0, y + slope * x0 + off])
            p2.append([x1, y + slope * x1 + off])
    p1 = np.round(np.array(p1) * 2) / 2 + 0.5
    p2 = np.round(np.array(p2) * 2) / 2 + 0.5
    L = np.hypot(*(p2 - p1).T)
    ref = _candidates_reference(p1, p2, L, view, p)
    got = _wall_boundary._candidates(p1, p2, L, view, p)
    assert len(ref) > 0
    assert len(got) == len(ref)
    np.testing.assert_allclose(np.array(got), np.array(ref), rtol=0, atol=1e-12)


def test_candidate_grouping_at_the_exact_collinear_limit():
    """Parallel edges exactly collinear_px (2 px) off a seed's line, along Pythagorean
    directions (unit vectors inexact in binary): a rounding of the distance that differs
    from the per-seed dot product's moves an edge into or out of a group."""
    view = _view(pitch_deg=25.0)
    p = W.WallParams()
    p1, p2 = [], []
    for k, (a, b) in enumerate([(4, 3), (3, 4), (12, 5), (5, 12), (15, 8), (8, 15),
                                (24, 7), (7, 24), (20, 21), (21, 20)]):
        for sx in (1, -1):
            c = np.hypot(a, b)
            d = np.array([sx * a, b]) / c            # direction; normal (-d1, d0)
            n = np.array([-d[1], d[0]])
            o = np.array([60.5 + 45 * (k % 5), 330.5 + 25 * (k // 5) + 6 * (sx > 0)])
            p1.append(o)
            p2.append(o + d * c * 3)                 # the seed (longest)
            for t, e in ((c, 2.0), (2 * c, -2.0), (0.5 * c, 2.0)):
                q = o + d * t + n * e
                p1.append(q)
                p2.append(q + d * c)
    p1, p2 = np.array(p1), np.array(p2)
    L = np.hypot(*(p2 - p1).T)
    ref = _candidates_reference(p1, p2, L, view, p.__class__(max_candidates=100))
    got = _wall_boundary._candidates(p1, p2, L, view, p.__class__(max_candidates=100))
    assert len(got) == len(ref)
    np.testing.assert_allclose(np.array(got), np.array(ref), rtol=0, atol=1e-12)


@pytest.fixture(scope="module")
def frame():
    image, gt = render_scene(make_scene("easy", 45, 1.75, 0, seed=5))
    cp = gt["camera_pose"]
    return image, Pose(cp["xyz"], cp["quat_xyzw"])


def test_band_image_and_sampling_are_the_merge_and_sample_image(frame):
    image, pose = frame
    gray = cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
    band = _wall_view._Band(gray, 200, 480, 1.0)
    g = cv2.GaussianBlur(gray[200:480], (0, 0), 1.0)
    gx, gy = cv2.spatialGradient(g)
    # the reference: the one 3-channel image the band was (gradient x16, intensity x64)
    ref = cv2.merge([gx * np.int16(16), gy * np.int16(16), g.astype(np.int16) * np.int16(64)])
    np.testing.assert_array_equal(band.img, ref[..., :2])
    np.testing.assert_array_equal(band.inten, ref[..., 2])
    mag = cv2.magnitude(gx[::4, ::4].astype(np.float32) * 0.125,
                        gy[::4, ::4].astype(np.float32) * 0.125)
    p10, p50 = np.percentile(mag, [10, 50])
    assert (band.noise, band.sensor) == (float(p50), 2.5 * float(p10))
    xy = np.random.default_rng(2).uniform([-5, 150], [650, 490], (37, 11, 2))
    full = sample_image(ref, xy, offset=(0.0, 200.0)) * np.float32([1 / 128, 1 / 128, 1 / 64])
    np.testing.assert_array_equal(band.sample(xy), full[..., :2])
    np.testing.assert_array_equal(band.intensity(xy), full[..., 2])
    big = np.random.default_rng(3).uniform([-5, 150], [650, 490], (40000, 2))   # > 1 row
    np.testing.assert_array_equal(
        band.sample(big), (sample_image(ref, big, offset=(0.0, 200.0))
                           * np.float32([1 / 128, 1 / 128, 1 / 64]))[..., :2])


@pytest.mark.parametrize("yaw", np.linspace(-np.pi, np.pi, 41))
def test_wall_pose_quaternion_is_from_eulers(yaw):
    view = _view()
    pose, _ = _wall_view._wall_pose(view, float(yaw), 1.3, 0.015, -0.5, 0.5)
    ref = Pose.from_euler(pose.xyz, yaw=float(math.atan2(math.sin(yaw), math.cos(yaw))))
    np.testing.assert_array_equal(pose.quat_xyzw, ref.quat_xyzw)


def test_pose_cache_hits_only_within_the_tolerance_and_changes_nothing(frame):
    image, pose = frame
    cam = default_camera()
    _wall_view._ROWS_CACHE.clear()
    cold = W.detect_wall(image, cam, pose)
    warm = W.detect_wall(image, cam, pose)
    assert not cold.details["band_rows_cached"] and warm.details["band_rows_cached"]
    assert json.dumps(cold.to_dict() | {"timing_ms": 0}) == \
        json.dumps(warm.to_dict() | {"timing_ms": 0})          # (NaN-safe)
    near = Pose(np.asarray(pose.xyz) + [5e-5, 0, 0], pose.quat_xyzw)
    assert W.detect_wall(image, cam, near).details["band_rows_cached"]
    far = Pose(np.asarray(pose.xyz) + [0, 0, 2e-4], pose.quat_xyzw)
    assert not W.detect_wall(image, cam, far).details["band_rows_cached"]
    other = W.detect_wall(image, cam, pose, params=W.WallParams(max_range=5.0))
    assert not other.details["band_rows_cached"]
