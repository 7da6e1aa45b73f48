"""The wall detector's occlusion evidence (bpcsp.detectors._wall_evidence): a wall's
plane hides the floor behind it, a seam or a card's edge does not.

Ground truth twice: textures painted on the floor plane through the camera model
(receding stripes, a seam, a plain wall standing on the floor), where the answer is
known by construction, and rendered scenes of the synthesizer (bare floors and cards:
no wall; walls without a baseboard: the wall within 2 cm / 1 degree)."""

from __future__ import annotations

from dataclasses import replace

import cv2
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from bpcsp.detectors import WallParams, detect_wall
from bpcsp.detectors import _wall_evidence as ev
from bpcsp.detectors._wall_view import _View
from bpcsp.errors import InputError
from bpcsp.evaluate._wall_measure import wall_errors
from bpcsp.geometry import Pose
from bpcsp.io import parse_camera_pose
from bpcsp.synth import default_camera, make_scene, render_scene

CAM = default_camera()
# the protocol's camera height, looking along +X, pitched 12 degrees down
_TH = np.radians(12.0)
POSE = Pose.from_rotation([0.0, 0.0, 0.49], Rotation.from_matrix(np.array(
    [[0.0, -np.sin(_TH), np.cos(_TH)], [-1.0, 0.0, 0.0], [0.0, -np.cos(_TH), -np.sin(_TH)]])))
RHO = 1.6                     # the candidate line: x = RHO on the floor (normal toward -X)
PHI = np.pi                   # its normal angle (toward the camera at the origin)


def _floor_xy():
    """Floor points (H, W, 2) of every pixel (NaN above the horizon)."""
    u, v = np.meshgrid(np.arange(CAM.width, dtype=float), np.arange(CAM.height, dtype=float))
    view = _View(CAM, POSE)
    xy, ok = view.floor_points(np.stack([u, v], -1), 50.0)
    return np.where(ok[..., None], xy, np.nan)


def _image(wall: bool, seam: bool = True, seed: int = 0) -> np.ndarray:
    """Receding stripes (lines along X, 12 cm apart) on the floor; a dark seam across at
    x = RHO; with ``wall`` a plain wall standing on that line (everything whose floor
    point lies beyond it, and above the horizon); sensor noise."""
    rng = np.random.default_rng(seed)
    xy = _floor_xy()
    y = np.nan_to_num(xy[..., 1], nan=0.0)
    img = 120.0 + 30.0 * (np.mod(y, 0.12) < 0.06)
    if seam:
        img = np.where(np.abs(np.nan_to_num(xy[..., 0], nan=99.0) - RHO) < 0.004, 70.0, img)
    if wall:
        beyond = ~np.isfinite(xy[..., 0]) | (np.nan_to_num(xy[..., 0], nan=99.0) > RHO)
        img = np.where(beyond, 200.0, img)
    img = cv2.GaussianBlur(img.astype(np.float32), (0, 0), 0.8)
    return np.clip(img + rng.normal(0.0, 2.0, img.shape), 0, 255).astype(np.uint8)


def _assess(img):
    view = _View(CAM, POSE)
    fg = ev.FloorGradient(img)
    smooth = cv2.GaussianBlur(img.astype(np.float32), (0, 0), 1.0)
    return ev.assess(view, fg, smooth, PHI, RHO, -0.5, 0.5, (-0.5, 0.5), 0, 30.0, 6.0)


def test_the_floor_scene_is_as_built():
    # the seam's line projects inside the image and the stripes recede (sanity of the
    # construction the tests below rely on)
    view = _View(CAM, POSE)
    uv = view.project(np.array([[RHO, -0.5, 0.0], [RHO, 0.5, 0.0]]))
    assert np.isfinite(uv).all() and (uv[:, 1] > 240).all() and (uv[:, 1] < 470).all()
    assert abs(uv[0, 1] - uv[1, 1]) < 1.0              # a horizontal image line


def test_receding_stripes_are_anisotropic_and_noise_is_not():
    view = _View(CAM, POSE)
    n = np.array([np.cos(PHI), np.sin(PHI)])
    s = np.linspace(-0.5, 0.5, 48)
    d = np.linspace(0.05, 0.4, 10)
    fxy = view.c2 - RHO * n + s[None, :, None] * np.array([-n[1], n[0]]) + d[:, None, None] * n
    striped = ev.anisotropy(view, ev.FloorGradient(_image(False, seam=False)), fxy, n)[0]
    noise = np.clip(128 + np.random.default_rng(1).normal(0, 6, (CAM.height, CAM.width)),
                    0, 255).astype(np.uint8)
    plain = ev.anisotropy(view, ev.FloorGradient(noise), fxy, n)[0]
    assert striped > 3.0
    assert 0.6 < plain < 1.6


def test_a_seam_is_not_a_wall_and_a_wall_is():
    seam = _assess(_image(wall=False))
    assert seam["verdict"] is not None
    assert seam["corr_near"] > 0.65 or seam["aniso_near"] > 1.5
    wall = _assess(_image(wall=True))
    assert wall["verdict"] is None, wall
    assert wall["corr_near"] < 0.3 and wall["aniso_near"] < 1.5


def test_an_edge_ending_inside_the_frame_at_no_corner_is_rejected_with_the_extent_rule():
    view = _View(CAM, POSE)
    img = _image(wall=True)
    fg = ev.FloorGradient(img)
    smooth = cv2.GaussianBlur(img.astype(np.float32), (0, 0), 1.0)
    # seen over [-0.3, 0.3] of a line visible over [-1, 1]: neither end explained --
    # rejected with the extent rule on (min_ends_explained=1), not by default (off: a
    # free-standing panel is bounded too)
    on = ev.EvidenceParams(min_ends_explained=1)
    short = ev.assess(view, fg, smooth, PHI, RHO, -0.3, 0.3, (-1.0, 1.0), 0, 30.0, 6.0, on)
    assert short["ends_explained"] == 0 and "ends inside" in short["verdict"]
    corner = ev.assess(view, fg, smooth, PHI, RHO, -0.3, 0.3, (-1.0, 1.0), 1, 30.0, 6.0, on)
    assert corner["ends_explained"] == 1 and corner["verdict"] is None
    default = ev.assess(view, fg, smooth, PHI, RHO, -0.3, 0.3, (-1.0, 1.0), 0, 30.0, 6.0)
    assert default["ends_explained"] == 0 and default["verdict"] is None


def test_evidence_params_are_checked():
    with pytest.raises(InputError):
        ev.EvidenceParams(min_continue_corr=-1.0)
    with pytest.raises(InputError):
        WallParams(occlusion_evidence="yes")


@pytest.fixture(scope="module")
def floors():
    out = []
    for scenario in ("nowall-floor", "nowall-card"):
        for angle in (0, 45, 85):
            for seed in (0, 1, 2):
                img, gt = render_scene(make_scene(scenario, angle, 1.75, 0, seed=seed))
                out.append((img, parse_camera_pose(gt["camera_pose"])))
    return out


@pytest.mark.slow
def test_bare_floors_and_cards_get_fewer_walls(floors):
    # a seeded sweep of wall-less floors and cards (18 images, seeds 0-2): with the
    # occlusion evidence at most 45 % get a wall (6 of 18 when written; without it 10
    # of 18), and fewer than without it; every rejection is recorded with its reason
    def rate(p):
        res = [detect_wall(img, CAM, pose, params=p) for img, pose in floors]
        return sum(map(bool, res)) / len(res), res
    on, res_on = rate(WallParams())
    # without it (and without the order evidence of _wall_order, which turns down
    # some of the same seams, and the confidence floor)
    off, _ = rate(replace(WallParams(), occlusion_evidence=False, order_evidence=False,
                          min_confidence=0.0))
    assert on <= 0.45 and on < off, (on, off)
    rejected = [x for r in res_on for x in r.to_dict()["rejected"]]
    assert rejected and all(isinstance(x["reason"], str) and x["reason"] for x in rejected)


@pytest.mark.slow
def test_walls_without_baseboard_are_kept():
    # no baseboard: the boundary alone, the occlusion evidence must not reject it;
    # within 2 cm / 1 degree in at least 75 % of a seeded sweep (7 of 8 when written),
    # as often as without the evidence
    def ok_rate(p):
        n = ok = 0
        for angle in (0, 45):
            for dist in (1.5, 2.0):
                for seed in (0, 1):
                    img, gt = render_scene(make_scene("wall-nobase", angle, dist, 0, seed=seed))
                    if not gt.get("floor_line_visible", True):
                        continue
                    cam = parse_camera_pose(gt["camera_pose"])
                    r = detect_wall(img, CAM, cam, params=p)
                    n += 1
                    if r:
                        a, d = wall_errors(r.pose, Pose(gt["wall"]["xyz"],
                                                        gt["wall"]["quat_xyzw"]), cam)
                        ok += np.degrees(a) <= 1.0 and d <= 0.02
        return ok / max(n, 1), n
    on, n = ok_rate(WallParams())
    off, _ = ok_rate(replace(WallParams(), occlusion_evidence=False))
    assert n >= 6
    assert on >= 0.75 and on >= off - 1e-9, (on, off)
