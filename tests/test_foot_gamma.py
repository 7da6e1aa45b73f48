"""The foot's ridge points in linear light (bpcsp.detectors._foot_gamma): a blurred step
encoded with gamma 2.2 has its gradient peak off the edge toward the dark side; the
relocation puts it back, and seen along the wall the plane comes out within a
millimetre over dark floors and under dark walls."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy.special import erf

from bpcsp.errors import InputError
from bpcsp.detectors._foot_gamma import FootGammaParams, applies, relocate
from bpcsp.detectors._wall_view import _Band
from bpcsp.detectors.wall import WallParams, detect_wall
from bpcsp.synth import make_scene, render_scene

H, W = 80, 200


def _step_frame(rng):
    """A gamma-encoded frame of a blurred straight step (blurred in linear light), its
    true row at each column, the sign of the gradient across it (+y) and the ratio."""
    y0 = rng.uniform(35.0, 45.0)
    slope = rng.uniform(-0.05, 0.05)
    sigma = rng.uniform(0.8, 1.6)
    dark = rng.uniform(0.03, 0.25)
    ratio = rng.uniform(2.5, 8.0)
    light = min(0.95, dark * ratio)
    lo, hi = (dark, light) if rng.random() < 0.5 else (light, dark)
    yy, xx = np.mgrid[0:H, 0:W].astype(float)
    edge = y0 + slope * (xx - W / 2)
    # the line's signed distance (px) and a Gaussian blur across it
    dist = (yy - edge) / np.hypot(1.0, slope)
    lin = lo + (hi - lo) * 0.5 * (1.0 + erf(dist / (np.sqrt(2) * sigma)))
    enc = 255.0 * lin ** (1 / 2.2) + rng.normal(0.0, 0.5, lin.shape)
    gray = np.clip(np.round(enc), 0, 255).astype(np.uint8)
    return gray, y0, slope, float(np.sign(hi - lo))


def _gray_peaks(band, cols, rows, nrm, sign):
    """The gray band's signed gradient peak near ``rows`` (parabolic, as the wall
    refinement's ridge points): (N, 2) points."""
    offs = np.arange(-3.0, 3.0 + 1e-9, 0.25)
    pts = np.stack([cols, rows], 1)
    grid = pts[:, None, :] + offs[None, :, None] * nrm[None, None, :]
    a, _ = band.aligned(grid, np.broadcast_to(nrm, grid.shape))
    v = sign * a
    k = np.clip(np.argmax(v, 1), 1, len(offs) - 2)
    r = np.arange(len(v))
    va, vb, vc = v[r, k - 1], v[r, k], v[r, k + 1]
    frac = 0.5 * (va - vc) / (va - 2 * vb + vc)
    return pts + (offs[k] + np.clip(frac, -0.5, 0.5) * 0.25)[:, None] * nrm


def test_relocation_undoes_the_gamma_shift_on_a_seeded_sweep():
    rng = np.random.default_rng(13)
    before, after = [], []
    q = FootGammaParams()
    for _ in range(24):
        gray, y0, slope, sign = _step_frame(rng)
        band = _Band(gray, 10, H - 10, 1.0)
        nrm = np.array([-slope, 1.0]) / np.hypot(1.0, slope)
        cols = np.arange(20.0, W - 20.0, 4.0)
        rows = y0 + slope * (cols - W / 2)
        pts = _gray_peaks(band, cols, rows + rng.uniform(-0.5, 0.5), nrm, sign)
        moved = relocate(band, pts, np.broadcast_to(nrm, pts.shape), sign, q, 1.0)
        truth = np.stack([cols, rows], 1)
        # the signed offset toward the dark side (the gradient's sign points to light)
        dark = -sign * nrm
        before.append(np.median((pts - truth) @ dark))
        after.append(np.median((moved - truth) @ dark))
    before, after = np.array(before), np.array(after)
    # encoded, the peak lies toward the dark side in every frame (0.1-0.4 px)...
    assert np.all(before > 0.04) and np.median(before) > 0.12, before
    # ...in linear light, on the edge
    assert np.median(np.abs(after)) < 0.04 and np.max(np.abs(after)) < 0.15, after


def test_off_and_square_on_it_does_not_act():
    rng = np.random.default_rng(5)
    gray, y0, slope, sign = _step_frame(rng)
    band = _Band(gray, 10, H - 10, 1.0)
    q = FootGammaParams()
    assert applies(q, 85.0, band) and not applies(q, 45.0, band)
    assert not applies(FootGammaParams(gamma=0.0), 85.0, band)
    band.chroma = True          # a chroma channel has no tone curve
    assert not applies(q, 85.0, band)
    for bad in (dict(gamma=0.5), dict(gamma=-1.0), dict(window_px=0.0),
                dict(min_oblique_deg=120.0), dict(gamma="2.2")):
        with pytest.raises(InputError):
            FootGammaParams(**bad)
    with pytest.raises(InputError):
        WallParams(foot_gamma=dict(gamma=2.2))


@pytest.mark.parametrize("scenario,seed", [("wall-darkfloor", 98), ("wall-darkwall", 131)])
def test_edge_on_walls_over_dark_floors_and_under_dark_walls(scenario, seed):
    # seen along the wall (85 degrees) the plane within a millimetre of the truth in
    # linear light; in gray levels it sits 0.5-1.2 mm toward the darker surface, which
    # moves a plate 1-2.5 cm along the wall (the held-out wall sets of these seeds)
    off = WallParams(foot_gamma=FootGammaParams(gamma=0.0))
    errs, errs_off = [], []
    for dist in (1.5, 1.75, 2.0, 2.25):
        scene = make_scene(scenario, 85.0, dist, 0, seed=seed)
        image, _ = render_scene(scene)
        for p, out in ((None, errs), (off, errs_off)):
            res = detect_wall(image, scene.camera, scene.camera_pose, params=p)
            assert res, res.reason
            # the plane's offset where it matters, below the outlet (the true wall
            # frame's origin): a yaw error pivots it about the seen foot
            n = res.pose.rotation.as_matrix()[:2, 0]
            out.append(abs(float(n @ (np.asarray(scene.wall_pose.xyz[:2], float)
                                      - np.asarray(res.pose.xyz[:2], float)))))
    errs, errs_off = np.array(errs), np.array(errs_off)
    assert np.max(errs) < 1.0e-3, errs
    assert np.mean(errs) < 0.5 * np.mean(errs_off), (errs, errs_off)


def test_the_params_are_a_wall_params_field():
    p = WallParams()
    assert isinstance(p.foot_gamma, FootGammaParams) and p.foot_gamma.gamma == 2.2
    q = dataclasses.replace(p, foot_gamma=FootGammaParams(min_oblique_deg=70.0))
    assert q.foot_gamma.min_oblique_deg == 70.0 and q.foot_gamma.gamma == 2.2
    assert FootGammaParams(gamma=0.0).gamma == 0.0          # 0: off
    assert FootGammaParams(min_oblique_deg=0.0).min_oblique_deg == 0.0   # every wall
    for bad in ({"gamma": 0.5}, {"min_oblique_deg": 95.0}, {"window_px": -1.0}):
        with pytest.raises(InputError):
            FootGammaParams(**bad)
