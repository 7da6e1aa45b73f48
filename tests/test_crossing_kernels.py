"""The crossing-line evidence's compiled kernels (bpcsp.detectors._crossing_kernels)
against their numpy reference (``_wall_crossing.USE_KERNELS = False``): the same
measurement on rendered floors with seams, cards and wall variants, on every candidate
the detector tests, and on drawn crossing lines at random poses (hypothesis)."""

from __future__ import annotations

import numpy as np

from bpcsp.detectors import _wall_crossing as cross
from bpcsp.detectors import detect_wall
from bpcsp.detectors._wall_evidence import FloorGradient
from bpcsp.detectors._wall_view import _View
from bpcsp.io import parse_camera_pose
from bpcsp.synth import default_camera

from _walls import sweep

CAM = default_camera()
_MEASURE = cross.crossing_behind


def _both(*args, **kw):
    """crossing_behind compiled and by its numpy reference."""
    old = cross.USE_KERNELS
    try:
        cross.USE_KERNELS = True
        got = _MEASURE(*args, **kw)
        cross.USE_KERNELS = False
        ref = _MEASURE(*args, **kw)
    finally:
        cross.USE_KERNELS = old
    return got, ref


def test_the_detectors_candidates_measure_the_same_compiled(monkeypatch):
    # every crossing_behind call the detector makes on rendered rooms, bare floors,
    # cards and wall variants: the compiled measurement is the reference's
    data = []
    for scenario in ("room", "nowall-floor", "nowall-card", "wall-nobase", "easy"):
        data += sweep(scenario, (0.0, 45.0), (1.0, 2.0), (12,))
    calls = []

    def check(*a, **k):
        got, ref = _both(*a, **k)
        calls.append((got, ref))
        return got

    monkeypatch.setattr(cross, "crossing_behind", check)
    for img, gt in data:
        detect_wall(img, CAM, parse_camera_pose(gt["camera_pose"]))
    monkeypatch.undo()
    assert len(calls) >= 20          # (seed 12 alone: passes; seed 11 reads no seam)
    assert sum(ref["cross_behind"] > 0 for _, ref in calls) >= 1   # seams were read
    for got, ref in calls:
        assert got == ref


def _floor(view, phi, rho, spacing, width, contrast, rng):
    import cv2
    n = np.array([np.cos(phi), np.sin(phi)])
    u = np.array([-n[1], n[0]])
    foot0 = view.c2 - rho * n
    img = rng.normal(128, 2.0, (CAM.height, CAM.width))
    img = np.clip(img, 0, 255).astype(np.uint8)
    for s in np.arange(-1.5, 1.5, spacing):
        a, b = foot0 + s * u - 0.01 * n, foot0 + s * u - 0.6 * n
        uv = view.project(np.array([[*a, 0.0], [*b, 0.0]]))
        if np.isfinite(uv).all() and np.abs(uv).max() < 1e5:
            cv2.line(img, tuple(np.round(uv[0]).astype(int)), tuple(np.round(uv[1]).astype(int)),
                     int(128 - contrast), width, cv2.LINE_AA)
    return img


def _draw(rng):
    return dict(phi_deg=rng.uniform(140.0, 220.0), rho=rng.uniform(0.4, 2.5),
                s=rng.uniform(-1.2, 0.2), length=rng.uniform(0.1, 2.0),
                height=rng.uniform(0.3, 1.4), tilt=rng.uniform(0.0, 0.5),
                spacing=rng.uniform(0.05, 0.4), width=int(rng.integers(1, 3)),
                contrast=rng.uniform(3.0, 60.0), thin=bool(rng.integers(0, 2)))


def test_compiled_equals_the_reference_on_drawn_floors():
    # seeded draws: a camera looking forward and down at random heights and tilts,
    # floor lines across a random candidate drawn behind and in front of it, random
    # spacing, width and contrast over sensor noise; the compiled measurement is the
    # reference's on every draw, and the draws exercise both verdicts
    from scipy.spatial.transform import Rotation

    rng = np.random.default_rng(14)
    found = readable = 0
    for _ in range(40):
        d = _draw(rng)
        pitch = 0.25 + d["tilt"]
        cy, sy = np.cos(pitch), np.sin(pitch)
        # optical frame in base: Z forward and down, X right, Y down
        R = np.array([[0.0, -sy, cy], [-1.0, 0.0, 0.0], [0.0, -cy, -sy]])
        q = Rotation.from_matrix(R).as_quat()
        pose = parse_camera_pose({"xyz": [0.0, 0.0, d["height"]],
                                  "quat_xyzw": [float(v) for v in q]})
        view = _View(CAM, pose)
        phi = np.radians(d["phi_deg"])
        img = _floor(view, phi, d["rho"], d["spacing"], d["width"], d["contrast"], rng)
        fg = FloorGradient(img, 1.0, sensor=1.0)
        cp = cross.CrossingParams(thin_line=d["thin"])
        got, ref = _both(view, fg, phi, d["rho"], d["s"], d["s"] + d["length"], 3.0, cp)
        assert got == ref, d
        found += ref["cross_behind"] > 0
        readable += ref["cross_cols"] >= cp.min_cols
    assert found >= 5 and readable - found >= 3, (found, readable)


def test_a_distorted_camera_takes_the_reference():
    # the kernels serve pinhole cameras; with distortion the numpy path measures
    from dataclasses import replace
    cam = replace(CAM, dist=np.array([-0.1, 0.01, 0.0, 0.0, 0.0]))
    assert cam.has_distortion
    pose = parse_camera_pose({"xyz": [0.0, 0.0, 0.5],
                              "quat_xyzw": [0.5609, -0.5609, 0.4305, -0.4305]})
    view = _View(cam, pose)
    assert cross._kernels(view) is None
    assert cross._kernels(_View(CAM, pose)) is not None
