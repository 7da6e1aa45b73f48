"""Each detection's record carries its pose covariance (issue 13, item 6): from the image
edges at the refined pose, on the wall's line when bound.  Checked against the
renderer's ground truth: the errors it claims are the errors it makes."""

from __future__ import annotations

import numpy as np

from bpcsp.detectors import Detector
from bpcsp.io import parse_camera_pose
from bpcsp.synth import default_camera, make_scene, render_scene


def _run(scenario, target, cases, seed):
    """(error (x, y, z, yaw), sigma of the same, record) per detection of ``target``
    matched to its truth."""
    cam = default_camera()
    out = []
    for angle, dist, rep in cases:
        img, gt = render_scene(make_scene(scenario, angle, dist, rep, seed=seed))
        cib = parse_camera_pose(gt["camera_pose"])
        res = Detector(target, cam, cib).detect(img)
        truth = [o for o in gt["objects"] if o["entity"] == target][0]
        for d in res.detections:
            if d.entity != target:
                continue
            rec = d.to_dict(parent=res.parent)
            err = np.r_[np.subtract(rec["xyz"], truth["xyz"]),
                        (rec["rpy"][2] - truth["rpy"][2] + np.pi) % (2 * np.pi) - np.pi]
            if np.linalg.norm(err[:3]) > 0.2:          # not this target: a false one
                continue
            c = np.asarray(rec["covariance"], float).reshape(6, 6)
            out.append((err, np.sqrt(np.diag(c)[[0, 1, 2, 5]]), c))
    return out


def test_a_covariance_is_a_covariance():
    found = _run("easy", "outlet", [(0, 1.5, 0), (45, 2.0, 0)], seed=1)
    assert found
    for _, _, c in found:
        assert np.allclose(c, c.T)
        assert np.linalg.eigvalsh(c).min() > 0


def test_bound_outlet_errors_within_three_sigma():
    # on the wall's line: (s, z) from the edges, yaw and the wall's distance from the
    # wall; the claimed sigma bounds the error in >= 90% of components (seeds 2)
    cases = [(a, d, 0) for a in (0, 45) for d in (1.5, 1.75, 2.0, 2.25)]
    found = _run("easy", "outlet", cases, seed=2)
    assert len(found) >= 7
    inside = np.array([np.abs(e) <= 3 * s + 1e-4 for e, s, _ in found])
    assert inside.mean() >= 0.9, inside
    # and it is not vacuous: the bound wall's position is claimed to centimetres
    assert np.median([s[:2].max() for _, s, _ in found]) < 0.03


def test_square_on_switch_yaw_is_reported_as_unknown():
    # a 2.75 in plate seen square on, the floor out of view (the camera raised to the
    # switch): its width changes by cos(yaw), to second order, so the edges do not fix
    # yaw; the record says so (sigma >= 5 degrees) and the error stays inside 3 sigma
    cases = [(0, d, r) for d in (1.5, 1.75, 2.0, 2.25) for r in (0, 1)]
    found = _run("switch-high", "light_switch", cases, seed=8)
    assert len(found) >= 6
    yaw_err = np.degrees(np.abs([e[3] for e, _, _ in found]))
    yaw_sig = np.degrees([s[3] for _, s, _ in found])
    assert np.median(yaw_sig) >= 5.0, yaw_sig
    assert np.mean(yaw_err <= 3 * yaw_sig) >= 0.9, (yaw_err, yaw_sig)


def test_a_cover_placed_by_its_openings_still_reports_a_covariance():
    # a taped cover seen edge on is placed on the line by its openings' dark slits, with
    # no fitted outline edges: the record still carries a covariance, edge on one pixel
    # of image motion along the wall (centimetres), and the error is inside 3 sigma
    found = _run("challenge", "outlet", [(85, 2.0, 1), (45, 2.0, 1)], seed=1)
    assert len(found) == 2
    for err, sig, c in found:
        assert np.all(np.isfinite(c)) and np.all(np.abs(err[:3]) <= 3 * sig[:3] + 1e-4)
