"""prime() / sense() / baseline against exact ground truth from the minimal renderer."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from _scenes import (INCH, camera_pose, draw_quads, outlet_pose, tape_over_top_right,
                     thesis_camera)
from bpcsp.constraints import thesis_outlet_constraints
from bpcsp.engine import SenseParams, prime, sense, thesis_pose_samples
from bpcsp.features._matching import match_wave1
from bpcsp.model import ObjectModel
from bpcsp.detectors import Detector
from bpcsp.detectors.priming import Target, get_target

COVER = (3 * INCH, 4.75 * INCH)


def _flat_outlet():
    """The outlet as the minimal renderer draws it, a flat quad: its rectangle is all
    the camera sees (no rim, no shadow), so the bundled model without its ``bevel``
    and ``outline_band`` (docs/visible_outline.md)."""
    t = get_target("outlet")
    return Target("outlet", dataclasses.replace(t.model, bevel=0.0, outline_band=None),
                  t.kind)


FLAT = _flat_outlet()


@pytest.fixture(scope="module")
def setup():
    cam = thesis_camera()
    cib = camera_pose()
    model = ObjectModel.load("outlet_cover")
    return cam, cib, model


def _scene(setup, angle, distance=1.5, *, tape=False, height=12 * INCH, seed=0):
    cam, cib, model = setup
    gt = outlet_pose(distance, angle, cib, height=height)
    uv = cam.project(model.points, cib.inverse().compose(gt))
    occ = [(tape_over_top_right(uv), 200)] if tape else []
    img = draw_quads(cam, cib, [(gt, COVER, 60)], background=200, tape=occ, seed=seed)
    return gt, img


def _errors(det, gt):
    return det.pose_base.distance_to(gt), np.degrees(det.pose_base.angle_to(gt))


def test_thesis_pose_space_is_110_upright_poses_at_12in(setup):
    cam, cib, model = setup
    samples = thesis_pose_samples(cib)
    assert len(samples) == 110
    np.testing.assert_allclose(samples.xyz[:, 2], 12 * INCH)
    np.testing.assert_allclose(samples.rpy[:, :2], 0, atol=1e-12)
    ahead = np.hypot(samples.xyz[:, 0] - cib.xyz[0], samples.xyz[:, 1] - cib.xyz[1])
    assert 0.9 < ahead.min() and ahead.max() < 1.6   # a disc about 4 ft ahead


def test_prime_projects_every_sample_in_one_batch(setup):
    cam, cib, model = setup
    samples = thesis_pose_samples(cib)
    bp = prime(model, cam, cib, samples)
    assert len(bp) == 110 and len(bp.bp_features) == 440
    k = 37
    expected = cam.project(model.points, cib.inverse().compose(samples[k]))
    np.testing.assert_allclose(bp.uv[k], expected, atol=1e-9)
    mine = bp.bp_features.owner == k
    np.testing.assert_array_equal(bp.bp_features.model_edge[mine], np.arange(4))


@pytest.mark.parametrize("angle", [0, 45])
def test_priming_finds_cover_with_and_without_refinement(setup, angle):
    gt, img = _scene(setup, angle)
    cam, cib, _ = setup
    raw = Detector(FLAT, cam, cib, params=SenseParams(refine=False)).detect(img)
    assert len(raw.detections) == 1
    t, r = _errors(raw.detections[0], gt)
    assert t < 0.03 and r < 5.0
    refined = Detector(FLAT, cam, cib).detect(img)
    assert len(refined.detections) == 1
    t, r = _errors(refined.detections[0], gt)
    assert t < 0.015 and r < 2.0
    rec = refined.record()
    assert rec["refinements"] and {"before", "after"} <= set(rec["refinements"][0])


@pytest.mark.parametrize("angle", [0, 45])
def test_two_adjacent_edges_hidden_priming_finds_baseline_does_not(setup, angle):
    gt, img = _scene(setup, angle, tape=True)
    cam, cib, _ = setup
    primed = Detector(FLAT, cam, cib).detect(img)
    assert len(primed.detections) == 1
    t, r = _errors(primed.detections[0], gt)
    assert t < 0.03 and r < 5.0
    base = Detector(FLAT, cam, cib, method="baseline").detect(img)
    assert not base.detections


@pytest.mark.parametrize("method", ["priming", "baseline"])
def test_cover_at_wrong_height_is_rejected_naming_height(setup, method):
    _, img = _scene(setup, 0, height=0.6)
    cam, cib, _ = setup
    res = Detector(FLAT, cam, cib, method=method).detect(img)
    assert res.detections == []
    assert res.rejected and all("height_above" in d.reason for d in res.rejected)


def test_baseline_finds_unoccluded_cover(setup):
    gt, img = _scene(setup, 0)
    cam, cib, _ = setup
    res = Detector(FLAT, cam, cib, method="baseline").detect(img)
    assert len(res.detections) == 1
    assert res.detections[0].pose_base.distance_to(gt) < 0.05


def test_pairs_examined_second_order_vs_exhaustive(setup):
    cam, cib, model = setup
    _, img = _scene(setup, 45)
    bp = prime(model, cam, cib, thesis_pose_samples(cib))
    val = thesis_outlet_constraints()
    so = sense(img, bp, validator=val, params=SenseParams(pairing="second-order"))
    ex = sense(img, bp, validator=val, params=SenseParams(pairing="exhaustive"))
    m = match_wave1(bp.bp_features, so.image_features)
    owner = bp.bp_features.owner[m.bp]
    edge = bp.bp_features.model_edge[m.bp]
    per_bp = np.bincount(owner, minlength=len(bp))
    expected_so = int(np.sum(np.maximum(per_bp - 1, 0)))
    assert so.counts["pairs_examined"] == expected_so
    # at most L*N - 1 per back-projection (L lists of at most N matches)
    n = SenseParams().max_matches_per_feature
    assert so.counts["pairs_examined_max_per_bp"] <= 4 * n - 1
    counts = np.zeros((len(bp), 4), int)
    np.add.at(counts, (owner, edge), 1)
    expected_ex = sum(int(counts[:, i] @ counts[:, j]) for i in range(4) for j in range(i + 1, 4))
    assert ex.counts["pairs_examined"] == expected_ex
    assert ex.counts["pairs_examined"] > so.counts["pairs_examined"]
    assert len(ex.detections) == len(so.detections) == 1


@pytest.mark.parametrize("angle, tape", [(0, False), (45, True)])
def test_step_record_has_counts_and_times(setup, angle, tape):
    import time

    from bpcsp.evaluate import BENCH_STAGES

    gt, img = _scene(setup, angle, tape=tape)
    cam, cib, _ = setup
    det = Detector(FLAT, cam, cib, method="priming")      # sense() on the unbound space
    det.prime()
    t0 = time.perf_counter()
    res = det.detect(img)
    elapsed_ms = (time.perf_counter() - t0) * 1e3
    rec = res.record()
    c = rec["counts"]
    # the funnel: every step keeps at most what the one before it gave, and the last
    # counts are what was reported
    assert c["backprojections"] == len(det.primed) > 0
    assert c["bp_features"] == 4 * c["backprojections"]
    assert c["image_features"] == len(res.image_features) > 0
    assert 0 < c["matches"] <= c["bp_features"] * c["image_features"]
    assert 0 < c["pairs"] <= c["pairs_examined"]
    assert 0 < c["fits_wave2"] <= c["fits"]
    assert 0 < c["valid"] <= c["fits_wave2"] and 0 < c["clusters"] <= c["fits_wave2"]
    assert c["accepted"] == len(res.detections) == 1
    assert c["rejected"] == len(res.rejected)
    assert c["accepted"] + c["rejected"] <= c["clusters"]
    # one time per thesis step (the bench's stages), each real, together within the call
    times = rec["times_ms"]
    assert list(times) == [k for k, _ in BENCH_STAGES]
    assert all(np.isfinite(v) and v >= 0 for v in times.values())
    assert times["features"] > 0 and times["wave1"] > 0
    assert sum(times.values()) <= elapsed_ms + 0.01 * len(times)   # rounding to 1 us
    d = res.detections[0]
    assert d.pose_base.distance_to(gt) < 0.03
    assert 2 <= d.n_features <= c["image_features"] and 0 <= d.backprojection < len(det.primed)
    assert d.pose_cam.allclose(cib.inverse().compose(d.pose_base), atol=1e-9)


def test_empty_image_gives_no_detection(setup):
    cam, cib, _ = setup
    img = np.full((480, 640), 128, np.uint8)
    res = Detector(FLAT, cam, cib).detect(img)
    assert res.detections == [] and res.counts["image_features"] == 0


def test_empty_pose_space_gives_empty_result(setup):
    cam, cib, model = setup
    _, img = _scene(setup, 0)
    from bpcsp.geometry import PoseArray

    bp = prime(model, cam, cib, PoseArray.empty())
    res = sense(img, bp)
    assert len(bp) == 0 and res.detections == []
