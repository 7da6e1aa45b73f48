"""Top-down primed edge sensing (thesis chapter 7; DESIGN.md 10) against exact ground truth."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from _scenes import INCH, camera_pose, draw_quads, outlet_pose, thesis_camera
from bpcsp.errors import InputError
from bpcsp.features import (FrameGradient, SensingParams, extract_oriented_edges, segment_coverage,
                            polarity_towards, segments_from_projection, sense_edges,
                            silhouette_segments)
from bpcsp.geometry import Pose
from bpcsp.features import to_gray
from bpcsp.model import ObjectModel
from bpcsp.synth import make_scene, render_scene

MODEL = ObjectModel.load("outlet_cover")


def _predicted(camera, camera_in_base, pose):
    uv = camera.project(MODEL.points, camera_in_base.inverse().compose(pose))
    p1, p2, owner, _ = segments_from_projection(uv, MODEL.edges)
    return uv, p1, p2, owner


@pytest.mark.parametrize("angle, distance, seed", [(0, 1.5, 0), (30, 1.2, 1), (-40, 1.0, 2),
                                                   (60, 1.0, 3)])
def test_true_pose_supported_and_offsets_subpixel(angle, distance, seed):
    """An exactly drawn dark plate (8x supersampled, noise 2 gray levels): every edge
    supported and its mean offset within 0.5 px; moved 3 px to the right the two
    vertical edges lose their support and report the shift along their normals."""
    cam, cib = thesis_camera(), camera_pose()
    gt = outlet_pose(distance, angle, cib)
    img = draw_quads(cam, cib, [(gt, (3 * INCH, 4.75 * INCH), 90)], background=170,
                     noise=2.0, seed=seed)
    grad = FrameGradient.from_gray(img)
    uv, p1, p2, owner = _predicted(cam, cib, gt)
    pol = polarity_towards(p1, p2, uv.mean(0), -1)          # the plate is darker
    res = sense_edges(grad, p1, p2, owner=owner, polarity=pol)
    assert np.all(res.support >= 0.9), res.support
    assert np.all(np.abs(res.edge_offset) <= 0.5), res.edge_offset
    assert res.outline_support[0] >= 0.95
    shift = np.array([3.0, 0.0])
    moved = sense_edges(grad, p1 + shift, p2 + shift, owner=owner, polarity=pol)
    d = p2 - p1
    nrm = np.stack([-d[:, 1], d[:, 0]], 1) / np.hypot(d[:, 0], d[:, 1])[:, None]
    vertical = np.abs(nrm[:, 0]) > 0.7
    expect = -(nrm @ shift)
    assert np.all(moved.support[vertical] <= 0.2), moved.support
    np.testing.assert_allclose(moved.edge_offset[vertical], expect[vertical], atol=0.5)
    assert moved.outline_support[0] < res.outline_support[0] - 0.3


@settings(max_examples=40)
@given(offset=st.floats(-2.5, 2.5), angle=st.floats(0, np.pi), contrast=st.floats(15, 80),
       sign=st.sampled_from([-1, 1]))
def test_subpixel_offset_of_a_straight_step(offset, angle, contrast, sign):
    """A straight step edge (supersampled, no noise) at a known sub-pixel distance from
    the prediction: the measured offset is within 0.15 px of it, at any orientation."""
    ss, size = 8, 64
    c = np.array([size / 2, size / 2])
    u = np.array([np.cos(angle), np.sin(angle)])
    n = np.array([-u[1], u[0]])
    yy, xx = np.mgrid[0:size * ss, 0:size * ss]
    px = (np.stack([xx, yy], -1) + 0.5) / ss - 0.5                # pixel coordinates
    side = (px - (c + offset * n)) @ n
    hi = np.where(side > 0, 120.0 + sign * contrast / 2, 120.0 - sign * contrast / 2)
    img = cv2.resize(hi.astype(np.float32), (size, size), interpolation=cv2.INTER_AREA)
    grad = FrameGradient.from_gray(np.clip(img / 255.0, 0, 1).astype(np.float32))
    res = sense_edges(grad, [c - 12 * u], [c + 12 * u], polarity=sign)
    assert res.support[0] > 0.9 or abs(offset) > 1.4
    assert abs(res.edge_offset[0] - offset) <= 0.15, (res.edge_offset[0], offset)
    # the measured points lie on the true line
    pts = res.points[res.found]
    np.testing.assert_allclose((pts - c) @ n, offset, atol=0.25)


def test_noise_model_and_false_alarms_on_pure_noise():
    """On white noise the MAD sigma matches the filter's theoretical gradient noise
    (within 5 %), and random predicted edges are supported at the rate the noise model
    gives (3 sigma, about 3 independent taps per profile: 0.4 %): below 0.6 % of the
    samples with a known polarity, 1 % with either."""
    rng = np.random.default_rng(7)
    noise = 4.0
    img = np.clip(128 + rng.normal(0, noise, (480, 640)), 0, 255).astype(np.float32) / 255
    params = SensingParams()
    grad = FrameGradient.from_gray(img, params=params)
    delta = np.zeros((41, 41), np.float32)
    delta[20, 20] = 1.0
    kern = cv2.Sobel(cv2.GaussianBlur(delta, (0, 0), params.blur_sigma), cv2.CV_32F, 1, 0,
                     ksize=3, scale=0.125)
    expect = noise * float(np.sqrt(np.sum(kern.astype(float) ** 2)))
    assert abs(grad.sigma / expect - 1) < 0.05, (grad.sigma, expect)
    m = 2000
    p1 = rng.uniform([20, 20], [620, 460], (m, 2))
    ang = rng.uniform(0, np.pi, m)
    p2 = p1 + 20 * np.stack([np.cos(ang), np.sin(ang)], 1)
    known = sense_edges(grad, p1, p2, polarity=rng.choice([-1, 1], m))
    either = sense_edges(grad, p1, p2, polarity=0)
    assert known.supported.mean() < 0.006, known.supported.mean()
    assert either.supported.mean() < 0.01, either.supported.mean()
    assert np.all(known.support < 0.35)                # no random edge looks half-there


def test_batched_owners_and_cost_scale_with_outline_length():
    """Many back-projections in one call: per-owner support equals the one-owner
    result, and samples scale with the predicted length (every 2 px)."""
    cam, cib = thesis_camera(), camera_pose()
    gt = outlet_pose(1.5, 20, cib)
    img = draw_quads(cam, cib, [(gt, (3 * INCH, 4.75 * INCH), 90)], background=170)
    grad = FrameGradient.from_gray(img)
    poses = [gt.compose(Pose([0, dy, 0])) for dy in np.linspace(-0.05, 0.05, 11)]
    uv = np.stack([cam.project(MODEL.points, cib.inverse().compose(p)) for p in poses])
    p1, p2, owner, _ = segments_from_projection(uv, MODEL.edges)
    res = sense_edges(grad, p1, p2, owner=owner)
    assert len(res.outline_support) == 11
    assert int(np.argmax(res.outline_support)) == 5
    one = sense_edges(grad, p1[owner == 5], p2[owner == 5])
    assert one.outline_support[0] == pytest.approx(res.outline_support[5])
    length = np.hypot(*(p2 - p1).T).sum()
    assert abs(len(res.base) - length / 2.0) <= len(p1)


def test_roi_gradient_marks_samples_outside_invalid():
    cam, cib = thesis_camera(), camera_pose()
    gt = outlet_pose(1.5, 0, cib)
    img = draw_quads(cam, cib, [(gt, (3 * INCH, 4.75 * INCH), 90)], background=170)
    uv, p1, p2, owner = _predicted(cam, cib, gt)
    lo, hi = uv.min(0), uv.max(0)
    full = sense_edges(FrameGradient.from_gray(img), p1, p2)
    roi = sense_edges(FrameGradient.from_gray(img, roi=(*lo, *hi)), p1, p2)
    np.testing.assert_allclose(roi.support, full.support)
    far = sense_edges(FrameGradient.from_gray(img, roi=(0, 0, 40, 40)), p1, p2)
    assert not far.valid.any() and np.all(far.support == 0)


def test_errors_name_the_parameter():
    with pytest.raises(InputError, match="positive"):
        SensingParams(radius_px=0)
    with pytest.raises(InputError, match="2-D gray"):
        FrameGradient.from_gray(np.zeros((0, 0), np.uint8))
    grad = FrameGradient.from_gray(np.zeros((20, 20), np.uint8))
    with pytest.raises(InputError, match="differ in shape"):
        sense_edges(grad, np.zeros((2, 2)), np.zeros((3, 2)))


# --- rendered scenes (bpcsp.synth), ground truth from the renderer --------------------

def _render(scenario, angle, distance, seed):
    scene = make_scene(scenario, angle, distance, seed % 10, seed=seed)
    img, gt = render_scene(scene)
    cib = Pose(gt["camera_pose"]["xyz"], gt["camera_pose"]["quat_xyzw"])
    o = gt["objects"][0]
    return scene, to_gray(img), cib, Pose(o["xyz"], o["quat_xyzw"])


@pytest.mark.parametrize("scenario, angle", [("easy", 0), ("easy", 45), ("occlusion", 0)])
def test_rendered_true_pose_high_support_shift_drops(scenario, angle):
    """Rendered covers (bevel, shadow, JPEG): at the true pose the outline is supported
    (>= 0.8; with tape >= 0.5), the vertical edges are found within 1 px and the
    others within 2 px (the plate's band: its cast shadow moves the strongest response
    at the bottom edge 1.2-1.6 px below the model's outline at the wall); 3 px to the
    side, support drops by more than 0.3 and the vertical edges report the shift
    within 1 px."""
    for seed in range(3):
        scene, gray, cib, pose = _render(scenario, angle, (1.5, 1.75, 2.0)[seed], seed)
        grad = FrameGradient.from_gray(gray)
        uv, p1, p2, owner = _predicted(scene.camera, cib, pose)
        pol = polarity_towards(p1, p2, uv.mean(0), 1)
        res = sense_edges(grad, p1, p2, owner=owner, polarity=pol, choose_sign=True)
        floor = 0.5 if scenario == "occlusion" else 0.8
        assert res.outline_support[0] >= floor, (seed, res.support)
        seen = res.support >= 0.5
        d = p2 - p1
        nrm = np.stack([-d[:, 1], d[:, 0]], 1) / np.hypot(d[:, 0], d[:, 1])[:, None]
        assert np.all(np.abs(res.edge_offset[seen]) <= 2.0), res.edge_offset
        side = seen & (np.abs(nrm[:, 0]) > 0.7)
        assert np.all(np.abs(res.edge_offset[side]) <= 1.0), res.edge_offset
        shift = np.array([3.0, 0.0])
        # the plate's polarity is what the fit measured (darker or brighter than the wall)
        moved = sense_edges(grad, p1 + shift, p2 + shift, owner=owner,
                            polarity=pol * res.owner_sign[owner])
        assert moved.outline_support[0] < res.outline_support[0] - 0.3
        vertical = (np.abs(nrm[:, 0]) > 0.7) & seen & (moved.n_valid > 0)
        np.testing.assert_allclose(moved.edge_offset[vertical] - res.edge_offset[vertical],
                                   -(nrm @ shift)[vertical], atol=1.0)


def test_edge_on_low_contrast_long_edges_found_top_down_where_canny_misses():
    """85 degrees, low contrast (a white cover on a white wall: a 1.5-3 px sliver),
    8 seeds over the four protocol distances: the two long vertical silhouette edges
    are supported (>= 0.5) top-down in >= 7 of 8 frames each, and in more frames than
    bottom-up Canny (extract_oriented_edges) covers half of them within 1 px."""
    top = np.zeros((8, 2), bool)
    bottom = np.zeros((8, 2), bool)
    for seed in range(8):
        scene, gray, cib, pose = _render("low-contrast", 85, (1.5, 1.75, 2.0, 2.25)[seed % 4],
                                         seed)
        in_cam = cib.inverse().compose(pose)
        p1, p2, owner, me = silhouette_segments(
            MODEL.points, MODEL.edges, MODEL.thickness,
            lambda q: scene.camera.project(q, in_cam))
        centre = 0.5 * (p1.mean(0) + p2.mean(0))
        res = sense_edges(FrameGradient.from_gray(gray), p1, p2, owner=owner,
                          polarity=polarity_towards(p1, p2, centre, 1), choose_sign=True)
        edges = extract_oriented_edges(gray)
        for j, k in enumerate((1, 3)):                   # right and left edges
            top[seed, j] = res.support[me == k][0] >= 0.5
            bottom[seed, j] = segment_coverage(edges, p1[me == k][0], p2[me == k][0]) >= 0.5
    assert np.all(top.sum(0) >= 7), top
    assert top.sum() > bottom.sum(), (top.sum(), bottom.sum())


def test_translation_recovers_a_shift_of_the_prediction():
    """Predicted 2.2 px right and 1.4 px up of an exactly drawn plate: the per-owner
    least-squares translation moves it back within 0.3 px; an unshifted second owner
    in the same call gets ~0."""
    cam, cib = thesis_camera(), camera_pose()
    gt = outlet_pose(1.2, 25, cib)
    img = draw_quads(cam, cib, [(gt, (3 * INCH, 4.75 * INCH), 90)], background=170,
                     noise=2.0, seed=5)
    uv, p1, p2, owner = _predicted(cam, cib, gt)
    shift = np.array([2.2, -1.4])
    q1 = np.concatenate([p1 + shift, p1])
    q2 = np.concatenate([p2 + shift, p2])
    own = np.concatenate([owner, owner + 1])
    pol = polarity_towards(q1, q2, uv.mean(0) + np.repeat([shift, [0, 0]], len(p1), 0), -1)
    res = sense_edges(FrameGradient.from_gray(img), q1, q2, owner=own, polarity=pol)
    t, _, n = res.translation()
    np.testing.assert_allclose(t[0], -shift, atol=0.3)
    np.testing.assert_allclose(t[1], [0, 0], atol=0.3)
    assert n.min() > 20
