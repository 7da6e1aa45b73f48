"""Sequences: the robot drives past the protocol's prop wall, 10 Hz, with exact ground
truth; written as real ROS 2 (MCAP / sqlite3) or ROS 1 bags.

One wall carries two outlets at 12 in (``outlet_0`` is the protocol's cover with its
balls, tape and decoys; ``outlet_1`` sits 0.75 m to the viewer's left) and a light
switch at 48 in 0.30 m to the right of ``outlet_0``.  Three motions:

``approach``
    From 3.0 m and 55 deg off the wall's normal to 1.6 m, square to the wall (elevated
    camera, 0.9 m, 5 deg down: both outlets' height and the switch's are in view).
``drive-by``
    Parallel to the wall, the camera 0.5 m from it (the protocol's 0.5 m / 15 deg
    camera, so the switch at 48 in stays above the view), the robot yawing to look at
    ``outlet_0`` from 80 deg off the normal until it is 10 deg off it, then 10 deg
    ahead along the wall until ``outlet_1`` is 10 deg off it (both outlets from
    about 80 deg to 10 deg).
``pan``
    Standing 1.8 m from the wall at 20 deg, the robot yaws 50 deg away towards the
    open end of the wall (the outlets and the switch leave the view) and back.

The camera pose reaches tf through ``odom -> base_link -> camera_link ->
camera_optical_frame``: ``odom`` is where ``base_link`` was at the first stamp;
``base_link -> camera_link`` is the thesis robot's mount (URDF) with a known small
vibration (pitch 0.2 deg at 3.1 Hz, roll 0.1 deg at 4.3 Hz, 0.5 mm vertical at
4.7 Hz); ``camera_link -> camera_optical_frame`` is the REP 103 rotation on
``/tf_static``.  tf runs at 50 Hz and every image stamp is a tf stamp, so a lookup at
an image's stamp returns the exact pose the image was rendered from.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..geometry import CAMERA_OPTICAL_IN_LINK, Camera, FrameTree, Pose
from ..io import camera_info_dict
from ._render import render_scene
from ._scene import ALBEDO, IN, Scene, _box, _check_seed, default_camera, make_scene

__all__ = ["Sequence", "make_sequence", "render_sequence", "sequence_truth",
           "write_sequence_bag", "write_sequence_video", "SEQUENCE_KINDS",
           "SEQUENCE_SCENARIOS", "truth_path"]

SEQUENCE_KINDS = ("approach", "drive-by", "pan")
#: Scenarios of the thesis protocol a sequence can be built in (DESIGN.md 7).
SEQUENCE_SCENARIOS = ("easy", "decoy", "low-contrast", "occlusion", "challenge")

OUTLET_1_OFFSET = -0.75          # the second outlet, along the wall (W y), metres
SWITCH_OFFSET = 0.30
T0 = 1000.0                      # stamp of the first frame, seconds
TF_PER_FRAME = 5                 # tf at 5 x the image rate
ELEVATED = {"elevator_joint": 0.40, "arm_joint": -0.17}   # camera 0.9 m, 5 deg down
LOW = {"elevator_joint": 0.0, "arm_joint": 0.0}           # the protocol's 0.5 m, 15 deg

#: Vibration of camera_link on its mount: (amplitude, frequency Hz) per component.
VIBRATION = {"pitch_rad": (np.radians(0.2), 3.1), "roll_rad": (np.radians(0.1), 4.3),
             "z_m": (0.0005, 4.7)}

#: An object is ``in_view`` when its model's corners project into the image and more
#: than this fraction of its plate's pixels is not hidden (tape over a cover still
#: leaves it in view).
IN_VIEW_FRACTION = 0.2

TOPICS = {"image": "/camera/image_raw/compressed", "camera_info": "/camera/camera_info"}


@dataclass(eq=False)
class Sequence:
    """A drive past the wall: the scene (in the wall frame W) and the robot's motion.

    ``stamps`` (N,) are the image stamps; ``tf_stamps`` (M,) the tf stamps (a
    superset).  Poses: ``base_in_wall(t)``, ``camera_link_in_base(t)``, and
    ``wall_in_odom`` (odom = base_link at the first stamp).
    """

    kind: str
    scenario: str
    seed: int
    rate_hz: float
    camera: Camera
    scene: Scene
    joints: dict
    mount: Pose                  # camera_link in base_link without vibration
    stamps: np.ndarray
    tf_stamps: np.ndarray
    phases: np.ndarray           # vibration phases (3,)
    objects: list                # [{"id", "entity", "model", "pose_w"}]
    wall_in_odom: Pose = None

    def __post_init__(self):
        if self.wall_in_odom is None:
            self.wall_in_odom = self.base_in_wall(self.stamps[0]).inverse()

    def __len__(self) -> int:
        return len(self.stamps)

    # motion -------------------------------------------------------------------
    def base_in_wall(self, t: float) -> Pose:
        s = (float(t) - self.stamps[0]) / max(self.stamps[-1] - self.stamps[0], 1e-9)
        cam_xy, yaw = _camera_path(self.kind, float(np.clip(s, 0.0, 1.0)))
        x_c = float(self.mount.xyz[0])
        base_xy = np.asarray(cam_xy) - x_c * np.array([np.cos(yaw), np.sin(yaw)])
        return Pose.from_euler([base_xy[0], base_xy[1], 0.0], yaw=yaw)

    def camera_link_in_base(self, t: float) -> Pose:
        tt = float(t) - self.stamps[0]
        (ap, fp), (ar, fr), (az, fz) = (VIBRATION[k] for k in ("pitch_rad", "roll_rad",
                                                               "z_m"))
        pitch = ap * np.sin(2 * np.pi * fp * tt + self.phases[0])
        roll = ar * np.sin(2 * np.pi * fr * tt + self.phases[1])
        dz = az * np.sin(2 * np.pi * fz * tt + self.phases[2])
        return self.mount.compose(Pose.from_euler([0.0, 0.0, dz], pitch=pitch, roll=roll))

    def base_in_odom(self, t: float) -> Pose:
        return self.wall_in_odom.compose(self.base_in_wall(t))

    def camera_in_odom(self, t: float) -> Pose:
        """camera_optical_frame in odom at ``t``."""
        return self.base_in_odom(t).compose(self.camera_link_in_base(t)).compose(
            CAMERA_OPTICAL_IN_LINK)

    def scene_at(self, i: int) -> Scene:
        """The scene of frame ``i`` (the robot where it is at ``stamps[i]``)."""
        t = self.stamps[i]
        render = dict(self.scene.render)
        render["noise_seed"] = _frame_seed(self.seed, self.kind, self.scenario, i)
        return dataclasses.replace(
            self.scene, repeat=int(i), render=render,
            camera_pose=self.camera_link_in_base(t).compose(CAMERA_OPTICAL_IN_LINK),
            wall_pose=self.base_in_wall(t).inverse())

    def object_in_odom(self, obj: dict) -> Pose:
        return self.wall_in_odom.compose(obj["pose_w"])


def _smooth(s: float) -> float:
    return s * s * (3.0 - 2.0 * s)


def _aim_yaw(cam_xy, aim_xy) -> float:
    d = np.asarray(aim_xy, float) - np.asarray(cam_xy, float)
    return float(np.arctan2(d[1], d[0]))


def _camera_path(kind: str, s: float):
    """camera_link (x, y) in W and the base's yaw at progress ``s`` in [0, 1]."""
    if kind == "approach":
        u = _smooth(s)
        aim = np.array([0.0, SWITCH_OFFSET / 2])
        dist = 3.0 + (1.6 - 3.0) * u
        th = np.radians(55.0 * (1.0 - u))
        cam = aim + dist * np.array([np.cos(th), np.sin(th)])
        return cam, _aim_yaw(cam, aim)
    if kind == "drive-by":
        x = 0.5
        y0 = x * np.tan(np.radians(80.0))                 # outlet_0 80 deg off the normal
        y1 = OUTLET_1_OFFSET + x * np.tan(np.radians(10.0))  # outlet_1 10 deg off it
        cam = np.array([x, y0 + (y1 - y0) * s])
        # look at outlet_0 until it is 10 deg off the normal, then keep looking 10 deg
        # ahead along the wall (the view passes on to outlet_1)
        lead = x * np.tan(np.radians(10.0))
        look = np.array([0.0, float(np.clip(cam[1] - lead, OUTLET_1_OFFSET, 0.0))])
        return cam, _aim_yaw(cam, look)
    if kind == "pan":
        aim = np.array([0.0, SWITCH_OFFSET / 2])
        th = np.radians(20.0)
        cam = aim + 1.8 * np.array([np.cos(th), np.sin(th)])
        # still, away (50 deg), hold, back, still: cosine ramps
        knots = [0.0, 0.2, 0.45, 0.6, 0.85, 1.0]
        if s <= knots[1] or s >= knots[4]:
            pan = 0.0
        elif s < knots[2]:
            pan = _smooth((s - knots[1]) / (knots[2] - knots[1]))
        elif s <= knots[3]:
            pan = 1.0
        else:
            pan = 1.0 - _smooth((s - knots[3]) / (knots[4] - knots[3]))
        return cam, _aim_yaw(cam, aim) - np.radians(50.0) * pan
    raise InputError(f"unknown sequence {kind!r}; expected one of "
                     f"{', '.join(SEQUENCE_KINDS)}", field="kind")


def _frame_seed(seed: int, kind: str, scenario: str, i: int) -> int:
    key = f"seq|{kind}|{scenario}|{int(i)}"
    h = int.from_bytes(hashlib.sha256(key.encode()).digest()[:8], "little")
    return int(np.random.default_rng(np.random.SeedSequence([int(seed), h])).integers(
        0, 2**63 - 1))


def make_sequence(kind: str = "drive-by", scenario: str = "easy", *, n_frames: int = 40,
                  rate_hz: float = 10.0, seed: int = 0, camera: Camera | None = None
                  ) -> Sequence:
    """Build a sequence (nothing rendered yet).

    Parameters
    ----------
    kind : {"approach", "drive-by", "pan"}
    scenario : str
        A protocol scenario (``easy, decoy, low-contrast, occlusion, challenge``): the
        cover colour, tape and decoys of ``outlet_0``; the second outlet has the same
        colour; the switch plate is ivory.
    n_frames : int
        Frames over the whole motion (the motion's shape does not depend on it; the
        robot moves faster with fewer frames at the same rate).
    rate_hz : float
        Image rate; tf runs at 5 x this rate.
    camera : Camera, optional
        Default the protocol's 640 x 480, 60 deg camera.
    """
    if kind not in SEQUENCE_KINDS:
        raise InputError(f"unknown sequence {kind!r}; expected one of "
                         f"{', '.join(SEQUENCE_KINDS)}", field="kind")
    if scenario not in SEQUENCE_SCENARIOS:
        raise InputError(f"unknown scenario {scenario!r}; expected one of "
                         f"{', '.join(SEQUENCE_SCENARIOS)}", field="scenario")
    if isinstance(n_frames, bool) or not isinstance(n_frames, (int, np.integer)) \
            or not 2 <= n_frames <= 10000:
        raise InputError(f"expected 2 to 10000 frames, got {n_frames!r}", field="n_frames")
    if not (isinstance(rate_hz, (int, float)) and 0.1 <= rate_hz <= 1000):
        raise InputError(f"expected a rate in [0.1, 1000] Hz, got {rate_hz!r}",
                         field="rate_hz")
    seed = _check_seed(seed)
    camera = camera or default_camera()
    cover = "white" if scenario in ("low-contrast", "challenge") else "green"
    joints = dict(LOW if kind == "drive-by" else ELEVATED)
    extra = [
        dict(model="switch_plate", entity="light_switch", height=48 * IN,
             offset=SWITCH_OFFSET, albedo="ivory"),
        dict(model="outlet_cover", entity="outlet", height=12 * IN, offset=OUTLET_1_OFFSET,
             albedo=cover),
    ]
    scene = make_scene(scenario, 0.0, 2.0, 0, seed=seed, camera=camera, jitter=False,
                       extra_objects=extra, joints=joints)
    # the switch's toggle lever, as make_scene builds it for the switch family
    sw = next(o for o in scene.objects if o["entity"] == "light_switch")
    lever_pose = sw["pose_w"].compose(Pose.from_euler([0.0, 0.0, 0.002], pitch=-0.35))
    scene.primitives.append(_box("toggle", (-0.004, -0.0035, -0.006), (0.011, 0.0035, 0.006),
                                 ALBEDO["ivory"] * 0.97, local=lever_pose,
                                 group=sw["prim"].group))
    objects, counts = [], {}
    order = sorted(scene.objects, key=lambda o: (o["entity"], -o["pose_w"].xyz[1]))
    for o in order:
        k = counts.get(o["entity"], 0)
        counts[o["entity"]] = k + 1
        objects.append(dict(id=f"{o['entity']}_{k}", entity=o["entity"], model=o["model"],
                            pose_w=o["pose_w"], prim=o["prim"]))
    mount = FrameTree.from_urdf(joints=joints).lookup("base_link", "camera_link")
    rng = np.random.default_rng(np.random.SeedSequence([seed, len(kind), 7]))
    stamps = T0 + np.arange(n_frames) / float(rate_hz)
    tf_stamps = T0 + np.arange((n_frames - 1) * TF_PER_FRAME + 1) / (TF_PER_FRAME * rate_hz)
    return Sequence(kind=kind, scenario=scenario, seed=seed, rate_hz=float(rate_hz),
                    camera=camera, scene=scene, joints=joints, mount=mount, stamps=stamps,
                    tf_stamps=tf_stamps, phases=rng.uniform(0, 2 * np.pi, 3),
                    objects=objects)


def render_sequence(seq: Sequence, *, progress=None):
    """Yield ``(index, image BGR, per-frame ground truth of render_scene)``."""
    for i in range(len(seq)):
        image, gt = render_scene(seq.scene_at(i))
        if progress is not None:
            progress(i, len(seq))
        yield i, image, gt


def _view_angle_deg(seq: Sequence, obj: dict, t: float) -> float:
    """Angle between the horizontal line of sight to the object and the wall normal."""
    cam_w = seq.base_in_wall(t).compose(seq.camera_link_in_base(t)).xyz
    d = cam_w[:2] - obj["pose_w"].xyz[:2]
    return float(np.degrees(np.arctan2(abs(d[1]), d[0])))


def _pose_dict(p: Pose) -> dict:
    return {"xyz": [float(v) for v in p.xyz], "quat_xyzw": [float(v) for v in p.quat_xyzw]}


def sequence_truth(seq: Sequence, frame_truths: list | None = None) -> dict:
    """The sequence's ground truth (all poses in ``odom``).

    ``objects``: ``{id, entity, model, frame: odom, xyz, quat_xyzw, rpy}``; ``decoys``;
    ``wall`` (W in odom); ``frames``: per image ``{index, stamp, camera_in_odom,
    base_in_odom, camera_link_in_base, objects: {id: {visible_fraction, in_view,
    view_angle_deg, distance_m, corners_px}}}`` (``visible_fraction``, ``in_view`` and
    ``corners_px`` only when the rendered frames' truths are given; ``view_angle_deg``
    is the horizontal line of sight's angle to the wall normal, ``distance_m`` from
    camera_link).
    """
    objects = []
    for o in seq.objects:
        p = seq.object_in_odom(o)
        objects.append({"id": o["id"], "entity": o["entity"], "model": o["model"].name,
                        "frame": "odom", **_pose_dict(p), "rpy": [float(v) for v in p.rpy]})
    decoys = [{"kind": d["kind"], "frame": "odom",
               **_pose_dict(seq.wall_in_odom.compose(d["pose_w"]))}
              for d in seq.scene.decoys]
    frames = []
    for i, t in enumerate(seq.stamps):
        rec = {"index": i, "stamp": float(t),
               "camera_in_odom": _pose_dict(seq.camera_in_odom(t)),
               "base_in_odom": _pose_dict(seq.base_in_odom(t)),
               "camera_link_in_base": _pose_dict(seq.camera_link_in_base(t)),
               "objects": {}}
        gt = frame_truths[i] if frame_truths is not None else None
        by_entity: dict = {}
        if gt is not None:   # render_scene lists objects in scene.objects order
            for o_gt, o in zip(gt["objects"], seq.scene.objects):
                by_entity[id(o["prim"])] = o_gt
        for o in seq.objects:
            cam_w = seq.base_in_wall(t).compose(seq.camera_link_in_base(t)).xyz
            entry = {"view_angle_deg": _view_angle_deg(seq, o, t),
                     "distance_m": float(np.linalg.norm(cam_w - o["pose_w"].xyz))}
            o_gt = by_entity.get(id(o["prim"]))
            if o_gt is not None:
                c = np.asarray(o_gt["corners_px"], float)
                inside = bool(np.all(np.isfinite(c)) and np.all(c >= 0)
                              and np.all(c[:, 0] <= seq.camera.width - 1)
                              and np.all(c[:, 1] <= seq.camera.height - 1))
                entry.update(visible_fraction=float(o_gt["visible_fraction"]),
                             in_view=bool(inside and o_gt["visible_fraction"] > IN_VIEW_FRACTION),
                             corners_px=o_gt["corners_px"])
            rec["objects"][o["id"]] = entry
        frames.append(rec)
    return {
        "kind": seq.kind, "scenario": seq.scenario, "seed": seq.seed,
        "rate_hz": seq.rate_hz, "tf_rate_hz": seq.rate_hz * TF_PER_FRAME,
        "fixed_frame": "odom", "topics": dict(TOPICS),
        "camera_info": camera_info_dict(seq.camera),
        "joints": {k: float(v) for k, v in seq.joints.items()},
        "mount": {"parent": "base_link", "child": "camera_link", **_pose_dict(seq.mount)},
        "vibration": {k: {"amplitude": float(a), "frequency_hz": float(f),
                          "phase_rad": float(ph)}
                      for (k, (a, f)), ph in zip(VIBRATION.items(), seq.phases)},
        "wall": {"frame": "odom", **_pose_dict(seq.wall_in_odom)},
        "objects": objects, "decoys": decoys, "frames": frames,
    }


def truth_path(bag_path) -> Path:
    """Where :func:`write_sequence_bag` puts the ground truth: ``<bag>_truth.json``
    beside the bag (``seq.bag`` -> ``seq_truth.json``)."""
    p = Path(bag_path)
    stem = p.stem if p.suffix.lower() == ".bag" else p.name
    return p.with_name(stem + "_truth.json")


def write_sequence_bag(out_path, seq: Sequence, *, storage: str = "mcap",
                       compressed: bool = True, jpeg_quality: int = 90,
                       progress=None) -> dict:
    """Render ``seq`` and write it as a bag with its ground truth beside it.

    ``out_path`` is a ROS 2 bag directory (``storage`` mcap or sqlite3) or, ending in
    ``.bag``, a ROS 1 bag.  Topics: ``/camera/image_raw/compressed`` (JPEG; with
    ``compressed=False`` raw bgr8 on ``/camera/image_raw``), ``/camera/camera_info``
    (every frame), ``/tf`` (odom -> base_link and base_link -> camera_link at 5 x
    the image rate), ``/tf_static`` (camera_link -> camera_optical_frame).

    Returns ``{"bag": path, "truth": path, "frames": n, "counts": {topic: n}}``.
    """
    from ..io import BagWriter

    out_path = Path(out_path)
    image_topic = TOPICS["image"] if compressed else "/camera/image_raw"
    truths = []
    with BagWriter(out_path, storage=storage) as bag:
        bag.write_tf(seq.tf_stamps[0], [("camera_link", "camera_optical_frame",
                                         CAMERA_OPTICAL_IN_LINK)], static=True)
        k = 0
        for i, image, gt in render_sequence(seq, progress=progress):
            t = seq.stamps[i]
            while k < len(seq.tf_stamps) and seq.tf_stamps[k] <= t + 1e-9:
                ts = seq.tf_stamps[k]
                bag.write_tf(ts, [("odom", "base_link", seq.base_in_odom(ts)),
                                  ("base_link", "camera_link", seq.camera_link_in_base(ts))])
                k += 1
            bag.write_camera_info(TOPICS["camera_info"], t, seq.camera)
            bag.write_image(image_topic, t, image, compressed=compressed,
                            jpeg_quality=jpeg_quality)
            truths.append(gt)
        counts = dict(bag.counts)
    truth = sequence_truth(seq, truths)
    truth["topics"]["image"] = image_topic
    tp = truth_path(out_path)
    _write_truth(tp, truth)
    return {"bag": str(out_path), "truth": str(tp), "frames": len(seq), "counts": counts}


def _write_truth(path: Path, truth: dict) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(truth, indent=1))
    os.replace(tmp, path)


def write_sequence_video(out_path, seq: Sequence, *, progress=None) -> dict:
    """Render ``seq`` as a video with what :func:`bpcsp.io.open_source` needs beside it.

    Writes ``out_path`` (Motion-JPEG in an ``.avi``, at the sequence's rate),
    ``<stem>_poses.jsonl`` (camera_optical_frame in odom at the tf rate, one
    ``{"stamp", "parent", "child", "xyz", "quat_xyzw"}`` per line),
    ``<stem>_camera_info.yaml`` and ``<stem>_truth.json``; the video's first frame is
    at the first pose's stamp, so ``open_source(video, camera_info=..., poses=...)``
    gives each frame the pose it was rendered from.
    """
    import cv2

    from ..io import write_camera_info

    out_path = Path(out_path)
    if out_path.suffix.lower() != ".avi":
        raise InputError(f"expected an .avi path, got {out_path.name!r}", field="out_path")
    if out_path.exists():
        raise InputError("exists already; not overwriting", source=str(out_path))
    stem = out_path.with_suffix("")
    poses = Path(f"{stem}_poses.jsonl")
    info = Path(f"{stem}_camera_info.yaml")
    with poses.open("w") as fh:
        for ts in seq.tf_stamps:
            fh.write(json.dumps({"stamp": float(ts), "parent": "odom",
                                 "child": "camera_optical_frame",
                                 **_pose_dict(seq.camera_in_odom(ts))}) + "\n")
    write_camera_info(seq.camera, info)
    vw = cv2.VideoWriter(str(out_path), cv2.VideoWriter_fourcc(*"MJPG"), seq.rate_hz,
                         (seq.camera.width, seq.camera.height))
    if not vw.isOpened():  # pragma: no cover - MJPG/avi is built into OpenCV
        raise InputError("OpenCV cannot write Motion-JPEG video here", source=str(out_path))
    truths = []
    try:
        for _i, image, gt in render_sequence(seq, progress=progress):
            vw.write(image)
            truths.append(gt)
    finally:
        vw.release()
    truth = sequence_truth(seq, truths)
    truth["topics"] = {}
    tp = Path(f"{stem}_truth.json")
    _write_truth(tp, truth)
    return {"video": str(out_path), "poses": str(poses), "camera_info": str(info),
            "truth": str(tp), "frames": len(seq)}
