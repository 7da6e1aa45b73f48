"""Partly hidden and edge-on covers on a bound wall's line
(bpcsp.detectors._line_partial), against the renderer's ground truth: seeded
sweeps with a success threshold on the taped covers (45 and 85 degrees), the
relocation of a taped sliver, nothing on a plain wall, and the Detector's use."""

from __future__ import annotations

import numpy as np
import pytest

from bpcsp.detectors import Detector
from bpcsp.detectors._line_partial import (PartialParams, opposite_pairs, relocate_edge_on,
                                           sense_line_partial, slit_scores,
                                           slit_scores_each)
from bpcsp.detectors._line_sensing import _LineProjector, sense_line_top_down
from bpcsp.engine import prime
from bpcsp.geometry import PoseArray

from _line_scenes import ONTO, Shifted, frame, on_line

DISTANCES = (1.5, 1.75, 2.0, 2.25)


def _along(det, d, target):
    return float((np.asarray(d.pose_base.xyz) - target) @ det.validator.bound_line().direction)


def _errors(result, det, target):
    if result is None or not result.detections:
        return None
    return abs(_along(det, result.detections[0], target))


def test_taped_cover_at_45_degrees_from_a_pair_of_edges_and_its_sockets():
    """The protocol's challenge cover (white on white, tape over its top-right corner)
    at 45 degrees, the wall bound at its true pose, 8 seeds over the protocol
    distances: found from its top and bottom edges and its sockets in >= 7 of 8
    frames, within 2 cm along the wall in >= 6 of 8 (600 protocol images, 45-degree
    challenge cell: 97.5 % found, all within 2 cm)."""
    errs = []
    for seed in range(8):
        cam, cib, gray, wall, target = frame("challenge", 45, DISTANCES[seed % 4], 500 + seed)
        det = on_line(cam, cib, wall)
        errs.append(_errors(sense_line_partial(gray, det.primed, det.validator, "outlet"),
                            det, target))
    found = [e for e in errs if e is not None]
    assert len(found) >= 7, errs
    assert sum(e <= 0.02 for e in found) >= 6, errs


def test_taped_cover_edge_on_from_the_dark_slits_of_its_sockets():
    """The challenge cover at 85 degrees (its outline at the noise level, 3-5 sigma on
    40 % of its samples): found from the sockets' dark slits in >= 5 of 8 frames, within
    3 cm along the wall in >= 5 of 8 (600 protocol images: 5 % -> 82.5 % found)."""
    errs = []
    for seed in range(8):
        cam, cib, gray, wall, target = frame("challenge", 85, DISTANCES[seed % 4], 600 + seed)
        det = on_line(cam, cib, wall)
        res = sense_line_partial(gray, det.primed, det.validator, "outlet")
        if res is not None:
            assert "dark slit" in res.counts["top_down_partial"]
        errs.append(_errors(res, det, target))
    assert sum(e is not None and e <= 0.03 for e in errs) >= 5, errs


def test_taped_sliver_relocated_to_the_sockets():
    """The green cover under tape at 85 degrees: the outline fit takes the face's
    crease for the near flank (the bevel is under the tape) and sits 4-6 cm along the
    wall, in none of 8 frames within 2 cm; moved to the sockets' dark slits, >= 5 of 8
    are within 2 cm (600 protocol images, 85-degree occlusion strict: 0 -> 70 %)."""
    before, after = [], []
    for seed in range(8):
        cam, cib, gray, wall, target = frame("occlusion", 85, DISTANCES[seed % 4], 700 + seed)
        det = on_line(cam, cib, wall)
        res = sense_line_top_down(gray, det.primed, det.validator, "outlet")
        before.append(_errors(res, det, target))
        if res is not None:
            relocate_edge_on(gray, det.primed, det.validator, res)
        after.append(_errors(res, det, target))
    assert sum(e is not None and e <= 0.02 for e in before) <= 2, before
    assert sum(e is not None and e <= 0.02 for e in after) >= 5, after


def test_relocation_leaves_a_well_fitting_sliver_alone():
    """An untaped cover at 85 degrees fits its silhouette (residual < 1.15 px): the
    relocation does not move it (the slits of a green cover are 2-3 cm off)."""
    for seed in range(3):
        cam, cib, gray, wall, target = frame("easy", 85, DISTANCES[seed], 800 + seed)
        det = on_line(cam, cib, wall)
        res = sense_line_top_down(gray, det.primed, det.validator, "outlet")
        assert res is not None and res.detections
        xyz = np.array(res.detections[0].pose_base.xyz)
        relocate_edge_on(gray, det.primed, det.validator, res)
        assert np.allclose(res.detections[0].pose_base.xyz, xyz)


@pytest.mark.parametrize("scenario", ["challenge", "occlusion", "low-contrast"])
def test_no_partial_detection_on_plain_wall(scenario):
    """The line primed 6 in above the cover (plain wall, tape reaching into it) at 0, 45
    and 85 degrees, one seed (two until the CI budget): neither a pair of edges with
    sockets nor a dark slit is accepted there."""
    for angle in (0, 45, 85):
        for seed in range(1):
            cam, cib, gray, wall, _ = frame(scenario, angle, (1.5, 2.0)[seed], 900 + seed)
            det = on_line(cam, cib, wall)
            shifted = Shifted(det.validator, 6 * 0.0254)
            xyz = det.primed.poses_base.xyz + [0.0, 0.0, shifted.dz]
            samples = PoseArray.from_euler(xyz, det.primed.poses_base.euler[:, 0])
            primed = prime(det.target.model, cam, cib, samples)
            res = sense_line_partial(gray, primed, shifted, "outlet")
            assert res is None or not res.detections, (angle, seed, res.counts)


def test_detector_finds_the_taped_cover_by_default():
    """The default method end to end on a 45-degree challenge frame: the cover is found
    (within 2 cm) and the record says how (``top_down_partial``)."""
    cam, cib, gray, _, target = frame("challenge", 45, 1.5, 502)
    det = Detector("outlet", cam, cib, ontology=ONTO)
    res = det.detect(gray)
    assert res.detections, [d.reason for d in res.rejected]
    assert np.linalg.norm(res.detections[0].pose_base.xyz - target) < 0.02
    assert "top_down_partial" in res.counts or "top_down_line" in res.counts


def test_opposite_pairs_of_the_outlet():
    model = Detector("outlet", *frame("easy", 0, 2.0, 1)[:2], ontology=ONTO).target.model
    assert sorted(opposite_pairs(model)) == [(0, 2), (1, 3)]


def test_slit_scores_peak_at_the_true_cover():
    """On an 85-degree challenge frame the dark-slit score along the true line peaks
    within 3 cm of the cover, at >= 18 noise sigma, and is below 10 sigma beyond 10 cm."""
    cam, cib, gray, wall, target = frame("challenge", 85, 1.75, 604)
    det = on_line(cam, cib, wall)
    line = det.validator.bound_line()
    proj = _LineProjector(cam, cib, line.yaw)
    ds = np.arange(-0.3, 0.3, 0.004)
    xyz = target[None] + ds[:, None] * line.direction[None]
    from bpcsp.features import FrameGradient

    sigma = FrameGradient.from_gray(gray).sigma
    score, _, _ = slit_scores(gray, det.target.model, proj, xyz, PartialParams(), sigma)
    k = int(np.argmax(score))
    assert abs(ds[k]) <= 0.03 and score[k] >= 18, (ds[k], score[k])
    assert np.max(score[np.abs(ds) > 0.10]) < 10
    # the frame sampled once for several variants: each the same bytes as its own call
    # (the plate check asks with and without the bands)
    for kw in ({}, {"dark_wall_sigma": 3.0}, {"noise_model": True}):
        each = slit_scores_each(gray, det.target.model, proj, xyz, PartialParams(), sigma,
                                bands=(True, False), **kw)
        for b, got in zip((True, False), each):
            want = slit_scores(gray, det.target.model, proj, xyz, PartialParams(), sigma,
                               bands=b, **kw)
            assert all(g.tobytes() == w.tobytes() for g, w in zip(got, want)), (kw, b)
