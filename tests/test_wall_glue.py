"""The wall detector's Python glue rewritten for speed keeps its values: the
farther-foot test's primed lines (farther_lines, over Python floats instead of numpy
scalars), the family test's image thinning (family_behind) and Chroma.median (one
interleaved remap map instead of two planes).

Ground truth: the rules the functions document, written out here on seeded random
inputs (NaN and out-of-frame values included), and OpenCV's own two-plane remap."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from bpcsp.detectors import _farther_foot as far
from bpcsp.detectors import _wall_order as order


def _reference_lines(near, H, h_max, image_pos, fp):
    """farther_lines' documented rule over numpy scalars (the code before the rewrite)."""
    r0 = near["rho"] * H / (H - h_max) + fp.margin_m
    r1 = near["rho"] + fp.reach_m
    grid = np.arange(r0, r1, 0.01)
    out = []
    for t in fp.turns_deg:
        phi = float(near["phi"] + np.radians(t))
        pos = np.asarray(image_pos(phi, grid), float)
        last = None
        for r, u in zip(grid, pos):
            if not np.isfinite(u):
                continue
            if last is None or abs(u - last) >= fp.step_px:
                out.append((phi, float(r), 0.0))
                last = u
    return out


@pytest.mark.parametrize("seed", range(6))
def test_farther_lines_match_the_rule(seed):
    rng = np.random.default_rng([seed, 41])
    near = dict(phi=float(rng.uniform(-np.pi, np.pi)), rho=float(rng.uniform(0.8, 2.5)))
    fp = far.FartherParams(step_px=float(rng.uniform(1.0, 6.0)))

    def image_pos(phi, rs):
        # a monotone image position with noise, NaN where "not seen"
        u = 400.0 - 150.0 * np.log(rs) + rng.normal(0.0, 0.7, len(rs)) + 3.0 * phi
        u[rng.random(len(rs)) < 0.1] = np.nan
        return u

    state = rng.bit_generator.state
    got = far.farther_lines(near, 0.5, 0.12, image_pos, fp)
    rng.bit_generator.state = state
    want = _reference_lines(near, 0.5, 0.12, image_pos, fp)
    assert got == want
    assert len(got) > 20
    assert all(isinstance(r, float) and not isinstance(r, np.floating) for _, r, _ in got)


def test_family_thinning_keeps_lines_min_px_apart():
    # image positions 0.5 px apart (sums exact in binary) -> every k-th line kept
    op = order.OrderParams()
    seen = []

    def sense(cands):
        seen.extend(r for _, r, _ in cands)
        return [None] * len(cands)

    order.family_behind(0.0, 1.0, 0.5, 0.12, sense, 40.0, 0.3, 4.0, op,
                        image_step=lambda rs: 0.5 * np.arange(len(rs)))
    rs = np.arange(max(0.05, 1.0 - op.front_reach_m),
                   min(1.0 + op.reach_m, 1.0 * 0.5 / (0.5 - op.max_height_frac * 0.5), 4.0),
                   op.step_m)
    k = int(np.ceil(op.min_px / 0.5))
    assert len(seen) >= 3
    np.testing.assert_array_equal(seen, rs[::k][:len(seen)])


@pytest.mark.parametrize("dtype", [np.uint8, np.uint16, np.float32, np.float64])
def test_chroma_median_equals_two_plane_remap(dtype):
    rng = np.random.default_rng(7)
    img = rng.integers(0, 256, (120, 160, 3)).astype(dtype)
    ch = order.Chroma(img)
    for n in (5, 8, 40, 3000):
        uv = np.stack([rng.uniform(-3, 163, n), rng.uniform(-3, 123, n)], 1)
        uv[rng.random(n) < 0.05] = np.nan
        got = ch.median(uv)
        # the reference: the finite in-frame pixels, remapped with two float planes
        q = uv[np.isfinite(uv).all(1)]
        q = q[(q[:, 0] >= 0) & (q[:, 0] <= 159) & (q[:, 1] >= 0) & (q[:, 1] <= 119)]
        if len(q) < 8:
            assert got is None
            continue
        m = q.astype(np.float32).reshape(-1, 1, 2)
        v = cv2.remap(ch.img, m[..., 0], m[..., 1], cv2.INTER_LINEAR).reshape(-1, 3)
        v = v.astype(np.float64)
        s = v.sum(1) + ch.eps
        want = np.median(np.stack([v[:, 2] / s, v[:, 1] / s], 1), 0)
        np.testing.assert_array_equal(got, want)


@pytest.mark.parametrize("lens", ["default", "wide"])
def test_camera_rays_equal_the_stacked_form(lens):
    from bpcsp.synth import lens_camera

    cam = lens_camera(lens)
    rng = np.random.default_rng(3)
    px = rng.uniform(-10.0, 650.0, (40, 7, 2))
    flat = px.reshape(-1, 1, 2)
    if cam.has_distortion:
        crit = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 100, 1e-10)
        xy = (cv2.undistortPointsIter(flat, cam.K, cam.dist, None, None, crit)
              if hasattr(cv2, "undistortPointsIter")
              else cv2.undistortPoints(flat, cam.K, cam.dist, None, None, None, crit))
        xy = xy.reshape(-1, 2)
    else:
        y = (flat[:, 0, 1] - cam.K[1, 2]) / cam.K[1, 1]
        x = (flat[:, 0, 0] - cam.K[0, 2] - cam.K[0, 1] * y) / cam.K[0, 0]
        xy = np.stack([x, y], -1)
    d = np.concatenate([xy, np.ones((len(xy), 1))], 1)
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    got = cam.rays(px)
    np.testing.assert_array_equal(got, d.reshape(40, 7, 3))
    np.testing.assert_allclose(np.linalg.norm(got, axis=-1), 1.0, atol=1e-12)
