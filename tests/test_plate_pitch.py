"""A duplex cover's openings, not a data jack's; a plate ends, a cord does not (issue 16,
items 3-4): the two checks added to the plate check, against the renderer's ground
truth and a drawn cord."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from _plates import swapped
from bpcsp.detectors import get_target
from bpcsp.features import to_gray
from bpcsp.detectors._plate_check import check_plates
from bpcsp.detectors._plate_ends import plate_ends, plate_ends_reasons
from bpcsp.detectors._socket_pitch import pitch_reasons, socket_pitch
from bpcsp.geometry import Pose
from bpcsp.io import parse_camera_pose
from bpcsp.synth import default_camera, make_scene, render_scene
from bpcsp.synth._scene import OUTLET_HEIGHT


CAM = default_camera()
MODEL = get_target("outlet").model


def _pose(rec):
    return Pose(rec["xyz"], rec["quat_xyzw"])


@pytest.mark.slow
def test_data_jacks_fail_the_pitch_and_covers_pass_seeded_sweep():
    # a data jack at the cover's place against the cover itself, the same rooms, at 0
    # and 45 degrees and 1.5-2.25 m, seeds 0-1 (0-3 until the CI budget): the openings'
    # extent along the plate's height is the model's scaled by about 0.7 for the jack
    # and about 1 for the cover.  Measured on seeds 0-3: 15 of 16 jacks rejected, 16 of
    # 16 covers passed; the bars are fractions of the images (seeds 0-1 pass them)
    jacks = covers = n = 0
    scales = []
    for seed in range(2):
        for angle, distance in ((0, 1.5), (45, 2.25), (0, 2.0), (45, 1.75)):
            scen = ("room", "room-plates")[seed % 2]
            img, gt = render_scene(swapped("data_jack", angle, seed, scen, distance))
            cib = parse_camera_pose(gt["camera_pose"])
            why = pitch_reasons(img, MODEL, CAM, cib, [_pose(gt["objects"][0])])[0]
            jacks += why is not None
            assert why is None or "data jack" in why, why
            img, gt = render_scene(make_scene(scen, angle, distance, 0, seed=seed))
            cib = parse_camera_pose(gt["camera_pose"])
            o = [o for o in gt["objects"] if o["entity"] == "outlet"][0]
            m = socket_pitch(img, MODEL, CAM, cib, _pose(o))
            scales.append(m[0])
            covers += pitch_reasons(img, MODEL, CAM, cib, [_pose(o)])[0] is None
            n += 1
    assert jacks >= 0.8 * n and covers >= n - 1, (jacks, covers, n, scales)
    assert np.median(scales) >= 0.9, scales


def test_taped_protocol_covers_pass_the_pitch():
    # tape over one socket leaves the other: the test is undetermined, never a reject
    for seed in range(3):
        for angle in (0, 45):
            img, gt = render_scene(make_scene("occlusion", angle, 1.75, 0, seed=seed))
            o = [o for o in gt["objects"] if o["entity"] == "outlet"][0]
            cib = parse_camera_pose(gt["camera_pose"])
            assert pitch_reasons(img, MODEL, CAM, cib, [_pose(o)])[0] is None, (seed, angle)


def _edge_on_scene():
    """A room scene at 85 degrees with its camera and the cover's true pose."""
    img, gt = render_scene(make_scene("room", 85, 1.75, 0, seed=0))
    cib = parse_camera_pose(gt["camera_pose"])
    o = [o for o in gt["objects"] if o["entity"] == "outlet"][0]
    return img, cib, _pose(o)


def _draw_vertical(img, cib, pose, z0, z1, shift_m=0.05, width=2, value=40):
    """Draw a dark vertical structure on the wall, ``shift_m`` along it from the
    cover, from height z0 to z1 (m): a cord when long, a plate's sliver when short."""
    out = img.copy()
    R = pose.rotation.as_matrix()
    base = np.asarray(pose.xyz, float) + shift_m * R[:, 1]
    for z in np.linspace(z0, z1, 400):
        p = base.copy()
        p[2] = z
        u, v = CAM.project_points(cib.inverse().apply(p[None]))[0]
        iu, iv = int(round(u)), int(round(v))
        if 0 <= iv < out.shape[0] and 0 <= iu < out.shape[1] - width:
            out[iv, iu:iu + width] = value
    fit = Pose(base, pose.quat_xyzw) if hasattr(pose, "quat_xyzw") else \
        Pose(base, pose.rotation.as_quat())
    return out, fit


def test_a_cord_down_the_wall_is_not_a_plate_a_plate_length_sliver_is_judged():
    img, cib, pose = _edge_on_scene()
    gray = np.ascontiguousarray(to_gray(img))
    # a cord from 1 m down to the floor, a fit on it at 12 in: the image above and
    # below continues it
    cord, fit = _draw_vertical(gray, cib, pose, 0.0, 1.0)
    why = plate_ends_reasons(cord, MODEL, CAM, cib, [fit])[0]
    assert why is not None and why.startswith("plate_ends:"), plate_ends(
        cord, MODEL, CAM, cib, fit)
    # the same dark structure only as long as the plate: it ends, not judged a line
    short, fit = _draw_vertical(gray, cib, pose, OUTLET_HEIGHT - 0.06, OUTLET_HEIGHT + 0.06)
    assert plate_ends_reasons(short, MODEL, CAM, cib, [fit])[0] is None, plate_ends(
        short, MODEL, CAM, cib, fit)


def test_true_covers_edge_on_end_seeded_sweep():
    # at the renderer's true poses at 85 degrees (room scenarios, seeds 0-3), the
    # image above and below a cover does not continue it
    ok = n = 0
    for seed in range(4):
        for scen in ("room", "room-clutter", "room-plates"):
            img, gt = render_scene(make_scene(scen, 85, 1.75, 0, seed=seed))
            cib = parse_camera_pose(gt["camera_pose"])
            o = [o for o in gt["objects"] if o["entity"] == "outlet"][0]
            ok += plate_ends_reasons(img, MODEL, CAM, cib, [_pose(o)])[0] is None
            n += 1
    assert ok >= n - 1, (ok, n)


def test_the_plate_check_names_the_new_reasons():
    # the plate check runs both: a data jack square on fails with the pitch named
    img, gt = render_scene(swapped("data_jack", 0, 0, "room", 1.5))
    cib = parse_camera_pose(gt["camera_pose"])
    why = check_plates(img, MODEL, CAM, cib, [_pose(gt["objects"][0])])[0]
    assert why is not None and why.startswith("inner_features:"), why


def test_a_plate_whose_openings_are_unresolved_is_undetermined_not_an_error():
    # a plate lying on the floor (a power strip's pose) seen from the robot's camera:
    # its centre line runs along the line of sight, the openings span under a pixel,
    # the smoothing kernel is longer than the profile (an IndexError before)
    cam = default_camera()
    cib = Pose([0.148, 0.0, 0.499], [0.5614621, -0.5614621, 0.4298376, -0.4298376])
    model = get_target("outlet").model
    gray = np.full((cam.height, cam.width), 128, np.uint8)
    flat = Pose([1.694, -0.548, 0.036], [0.5333581, 0.4642511, 0.5333581, -0.4642511])
    assert socket_pitch(gray, model, cam, cib, flat) is None
    assert pitch_reasons(gray, model, cam, cib, [flat]) == [None]


@given(st.integers(8, 300), st.integers(1, 12), st.integers(1, 5), st.integers(0, 2**31 - 1))
@settings(max_examples=60, deadline=None)
def test_the_templates_are_smoothed_as_np_convolve_does(n, half, rows, seed):
    from bpcsp.detectors._pitch_templates import convolve_rows

    rng = np.random.default_rng(seed)
    kern = np.exp(-0.5 * (np.arange(-half, half + 1) / max(half / 3, 0.5)) ** 2)
    kern /= kern.sum()
    if len(kern) >= n:
        return
    t = (rng.random((rows, n)) > 0.7).astype(float)
    want = np.stack([np.convolve(r, kern, mode="same") for r in t])
    np.testing.assert_allclose(convolve_rows(t, kern), want, atol=1e-12)
