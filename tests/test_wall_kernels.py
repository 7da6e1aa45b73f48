"""The wall detector's compiled kernels (bpcsp.detectors._wall_kernels) against the
numpy / OpenCV code they replace, which stays in bpcsp.detectors.wall as the reference
(``_wall_view.USE_KERNELS = False`` selects it).

Kernels that only reorder work (the band image, the gradient samples, the peak / run /
vote loops) must give the reference's values exactly; kernels that recompute geometry
or sums (projection, the arc-length resampling, the line fits) agree to rounding (BLAS
may fuse the multiply-adds of numpy's matmul), checked to 1e-9 here, and the detector's
results on rendered scenes must be the reference's (same found / reason / candidate
counts, poses to 1e-9).
"""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bpcsp.geometry import Pose
from bpcsp.synth import default_camera, make_scene, render_scene
from bpcsp.detectors import wall as W
from bpcsp.detectors import _wall_boundary, _wall_top, _wall_view
from bpcsp.detectors import _wall_kernels as K


@pytest.fixture
def reference():
    """Run the body with the numpy reference path, restore the kernels after."""
    _wall_view.USE_KERNELS = False
    try:
        yield
    finally:
        _wall_view.USE_KERNELS = True


def _both(fn):
    """fn() with the kernels, then with the numpy reference."""
    _wall_view.USE_KERNELS = True
    try:
        got = fn()
        _wall_view.USE_KERNELS = False
        ref = fn()
    finally:
        _wall_view.USE_KERNELS = True
    return got, ref


_SCENES = [("easy", 0, 1.5, 0), ("easy", 45, 1.75, 0), ("decoy", 85, 2.0, 0),
           ("low-contrast", 45, 1.5, 1), ("occlusion", 0, 2.25, 0), ("challenge", 45, 1.5, 0),
           ("wall-nobase", 0, 1.75, 0), ("wall-darkfloor", 45, 1.5, 0),
           ("nowall-floor", 0, 1.5, 0), ("room", 0, 1.75, 0)]


@pytest.fixture(scope="module")
def scenes():
    out = []
    for name, ang, dist, rep in _SCENES:
        image, gt = render_scene(make_scene(name, ang, dist, rep, seed=5))
        cp = gt["camera_pose"]
        out.append((cv2.cvtColor(image, cv2.COLOR_BGR2GRAY), Pose(cp["xyz"], cp["quat_xyzw"])))
    return out


def _state(gray, pose, p=None):
    """The band, threshold and view of a frame (as detect_wall builds them)."""
    p = p or W.WallParams()
    view = _wall_view._View(default_camera(), pose)
    rows = _wall_view._band_rows(view, p)
    band = _wall_view._Band(gray, rows[0], rows[1], p.blur_sigma)
    return view, band, max(p.min_gradient, p.noise_factor * band.noise), p


# --- exact kernels -----------------------------------------------------------------------
@settings(max_examples=60, deadline=None)
@given(st.integers(2, 40), st.integers(2, 60), st.integers(0, 2 ** 31))
def test_band_image_is_spatial_gradient_shifted(h, w, seed):
    g = np.random.default_rng(seed).integers(0, 256, (h, w)).astype(np.uint8)
    gx, gy = cv2.spatialGradient(g)
    assert all((x == y).all() for x, y in zip(K.grad_band(g), K.interleave_band(g, gx, gy)))
    img, inten, sx, sy = K.grad_band(g)
    np.testing.assert_array_equal(img[..., 0], gx * np.int16(16))
    np.testing.assert_array_equal(img[..., 1], gy * np.int16(16))
    np.testing.assert_array_equal(inten, g.astype(np.int16) * np.int16(64))
    np.testing.assert_array_equal(sx, gx[::4, ::4].astype(np.float32) * 0.125)
    np.testing.assert_array_equal(sy, gy[::4, ::4].astype(np.float32) * 0.125)


def test_band_with_kernels_is_the_reference_band(scenes):
    for gray, pose in scenes[:4]:
        view = _wall_view._View(default_camera(), pose)
        y0, y1 = _wall_view._band_rows(view, W.WallParams())
        got, ref = _both(lambda: _wall_view._Band(gray, y0, y1, 1.0))
        np.testing.assert_array_equal(got.img, ref.img)
        np.testing.assert_array_equal(got.inten, ref.inten)
        assert (got.noise, got.sensor) == (ref.noise, ref.sensor)


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2 ** 31), st.integers(0, 60))
def test_gradient_samples_are_cv2_remaps(seed, y0):
    """The scalar remap (remap_grad), the map + cv2.remap + reduction (across_grid,
    aligned_grid) and the numpy path all give cv2.remap's values, borders included."""
    rng = np.random.default_rng(seed)
    img = rng.integers(-16000, 16000, (50, 80, 2)).astype(np.int16)
    band = _wall_view._Band(np.zeros((200, 80), np.uint8), y0, y0 + 50, 0.0)
    band.img = img
    xy = np.c_[rng.uniform(-4, 84, 705), rng.uniform(y0 - 4, y0 + 54, 705)]
    xy[:5] = [[-10, y0], [np.nan, y0 + 3], [0, y0], [79, y0 + 49], [1e7, y0]]
    q = np.c_[np.float32(xy[:, 0]), np.float32(xy[:, 1]) - np.float32(y0)]
    ref = cv2.remap(img, q.reshape(1, -1, 2), None, cv2.INTER_LINEAR,
                    borderMode=cv2.BORDER_CONSTANT, borderValue=0).reshape(-1, 2)
    got = K.remap_grad(img, y0, np.float32(1 / 128), xy)
    np.testing.assert_array_equal(got, ref.astype(np.float32) * np.float32(1 / 128))
    uv, nrm = xy[5:105], rng.normal(size=(100, 2))
    nrm /= np.linalg.norm(nrm, axis=1)[:, None]
    offs = np.arange(-3.25, 6.26, 0.25)
    (a, g), (a0, g0) = _both(lambda: band.across_grid(uv, nrm, offs))
    np.testing.assert_array_equal(a, a0)
    np.testing.assert_array_equal(g, g0)
    a1, g1 = K.across(img, y0, np.float32(1 / 128), uv, nrm, offs)
    np.testing.assert_array_equal(a1, a0)
    np.testing.assert_array_equal(g1, g0)
    grid = xy[105:705].reshape(25, 24, 2)
    (a, m), (a0, m0) = _both(lambda: band.aligned_grid(grid, nrm[:24]))
    np.testing.assert_array_equal(a, a0)
    np.testing.assert_array_equal(m, m0)


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2 ** 31), st.integers(1, 70), st.integers(2, 90))
def test_table_sampler_is_cv2_remap_at_ties_and_borders(seed, h, w):
    """The table-driven scalar sampler (``_remap1``: cv2's weight table, the fixed-point
    coordinate rounded half to even by the double trick) against cv2.remap itself on
    random int16 bands, at points where x * 32 is exactly half-way between two table
    entries (the rounding's ties, both parities, negative too), on and just outside
    every border, and far outside; the sums saturating at the int16 range included."""
    rng = np.random.default_rng(seed)
    img = rng.integers(-32768, 32768, (h, w, 2)).astype(np.int16)
    if seed % 3 == 0:
        img[...] = rng.choice(np.array([-32768, 32767], np.int16), img.shape)
    n = 600
    ties = (rng.integers(-3 * 64, (w + 3) * 64, (n, 1)) + 0.5) / 32.0   # x * 32 = k + 1/2
    tiesy = (rng.integers(-3 * 64, (h + 3) * 64, (n, 1)) + 0.5) / 32.0
    free = np.c_[rng.uniform(-2, w + 1, n), rng.uniform(-2, h + 1, n)]
    edge = np.c_[rng.choice([-1.0, -0.5, -1 / 64, 0.0, w - 1.0, w - 1 + 1 / 64, w - 0.5, w],
                            n) + rng.uniform(-1e-3, 1e-3, n) * (seed % 2),
                 rng.uniform(-1, h, n)]
    far = np.array([[1e6, 0.0], [-1e6, 1.0], [1e5, 1e5], [3.3e4, 2.0], [-3.3e4, 2.0],
                    [np.inf, 0.0], [0.0, -np.inf], [np.nan, 1.0]])
    q = np.concatenate([np.c_[ties, tiesy], free, edge, edge[:, ::-1], far]).astype(np.float32)
    ref = cv2.remap(img, q.reshape(1, -1, 2), None, cv2.INTER_LINEAR,
                    borderMode=cv2.BORDER_CONSTANT, borderValue=0).reshape(-1, 2)
    got = K.remap_grad(img, 0, np.float32(1.0), q.astype(float))
    np.testing.assert_array_equal(got, ref.astype(np.float32))


def test_bilinear_table_is_the_products():
    """The table holds the four weight products per 1/32 fraction (rows sum to ~1)."""
    t = np.arange(32, dtype=np.float32) / np.float32(32)
    tab = K._TAB.reshape(32, 32, 4)
    assert tab.dtype == np.float32
    np.testing.assert_array_equal(tab[5, 7], [(1 - t[5]) * (1 - t[7]), (1 - t[5]) * t[7],
                                              t[5] * (1 - t[7]), t[5] * t[7]])
    np.testing.assert_allclose(tab.sum(-1), 1.0, atol=1e-6)


def _group_runs_both(sup, ids, n_lines, gap):
    a = np.zeros((len(sup), 1))
    a[sup, 0] = 1.0
    _, _, sups, first, last, count = K.bottoms_core(a, np.zeros((len(sup), 1, 2), np.float32),
                                                    ids, n_lines, 0.5, 0.0, gap)
    return (first[0], last[0], count[0]), _wall_boundary._group_runs(sup, ids, n_lines, gap)


@settings(max_examples=200, deadline=None)
@given(st.lists(st.integers(1, 30), min_size=1, max_size=6), st.integers(0, 2 ** 31),
       st.integers(0, 4), st.floats(0.2, 0.9))
def test_bottoms_runs_are_group_runs(sizes, seed, gap, p_sup):
    rng = np.random.default_rng(seed)
    ids = np.repeat(np.arange(len(sizes)), sizes)
    sup = rng.random(len(ids)) < p_sup
    got, ref = _group_runs_both(sup, ids, len(sizes), gap)
    for x, y in zip(got, ref):
        np.testing.assert_array_equal(x, y)


def test_line_search_kernels_are_the_numpy_loops(scenes):
    """Peaks, support, runs (bottoms_core), ridge peaks (ridge_core) and the top votes
    on the detector's own sample grids: the numpy code's values exactly."""
    for gray, pose in scenes:
        view, band, thr, p = _state(gray, pose)
        cands = _wall_boundary._candidates(*_wall_boundary._candidate_edges(band, p), view, p)
        if not cands:
            continue
        got, ref = _both(lambda: _wall_boundary._sense_bottoms(view, band, thr, cands, p))
        assert [b is None for b in got] == [b is None for b in ref]
        for b, r in zip(got, ref):
            if b is not None:
                assert b.keys() == r.keys()
                for k in b:
                    assert b[k] == pytest.approx(r[k], rel=1e-9, abs=1e-9), k
        for (phi, rho, _), b in zip(cands, ref):
            if b is None or b["run_px"] < p.min_run_px:
                continue
            for floor_most in (True, False):
                got, ref_px = _both(lambda: _wall_boundary._ridge_points(
                    view, band, thr, phi, rho, 0.0, b["s0"], b["s1"], b["sign"], p, 3.0,
                    floor_most=floor_most, floor_half=6.0))
                assert got.shape == ref_px.shape
                np.testing.assert_allclose(got, ref_px, rtol=0, atol=1e-7)
            got, ref_t = _both(lambda: _wall_top._sense_top(view, band, thr, phi, rho, b["s0"],
                                                    b["s1"], p))
            assert (got is None) == (ref_t is None)
            if got is not None:
                assert got["sign"] == ref_t["sign"] and got["ok"] == ref_t["ok"]
                assert got["h"] == pytest.approx(ref_t["h"], abs=1e-9)
                assert got["frac"] == ref_t["frac"] and got["eligible"] == ref_t["eligible"]


@settings(max_examples=100, deadline=None)
@given(st.integers(1, 200), st.integers(2, 30), st.integers(0, 2 ** 31))
def test_top_votes_are_the_numpy_votes(nh, ns, seed):
    rng = np.random.default_rng(seed)
    a = rng.normal(size=(nh, ns)) * 3
    a[rng.random((nh, ns)) < 0.1] = 0.0
    m = (np.abs(a) * rng.uniform(0.9, 1.3, (nh, ns))).astype(np.float32)
    eligible = rng.random((nh, ns)) < 0.85
    k = rng.integers(1, 4, ns)
    j = np.arange(nh)[:, None]
    lo, hi = np.clip(j - k, 0, nh - 1), np.clip(j + k, 0, nh - 1)
    thr, cos_al = 1.0, float(np.cos(np.radians(25.0)))
    got = K.top_votes(a, m, eligible, lo, hi, thr, cos_al)
    strong = (np.abs(a) >= thr) & (np.abs(a) >= cos_al * m) & eligible
    cols = np.arange(ns)[None, :]
    for si, sign in enumerate((1.0, -1.0)):
        v = sign * a
        ridge = strong & (v > 0)
        ridge[1:] &= v[1:] >= v[:-1]
        ridge[:-1] &= v[:-1] >= v[1:]
        c = np.concatenate([np.zeros((1, ns)), np.cumsum(ridge, 0)], 0)
        ref = (((c[hi + 1, cols] - c[lo, cols]) > 0) & eligible).mean(1)
        np.testing.assert_array_equal(got[si], ref)


# --- kernels equal to rounding -----------------------------------------------------------
@settings(max_examples=60, deadline=None)
@given(st.floats(-np.pi, np.pi), st.floats(0.3, 4.0), st.floats(0.0, 0.15),
       st.sampled_from([0.25, 1.0, 2.0, 3.0]), st.booleans())
def test_line_grid_is_line_samples_and_image_of(phi, rho, h, step, ranged):
    view = _wall_view._View(default_camera(), _pose())
    phis, rhos = np.array([phi, phi + 0.3, phi - 0.2]), np.array([rho, rho * 1.2, rho + 0.5])
    s_range = (np.array([-0.7, -1.0, 0.2]), np.array([0.9, 0.1, 1.5])) if ranged else None
    (s, ids, uv, nrm), (s0, ids0, uv0, nrm0) = _both(
        lambda: _wall_view._line_grid(view, phis, rhos, h, 4.0, step, 64 if ranged else 240, s_range))
    np.testing.assert_array_equal(ids, ids0)
    np.testing.assert_allclose(s, s0, rtol=0, atol=1e-9)
    np.testing.assert_allclose(uv, uv0, rtol=0, atol=1e-7)
    np.testing.assert_allclose(nrm, nrm0, rtol=0, atol=1e-7)


def _pose(z=0.5, pitch_deg=20.0, yaw_deg=10.0):
    base_from_opt = np.array([[0, 0, 1], [-1, 0, 0], [0, -1, 0]], float)
    p, y = np.radians(pitch_deg), np.radians(yaw_deg)
    ry = np.array([[np.cos(p), 0, np.sin(p)], [0, 1, 0], [-np.sin(p), 0, np.cos(p)]])
    rz = np.array([[np.cos(y), -np.sin(y), 0], [np.sin(y), np.cos(y), 0], [0, 0, 1]])
    from scipy.spatial.transform import Rotation
    return Pose([0.1, -0.2, z], Rotation.from_matrix(rz @ ry @ base_from_opt).as_quat())


@settings(max_examples=100, deadline=None)
@given(st.integers(10, 400), st.integers(0, 2 ** 31), st.floats(-1.5, 1.5))
def test_irls_fit_is_the_numpy_fit(n, seed, ang):
    rng = np.random.default_rng(seed)
    t = rng.uniform(-0.5, 0.5, n)
    pts = np.c_[t * math.cos(ang), 0.2 + t * math.sin(ang)] + rng.normal(0, 1e-3, (n, 2))
    pts[rng.random(n) < 0.1] += rng.normal(0, 0.02, (1, 2))          # outliers
    view = _wall_view._View(default_camera(), _pose())
    got, ref = _both(lambda: _wall_boundary._fit_bottom(view, pts, 550.0, 1.0, 0.3, 1.0, -0.5, 0.5))
    assert got[4] == ref[4]
    np.testing.assert_allclose([got[0], got[1], got[3]], [ref[0], ref[1], ref[3]],
                               rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(got[2], ref[2], rtol=1e-6)


def test_candidates_are_the_numpy_grouping(scenes):
    for gray, pose in scenes:
        view, band, _, p = _state(gray, pose)
        edges = _wall_boundary._candidate_edges(band, p)
        got, ref = _both(lambda: _wall_boundary._candidates(*edges, view, p))
        assert len(got) == len(ref)
        np.testing.assert_allclose(np.array(got).reshape(-1, 3), np.array(ref).reshape(-1, 3),
                                   rtol=1e-9, atol=1e-12)


def test_detector_with_kernels_is_the_reference_detector(scenes):
    """End to end on rendered scenes (floor only, no baseboard, dark floor, rooms):
    the same outcome, reasons and counts, poses and figures to rounding."""
    for gray, pose in scenes:
        for near in (None, Pose([1.8, 0.1, 0.3], [0, 0, 1, 0])):
            got, ref = _both(lambda: W.detect_wall(gray, default_camera(), pose, near=near))
            assert bool(got) == bool(ref) and got.reason == ref.reason
            assert got.n_candidates == ref.n_candidates
            if ref:
                np.testing.assert_allclose(got.pose.xyz, ref.pose.xyz, rtol=0, atol=1e-9)
                np.testing.assert_allclose(got.pose.quat_xyzw, ref.pose.quat_xyzw, rtol=0,
                                           atol=1e-9)
                assert got.confidence == pytest.approx(ref.confidence, rel=1e-9)
                assert got.baseboard_height == pytest.approx(ref.baseboard_height, abs=1e-9,
                                                             nan_ok=True)
                assert len(got.alternatives) == len(ref.alternatives)


def test_family_line_search_is_the_full_line_search(scenes):
    """The family test's primed lines (``_sense_bottoms(step_ratio=False)``: the runs
    reduced in the remap's pass, ``runs_from``, and no step probes) give the full line
    search's values exactly (every key but ``step_ratio``), with the kernels and with
    the numpy reference; and they reach runs on these scenes (the test can fail)."""
    n_runs = 0
    for gray, pose in scenes:
        view, band, thr, p = _state(gray, pose)
        cands = _wall_boundary._candidates(*_wall_boundary._candidate_edges(band, p), view, p)
        if not cands:
            continue
        # the family test's grid: parallel lines 1 cm apart around the best candidate
        phi, rho, _ = cands[0]
        lines = [(phi, float(r), 0.0) for r in np.arange(max(0.1, rho - 0.6), rho + 1.5, 0.01)]
        for kernels in (True, False):
            _wall_view.USE_KERNELS = kernels
            try:
                full = _wall_boundary._sense_bottoms(view, band, thr, lines, p, step=6.0)
                fam = _wall_boundary._sense_bottoms(view, band, thr, lines, p, step=6.0, step_ratio=False)
            finally:
                _wall_view.USE_KERNELS = True
            assert [b is None for b in full] == [b is None for b in fam]
            for b, r in zip(fam, full):
                if b is None:
                    continue
                n_runs += 1
                assert math.isnan(b["step_ratio"])
                assert {k: v for k, v in b.items() if k != "step_ratio"} == \
                    {k: v for k, v in r.items() if k != "step_ratio"}
    assert n_runs > 50
