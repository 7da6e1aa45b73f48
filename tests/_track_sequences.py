"""Short rendered sequences for the tracker tests: one prop wall, the camera moving.

The fixed frame is the scene's wall frame W (its z = 0 plane is the floor, as odom's
is): every frame of a sequence is one :func:`bpcsp.synth.make_scene` view of the same
wall (same scenario and seed, so the same geometry in W) and its camera pose in W.
Until the sequence synthesizer (bpcsp.synth sequences and bags) lands, this is the
tests' own source of frames with ground truth.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bpcsp.geometry import Camera, Pose
from bpcsp.synth import make_scene, render_scene


@dataclass
class SeqFrame:
    """What the tracker reads, plus the truth (stand-in for bpcsp.io.Frame)."""

    stamp: float
    index: int
    name: str
    image: np.ndarray
    camera: Camera
    camera_in_fixed: Pose | None
    base_in_fixed: Pose | None = None
    fixed_frame: str = "odom"
    error: str | None = None
    truth: dict | None = None          # entity -> list of Pose in the fixed frame
    visible: dict | None = None        # entity -> list of bool (fully in view)


def viewpoints(kind: str, n: int) -> list:
    """(angle_deg, distance_m) along a path."""
    t = np.linspace(0.0, 1.0, n)
    if kind == "approach":          # far and oblique to close and square
        return list(zip(60.0 * (1 - t), 3.0 - 1.6 * t))
    if kind == "driveby":           # the object from 84 deg to 10 deg
        return list(zip(84.0 - 74.0 * t, 2.0 - 0.8 * t))
    if kind == "departure":         # mapped square on, then followed to 86 deg
        return list(zip(10.0 + 76.0 * t, 1.2 + 0.8 * t))
    if kind == "static":
        return [(30.0, 1.8)] * n
    raise ValueError(kind)


def render_sequence(scenario: str = "easy", kind: str = "approach", n: int = 10, *,
                    seed: int = 0, rate_hz: float = 10.0, views=None) -> list:
    frames = []
    for i, (ang, dist) in enumerate(views or viewpoints(kind, n)):
        sc = make_scene(scenario, float(ang), float(dist), i, seed=seed)
        image, gt = render_scene(sc)
        truth, visible = {}, {}
        cam_inv = sc.camera_in_wall.inverse()
        for o, g in zip(sc.objects, gt["objects"]):
            truth.setdefault(o["entity"], []).append(o["pose_w"])
            # in view: the whole outline inside the image, 90 % of the face not hidden
            # (a switch's toggle hides a few per cent of its plate)
            uv = sc.camera.project_points(cam_inv.compose(o["pose_w"]).apply(
                o["model"].points))
            inside = bool(np.all(np.isfinite(uv)) and uv.min() >= 1 and
                          np.all(uv.max(0) <= [sc.camera.width - 2, sc.camera.height - 2]))
            visible.setdefault(o["entity"], []).append(
                inside and g.get("visible_fraction", 0) >= 0.9)
        frames.append(SeqFrame(stamp=i / rate_hz, index=i, name=f"{kind}_{i:03d}",
                               image=image, camera=sc.camera,
                               camera_in_fixed=sc.camera_in_wall,
                               base_in_fixed=sc.base_in_wall, truth=truth,
                               visible=visible))
    return frames
