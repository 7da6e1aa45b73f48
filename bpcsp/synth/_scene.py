"""Scene description for the synthetic thesis test protocol (thesis 5.3-5.4).

A scene is a prop wall standing on the floor of a room, lit by three overhead lamps,
with an outlet cover (and, in the ``switch`` family, a light-switch plate), four red
tracking balls, optional index-card decoys and an optional strip of tape; plus the
robot's camera pose. Geometry lives in the *wall frame* W (origin on the wall's front
plane at floor height below the outlet, X the wall normal into the room, Z up,
Y = Z x X, so +Y is the viewer's right); the ground truth is expressed in the robot's
``base_link`` (the robot's base is the world of each image).

Every shape is a convex polyhedron (intersection of half-spaces, which covers boxes,
bevelled plates, thin cards and the tape's tent over the cover) or a sphere; the
renderer in :mod:`._render` casts rays against them, vectorised over pixels.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np
from scipy.spatial.transform import Rotation

from ..errors import InputError
from ..geometry import Camera, FrameTree, Pose
from ..model import ObjectModel
from ..units import parse_length
from .protocol import (ALL_SCENARIOS, FAMILIES, NOWALL_SCENARIOS, ROOM_SCENARIOS,
                       WALL_SCENARIOS)
from .protocol import THESIS_SCENARIOS as SCENARIOS

__all__ = ["Scene", "Polyhedron", "Sphere", "make_scene", "image_rng", "SCENARIOS",
           "FAMILIES", "ALL_SCENARIOS", "ROOM_SCENARIOS", "WALL_SCENARIOS", "NOWALL_SCENARIOS",
           "LENSES", "default_camera", "lens_camera"]

IN = 0.0254

# --- the set ------------------------------------------------------------------------
WALL_WIDTH = 2.4             # prop wall, metres
WALL_HEIGHT = 1.2
WALL_HEIGHT_SWITCH = 1.6     # the switch family needs room for a plate at 48 in
WALL_THICKNESS = 0.09
BASEBOARD_HEIGHT = 3.25 * IN  # a standard 3 1/4 in baseboard (the balls clear it)
BASEBOARD_DEPTH = 0.015
BASEBOARD_CHAMFER = 0.005
OUTLET_HEIGHT = 12 * IN
SWITCH_HEIGHT = 48 * IN
SWITCH_OFFSET = 0.30          # switch plate this far to the viewer's right of the outlet
BALL_RADIUS = 0.02
BALL_OFFSET = 0.20            # tracking balls at +-0.20 m in wall Y and Z (thesis 5.3)
CARD_SIZE = (3 * IN, 5 * IN)  # index card, width x height
CARD_THICKNESS = 0.0003
TAPE_WIDTH = 0.072            # 72 mm (2.83 in) painter's tape
TAPE_LENGTH = 0.34
TAPE_THICKNESS = 0.00015
TAPE_REACH = 0.030            # the tape tents this far beyond the cover's outline
ROOM = ((-2.0, 5.5), (-4.5, 4.5), (0.0, 2.6))  # room interior (W), metres
# three compact-fluorescent lamps hanging just under the ceiling, spread out (W)
LIGHTS = np.array([[1.3, -1.3, 2.45], [2.0, 0.3, 2.45], [1.0, 1.5, 2.45]])
LIGHT_COLOUR = np.array([1.0, 0.96, 0.90])

# --- linear RGB albedos -------------------------------------------------------------
WALL_ALBEDO = np.array([0.80, 0.80, 0.78])
ALBEDO = {
    "wall": WALL_ALBEDO,
    "baseboard": np.array([0.79, 0.79, 0.775]),
    "green": np.array([0.16, 0.40, 0.20]),
    # within 2 % of the wall in every channel: it shows only by shading, shadow, sockets
    "white": WALL_ALBEDO * np.array([0.985, 0.982, 0.99]),
    "ivory": np.array([0.78, 0.72, 0.58]),
    "ball": np.array([0.62, 0.045, 0.035]),
    "card": np.array([0.86, 0.86, 0.85]),
    "tape": WALL_ALBEDO * np.array([1.015, 1.015, 1.01]),
    "floor": np.array([0.36, 0.31, 0.25]),
    "room_wall": np.array([0.30, 0.31, 0.34]),
    "ceiling": np.array([0.62, 0.62, 0.60]),
    "slot": np.array([0.025, 0.025, 0.025]),
}

# decoy cards: (kind, wall y, height z or floor x, yaw on the floor in degrees)
DECOYS_WALL_ABOVE = ("card_wall", -0.10, 0.60, 0.0)
DECOYS_WALL_RIGHT = ("card_wall", 0.45, 20 * IN, 0.0)
DECOYS_WALL_LEFT = ("card_wall", -0.45, 7 * IN, 0.0)
DECOYS_FLOOR = ("card_floor", 0.12, 0.45, 15.0)   # y, x in front of the wall, yaw

_CONFIGS = {
    "easy": dict(cover="green", tape=False, decoys=()),
    "decoy": dict(cover="green", tape=False,
                  decoys=(DECOYS_WALL_ABOVE, DECOYS_WALL_RIGHT, DECOYS_WALL_LEFT,
                          DECOYS_FLOOR)),
    "low-contrast": dict(cover="white", tape=False, decoys=()),
    "occlusion": dict(cover="green", tape=True, decoys=()),
    "challenge": dict(cover="white", tape=True,
                      decoys=(DECOYS_WALL_ABOVE, DECOYS_WALL_LEFT, DECOYS_FLOOR)),
    "switch": dict(cover="green", tape=False, decoys=(), switch=True),
    "switch-high": dict(cover="green", tape=False, decoys=(), switch=True, high=True),
}

#: Elevator height of the switch family (metres above the default 0.5 m camera).
SWITCH_ELEVATOR = 0.40
#: ``switch-high``: the camera about 1.1 m up, pitched so the switch sits this far down
#: the image (fraction of its height): the floor line stays below the view.
SWITCH_HIGH_ELEVATOR = 0.60
SWITCH_HIGH_ROW = 0.70


def default_camera() -> Camera:
    """The protocol's camera: 640 x 480, 60 degree horizontal field of view."""
    return Camera.from_fov(640, 480, 60.0)


#: Selectable lenses: ``default`` (the protocol's) and ``wide`` (f = 470 px, k1 = -0.1,
#: plumb_bob; about 71 degrees across the image's width with the barrel distortion).
LENSES = ("default", "wide")


def lens_camera(lens: str = "default") -> Camera:
    """The camera of a named lens (:data:`LENSES`), 640 x 480."""
    if lens == "default":
        return default_camera()
    if lens == "wide":
        return Camera(np.array([[470.0, 0.0, 319.5], [0.0, 470.0, 239.5], [0.0, 0.0, 1.0]]),
                      640, 480, dist=np.array([-0.1, 0.0, 0.0, 0.0, 0.0]), name="wide")
    raise InputError(f"unknown lens {lens!r}; expected one of {', '.join(LENSES)}",
                     field="lens")


# --- primitives ----------------------------------------------------------------------
@dataclass(eq=False)
class Polyhedron:
    """A convex polyhedron ``{p : normals @ p <= offsets}`` in the wall frame.

    ``local`` is the pose of the shape's own frame in W (materials are evaluated in
    it); ``kind`` names the material (uniform, plate, card, tape_tent).
    """

    name: str
    kind: str
    normals: np.ndarray
    offsets: np.ndarray
    local: Pose
    center: np.ndarray
    radius: float
    albedo: np.ndarray
    params: dict = field(default_factory=dict)
    shadow: bool = True
    group: str | None = None
    lo: np.ndarray | None = None     # axis-aligned bounding box in W
    hi: np.ndarray | None = None

    @classmethod
    def from_local(cls, name, kind, planes, local: Pose, lo, hi, albedo, *,
                   params=None, shadow=True, group=None) -> "Polyhedron":
        """From local half-spaces ``planes (K, 4)`` (n, d: n.p <= d) and a local box."""
        planes = np.asarray(planes, dtype=float)
        n = planes[:, :3] / np.linalg.norm(planes[:, :3], axis=1, keepdims=True)
        d = planes[:, 3] / np.linalg.norm(planes[:, :3], axis=1)
        r = local.rotation.as_matrix()
        nw = n @ r.T
        dw = d + nw @ local.xyz
        lo, hi = np.asarray(lo, float), np.asarray(hi, float)
        corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1])
                            for z in (lo[2], hi[2])])
        cw = local.apply(corners)
        c = cw.mean(0)
        rad = float(np.linalg.norm(cw - c, axis=1).max()) * 1.001 + 1e-4
        return cls(name, kind, nw, dw, local, c, rad, np.asarray(albedo, float),
                   params or {}, shadow, group, cw.min(0) - 1e-6, cw.max(0) + 1e-6)


@dataclass(eq=False)
class Sphere:
    name: str
    center: np.ndarray
    radius: float
    albedo: np.ndarray
    kind: str = "sphere"
    shadow: bool = True
    group: str | None = None
    params: dict = field(default_factory=dict)

    @property
    def lo(self):
        return self.center - self.radius

    @property
    def hi(self):
        return self.center + self.radius


def _box_planes(lo, hi):
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    return np.array([[1, 0, 0, hi[0]], [-1, 0, 0, -lo[0]], [0, 1, 0, hi[1]],
                     [0, -1, 0, -lo[1]], [0, 0, 1, hi[2]], [0, 0, -1, -lo[2]]], float)


def _box(name, lo, hi, albedo, *, local=None, kind="uniform", group=None, params=None,
         shadow=True):
    local = local or Pose.identity()
    return Polyhedron.from_local(name, kind, _box_planes(lo, hi), local, lo, hi, albedo,
                                 params=params, group=group, shadow=shadow)


def _plate(name, model: ObjectModel, pose_w: Pose, albedo, openings, screws, group):
    """A bevelled wall plate: outline of the model at the wall, flat face inset by the
    bevel, front face on the model frame's x = 0 plane (DESIGN.md section 2).

    Faces: 0 front, 1 back (on the wall), 2 top, 3 bottom, 4 right (+Y), 5 left bevel.
    """
    t = float(model.thickness) or 0.006
    b = parse_length(model.appearance.get("bevel", "4 mm"), default_unit="m")
    wh, hh = model.size[1] / 2, model.size[2] / 2
    planes = np.array([
        [1, 0, 0, 0.0],
        [-1, 0, 0, t],
        [b, 0, t, t * (hh - b)],
        [b, 0, -t, t * (hh - b)],
        [b, t, 0, t * (wh - b)],
        [b, -t, 0, t * (wh - b)],
    ])
    params = dict(thickness=t, bevel=b, half_width=wh, half_height=hh,
                  openings=openings, screws=screws)
    return Polyhedron.from_local(name, "plate", planes, pose_w, (-t, -wh, -hh), (0, wh, hh),
                                 albedo, params=params, group=group)


def _outlet_openings(model: ObjectModel, depth=0.0025):
    ops = []
    for s in model.appearance.get("sockets", []):
        ops.append(dict(shape="duplex", y=parse_length(s["y"]), z=parse_length(s["z"]),
                        w=parse_length(s["width"]), h=parse_length(s["height"]), depth=depth))
    return ops


def _switch_openings(model: ObjectModel, depth=0.004):
    tg = model.appearance.get("toggle")
    if not tg:
        return []
    return [dict(shape="rect", y=parse_length(tg["y"]), z=parse_length(tg["z"]),
                 w=parse_length(tg["width"]), h=parse_length(tg["height"]), depth=depth)]


def _tape(cover_pose_w: Pose, model: ObjectModel, group):
    """A strip of tape across the cover's top-right corner, along the cover's diagonal
    (top-left to bottom-right), lying flat on the wall and tenting over the cover.

    Returns the tent (over the cover) and the flat strip, both convex polyhedra.
    """
    t = float(model.thickness) or 0.006
    b = parse_length(model.appearance.get("bevel", "4 mm"), default_unit="m")
    wh, hh = model.size[1] / 2, model.size[2] / 2
    y0, z0 = cover_pose_w.xyz[1], cover_pose_w.xyz[2]
    diag = np.array([2 * wh, -2 * hh])
    e = diag / np.linalg.norm(diag)             # along the strip (TL -> BR)
    n = np.array([-e[1], e[0]])                  # across it, towards the top-right corner
    if n @ np.array([wh, hh]) < 0:
        n = -n
    # covers n.(y, z) in [c - w/2, c + w/2]; the top-right corner sits at n.(wh, hh)
    c_lo = 0.004
    c_hi = c_lo + TAPE_WIDTH
    tau = TAPE_THICKNESS
    s = t / (TAPE_REACH + b)                     # ramp slope of the tent
    off_n = n @ [y0, z0]
    off_e = e @ [y0, z0]
    strip = [
        [0, n[0], n[1], c_hi + off_n],
        [0, -n[0], -n[1], -(c_lo + off_n)],
        [0, e[0], e[1], TAPE_LENGTH / 2 + off_e],
        [0, -e[0], -e[1], TAPE_LENGTH / 2 - off_e],
    ]
    tent = np.array([
        [1, 0, 0, t + tau],                                   # 0 cap over the front face
        [1, 0, s, tau + s * (hh + TAPE_REACH) + s * z0],      # 1 top ramp
        [1, 0, -s, tau + s * (hh + TAPE_REACH) - s * z0],     # 2 bottom ramp
        [1, s, 0, tau + s * (wh + TAPE_REACH) + s * y0],      # 3 right ramp
        [1, -s, 0, tau + s * (wh + TAPE_REACH) - s * y0],     # 4 left ramp
        [-1, 0, 0, 0.001],                                    # 5 back (inside the wall)
        *strip,                                               # 6-9 cut edges
    ])
    params = dict(thickness=t, tau=tau, slope=s, y0=y0, z0=z0, half_width=wh,
                  half_height=hh, reach=TAPE_REACH, n=n, e=e, c_lo=c_lo, c_hi=c_hi)
    ext = TAPE_LENGTH / 2 + 0.01
    lo = (-0.001, y0 - ext, z0 - ext)
    hi = (t + tau, y0 + ext, z0 + ext)
    tent_p = Polyhedron.from_local("tape_tent", "tape_tent", tent, Pose.identity(),
                                   (-0.001, y0 - wh - TAPE_REACH, z0 - hh - TAPE_REACH),
                                   (t + tau, y0 + wh + TAPE_REACH, z0 + hh + TAPE_REACH),
                                   ALBEDO["tape"], params=params, group=group)
    flat = np.array([[1, 0, 0, tau], [-1, 0, 0, 0.001], *strip])
    flat_p = Polyhedron.from_local("tape", "uniform", flat, Pose.identity(), lo, hi,
                                   ALBEDO["tape"], group=group, shadow=False)
    return [tent_p, flat_p]


def _card(name, pose_w: Pose, print_albedo, model: ObjectModel, group):
    """An index card; its front face (local x = 0, face 0) carries an outlet print the
    size of the model, centred on the card."""
    cw, ch = CARD_SIZE
    lo, hi = (-CARD_THICKNESS, -cw / 2, -ch / 2), (0.0, cw / 2, ch / 2)
    params = dict(print_albedo=np.asarray(print_albedo, float),
                  half_width=model.size[1] / 2, half_height=model.size[2] / 2,
                  bevel=parse_length(model.appearance.get("bevel", "4 mm"), default_unit="m"),
                  openings=_outlet_openings(model), screws=[(0.0, 0.0)])
    # 0.3 mm thin: its shadow is far below a pixel, so it casts none
    return _box(name, lo, hi, ALBEDO["card"], local=pose_w, kind="card", group=group,
                params=params, shadow=False)


# --- the scene -----------------------------------------------------------------------
@dataclass(eq=False)
class Scene:
    """Everything needed to render one image and write its ground truth.

    Geometry (``primitives``, ``lights``, ``room``) is in the wall frame W; poses of
    the camera and of the wall are in ``base_link``.
    """

    scenario: str
    angle_deg: float
    distance_m: float
    repeat: int
    seed: int
    camera: Camera
    joints: dict
    camera_pose: Pose          # camera_optical_frame in base_link
    wall_pose: Pose            # wall frame W in base_link
    primitives: list
    lights: np.ndarray         # (L, 3) in W
    light_power: float
    objects: list              # [{"entity", "model", "pose_w", "prim"}]
    decoys: list               # [{"kind", "pose_w", "prim"[, "entity", "model"]}]
    target: str
    render: dict               # blur_sigma, noise_sigma, jpeg_quality, noise_seed, ...
    floor_seed: int
    room: tuple = ROOM
    #: Room scenes only: materials of the room's faces (floor, walls, ceiling); None
    #: renders the protocol's room.
    style: dict | None = None
    #: Room scenes only: what the ground truth adds (walls, floor line, occluders).
    info: dict | None = None

    @property
    def base_in_wall(self) -> Pose:
        return self.wall_pose.inverse()

    @property
    def camera_in_wall(self) -> Pose:
        """camera_optical_frame in W."""
        return self.base_in_wall.compose(self.camera_pose)


def image_rng(seed: int, scenario: str, angle_deg: float, distance_m: float,
              repeat: int) -> np.random.Generator:
    """The random generator of one image, derived from (seed, scenario, angle, distance,
    repeat) only, so any subset of a dataset renders identically."""
    key = f"{scenario}|{float(angle_deg):.6g}|{float(distance_m):.6g}|{int(repeat)}"
    h = int.from_bytes(hashlib.sha256(key.encode()).digest()[:8], "little")
    return np.random.default_rng(np.random.SeedSequence([int(seed), h]))


def _check_seed(seed) -> int:
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise InputError(f"expected a non-negative integer, got {seed!r}", field="seed")
    return int(seed)


_TREE: list = []


def _robot(joints: dict) -> FrameTree:
    """The thesis robot's kinematic tree with ``joints`` set (one tree, reused)."""
    if not _TREE:
        _TREE.append(FrameTree.from_urdf())
    tree = _TREE[0]
    for name in ("elevator_joint", "arm_joint"):
        tree.set_joint(name, float(joints.get(name, 0.0)))
    return tree


@lru_cache(maxsize=8)
def _model(name: str) -> ObjectModel:
    return ObjectModel.load(name)


def _camera_link_offset(joints: dict) -> tuple[float, float, float]:
    p = _robot(joints).lookup("base_link", "camera_link")
    return float(p.xyz[0]), float(p.xyz[2]), float(p.euler[1])


def _nominal_joints(targets_w, cam_xy, scenario) -> dict:
    """Joint positions: zero for the thesis protocol; for the switch family the
    elevator is raised and the arm pitched so that the span from the bottom of the
    lowest to the top of the highest target is centred vertically in the view.

    ``targets_w``: [(centre (3,), half height)] in W."""
    joints = {"elevator_joint": 0.0, "arm_joint": 0.0}
    if scenario == "switch-high":
        joints["elevator_joint"] = SWITCH_HIGH_ELEVATOR
        return _aim_arm(joints, targets_w[0][0], cam_xy, SWITCH_HIGH_ROW)
    if scenario != "switch":
        return joints
    joints["elevator_joint"] = SWITCH_ELEVATOR
    return _centre_arm(joints, targets_w, cam_xy)


def _centre_arm(joints, targets_w, cam_xy) -> dict:
    """Set ``joints["arm_joint"]`` (in place, from its current value) so that the span
    from the bottom of the lowest to the top of the highest of ``targets_w``
    [(centre (3,), half height)] is centred vertically in the view."""
    for _ in range(4):
        x_c, z_c, pitch = _camera_link_offset(joints)
        elev = []
        for c, hh in targets_w:
            horiz = float(np.linalg.norm(np.asarray(c[:2]) - cam_xy))
            elev += [np.arctan2(c[2] + hh - z_c, horiz), np.arctan2(c[2] - hh - z_c, horiz)]
        want = -0.5 * (max(elev) + min(elev))       # pitch down is positive
        joints["arm_joint"] = float(joints["arm_joint"] + (want - pitch))
    return joints


def _aim_arm(joints, target_w, cam_xy, row, camera=None) -> dict:
    """Set ``joints["arm_joint"]`` so that ``target_w`` (3,) in W appears at ``row``
    (fraction of the image height from the top) of ``camera`` (default the protocol's)."""
    cam = camera or default_camera()
    off = np.arctan2((row - 0.5) * cam.height, cam.fy)   # below the axis: pitch up
    for _ in range(4):
        x_c, z_c, pitch = _camera_link_offset(joints)
        horiz = float(np.linalg.norm(np.asarray(target_w[:2]) - cam_xy))
        elev = float(np.arctan2(target_w[2] - z_c, horiz))
        want = -(elev + off)                              # pitch down is positive
        joints["arm_joint"] = float(joints["arm_joint"] + (want - pitch))
    return joints


#: Keys of an ``extra_objects`` entry of :func:`make_scene`.
EXTRA_KEYS = {"model", "entity", "height", "offset", "albedo", "decoy"}
#: Joints :func:`make_scene` accepts in ``joints``.
JOINTS = ("elevator_joint", "arm_joint")


def _joint(value, name) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)) \
            or not np.isfinite(value):
        what = "a number or 'centre'" if name == "arm_joint" else "a number"
        raise InputError(f"expected {what}, got {value!r}", field=f"joints.{name}")
    _robot({})
    lower, upper = _TREE[0]._joints[name]["limits"]
    if not lower <= value <= upper:
        raise InputError(f"expected a position within the URDF limits [{lower:g}, {upper:g}], "
                         f"got {value:g}", field=f"joints.{name}")
    return float(value)


def _length(value, where) -> float:
    """Metres from a number (metres) or a string with a unit (``"60 in"``)."""
    if isinstance(value, bool):
        raise InputError(f"expected a length, got {value!r}", field=where)
    if isinstance(value, (int, float, np.integer, np.floating)):
        return float(value)
    return float(parse_length(value, default_unit="m", field=where))


def _albedo(value, where) -> np.ndarray:
    """Linear RGB albedo from a name of :data:`ALBEDO` or three numbers in [0, 1]."""
    if isinstance(value, str):
        if value not in ALBEDO:
            raise InputError(f"unknown albedo {value!r}; expected three numbers (linear "
                             f"RGB, 0-1) or one of {', '.join(sorted(ALBEDO))}", field=where)
        return np.array(ALBEDO[value], float)
    try:
        a = np.array(value, float).reshape(-1)
    except (TypeError, ValueError):
        a = np.zeros(0)
    if a.shape != (3,) or not np.all(np.isfinite(a)) or np.any(a < 0) or np.any(a > 1):
        raise InputError(f"expected three numbers in [0, 1] (linear RGB), got {value!r}",
                         field=where)
    return a


def _plate_panels(model: ObjectModel, where) -> list:
    """Flat painted regions of a plate's front face (``appearance.panels``: a display
    window, a label), each ``{y, z, width, height, albedo}`` relative to the centre."""
    out = []
    for i, pn in enumerate(model.appearance.get("panels") or []):
        w = f"{where}.appearance.panels[{i}]"
        if not isinstance(pn, dict) or not {"width", "height", "albedo"} <= set(pn):
            raise InputError("expected {y, z, width, height, albedo}", source=model.source,
                             field=w)
        out.append(dict(y=_length(pn.get("y", 0.0), w + ".y"),
                        z=_length(pn.get("z", 0.0), w + ".z"),
                        w=_length(pn["width"], w + ".width"),
                        h=_length(pn["height"], w + ".height"),
                        albedo=_albedo(pn["albedo"], w + ".albedo")))
    return out


def _extra_object(i: int, spec) -> dict:
    """Validate one ``extra_objects`` entry and build its plate (wall frame)."""
    where = f"extra_objects[{i}]"
    if not isinstance(spec, dict):
        raise InputError(f"expected a mapping, got {type(spec).__name__}", field=where)
    bad = set(spec) - EXTRA_KEYS
    if bad:
        raise InputError(f"unknown key(s) {', '.join(sorted(bad))}; expected "
                         f"{', '.join(sorted(EXTRA_KEYS))}", field=f"{where}.{sorted(bad)[0]}")
    for k in ("model", "height"):
        if k not in spec:
            raise InputError("missing key", field=f"{where}.{k}")
    model = spec["model"]
    if not isinstance(model, ObjectModel):
        model = _model(str(model))
    entity = spec.get("entity", model.name)
    if not isinstance(entity, str) or not entity:
        raise InputError(f"expected a non-empty string, got {entity!r}", field=f"{where}.entity")
    height = _length(spec["height"], f"{where}.height")
    offset = _length(spec.get("offset", 0.0), f"{where}.offset")
    hh = model.size[2] / 2
    if height - hh < BASEBOARD_HEIGHT or height + hh > ROOM[2][1] - 0.3:
        raise InputError(f"expected a centre height that keeps the object between the "
                         f"baseboard and {ROOM[2][1] - 0.3:.1f} m, got {height:g} m",
                         field=f"{where}.height")
    if abs(offset) > 3.0:
        raise InputError(f"expected an offset along the wall within +-3 m, got {offset:g} m",
                         field=f"{where}.offset")
    default = model.appearance.get("albedo", "ivory")
    albedo = _albedo(spec.get("albedo", default), f"{where}.albedo")
    screws = [(_length(sc.get("y", 0.0), f"{where}.appearance.screws"),
               _length(sc.get("z", 0.0), f"{where}.appearance.screws"))
              for sc in model.appearance.get("screws") or []]
    pose_w = Pose([float(model.thickness), offset, height])
    group = f"extra_{i}"
    plate = _plate(f"{group}_{entity}", model, pose_w, albedo,
                   _outlet_openings(model) + _switch_openings(model), screws, group=group)
    panels = _plate_panels(model, where)
    if panels:
        plate.params["panels"] = panels
    return dict(entity=entity, model=model, pose_w=pose_w, prim=plate,
                decoy=bool(spec.get("decoy", False)))


def make_scene(scenario: str = "easy", angle_deg: float = 0.0, distance_m: float = 2.0,
               repeat: int = 0, *, seed: int = 0, rng: np.random.Generator | None = None,
               camera: Camera | None = None, jitter: bool = True,
               extra_objects=None, joints: dict | None = None,
               aim: str | None = None) -> Scene:
    """Build the scene of one image of the protocol.

    Parameters
    ----------
    scenario : str
        One of ``easy, decoy, low-contrast, occlusion, challenge`` (thesis 5.3) or
        ``switch`` (a light-switch plate at 48 in and an outlet at 12 in on one wall).
    angle_deg : float
        Angle between the camera's horizontal viewing direction and the wall's inward
        normal (0 = facing the wall); the camera sits on the viewer's-right side (+Y).
    distance_m : float
        Horizontal distance from the camera (camera_link origin) to the aim point: the
        outlet cover's front-face centre (the midpoint of outlet and switch for
        ``switch``; the ``aim`` entity's when given). The robot yaws so the optical
        axis passes through it horizontally.
    repeat : int
        Index of the image at this position (jitter and noise differ per repeat).
    seed : int
        Dataset seed; with (scenario, angle, distance, repeat) it fixes everything.
    rng : numpy Generator, optional
        Overrides the per-image generator derived by :func:`image_rng`.
    camera : Camera, optional
        Intrinsics; default :func:`default_camera` (640 x 480, 60 degree HFOV).
    jitter : bool
        Perturb the robot pose (+-1 cm, +-1 deg yaw), arm (+-0.5 deg), elevator (+-5 mm).
    extra_objects : list of dict, optional
        More wall-mounted objects on the prop wall, each rendered as a bevelled plate of
        its model's extent (``thickness`` out of the wall, ``appearance.bevel``,
        ``sockets`` / ``toggle`` openings, ``screws`` and flat ``panels`` such as a
        display window). Keys: ``model`` (an :class:`~bpcsp.model.ObjectModel`, a
        bundled model name or a YAML path), ``height`` (centre above the floor: metres
        or ``"60 in"``), ``offset`` (along the wall, + to the viewer's right of the
        outlet; default 0), ``entity`` (ground-truth name; default the model's name),
        ``albedo`` (linear RGB in [0, 1] or an :data:`ALBEDO` name; default the
        model's ``appearance.albedo``, else ivory) and ``decoy`` (True: listed in the
        ground truth's ``decoys`` with ``kind: "object"``, not in ``objects``). The
        wall grows to hold them.
    joints : dict, optional
        ``elevator_joint`` / ``arm_joint`` positions (metres / radians, URDF) replacing
        the scenario's nominal ones before jitter; a missing joint keeps its nominal
        value, and ``arm_joint: "centre"`` pitches the arm so that the aim object and
        the extra objects are centred vertically in the view.
    aim : str, optional
        Entity whose front-face centre the camera is placed ``distance_m`` from and
        faces (default the outlet, the outlet/switch midpoint for ``switch``); it
        becomes the ground truth's ``target``.
    """
    if scenario in ROOM_SCENARIOS + WALL_SCENARIOS + NOWALL_SCENARIOS:
        if extra_objects or aim is not None or joints is not None:
            raise InputError("extra_objects, joints and aim apply to the prop-wall scenarios "
                             "only", field="scenario")
        from ._room import make_room_scene

        return make_room_scene(scenario, angle_deg, distance_m, repeat, seed=seed, rng=rng,
                               camera=camera, jitter=jitter)
    if scenario not in _CONFIGS:
        raise InputError(f"unknown scenario {scenario!r}; expected one of "
                         f"{', '.join(ALL_SCENARIOS)}", field="scenario")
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
    cfg = _CONFIGS[scenario]
    switch = cfg.get("switch", False)
    aim_entity = aim
    if joints is not None:
        if not isinstance(joints, dict):
            raise InputError(f"expected a mapping of joint positions, got "
                             f"{type(joints).__name__}", field="joints")
        bad = set(joints) - set(JOINTS)
        if bad:
            raise InputError(f"unknown joint(s) {', '.join(sorted(bad))}; expected "
                             f"{', '.join(JOINTS)}", field=f"joints.{sorted(bad)[0]}")

    outlet_model = _model("outlet_cover")
    cover_albedo = ALBEDO[cfg["cover"]]
    t_out = float(outlet_model.thickness)
    outlet_w = Pose([t_out, 0.0, OUTLET_HEIGHT])
    prims: list = []
    objects: list = []
    decoys: list = []
    if extra_objects is not None and not isinstance(extra_objects, (list, tuple)):
        raise InputError(f"expected a list of mappings, got {type(extra_objects).__name__}",
                         field="extra_objects")
    extras = [_extra_object(i, spec) for i, spec in enumerate(extra_objects or ())]

    # the prop wall and its baseboard
    wall_h = WALL_HEIGHT_SWITCH if switch else WALL_HEIGHT
    if cfg.get("high"):      # seen from 1.1 m, pitched up: a wall up to the ceiling
        wall_h = ROOM[2][1]
    yc = SWITCH_OFFSET / 2 if switch else 0.0
    y_lo, y_hi = yc - WALL_WIDTH / 2, yc + WALL_WIDTH / 2
    if cfg.get("high"):      # ... and across the room: no prop edge in the raised view
        y_lo, y_hi = ROOM[1][0] + 0.01, ROOM[1][1] - 0.01
    for ex in extras:   # the wall holds every extra object with 0.3 m to spare
        half = ex["model"].size[1:] / 2
        wall_h = max(wall_h, ex["pose_w"].xyz[2] + half[1] + 0.3)
        y_lo = min(y_lo, ex["pose_w"].xyz[1] - half[0] - 0.3)
        y_hi = max(y_hi, ex["pose_w"].xyz[1] + half[0] + 0.3)
    prims.append(_box("wall", (-WALL_THICKNESS, y_lo, 0.0), (0.0, y_hi, wall_h),
                      ALBEDO["wall"]))
    bb = np.array([[1, 0, 0, BASEBOARD_DEPTH], [-1, 0, 0, 0.01], [0, 1, 0, y_hi],
                   [0, -1, 0, -y_lo], [0, 0, 1, BASEBOARD_HEIGHT], [0, 0, -1, 0.0],
                   [1, 0, 1, BASEBOARD_DEPTH + BASEBOARD_HEIGHT - BASEBOARD_CHAMFER]])
    prims.append(Polyhedron.from_local("baseboard", "uniform", bb, Pose.identity(),
                                       (-0.01, y_lo, 0), (BASEBOARD_DEPTH, y_hi,
                                                          BASEBOARD_HEIGHT),
                                       ALBEDO["baseboard"]))

    # the outlet cover and the tracking balls
    cover = _plate("outlet", outlet_model, outlet_w, cover_albedo,
                   _outlet_openings(outlet_model), [(0.0, 0.0)], group="outlet")
    prims.append(cover)
    objects.append(dict(entity="outlet", model=outlet_model, pose_w=outlet_w, prim=cover))
    for sy in (-1, 1):
        for sz in (-1, 1):
            prims.append(Sphere(f"ball_{'l' if sy < 0 else 'r'}{'b' if sz < 0 else 't'}",
                                np.array([BALL_RADIUS, sy * BALL_OFFSET,
                                          OUTLET_HEIGHT + sz * BALL_OFFSET]),
                                BALL_RADIUS, ALBEDO["ball"], group="balls"))
    if cfg["tape"]:
        prims.extend(_tape(outlet_w, outlet_model, group="outlet"))

    aim = np.array(outlet_w.xyz)
    if switch:
        sw_model = _model("switch_plate")
        sw_w = Pose([float(sw_model.thickness), SWITCH_OFFSET, SWITCH_HEIGHT])
        plate = _plate("light_switch", sw_model, sw_w, ALBEDO["ivory"],
                       _switch_openings(sw_model), [(0.0, 1.1875 * IN), (0.0, -1.1875 * IN)],
                       group="switch")
        prims.append(plate)
        # the toggle lever, pitched up, standing out of the opening
        lever_pose = sw_w.compose(Pose.from_euler([0.0, 0.0, 0.002], pitch=-0.35))
        prims.append(_box("toggle", (-0.004, -0.0035, -0.006), (0.011, 0.0035, 0.006),
                          ALBEDO["ivory"] * 0.97, local=lever_pose, group="switch"))
        objects.insert(0, dict(entity="light_switch", model=sw_model, pose_w=sw_w,
                               prim=plate))
        aim = (np.array(outlet_w.xyz) + np.array(sw_w.xyz)) / 2
        if cfg.get("high"):
            aim = np.array(sw_w.xyz)

    # extra wall-mounted objects (and model decoys)
    protocol_objects = list(objects)
    for ex in extras:
        prims.append(ex["prim"])
        if ex["decoy"]:
            decoys.append(dict(kind="object", entity=ex["entity"], model=ex["model"],
                               pose_w=ex["pose_w"], prim=ex["prim"]))
        else:
            objects.append(dict(entity=ex["entity"], model=ex["model"], pose_w=ex["pose_w"],
                                prim=ex["prim"]))
    target = "light_switch" if switch else "outlet"
    aimed = protocol_objects
    if aim_entity is not None:
        named = {d["entity"]: d for d in decoys if "entity" in d}
        named.update({o["entity"]: o for o in objects})     # an object before a decoy
        if aim_entity not in named:
            raise InputError(f"unknown aim {aim_entity!r}; objects: "
                             f"{', '.join(sorted(named))}", field="aim")
        target = aim_entity
        aimed = [named[aim_entity]]
        aim = np.array(aimed[0]["pose_w"].xyz)

    # decoy index cards with an outlet print (the cover's colour)
    for i, (kind, a, b, yaw) in enumerate(cfg["decoys"]):
        if kind == "card_wall":
            pose = Pose([CARD_THICKNESS, a, b])
        else:  # lying flat on the floor: card X up, print "up" (Z) towards the wall
            flat = Rotation.from_matrix(np.array([[0.0, 0.0, -1.0], [0.0, 1.0, 0.0],
                                                  [1.0, 0.0, 0.0]]))
            r = Rotation.from_euler("z", np.radians(yaw)) * flat
            pose = Pose.from_rotation([b, a, CARD_THICKNESS], r)
        card = _card(f"decoy_{i}", pose, cover_albedo, outlet_model, group=f"decoy_{i}")
        prims.append(card)
        decoys.append(dict(kind=kind, pose_w=pose, prim=card))

    # the robot: camera at horizontal distance d from the aim point, yawed to face it
    th = np.radians(angle_deg)
    cam_xy = aim[:2] + distance_m * np.array([np.cos(th), np.sin(th)])
    joints_in = joints
    joints = _nominal_joints([(o["pose_w"].xyz, o["model"].size[2] / 2)
                              for o in protocol_objects], cam_xy, scenario)
    if joints_in is not None:
        centre = joints_in.get("arm_joint") == "centre"
        for name in JOINTS:
            if name in joints_in and not (name == "arm_joint" and centre):
                joints[name] = _joint(joints_in[name], name)
        if centre:
            joints = _centre_arm(joints, [(o["pose_w"].xyz, o["model"].size[2] / 2)
                                          for o in aimed + extras], cam_xy)
    x_c, _, _ = _camera_link_offset(joints)
    psi = float(np.arctan2(aim[1] - cam_xy[1], aim[0] - cam_xy[0]))
    base_xy = cam_xy - x_c * np.array([np.cos(psi), np.sin(psi)])
    jit = dict(dx=0.0, dy=0.0, dyaw=0.0, darm=0.0, delev=0.0)
    if jitter:
        u = rng.uniform(-1.0, 1.0, 5)
        jit = dict(dx=0.01 * u[0], dy=0.01 * u[1], dyaw=np.radians(1.0) * u[2],
                   darm=np.radians(0.5) * u[3], delev=0.005 * u[4])
    base_xy = base_xy + [jit["dx"], jit["dy"]]
    psi += jit["dyaw"]
    joints = {"elevator_joint": joints["elevator_joint"] + jit["delev"],
              "arm_joint": joints["arm_joint"] + jit["darm"]}
    base_in_wall = Pose.from_euler([base_xy[0], base_xy[1], 0.0], yaw=psi)
    cam_pose = _robot(joints).lookup("base_link", "camera_optical_frame")
    wall_pose = base_in_wall.inverse()

    render = dict(blur_sigma=float(rng.uniform(0.7, 1.0)),
                  # added before the JPEG round trip, which removes about 45 % of it:
                  # the saved images keep 2.1-2.6 gray levels of noise per channel
                  noise_sigma=float(rng.uniform(3.8, 4.6)),
                  jpeg_quality=90,
                  noise_seed=int(rng.integers(0, 2**63 - 1)),
                  supersample=3, ambient=0.10, vignetting=0.18, gamma=2.2)
    lights = LIGHTS.copy()
    if switch:
        lights[:, 1] += SWITCH_OFFSET / 2
    return Scene(scenario=scenario, angle_deg=angle_deg, distance_m=distance_m,
                 repeat=repeat, seed=seed, camera=camera, joints=joints,
                 camera_pose=cam_pose, wall_pose=wall_pose, primitives=prims,
                 lights=lights, light_power=3.6, objects=objects, decoys=decoys,
                 target=target, render=render,
                 floor_seed=seed,
                 info=(dict(walls=[dict(name="main", pose_w=Pose.identity(),
                                        extent=(y_lo, y_hi), boundary_offset=BASEBOARD_DEPTH,
                                        baseboard_height=BASEBOARD_HEIGHT)])
                       if cfg.get("high") else None))
