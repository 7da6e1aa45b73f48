"""Rooms instead of the prop wall (issue 16), wall variants and wall-less floors (issue 13).

A room scene is the inside of a box room whose face ``x = 0`` is *the* wall (the wall
frame W of :mod:`._scene`: origin on the wall's plane at floor height below the outlet,
X into the room, Z up). It is wide and reaches the ceiling; a corner wall may stand at
the viewer's left (``y = Y0``). In front of it, depending on the scenario:

``room-furniture``
    a table with legs and chairs (their shadows), boxes on the floor whose front edge is
    a long straight line parallel to the wall 0.4-1.2 m in front of it; in about half the
    images a chair leg stands across the outlet (partial occlusion).
``room-clutter``
    boxes, cords on the floor and on the wall, a power strip on the floor, door casing,
    low plates (a blank plate, a data jack at 12 or 18 in).
``room-plates``
    the switch family's raised camera; plates at other heights: a blank plate, a decora
    switch and a 2-gang plate at 48 in, a data jack, a toggle light switch (a ground-truth
    object), door and window casings.
``room``
    a random mixture of all of the above, at the protocol's camera.

All of them: textured paint, wood / tile / mottled floors (plank seams), white, wood or
wall-coloured baseboards, colour casts of the lamps, exposure changes, motion blur,
sensor noise, JPEG. The outlet (the protocol's cover model; green, white or ivory) is
at 12 in, in view, as in the protocol; furniture never hides it except by the chosen
chair leg.

``wall-nobase / wall-samecolour / wall-darkfloor / wall-darkwall`` are bare room walls
with the green cover (as ``easy``): no baseboard; a baseboard painted like the wall; a
light wall over a dark floor; a dark wall over a light floor.

``nowall-floor / nowall-card`` look down at a floor in the middle of a large room (no
wall in view, no outlet); ``nowall-card`` has a poster board and an index card on it.

Everything derives from the image's generator (:func:`._scene.image_rng`), so a seed
renders the same images.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from ..errors import InputError
from ..geometry import Camera, Pose
from ..model import ObjectModel
from ._scene import (ALBEDO, CARD_THICKNESS, IN, LIGHTS, NOWALL_SCENARIOS, OUTLET_HEIGHT,
                     ROOM_SCENARIOS, SWITCH_ELEVATOR, SWITCH_HEIGHT, WALL_SCENARIOS, Polyhedron,
                     Scene, _box, _camera_link_offset, _card, _centre_arm,
                     _check_seed, _model, _outlet_openings, _plate, _robot, _switch_openings,
                     default_camera, image_rng)

__all__ = ["make_room_scene", "plate_model", "DECOY_PLATES"]

# --- other plates (decoys) ------------------------------------------------------------
#: Models of the plates that are not the target: name -> (width, height, thickness,
#: openings). Openings: (shape, y, z, width, height, depth, albedo gain), inches.
DECOY_PLATES = {
    "blank_plate": (2.75, 4.5, 0.22, []),
    "data_jack": (2.75, 4.5, 0.22, [("rect", 0.0, 0.55, 0.58, 0.78, 0.10, 0.30),
                                    ("rect", 0.0, -0.55, 0.58, 0.78, 0.10, 0.30)]),
    "decora_switch": (2.75, 4.5, 0.22, [("rect", 0.0, 0.0, 1.31, 2.63, 0.03, 0.93)]),
    "two_gang_switch": (4.56, 4.5, 0.22, [("rect", -0.91, 0.0, 0.4, 0.95, 0.16, 0.35),
                                          ("rect", 0.91, 0.0, 0.4, 0.95, 0.16, 0.35)]),
    "power_strip": (2.1, 11.0, 1.4, [("duplex", 0.0, z, 1.2, 1.0, 0.10, 0.85)
                                     for z in (3.6, 1.2, -1.2, -3.6)]),
}


def plate_model(name: str) -> ObjectModel:
    """The rectangle model of a decoy plate of :data:`DECOY_PLATES` (outline at the
    wall, ``thickness`` out of it), with the openings as ``appearance`` hints."""
    w, h, t, ops = DECOY_PLATES[name]
    return ObjectModel.from_dict({
        "name": name, "rectangle": {"width": f"{w} in", "height": f"{h} in", "at": "back"},
        "thickness": f"{t} in",
        "appearance": {"bevel": "3 mm" if name != "power_strip" else "6 mm",
                       "openings": [dict(shape=o[0], y=o[1] * IN, z=o[2] * IN, w=o[3] * IN,
                                         h=o[4] * IN, depth=o[5] * IN, gain=o[6])
                                    for o in ops]}})


_PLATE_CACHE: dict = {}


def _plate_model(name):
    if name not in _PLATE_CACHE:
        _PLATE_CACHE[name] = plate_model(name)
    return _PLATE_CACHE[name]


# --- materials ------------------------------------------------------------------------
PAINTS = np.array([[0.80, 0.79, 0.75], [0.78, 0.74, 0.64], [0.70, 0.72, 0.70],
                   [0.66, 0.71, 0.76], [0.76, 0.70, 0.62], [0.82, 0.82, 0.80],
                   [0.62, 0.64, 0.60], [0.74, 0.66, 0.60]])
DARK_PAINTS = np.array([[0.10, 0.12, 0.18], [0.12, 0.12, 0.12], [0.16, 0.10, 0.08],
                        [0.08, 0.14, 0.12]])
WOODS = np.array([[0.42, 0.27, 0.14], [0.55, 0.40, 0.24], [0.30, 0.18, 0.10],
                  [0.62, 0.50, 0.34], [0.20, 0.13, 0.08], [0.48, 0.42, 0.36]])
LIGHT_FLOORS = np.array([[0.66, 0.55, 0.40], [0.62, 0.60, 0.56], [0.70, 0.62, 0.50]])
DARK_FLOORS = np.array([[0.08, 0.06, 0.05], [0.10, 0.09, 0.09], [0.12, 0.08, 0.06]])
#: Covers in rooms: the protocol's green and ivory, and a white plastic a little brighter
#: and bluer than white paint (the protocol's "white" matches its wall within 2 %).
COVERS = {"green": ALBEDO["green"], "white": np.array([0.86, 0.86, 0.86]),
          "ivory": ALBEDO["ivory"]}
BOX_COLOURS = np.array([[0.45, 0.33, 0.20], [0.50, 0.38, 0.24], [0.07, 0.07, 0.08],
                        [0.78, 0.78, 0.76], [0.20, 0.26, 0.40], [0.55, 0.10, 0.08]])
CORD_COLOURS = np.array([[0.03, 0.03, 0.03], [0.80, 0.80, 0.78], [0.35, 0.35, 0.36]])
#: Lamp colours (linear RGB gains): tungsten, warm LED, neutral, cool daylight.
CASTS = np.array([[1.0, 0.74, 0.48], [1.0, 0.86, 0.68], [1.0, 0.96, 0.90],
                  [0.84, 0.93, 1.06]])

LEG = 0.035            # chair / table leg, square, metres
CORD = 0.007


def _pick(rng, table):
    return np.array(table[int(rng.integers(len(table)))], float)


def _yaw_box(name, centre_xy, size, z0, yaw, albedo, group, *, kind="uniform"):
    """A box standing on z0, ``size`` (depth x, width y, height z), yawed about Z."""
    sx, sy, sz = size
    local = Pose.from_euler([centre_xy[0], centre_xy[1], z0], yaw=yaw)
    return _box(name, (-sx / 2, -sy / 2, 0.0), (sx / 2, sy / 2, sz), albedo, local=local,
                group=group, kind=kind)


def _segment_box(name, a, b, width, height, albedo, group):
    """A cord segment: a thin box from a to b (3,), its cross-section width x height,
    lying with its bottom face on the line's lowest point (floor) or flat on a wall."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    d = b - a
    length = float(np.linalg.norm(d)) + width            # overlap at the joints
    mid = (a + b) / 2
    ex = d / max(np.linalg.norm(d), 1e-9)
    up = np.array([0.0, 0.0, 1.0]) if abs(ex[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    ey = np.cross(up, ex)
    ey /= np.linalg.norm(ey)
    ez = np.cross(ex, ey)
    rot = Rotation.from_matrix(np.stack([ex, ey, ez], 1))
    return _box(name, (-length / 2, -width / 2, -height / 2),
                (length / 2, width / 2, height / 2), albedo,
                local=Pose.from_rotation(mid, rot), group=group)


def _cord(name, pts, albedo, group):
    out = [_segment_box(f"{name}_{i}", pts[i], pts[i + 1], CORD, CORD, albedo, group)
           for i in range(len(pts) - 1)]
    for p in out:        # a 7 mm cord's shadow is a pixel or two: not worth its rays
        p.shadow = False
    return out


def _wiggle(rng, a, b, n, amp):
    """n+1 points from a to b (2-D) with a smooth sideways wiggle of ``amp`` metres."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    s = np.linspace(0, 1, n + 1)
    d = b - a
    nrm = np.array([-d[1], d[0]]) / max(np.linalg.norm(d), 1e-9)
    k = rng.uniform(0.6, 2.2)
    ph = rng.uniform(0, 2 * np.pi)
    off = amp * np.sin(np.pi * s) * np.sin(2 * np.pi * k * s + ph)
    return a[None] + s[:, None] * d[None] + off[:, None] * nrm[None]


_SCREWS = {"blank_plate": [(0.0, 1.1875 * IN), (0.0, -1.1875 * IN)],
           "data_jack": [(0.0, 1.5 * IN), (0.0, -1.5 * IN)],
           "switch_plate": [(0.0, 1.1875 * IN), (0.0, -1.1875 * IN)],
           "decora_switch": [(0.0, 1.906 * IN), (0.0, -1.906 * IN)],
           "two_gang_switch": [(y * IN, z * IN) for y in (-0.91, 0.91) for z in (-1.1875,
                                                                                1.1875)]}


def _wall_plate(name, model, y, z, albedo, group):
    op = (_switch_openings(model) if model.name == "switch_plate"
          else list(model.appearance.get("openings", [])))
    pose_w = Pose([float(model.thickness), y, z])
    return pose_w, _plate(name, model, pose_w, albedo, op, _SCREWS.get(model.name, []),
                          group=group)


# --- the robot ------------------------------------------------------------------------
def _place_robot(aim, angle_deg, distance_m, joints, rng, jitter):
    """Camera ``distance_m`` from ``aim`` (W) at ``angle_deg`` from the wall normal,
    yawed to face it; the same jitter as the protocol. Returns (joints, base pose in W,
    camera pose in base_link)."""
    th = np.radians(angle_deg)
    cam_xy = aim[:2] + distance_m * np.array([np.cos(th), np.sin(th)])
    x_c, _, _ = _camera_link_offset(joints)
    psi = float(np.arctan2(aim[1] - cam_xy[1], aim[0] - cam_xy[0]))
    base_xy = cam_xy - x_c * np.array([np.cos(psi), np.sin(psi)])
    u = rng.uniform(-1.0, 1.0, 5) if jitter else np.zeros(5)
    base_xy = base_xy + 0.01 * u[:2]
    psi += np.radians(1.0) * u[2]
    joints = {"elevator_joint": joints["elevator_joint"] + 0.005 * u[4],
              "arm_joint": joints["arm_joint"] + np.radians(0.5) * u[3]}
    base_in_wall = Pose.from_euler([base_xy[0], base_xy[1], 0.0], yaw=psi)
    cam_pose = _robot(joints).lookup("base_link", "camera_optical_frame")
    return joints, base_in_wall, cam_pose, cam_xy


def _render_params(rng, *, effects):
    r = dict(blur_sigma=float(rng.uniform(0.7, 1.0)),
             noise_sigma=float(rng.uniform(3.8, 4.6)), jpeg_quality=90,
             noise_seed=int(rng.integers(0, 2**63 - 1)),
             supersample=2, ambient=0.10, vignetting=0.18, gamma=2.2)
    if effects:
        r["noise_sigma"] = float(rng.uniform(3.5, 7.0))
        r["jpeg_quality"] = int(rng.integers(78, 96))
        r["light_colour"] = [float(v) for v in _pick(rng, CASTS)]
        r["exposure_scale"] = float(np.exp(rng.uniform(np.log(0.6), np.log(1.5))))
        # a room's walls bounce light into every shadow: far more fill than the prop's
        r["ambient"] = float(rng.uniform(0.30, 0.55))
        if rng.random() < 0.3:
            r["motion_blur_px"] = float(rng.uniform(1.5, 5.0))
            r["motion_blur_deg"] = float(rng.uniform(0.0, 180.0))
    return r


# --- visibility checks ------------------------------------------------------------------
def _blocks(prims, origin, targets):
    """Of ``prims``, those any of whose segments origin -> targets (K, 3) pass through."""
    from ._render import _hit

    OT = np.asarray(origin, float)
    DT = np.ascontiguousarray((np.asarray(targets, float) - OT).T)
    out = []
    for p in prims:
        t, _ = _hit(p, OT, DT, seg=True)
        if np.any(np.isfinite(t) & (t < 0.995)):
            out.append(p)
    return out


def _plate_points(pose_w: Pose, model, n=5):
    wh, hh = model.size[1] / 2 * 0.9, model.size[2] / 2 * 0.9
    yy, zz = np.meshgrid(np.linspace(-wh, wh, n), np.linspace(-hh, hh, n))
    q = np.stack([np.zeros(yy.size), yy.ravel(), zz.ravel()], 1)
    return pose_w.apply(q)


def _in_view(camera: Camera, cam_in_w: Pose, pts, margin=4.0):
    uv = camera.project_points(cam_in_w.inverse().apply(np.asarray(pts, float)))
    with np.errstate(invalid="ignore"):
        return (np.all(np.isfinite(uv), 1) & (uv[:, 0] >= margin) & (uv[:, 1] >= margin)
                & (uv[:, 0] <= camera.width - 1 - margin)
                & (uv[:, 1] <= camera.height - 1 - margin))


# --- the scene ------------------------------------------------------------------------
def _features(scenario, rng):
    """Which parts a room scenario has (a dict of bools)."""
    r = rng.random(12)
    if scenario == "room-furniture":
        return dict(table=True, chairs=True, boxes=True, cords=r[0] < 0.4, strip=r[1] < 0.3,
                    door=r[2] < 0.5, window=r[3] < 0.3, low_plates=r[4] < 0.3,
                    high_plates=False, occluder=r[5] < 0.5, corner=r[6] < 0.5,
                    raised=False)
    if scenario == "room-clutter":
        return dict(table=r[0] < 0.3, chairs=r[1] < 0.3, boxes=True, cords=True, strip=True,
                    door=r[2] < 0.7, window=r[3] < 0.4, low_plates=True, high_plates=False,
                    occluder=False, corner=r[6] < 0.5, raised=False)
    if scenario == "room-plates":
        return dict(table=r[0] < 0.3, chairs=r[1] < 0.3, boxes=r[2] < 0.4, cords=r[3] < 0.5,
                    strip=r[4] < 0.5, door=r[5] < 0.6, window=r[7] < 0.6, low_plates=True,
                    high_plates=True, occluder=False, corner=r[6] < 0.5, raised=True)
    return dict(table=r[0] < 0.5, chairs=r[1] < 0.6, boxes=r[2] < 0.7, cords=r[3] < 0.6,
                strip=r[4] < 0.5, door=r[5] < 0.5, window=r[7] < 0.3, low_plates=r[8] < 0.6,
                high_plates=r[9] < 0.5, occluder=r[10] < 0.25, corner=r[6] < 0.5,
                raised=False)


def make_room_scene(scenario: str, angle_deg: float = 0.0, distance_m: float = 2.0,
                    repeat: int = 0, *, seed: int = 0, rng: np.random.Generator | None = None,
                    camera: Camera | None = None, jitter: bool = True) -> Scene:
    """Build one image's scene of a room, wall-variant or no-wall scenario (the module
    docstring lists them); the parameters are those of :func:`._scene.make_scene`."""
    if scenario not in ROOM_SCENARIOS + WALL_SCENARIOS + NOWALL_SCENARIOS:
        raise InputError(f"unknown room scenario {scenario!r}", field="scenario")
    seed = _check_seed(seed)
    angle_deg, distance_m, repeat = float(angle_deg), float(distance_m), int(repeat)
    if not (0.0 <= angle_deg < 90.0):
        raise InputError(f"expected an angle in [0, 90) degrees, got {angle_deg:g}",
                         field="angle_deg")
    if not (0.3 <= distance_m <= 4.0):
        raise InputError(f"expected a distance in [0.3, 4] m, got {distance_m:g}",
                         field="distance_m")
    rng = rng if rng is not None else image_rng(seed, scenario, angle_deg, distance_m, repeat)
    camera = camera or default_camera()
    if scenario in NOWALL_SCENARIOS:
        return _nowall_scene(scenario, angle_deg, distance_m, repeat, seed, rng, camera,
                             jitter)
    return _wall_scene(scenario, angle_deg, distance_m, repeat, seed, rng, camera, jitter)


def _floor_style(rng, kind=None, albedo=None):
    kind = kind or ("wood", "wood", "wood", "tile", "mottled")[int(rng.integers(5))]
    if albedo is None:
        albedo = _pick(rng, WOODS) if kind == "wood" else (
            _pick(rng, LIGHT_FLOORS) * rng.uniform(0.6, 1.0) if kind == "tile"
            else ALBEDO["floor"] * rng.uniform(0.8, 1.3))
    return dict(kind=kind, albedo=[float(v) for v in albedo],
                angle=float(rng.choice([0.0, 90.0]) + rng.uniform(-2, 2) if rng.random() < 0.8
                            else rng.uniform(0, 180)),
                plank_width=float(rng.uniform(0.09, 0.20)),
                plank_length=float(rng.uniform(0.9, 1.8)),
                seam=float(rng.uniform(0.0015, 0.003)),
                seam_gain=float(rng.uniform(0.35, 0.6)),
                tone=float(rng.uniform(0.08, 0.22)),
                tile=float(rng.uniform(0.3, 0.6)),
                grout_gain=float(rng.choice([0.6, 1.4])),
                texture_seed=int(rng.integers(0, 2**31)))


def _wall_scene(scenario, angle_deg, distance_m, repeat, seed, rng, camera, jitter):
    room_family = scenario in ROOM_SCENARIOS
    feats = _features(scenario, rng) if room_family else dict(
        table=False, chairs=False, boxes=False, cords=False, strip=False, door=False,
        window=False, low_plates=False, high_plates=False, occluder=False, corner=False,
        raised=False)
    prims: list = []
    objects: list = []
    decoys: list = []

    # --- room box, paint, floor, baseboard -------------------------------------------
    if feats["corner"]:
        y0 = -float(rng.uniform(0.9, 2.2))
    else:
        y0 = -float(rng.uniform(4.0, 6.0))
    y1 = float(rng.uniform(3.6, 5.5))
    x1 = float(rng.uniform(4.5, 6.0))
    ceil = float(rng.uniform(2.4, 2.75))
    room = ((0.0, x1), (y0, y1), (0.0, ceil))
    paint = _pick(rng, PAINTS) * rng.uniform(0.92, 1.04)
    floor = _floor_style(rng)
    baseboard = rng.random() < 0.85
    bb_h = float(rng.uniform(2.5, 5.5)) * IN
    bb_alb = np.array([0.84, 0.84, 0.82]) * rng.uniform(0.9, 1.0)
    if rng.random() < 0.3:
        bb_alb = _pick(rng, WOODS)
    elif rng.random() < 0.2:
        bb_alb = paint * 0.99
    if scenario == "wall-nobase":
        baseboard = False
        floor = _floor_style(rng, "mottled", ALBEDO["floor"])
    elif scenario == "wall-samecolour":
        baseboard, bb_alb = True, paint * rng.uniform(0.985, 1.0)
        bb_h = float(rng.uniform(3.0, 5.5)) * IN
        floor = _floor_style(rng, "mottled", ALBEDO["floor"])
    elif scenario == "wall-darkfloor":
        paint = _pick(rng, PAINTS[[0, 1, 5]])
        floor = _floor_style(rng, ("wood", "tile", "mottled")[int(rng.integers(3))],
                             _pick(rng, DARK_FLOORS))
        baseboard = rng.random() < 0.5
        bb_alb = paint * 0.99 if rng.random() < 0.5 else np.array([0.84, 0.84, 0.82])
    elif scenario == "wall-darkwall":
        paint = _pick(rng, DARK_PAINTS)
        floor = _floor_style(rng, ("wood", "tile", "mottled")[int(rng.integers(3))],
                             _pick(rng, LIGHT_FLOORS))
        baseboard = rng.random() < 0.5
        bb_alb = paint * 1.02 if rng.random() < 0.5 else np.array([0.84, 0.84, 0.82])
    paint_tex = float(rng.uniform(0.02, 0.06)) if room_family else float(rng.uniform(0.01, 0.03))
    style = dict(floor=floor, wall=[float(v) for v in paint], paint_texture=paint_tex,
                 ceiling=[0.80, 0.80, 0.78])
    bb_d = 0.015
    # --- the outlet ---------------------------------------------------------------------
    outlet_model = _model("outlet_cover")
    t_out = float(outlet_model.thickness)
    outlet_w = Pose([t_out, 0.0, OUTLET_HEIGHT])
    cover_name = "green" if not room_family else ("green", "white", "ivory")[
        int(rng.choice(3, p=[0.3, 0.4, 0.3]))]
    cover = _plate("outlet", outlet_model, outlet_w, COVERS[cover_name],
                   _outlet_openings(outlet_model), [(0.0, 0.0)], group="outlet")
    prims.append(cover)
    objects.append(dict(entity="outlet", model=outlet_model, pose_w=outlet_w, prim=cover))

    # --- trim: door and window casings (keep 0.45 m clear of the outlet) -------------
    keep_out = [(-0.12, 0.12)]          # wall y-ranges taken
    cam_y = distance_m * np.sin(np.radians(angle_deg))
    if angle_deg > 60:                  # nothing on the wall right beside the camera
        keep_out.append((cam_y - 0.8, cam_y + 2.0))
    trims = []

    def free(lo, hi):
        return all(hi < a - 0.05 or lo > b + 0.05 for a, b in keep_out)

    if feats["door"]:
        for _ in range(10):
            w = float(rng.uniform(0.76, 0.92))
            yd = float(rng.uniform(max(y0 + 0.15, -2.6), 2.6))
            lo, hi = yd - w / 2 - 0.07, yd + w / 2 + 0.07
            if lo > y0 + 0.08 and free(lo - 0.35, hi + 0.35):
                keep_out.append((lo, hi))
                trims.append(("door", yd, w))
                break
    if feats["window"]:
        for _ in range(10):
            w = float(rng.uniform(0.8, 1.3))
            yw = float(rng.uniform(max(y0 + 0.2, -2.6), 2.6))
            lo, hi = yw - w / 2 - 0.07, yw + w / 2 + 0.07
            if lo > y0 + 0.08 and free(lo, hi):
                keep_out.append((lo, hi))
                trims.append(("window", yw, w))
                break
    casing_alb = bb_alb if not np.allclose(bb_alb, paint * 0.99) else np.array([0.84, 0.84,
                                                                                0.82])
    door_alb = _pick(rng, WOODS) if rng.random() < 0.5 else np.array([0.82, 0.82, 0.80])
    for kind, yc, w in trims:
        g = f"{kind}"
        cw, cd = 0.065, 0.018
        if kind == "door":
            z0, z1 = 0.0, 2.03
            prims.append(_box("door_slab", (0.0, yc - w / 2, 0.0), (0.006, yc + w / 2, z1),
                              door_alb, group=g))
        else:
            z0, z1 = float(rng.uniform(0.85, 1.0)), 2.1
            prims.append(_box("window_glass", (0.0, yc - w / 2, z0), (0.003, yc + w / 2, z1),
                              np.array([0.92, 0.95, 0.98]), group=g))
            prims.append(_box("window_sill", (0.0, yc - w / 2 - cw - 0.03, z0 - 0.03),
                              (0.05, yc + w / 2 + cw + 0.03, z0), casing_alb, group=g))
        prims.append(_box(f"{kind}_casing_l", (0.0, yc - w / 2 - cw, z0), (cd, yc - w / 2, z1),
                          casing_alb, group=g))
        prims.append(_box(f"{kind}_casing_r", (0.0, yc + w / 2, z0), (cd, yc + w / 2 + cw, z1),
                          casing_alb, group=g))
        prims.append(_box(f"{kind}_casing_top", (0.0, yc - w / 2 - cw, z1),
                          (cd, yc + w / 2 + cw, z1 + cw), casing_alb, group=g))
    # baseboards: along the wall, broken by doors; along the corner wall
    if baseboard:
        cuts = sorted((yc - w / 2 - 0.065, yc + w / 2 + 0.065) for k, yc, w in trims
                      if k == "door")
        a = y0
        segs = []
        for lo, hi in cuts:
            segs.append((a, lo))
            a = hi
        segs.append((a, y1))
        for i, (lo, hi) in enumerate(segs):
            if hi - lo < 0.01:
                continue
            bb = np.array([[1, 0, 0, bb_d], [-1, 0, 0, 0.01], [0, 1, 0, hi], [0, -1, 0, -lo],
                           [0, 0, 1, bb_h], [0, 0, -1, 0.0],
                           [1, 0, 1, bb_d + bb_h - 0.004]])
            prims.append(Polyhedron.from_local("baseboard" if i == 0 else f"baseboard_{i}",
                                               "uniform", bb, Pose.identity(), (-0.01, lo, 0),
                                               (bb_d, hi, bb_h), bb_alb))
        prims.append(_box("baseboard_side", (0.0, y0, 0.0), (x1, y0 + bb_d, bb_h), bb_alb))

    # --- plates at other heights --------------------------------------------------------
    plate_alb = COVERS["white"] if cover_name != "ivory" else COVERS["ivory"]

    def add_plate(name, model_name, heights, offsets, albedo, *, entity=None, decoy=True):
        model = _model("switch_plate") if model_name == "switch_plate" else \
            _plate_model(model_name)
        hw = model.size[1] / 2
        for _ in range(12):
            y = float(rng.choice([-1, 1]) * rng.uniform(*offsets))
            z = float(rng.choice(heights))
            if y - hw < y0 + 0.1 or not free(y - hw, y + hw):
                continue
            keep_out.append((y - hw, y + hw))
            pose_w, prim = _wall_plate(name, model, y, z, albedo, group=name)
            prims.append(prim)
            if model_name == "switch_plate" or model_name == "two_gang_switch":
                for k, op in enumerate(model.appearance.get("openings", [])
                                       or [dict(y=0.0, z=0.0)]):
                    lever = pose_w.compose(Pose.from_euler([0.0, op["y"], op["z"] + 0.002],
                                                           pitch=-0.35))
                    prims.append(_box(f"{name}_toggle{k}", (-0.004, -0.0035, -0.006),
                                      (0.011, 0.0035, 0.006), albedo * 0.97, local=lever,
                                      group=name))
            rec = dict(entity=entity or model_name, model=model, pose_w=pose_w, prim=prim)
            if decoy:
                decoys.append(dict(kind="plate", **rec))
            else:
                objects.append(rec)
            return

    if feats["low_plates"]:
        add_plate("data_jack", "data_jack", [12 * IN, 18 * IN], (0.45, 1.4), plate_alb)
        if rng.random() < 0.6:
            add_plate("blank_plate", "blank_plate", [18 * IN, 24 * IN], (0.45, 1.6), plate_alb)
    if feats["high_plates"]:
        add_plate("light_switch", "switch_plate", [SWITCH_HEIGHT], (0.3, 0.8), plate_alb,
                  entity="light_switch", decoy=False)
        add_plate("decora_switch", "decora_switch", [SWITCH_HEIGHT], (0.5, 1.6), plate_alb)
        if rng.random() < 0.7:
            add_plate("two_gang_switch", "two_gang_switch", [SWITCH_HEIGHT], (0.6, 1.8),
                      plate_alb)
        if rng.random() < 0.5:
            add_plate("blank_plate_high", "blank_plate", [SWITCH_HEIGHT, 60 * IN], (0.5, 1.8),
                      plate_alb, entity="blank_plate")

    # --- the robot ------------------------------------------------------------------------
    joints = {"elevator_joint": 0.0, "arm_joint": 0.0}
    aim = np.array(outlet_w.xyz)
    th = np.radians(angle_deg)
    cam_xy0 = aim[:2] + distance_m * np.array([np.cos(th), np.sin(th)])
    if feats["raised"]:
        joints["elevator_joint"] = SWITCH_ELEVATOR
        joints = _centre_arm(joints, [(aim, outlet_model.size[2] / 2),
                                      (np.array([0.0, 0.0, SWITCH_HEIGHT]), 0.06)], cam_xy0)
    joints, base_in_wall, cam_pose, cam_xy = _place_robot(aim, angle_deg, distance_m, joints,
                                                           rng, jitter)
    cam_w = base_in_wall.compose(cam_pose)
    C = np.array(cam_w.xyz)
    outlet_pts = _plate_points(outlet_w, outlet_model)
    base_xy = np.array(base_in_wall.xyz[:2])

    def clear_of_robot(lo_xy, hi_xy, margin=0.45):
        """The footprint box stays off the robot (base and camera)."""
        for p in (base_xy, C[:2]):
            dx = max(lo_xy[0] - p[0], 0.0, p[0] - hi_xy[0])
            dy = max(lo_xy[1] - p[1], 0.0, p[1] - hi_xy[1])
            if np.hypot(dx, dy) < margin:
                return False
        return True

    footprints: list = []

    def fits(parts, *, may_hide=False):
        lo = np.min([p.lo for p in parts], 0)
        hi = np.max([p.hi for p in parts], 0)
        if lo[0] < 0.0 or lo[1] < y0 + 0.01 or not clear_of_robot(lo[:2], hi[:2]):
            return False
        for flo, fhi in footprints:
            if np.all(lo[:2] < fhi[:2]) and np.all(hi[:2] > flo[:2]):
                return False
        if not may_hide and _blocks(parts, C, outlet_pts):
            return False
        footprints.append((lo, hi))
        return True

    def view_point(xmin, xmax, near=0.9):
        """A random floor point (W) roughly in the camera's view, x in [xmin, xmax], at
        least ``near`` from the camera."""
        for _ in range(30):
            u = rng.uniform(0.0, 1.0) * camera.width
            v = rng.uniform(0.35, 0.9) * camera.height
            ray = cam_w.rotation.apply(camera.rays(np.array([[u, v]]))[0])
            if ray[2] >= -1e-3:
                continue
            p = C + ray * (-C[2] / ray[2])
            if xmin <= p[0] <= xmax and y0 + 0.2 < p[1] < y1 - 0.2 and \
                    np.hypot(*(p[:2] - C[:2])) >= near:
                return p[:2]
        return np.array([rng.uniform(xmin, xmax), rng.uniform(-1.0, 1.0)])

    furniture_alb = _pick(rng, WOODS) if rng.random() < 0.7 else _pick(rng, BOX_COLOURS[2:4])
    occluders: list = []
    # chair leg across the plate
    if feats["occluder"]:
        chair_alb = furniture_alb
        for _ in range(30):
            lam = rng.uniform(0.08, 0.3)
            P = np.array([t_out, 0.0, OUTLET_HEIGHT])
            Q = P + lam * (C - P)
            sight = (C - P)[:2] / np.linalg.norm((C - P)[:2])
            perp = np.array([-sight[1], sight[0]])
            shift = rng.choice([-1, 1]) * rng.uniform(0.45, 1.0) * outlet_model.size[1] / 2 \
                * (1 - lam)
            leg_xy = Q[:2] + shift * perp
            phi = rng.uniform(np.radians(30), np.radians(60)) * rng.choice([-1, 1])
            heading = np.arctan2(sight[1], sight[0]) + np.pi + phi   # facing the wall
            parts = _chair("chair_occluder", leg_xy, heading, chair_alb, rng,
                           from_leg=True)
            if fits(parts, may_hide=True):
                grid = _plate_points(outlet_w, outlet_model, n=7)
                pts_hidden = sum(len(_blocks(parts, C, grid[i:i + 1])) > 0
                                 for i in range(len(grid)))
                if 0.12 <= pts_hidden / len(grid) <= 0.5:   # a leg across, not a wall
                    prims.extend(parts)
                    occluders.append("chair_occluder")
                    break
                footprints.pop()
    if feats["table"]:
        for _ in range(20):
            tw, td = rng.uniform(0.9, 1.5), rng.uniform(0.6, 0.9)
            c = view_point(td / 2 + 0.05, td / 2 + 0.6, near=1.1)
            yaw = float(rng.uniform(-0.06, 0.06)) + (0.0 if rng.random() < 0.8 else np.pi / 2)
            parts = _table("table", c, (td, tw), rng.uniform(0.71, 0.76), yaw, furniture_alb)
            if fits(parts):
                prims.extend(parts)
                break
    if feats["chairs"]:
        for k in range(int(rng.integers(1, 4))):
            for _ in range(15):
                c = view_point(0.25, 1.3, near=1.0)
                parts = _chair(f"chair_{k}", c, rng.uniform(-np.pi, np.pi), furniture_alb, rng)
                if fits(parts):
                    prims.extend(parts)
                    break
    if feats["boxes"]:
        for k in range(int(rng.integers(1, 4))):
            for _ in range(15):
                w = rng.uniform(0.4, 1.4) if k == 0 else rng.uniform(0.3, 0.7)
                d = rng.uniform(0.25, 0.5)
                h = rng.uniform(0.12, 0.45)
                front = rng.uniform(0.4, 1.2)
                c = view_point(front - d / 2, front - d / 2)
                c[0] = front - d / 2
                yaw = float(rng.uniform(-np.radians(4), np.radians(4)))
                parts = [_yaw_box(f"box_{k}", c, (d, w, h), 0.0, yaw,
                                  _pick(rng, BOX_COLOURS) * rng.uniform(0.85, 1.1), f"box_{k}")]
                if fits(parts):
                    prims.extend(parts)
                    break
    if feats["strip"]:
        model = _plate_model("power_strip")
        for _ in range(15):
            c = view_point(0.08, 0.7, near=0.7)
            yaw = float(rng.uniform(-np.pi, np.pi))
            # front face up: model X -> world Z, model Z (its length) along yaw
            ez = np.array([np.cos(yaw), np.sin(yaw), 0.0])
            ex = np.array([0.0, 0.0, 1.0])
            rot = Rotation.from_matrix(np.stack([ex, np.cross(ez, ex), ez], 1))
            pose_w = Pose.from_rotation([c[0], c[1], float(model.thickness)], rot)
            prim = _plate("power_strip", model, pose_w, _pick(rng, BOX_COLOURS[2:4]) * 1.05,
                          list(model.appearance["openings"]), [], group="power_strip")
            if fits([prim], may_hide=False):
                prims.append(prim)
                decoys.append(dict(kind="power_strip", entity="power_strip", model=model,
                                   pose_w=pose_w, prim=prim))
                # its cord, back to the wall
                end = np.array(pose_w.apply([-0.01, 0.0, -model.size[2] / 2 - 0.01]))
                pts = _wiggle(rng, end[:2], [0.03, float(np.clip(end[1] + rng.uniform(-1, 1),
                                                                   y0 + 0.1, y1 - 0.1))],
                              10, 0.15)
                col = _pick(rng, CORD_COLOURS)
                prims.extend(_cord("strip_cord", np.c_[pts, np.full(len(pts), CORD / 2)], col,
                                   "strip_cord"))
                break
    if feats["cords"]:
        col = _pick(rng, CORD_COLOURS)
        a = view_point(0.2, 1.6)
        b = view_point(0.2, 1.6)
        pts = _wiggle(rng, a, b, 12, rng.uniform(0.05, 0.3))
        segs = _cord("floor_cord", np.c_[pts, np.full(len(pts), CORD / 2)], col, "floor_cord")
        if not _blocks(segs, C, outlet_pts):
            prims.extend(segs)
        # along the baseboard, or down the wall from higher up
        yl = float(rng.uniform(-1.5, 1.5))
        if abs(yl) > 0.3 and yl > y0 + 0.2:
            if rng.random() < 0.5:
                ys = np.linspace(yl, yl + rng.choice([-1, 1]) * rng.uniform(0.8, 2.0), 9)
                zz = (bb_h if baseboard else 0.0) + CORD / 2 + 0.0005
                xx = (bb_d if baseboard else 0.0) * 0.6 + CORD / 2
                pts3 = np.c_[np.full(9, xx), ys, np.full(9, zz)]
            else:
                zs = np.linspace(1.3, (bb_h if baseboard else 0.0) + 0.01, 9)
                ys = yl + 0.03 * np.sin(np.linspace(0, rng.uniform(2, 6), 9))
                pts3 = np.c_[np.full(9, CORD / 2 + 0.0005), ys, zs]
            segs = _cord("wall_cord", pts3, col, "wall_cord")
            if not _blocks(segs, C, outlet_pts):
                prims.extend(segs)

    # --- lights, render effects -----------------------------------------------------------
    lights = LIGHTS.copy()
    lights[:, :2] += rng.uniform(-0.4, 0.4, (3, 2))
    # recessed downlights, flush with the ceiling: they light the room, not the ceiling
    # (whose hot spots would drive the auto-exposure down to a dark frame)
    lights[:, 2] = ceil + 0.005
    power = 3.6 * (ceil / 2.45) ** 2
    render = _render_params(rng, effects=room_family)
    walls = [dict(name="main", pose_w=Pose.identity(), extent=(y0, y1),
                  boundary_offset=bb_d if baseboard else 0.0,
                  baseboard_height=bb_h if baseboard else 0.0),
             dict(name="left", pose_w=Pose.from_euler([0.0, y0, 0.0], yaw=np.pi / 2),
                  extent=(-x1, 0.0), boundary_offset=bb_d if baseboard else 0.0,
                  baseboard_height=bb_h if baseboard else 0.0),
             dict(name="right", pose_w=Pose.from_euler([0.0, y1, 0.0], yaw=-np.pi / 2),
                  extent=(0.0, x1), boundary_offset=0.0, baseboard_height=0.0),
             dict(name="back", pose_w=Pose.from_euler([x1, 0.0, 0.0], yaw=np.pi),
                  extent=(-y1, -y0), boundary_offset=0.0, baseboard_height=0.0)]
    info = dict(walls=walls, occluders=occluders, cover=cover_name,
                features={k: bool(v) for k, v in feats.items()} if room_family else {},
                floor=floor["kind"], baseboard=bool(baseboard))
    return Scene(scenario=scenario, angle_deg=angle_deg, distance_m=distance_m,
                 repeat=repeat, seed=seed, camera=camera, joints=joints,
                 camera_pose=cam_pose, wall_pose=base_in_wall.inverse(), primitives=prims,
                 lights=lights, light_power=power, objects=objects, decoys=decoys,
                 target="outlet", render=render, floor_seed=seed, room=room, style=style,
                 info=info)


def _table(name, centre, size, height, yaw, albedo):
    td, tw = size
    top = _yaw_box(f"{name}_top", centre, (td, tw, 0.03), height - 0.03, yaw, albedo, name)
    parts = [top]
    c, s = np.cos(yaw), np.sin(yaw)
    for i, (a, b) in enumerate([(1, 1), (1, -1), (-1, 1), (-1, -1)]):
        lx, ly = a * (td / 2 - 0.06), b * (tw / 2 - 0.06)
        xy = np.asarray(centre) + [c * lx - s * ly, s * lx + c * ly]
        parts.append(_yaw_box(f"{name}_leg{i}", xy, (LEG + 0.01, LEG + 0.01, height - 0.03),
                              0.0, yaw, albedo * 0.9, name))
    return parts


def _chair(name, pos, heading, albedo, rng, *, from_leg=False):
    """A chair: four legs, a seat at 0.45 m, a back (two posts, a rail). ``pos`` is its
    centre, or with ``from_leg`` its front-left leg; ``heading`` the way it faces."""
    w = 0.42
    seat_h = 0.45
    c, s = np.cos(heading), np.sin(heading)
    fwd, left = np.array([c, s]), np.array([-s, c])
    centre = np.asarray(pos, float) - (0.5 * w - 0.03) * (fwd + left) if from_leg else \
        np.asarray(pos, float)
    # the chair's own frame: x forward (front legs at +), y left
    parts = [_yaw_box(f"{name}_seat", centre, (w, w, 0.035), seat_h - 0.035, heading, albedo,
                      name)]
    off = w / 2 - 0.03
    for i, (a, b) in enumerate([(1, 1), (1, -1), (-1, 1), (-1, -1)]):
        xy = centre + a * off * fwd + b * off * left
        top = seat_h - 0.035 if a > 0 else 0.88
        parts.append(_yaw_box(f"{name}_leg{i}", xy, (LEG, LEG, top), 0.0, heading,
                              albedo * 0.92, name))
    back_xy = centre - off * fwd
    parts.append(_yaw_box(f"{name}_rail", back_xy, (0.03, w - 0.02, 0.12), 0.72, heading,
                          albedo, name))
    return parts


def _nowall_scene(scenario, angle_deg, distance_m, repeat, seed, rng, camera, jitter):
    """The camera in the middle of a large room, pitched down so that only floor is in
    view; W is a floor frame (no wall: the ground truth carries none)."""
    prims: list = []
    decoys: list = []
    room = ((-9.0, 9.0), (-9.0, 9.0), (0.0, 2.6))
    floor = _floor_style(rng)
    style = dict(floor=floor, wall=[float(v) for v in _pick(rng, PAINTS)],
                 paint_texture=0.03, ceiling=[0.80, 0.80, 0.78])
    aim = np.array([0.0, 0.0, 0.0])
    joints = {"elevator_joint": 0.0, "arm_joint": 0.0}
    # pitch down until the highest border ray is 6 degrees below the horizon
    jt, bw, cp, _ = _place_robot(aim, angle_deg, distance_m, dict(joints), rng, False)
    border = np.concatenate([np.c_[np.linspace(0, camera.width - 1, 33), np.zeros(33)],
                             np.c_[[0.0, camera.width - 1], [camera.height / 2] * 2]])
    rays = bw.compose(cp).rotation.apply(camera.rays(border))
    top = float(np.degrees(np.max(np.arcsin(rays[:, 2]))))
    joints["arm_joint"] = float(np.radians(top + 6.0 + rng.uniform(0.0, 6.0)))
    joints, base_in_wall, cam_pose, _ = _place_robot(aim, angle_deg, distance_m, joints, rng,
                                                     jitter)
    cam_w = base_in_wall.compose(cam_pose)
    if scenario == "nowall-card":
        # a poster board, its long edge across the view, and an index card with a print
        ray = cam_w.rotation.apply(camera.rays(np.array([[camera.width / 2,
                                                          camera.height * rng.uniform(0.35,
                                                                                      0.65)]]))[0])
        C = np.array(cam_w.xyz)
        p = C + ray * (-C[2] / ray[2])
        yaw = float(np.arctan2(ray[1], ray[0])) + rng.uniform(-0.15, 0.15)
        pw, pd = 0.71, 0.56
        # the board's near edge through p, the board beyond it
        fwd = np.array([np.cos(yaw), np.sin(yaw)])
        centre = p[:2] + fwd * pd / 2
        alb = np.array([0.85, 0.85, 0.83]) if rng.random() < 0.7 else np.array([0.1, 0.1, 0.1])
        prims.append(_yaw_box("poster_board", centre, (pd, pw, 0.003), 0.0, yaw, alb,
                              "poster_board"))
        decoys.append(dict(kind="board_floor", entity="poster_board",
                           model=ObjectModel.from_dict({"name": "poster_board", "rectangle": {
                               "width": f"{pw} m", "height": f"{pd} m"}}),
                           pose_w=Pose.from_rotation([centre[0], centre[1], 0.003],
                                                     Rotation.from_euler("z", yaw)
                                                     * Rotation.from_euler("y", -np.pi / 2)),
                           prim=prims[-1]))
        q = p[:2] - fwd * rng.uniform(0.15, 0.4) + np.array([-fwd[1], fwd[0]]) * rng.uniform(
            -0.3, 0.3)
        flat = Rotation.from_matrix(np.array([[0.0, 0.0, -1.0], [0.0, 1.0, 0.0],
                                              [1.0, 0.0, 0.0]]))
        r = Rotation.from_euler("z", yaw + np.pi + rng.uniform(-0.5, 0.5)) * flat
        pose = Pose.from_rotation([q[0], q[1], CARD_THICKNESS], r)
        card = _card("decoy_card", pose, ALBEDO["green"], _model("outlet_cover"), "decoy_card")
        prims.append(card)
        decoys.append(dict(kind="card_floor", pose_w=pose, prim=card))
    lights = LIGHTS.copy() - [1.5, 0.0, 0.0]
    lights[:, :2] += rng.uniform(-0.5, 0.5, (3, 2))
    render = _render_params(rng, effects=False)
    info = dict(walls=[], occluders=[], floor=floor["kind"], baseboard=False, features={})
    return Scene(scenario=scenario, angle_deg=angle_deg, distance_m=distance_m,
                 repeat=repeat, seed=seed, camera=camera, joints=joints,
                 camera_pose=cam_pose, wall_pose=base_in_wall.inverse(), primitives=prims,
                 lights=lights, light_power=3.6, objects=[], decoys=decoys, target="outlet",
                 render=render, floor_seed=seed, room=room, style=style, info=info)
