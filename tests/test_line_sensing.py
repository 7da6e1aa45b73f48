"""Top-down sensing on a bound wall's line (bpcsp.detectors._line_sensing), against the
renderer's ground truth: the along-wall error of the refined pose, seeded sweeps with a
success threshold, no detection on plain wall, and the Detector's use of it."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from bpcsp.detectors import Detector, detect_wall
from bpcsp.detectors._line_sensing import LineSensingParams, sense_line_top_down
from bpcsp.engine import prime
from bpcsp.errors import InputError
from bpcsp.features import FrameGradient, polarity_towards, sense_edges
from bpcsp.geometry import PoseArray

from _line_scenes import ONTO, Shifted, frame, on_line



def _along_error(det, result, target):
    """Along-wall error (m) of the first detection, None without one."""
    if result is None or not result.detections:
        return None
    line = det.validator.bound_line()
    return float((result.detections[0].pose_base.xyz - target) @ line.direction)


@pytest.mark.parametrize("scenario", ["easy", "low-contrast"])
def test_edge_on_85_degrees_along_wall_error_on_the_true_wall(scenario):
    """85 degrees (the cover a sliver 2-4 px wide), the wall bound at its true pose,
    8 seeds over the protocol distances: the refined pose is found in >= 7 of 8 frames
    and its along-wall error is within 2 cm in >= 6 of 8 (easy: 1 cm).  Before this
    sensor the bottom-up path was 25-32 mm off along the wall on easy frames (quick
    set), seen edge-on the support is flat over +-5 cm and only the measured offsets
    place the sliver."""
    errs = []
    for seed in range(8):
        cam, cib, gray, wall, target = frame(scenario, 85, (1.5, 1.75, 2.0, 2.25)[seed % 4],
                                              100 + seed)
        det = on_line(cam, cib, wall)
        res = sense_line_top_down(gray, det.primed, det.validator, "outlet")
        errs.append(_along_error(det, res, target))
    found = [abs(e) for e in errs if e is not None]
    assert len(found) >= 7, errs
    bound = 0.01 if scenario == "easy" else 0.02
    assert sum(e <= bound for e in found) >= 6, errs


@pytest.mark.slow
def test_square_on_and_oblique_sweep_within_5_mm_along_the_wall():
    """0 and 45 degrees, easy and decoy, 3 seeds each, the detected wall (the default
    path end to end): every frame found top-down (no bottom-up fallback) and >= 90 %
    within 5 mm along the wall."""
    errs, fallback = [], 0
    for scenario in ("easy", "decoy"):
        for angle in (0, 45):
            for seed in range(3):
                cam, cib, gray, _, target = frame(scenario, angle, (1.5, 1.75, 2.25)[seed],
                                                   200 + seed)
                wall = detect_wall(gray, cam, cib)
                assert wall, wall.reason
                det = on_line(cam, cib, wall.pose)
                res = sense_line_top_down(gray, det.primed, det.validator, "outlet")
                fallback += res is None or not res.detections
                errs.append(_along_error(det, res, target))
    assert fallback == 0, errs
    assert np.mean([e is not None and abs(e) <= 0.005 for e in errs]) >= 0.9, errs


@pytest.mark.parametrize("scenario", ["easy", "low-contrast", "occlusion"])
def test_no_detection_on_plain_wall(scenario):
    """The line primed 6 in above the cover (plain wall; the outline's top edge is 1.25 in
    below it), at 0, 45 and 85 degrees, one seed (two until the CI budget): nothing is
    accepted -- a single long line or noise never supplies 3 of 4 measured edges."""
    for angle in (0, 45, 85):
        for seed in range(1):
            cam, cib, gray, wall, _ = frame(scenario, angle, (1.5, 2.0)[seed], 300 + seed)
            det = on_line(cam, cib, wall)
            shifted = Shifted(det.validator, 6 * 0.0254)
            xyz = det.primed.poses_base.xyz + [0.0, 0.0, shifted.dz]
            samples = PoseArray.from_euler(xyz, det.primed.poses_base.euler[:, 0])
            primed = prime(det.target.model, cam, cib, samples)
            res = sense_line_top_down(gray, primed, shifted, "outlet")
            assert res is None or not res.detections, (angle, seed, res.detections[0])


def test_detector_senses_the_line_top_down_and_falls_back_bottom_up():
    """The default method: on a rendered frame the line is sensed top-down (no image
    features extracted); with the top-down sensor switched off the same frame goes
    through the bottom-up features and finds the same cover within 5 mm."""
    cam, cib, gray, _, target = frame("easy", 0, 1.75, 400)
    det = Detector("outlet", cam, cib, ontology=ONTO)
    assert det.method == "priming+wall"
    res = det.detect(gray)
    assert "top_down_line" in res.counts and "features" not in res.times_ms, res.counts
    assert res.detections and np.linalg.norm(res.detections[0].pose_base.xyz - target) < 0.01
    det.hierarchy = replace(det.hierarchy, line_sensing=None)
    bottom_up = det.detect(gray)
    assert "features" in bottom_up.times_ms
    assert np.linalg.norm(bottom_up.detections[0].pose_base.xyz
                          - res.detections[0].pose_base.xyz) < 0.005


@pytest.mark.parametrize("field, value", [("min_support", 1.5), ("min_edges", 0),
                                          ("clip_px", -1.0), ("coarse_px", 0.0),
                                          ("max_candidates", 0)])
def test_params_errors_name_the_field(field, value):
    with pytest.raises(InputError) as e:
        LineSensingParams(**{field: value})
    assert e.value.field == field


def test_choose_sign_per_edge_and_its_error():
    """``choose_sign="edge"``: a plate the colour of its wall with a lit rim inside its
    left edge and a bright strip outside its right edge (inside brighter on the left,
    darker on the right).  One sign per edge supports both vertical edges, one sign
    per plate only one of them.  An unknown rule is an InputError."""
    img = np.full((60, 90), 120, np.uint8)
    img[10:50, 20:30] = 180          # a lit rim inside the left edge (x = 20)
    img[10:50, 60:70] = 180          # a bright strip outside the right edge (x = 60)
    grad = FrameGradient.from_gray(img)
    # the two vertical edges of one plate, normals pointing outwards-left / right
    p1 = np.array([[20.0, 12.0], [60.0, 48.0]])
    p2 = np.array([[20.0, 48.0], [60.0, 12.0]])
    pol = polarity_towards(p1, p2, np.array([40.0, 30.0]), 1)       # inside brighter
    per_edge = sense_edges(grad, p1, p2, polarity=pol, choose_sign="edge")
    per_plate = sense_edges(grad, p1, p2, polarity=pol, choose_sign=True)
    assert np.all(per_edge.support >= 0.9), per_edge.support
    assert np.min(per_plate.support) <= 0.1, per_plate.support
    with pytest.raises(InputError) as e:
        sense_edges(grad, p1, p2, polarity=pol, choose_sign="sample")
    assert e.value.field == "choose_sign"
