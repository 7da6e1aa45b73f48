"""Wall variants of the protocol's scenes for the wall detector's tests (until the
synthesizer has its own wall scenario families): no baseboard, a baseboard exactly the
wall's colour, a dark floor under the light wall, a dark wall over a light floor, and
the wide distorting lens (f = 470 px, k1 = -0.1)."""

from __future__ import annotations

import contextlib
import dataclasses

import numpy as np

from bpcsp.geometry import Camera
from bpcsp.synth import make_scene, render_scene
from bpcsp.synth import _scene as synth_scene

VARIANTS = ("nobase", "samecolour", "darkfloor", "darkwall")


def wide_camera() -> Camera:
    """640x480, f = 470 px, k1 = -0.1 (barrel distortion)."""
    K = np.array([[470.0, 0, 319.5], [0, 470.0, 239.5], [0, 0, 1]])
    return Camera(K, 640, 480, dist=np.array([-0.1, 0.0, 0.0, 0.0, 0.0]))


@contextlib.contextmanager
def _floor_albedo(albedo):
    old = synth_scene.ALBEDO["floor"]
    synth_scene.ALBEDO["floor"] = np.asarray(albedo, float)
    try:
        yield
    finally:
        synth_scene.ALBEDO["floor"] = old


def boundary_in_view(scene, min_px: float = 60.0) -> bool:
    """Whether at least ``min_px`` of the wall's foot (W: x = 0, z = 0 over the prop
    wall's width) is inside the image."""
    wall = next(p for p in scene.primitives if p.name == "wall")
    y = np.linspace(wall.lo[1], wall.hi[1], 400)
    pts_w = np.stack([np.zeros_like(y), y, np.zeros_like(y)], 1)
    cam_in_w = scene.camera_in_wall
    uv = scene.camera.project_points(cam_in_w.inverse().apply(pts_w))
    with np.errstate(invalid="ignore"):
        ok = np.isfinite(uv).all(1) & (uv[:, 0] >= 0) & (uv[:, 0] <= scene.camera.width - 1) \
            & (uv[:, 1] >= 0) & (uv[:, 1] <= scene.camera.height - 1)
    if ok.sum() < 2:
        return False
    return float(np.hypot(*np.diff(uv[ok], axis=0).T).sum()) >= min_px


def render_variant(variant: str, scenario: str, angle: float, distance: float,
                   repeat: int = 0, *, seed: int = 0, camera: Camera | None = None):
    """(image, scene, boundary in view) of a protocol scene changed as ``variant`` says."""
    scene = make_scene(scenario, angle, distance, repeat, seed=seed, camera=camera)
    prims = list(scene.primitives)
    floor = synth_scene.ALBEDO["floor"]
    wall_alb = synth_scene.WALL_ALBEDO
    if variant == "nobase":
        # the baseboard sunk 1 m under the floor (the renderer's ground truth still
        # wants a primitive of that name)
        t = np.array([0.0, 0.0, -1.0])
        prims = [dataclasses.replace(p, offsets=p.offsets + p.normals @ t,
                                     center=p.center + t, lo=p.lo + t, hi=p.hi + t)
                 if p.name == "baseboard" else p for p in prims]
    elif variant == "samecolour":
        prims = [dataclasses.replace(p, albedo=wall_alb.copy()) if p.name == "baseboard"
                 else p for p in prims]
    elif variant == "darkfloor":
        floor = floor * 0.35
    elif variant == "darkwall":
        dark = np.array([0.22, 0.22, 0.24])
        prims = [dataclasses.replace(p, albedo=dark.copy()) if p.name in ("wall", "baseboard")
                 else p for p in prims]
        floor = np.array([0.78, 0.74, 0.68])
    elif variant != "protocol":
        raise ValueError(variant)
    scene = dataclasses.replace(scene, primitives=prims)
    with _floor_albedo(floor):
        image, _gt = render_scene(scene)
    return image, scene, boundary_in_view(scene)
