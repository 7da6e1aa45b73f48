"""A minimal, exact renderer for engine tests: flat polygons on a wall, supersampled.

It draws projected 3-D quadrilaterals (wall, cover, cards) with 8x supersampling and
area downsampling, then adds Gaussian noise; enough to test the engine against exact
ground truth without the full synthesizer.
"""

from __future__ import annotations

import cv2
import numpy as np

from bpcsp.geometry import Camera, FrameTree, Pose

from bpcsp.units import INCH
SS = 8
COVER_THICKNESS = 0.006


def thesis_camera():
    return Camera.from_fov(640, 480, 60.0)


def camera_pose():
    return FrameTree.from_urdf().lookup("base_link", "camera_optical_frame")


def outlet_pose(distance, angle_deg, camera_in_base, height=12 * INCH, lateral=0.0):
    """Outlet `distance` m ahead of the camera (horizontally), wall normal at angle_deg."""
    c = camera_in_base.xyz
    yaw_face = np.pi  # normal pointing back at the robot (-X of base)
    x = c[0] + distance
    y = c[1] + lateral
    return Pose.from_euler([x, y, height], yaw=yaw_face + np.radians(angle_deg))


def _duplex_faces():
    """The outlet cover's two receptacle faces on its front face (x = 0): polygons
    (K, 3) in the cover's frame, a 1.35 in circle cut by flats 1.15 in apart, centres
    +-0.78 in (models/outlet_cover.yaml)."""
    r, half = 1.35 * INCH / 2, 1.15 * INCH / 2
    a0 = np.arcsin(half / r)
    t = np.concatenate([np.linspace(-a0, a0, 9), np.linspace(np.pi - a0, np.pi + a0, 9)])
    yz = np.stack([r * np.cos(t), r * np.sin(t)], 1)
    return [np.column_stack([np.zeros(len(yz)), yz[:, 0], yz[:, 1] + zc])
            for zc in (0.78 * INCH, -0.78 * INCH)]


def draw_quads(camera, camera_in_base, quads, *, background=110, noise=2.0, seed=0,
               tape=(), sockets=0.45):
    """Render quads [(pose_in_base, (w, h), gray[, x0])] onto a uniform background.

    A quad lies in the plane x = x0 of its pose's frame; by default the outline plane
    of the outlet cover model (its back, ``COVER_THICKNESS`` behind the front face).
    A quad of the outlet cover's size (3 in x 4.75 in) gets its two receptacle faces,
    ``sockets`` times its gray (None: a blank plate): the Detector checks them.

    ``tape`` is a list of (pixel polygon, gray) painted on top (occluders).
    """
    img = np.full((camera.height * SS, camera.width * SS), float(background), np.float32)
    base2cam = camera_in_base.inverse()
    for quad in quads:
        pose, (w, h), gray = quad[:3]
        x0 = quad[3] if len(quad) > 3 else -COVER_THICKNESS
        pts = np.array([[x0, -w / 2, h / 2], [x0, w / 2, h / 2], [x0, w / 2, -h / 2],
                        [x0, -w / 2, -h / 2]])
        uv = camera.project(pts, base2cam.compose(pose))
        ph = (uv + 0.5) * SS - 0.5
        cv2.fillPoly(img, [np.round(ph * 16).astype(np.int32)], float(gray),
                     lineType=cv2.LINE_8, shift=4)
        if sockets is not None and abs(w - 3 * INCH) < 1e-4 and abs(h - 4.75 * INCH) < 1e-4:
            for face in _duplex_faces():
                uv = camera.project(face, base2cam.compose(pose))
                if np.all(np.isfinite(uv)):
                    ph = (uv + 0.5) * SS - 0.5
                    cv2.fillPoly(img, [np.round(ph * 16).astype(np.int32)],
                                 float(gray) * sockets, lineType=cv2.LINE_8, shift=4)
    for poly, gray in tape:
        ph = (np.asarray(poly, float) + 0.5) * SS - 0.5
        cv2.fillPoly(img, [np.round(ph * 16).astype(np.int32)], float(gray),
                     lineType=cv2.LINE_8, shift=4)
    small = cv2.resize(img, (camera.width, camera.height), interpolation=cv2.INTER_AREA)
    rng = np.random.default_rng(seed)
    small = small + rng.normal(0, noise, small.shape)
    return np.clip(small + 0.5, 0, 255).astype(np.uint8)


def tape_over_top_right(corners_px, margin=6.0):
    """A pixel polygon hiding the top and right edges of a projected rectangle.

    Its border runs just inside the diagonal from the top-left to the bottom-right
    corner, so the left and bottom edges stay fully visible.
    """
    tl, tr, br, bl = np.asarray(corners_px, float)
    centre = (tl + br) / 2
    push = (tr - centre) / np.linalg.norm(tr - centre) * 1.5
    out = (tr - centre) / np.linalg.norm(tr - centre) * (margin + np.linalg.norm(tr - centre))
    a = tl + push + (tl - br) / np.linalg.norm(tl - br) * margin
    b = br + push + (br - tl) / np.linalg.norm(br - tl) * margin
    return np.array([a, centre + out + (tl - br) * 0.5, centre + out + (br - tl) * 0.5, b])


def write_scene_set(folder, outlet_poses, seeds, *, prefix="img", target=None):
    """Render one cover per image (thesis camera, URDF pose) into ``folder`` with its
    ``camera_info.yaml``; return the manifest lines (``detect --batch`` format)."""
    from pathlib import Path

    from bpcsp.io import write_camera_info

    folder = Path(folder)
    cam, cib = thesis_camera(), camera_pose()
    write_camera_info(cam, folder / "camera_info.yaml")
    camera_pose_rec = {"parent": "base_link", "child": "camera_optical_frame", **cib.to_dict()}
    lines = []
    for k, (gt, seed) in enumerate(zip(outlet_poses, seeds)):
        img = draw_quads(cam, cib, [(gt, (3 * INCH, 4.75 * INCH), 60)], background=200,
                         seed=seed)
        cv2.imwrite(str(folder / f"{prefix}{k}.png"), img)
        line = {"image": f"{prefix}{k}.png", "camera_info": "camera_info.yaml",
                "camera_pose": dict(camera_pose_rec)}
        if target is not None:
            line["target"] = target
        lines.append(line)
    return lines


def textured_floor_image(cam, cib, wall_x):
    """A plain wall at x = ``wall_x`` (base_link) over a strongly textured floor."""
    v, u = np.mgrid[0:cam.height, 0:cam.width].astype(float)
    rays = cam.rays(np.stack([u, v], -1)) @ cib.rotation.as_matrix().T
    c = np.asarray(cib.xyz)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(rays[..., 2] < -1e-9, -c[2] / rays[..., 2], np.inf)
    floor = c[0] + t * rays[..., 0] < wall_x
    rng = np.random.default_rng(0)
    tex = cv2.GaussianBlur(rng.normal(0, 30, floor.shape).astype(np.float32), (0, 0), 1.2)
    img = np.where(floor, 110 + tex, 170.0) + rng.normal(0, 1.5, floor.shape)
    return np.clip(img, 0, 255).astype(np.uint8)
