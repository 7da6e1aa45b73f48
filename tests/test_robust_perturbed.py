"""Blur and sensor noise must not lose the wall or the cover: rendered scenes perturbed
the way a real camera's optics and sensor perturb them (a Gaussian PSF, additive
noise), with success thresholds; and the noise model's statistics on exact images
(the edge-level matched filter of sense_edges, the slit scan's pixel noise)."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from _line_scenes import frame, on_line
from bpcsp.detectors import WallParams, detect_wall
from bpcsp.detectors._line_partial import slit_noise
from bpcsp.detectors._line_sensing import LineSensingParams, sense_line_top_down
from bpcsp.features import FrameGradient, SensingParams, sense_edges


def _perturb(gray, blur=0.0, noise=0.0, seed=0):
    g = np.asarray(gray, np.float32)
    g = g * 255.0 if g.max() <= 1.0 else g
    if blur:
        g = cv2.GaussianBlur(g, (0, 0), blur)
    if noise:
        g = g + np.random.default_rng(seed).normal(0, noise, g.shape).astype(np.float32)
    return np.clip(np.round(g), 0, 255).astype(np.uint8)


def _wall_error(w, wall, cib):
    """(|range error| m, |yaw error| deg) of a detected wall against the truth."""
    if w is None or getattr(w, "pose", None) is None:
        return None
    yaw = wall.euler[0]
    n = np.array([np.cos(yaw), np.sin(yaw)])
    c = np.asarray(cib.xyz[:2])
    d_true = abs(n @ (np.asarray(wall.xyz[:2]) - c))
    d_det = abs(n @ (np.asarray(w.pose.xyz[:2]) - c))
    dyaw = abs((w.pose.euler[0] - yaw + np.pi) % (2 * np.pi) - np.pi)
    return abs(d_det - d_true), np.degrees(dyaw)


@pytest.mark.slow
def test_blurred_85_degree_frames_keep_the_wall_and_its_baseboard():
    """85 degrees, a 1-px Gaussian blur (demosaicing, JPEG, defocus), 12 seeds over the
    protocol's distances and three scenarios: the wall within 2 cm / 1 deg with its
    baseboard's top edge in >= 10 of 12 (on the protocol's 80 85-degree images blurred
    by 1.0 px: 66 -> 69 of 80 walls within 2 cm / 1 deg with the top edge also
    searched on the refined boundary, WallParams.top_refine)."""
    ok = 0
    for seed in range(12):
        scenario = ("easy", "decoy", "low-contrast")[seed % 3]
        cam, cib, gray, wall, _ = frame(scenario, 85, (1.5, 1.75, 2.0, 2.25)[seed % 4],
                                        500 + seed)
        w = detect_wall(_perturb(gray, blur=1.0), cam, cib)
        e = _wall_error(w, wall, cib)
        ok += e is not None and e[0] < 0.02 and e[1] < 1.0 and \
            w.accepted_because == "boundary + baseboard"
    assert ok >= 10, ok


def test_top_refine_is_a_switch():
    """WallParams.top_refine must be a bool (the field is named when it is not), and
    off it leaves a clean frame's wall as it is (the search runs only where no top
    edge stands on the candidate line)."""
    from bpcsp.errors import InputError
    with pytest.raises(InputError) as e:
        WallParams(top_refine=1.0)
    assert e.value.field == "top_refine"
    cam, cib, gray, wall, _ = frame("easy", 0, 1.75, 510)
    a = detect_wall(gray, cam, cib)
    b = detect_wall(gray, cam, cib, params=WallParams(top_refine=False))
    assert a.accepted_because == b.accepted_because == "boundary + baseboard"
    assert abs(a.distance - b.distance) < 1e-9


def _straight_edge(contrast, noise, seed, length=60):
    """A vertical step of ``contrast`` gray levels at x = 100 (exact, 8x supersampled)
    in additive normal noise; the predicted edge (p1, p2) on it."""
    rng = np.random.default_rng(seed)
    h, w = 120, 200
    xs = (np.arange(w * 8) + 0.5) / 8 - 0.5
    row = np.where(xs < 100.0 - 0.5, 120.0, 120.0 + contrast)
    img = np.tile(row.reshape(w, 8).mean(1), (h, 1))
    img = img + rng.normal(0, noise, img.shape)
    y0 = (h - length) / 2
    return np.clip(img, 0, 255).astype(np.uint8), np.array([[99.5, y0]]), \
        np.array([[99.5, y0 + length]])


def test_matched_filter_sees_a_faint_edge_the_per_sample_test_misses():
    """A 60-px straight step of 8 gray levels under noise of 8 (a median strength of
    2.1-2.7 gradient sigmas per sample, as the edge-on sliver's flanks under the
    protocol's noise 8): fewer than 60 % of the samples find it at 3 sigma (7-37 %),
    the median profile along the edge does (edge_z >= 5 within 1 px; measured 5.6-7.1)
    in >= 9 of 10 seeds."""
    seen = low = 0
    for seed in range(10):
        img, p1, p2 = _straight_edge(8.0, 8.0, seed)
        grad = FrameGradient.from_gray(img)
        # p1 -> p2 runs down: the normal (-dy, dx) points left, the right is brighter
        res = sense_edges(grad, p1, p2, polarity=-1, edge_level=True)
        low += res.support[0] < 0.6
        seen += res.edge_z[0] >= SensingParams().edge_z and abs(res.edge_z_offset[0]) <= 1.0
    assert low >= 9 and seen >= 9, (low, seen)


def test_matched_filter_false_alarms_on_pure_noise():
    """On pure noise, 2000 random 60-px edges of known polarity: edge_z >= 5 in fewer
    than 0.2 % (the stated rate, 3 x 2.9e-7 per edge, assumes normal noise and the
    correlation length of the blurred gradient); the median profile's z is about unit
    normal: its 97.5th percentile below 3 (the peak over ~3 independent taps)."""
    rng = np.random.default_rng(7)
    img = np.clip(128 + rng.normal(0, 8, (480, 640)), 0, 255).astype(np.uint8)
    grad = FrameGradient.from_gray(img)
    m = 2000
    p1 = rng.uniform(40, [600, 380], (m, 2))
    ang = rng.uniform(0, np.pi, m)
    p2 = p1 + 60 * np.stack([np.cos(ang), np.sin(ang)], 1)
    res = sense_edges(grad, p1, p2, owner=np.arange(m), polarity=1, edge_level=True)
    ok = res.n_valid > 20
    z = res.edge_z[ok]
    assert np.mean(z >= 5) < 0.002, np.mean(z >= 5)
    assert np.percentile(z, 97.5) < 3.0, np.percentile(z, 97.5)


def test_slit_noise_is_the_blurred_pixel_noise():
    """slit_noise recovers the pixel noise of the slit scan's 0.7-px blur from the
    frame's gradient sigma on white noise (within 5 %), for noise 4 and 8."""
    rng = np.random.default_rng(3)
    for s in (4.0, 8.0):
        img = 128 + rng.normal(0, s, (480, 640))
        grad = FrameGradient.from_gray(np.clip(img, 0, 255).astype(np.uint8))
        want = cv2.GaussianBlur(img.astype(np.float32), (0, 0), 0.7)[10:-10, 10:-10].std()
        assert abs(slit_noise(grad.sigma, 0.7) / want - 1) < 0.05, (s, want)


def test_noisy_taped_edge_on_covers_found_by_the_edge_level_decision():
    """85 degrees, the taped cover (occlusion), noise of 8 gray levels added, 8 seeds,
    the wall bound at its true pose: the line's top-down sensor finds the cover within
    7 cm along the wall (the tape's known 4-6 cm bias edge-on, docs/topdown_sensing.md)
    in >= 5 of 8 (measured 5), and without the edge-level decision in fewer (3): the
    tape fades the flanks along their length and the noise takes the per-sample count
    below 60 % while their matched filters stand at 6-15 standard errors."""
    found = {True: 0, False: 0}
    for seed in range(8):
        cam, cib, gray, wall, target = frame("occlusion", 85, (1.5, 1.75, 2.0, 2.25)[seed % 4],
                                             800 + seed)
        g = _perturb(gray, noise=8.0, seed=seed)
        det = on_line(cam, cib, wall)
        line = det.validator.bound_line()
        for edge_level in (True, False):
            res = sense_line_top_down(g, det.primed, det.validator, "outlet",
                                      LineSensingParams(edge_level=edge_level))
            found[edge_level] += res is not None and any(
                abs(float((d.pose_base.xyz - target) @ line.direction)) < 0.07
                for d in res.detections)
    assert found[True] >= 5 and found[False] < found[True], found
