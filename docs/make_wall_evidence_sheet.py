"""Render docs/wall_evidence.png (``python docs/make_wall_evidence_sheet.py``): the wall
detector's occlusion evidence on synthesized scenes, seed 5 of the walls set.  Drawn on
each tile: the ground-truth wall foot (thin green), the wall found (thick blue) or none,
and the candidates the evidence rejected (red), with the first reason written below."""

import sys

import cv2
import numpy as np

from bpcsp.detectors import detect_wall
from bpcsp.detectors.wall import _line_points, _View
from bpcsp.geometry import Pose
from bpcsp.io import parse_camera_pose
from bpcsp.synth import default_camera, make_scene, render_scene

TILES = [("nowall-floor", 85, 2.0, 0), ("nowall-card", 0, 2.0, 0),
         ("nowall-card", 45, 1.75, 0), ("wall-nobase", 0, 2.0, 0)]


def _draw_floor_line(img, view, yaw_deg, dist, colour, width):
    n = np.array([np.cos(np.radians(yaw_deg)), np.sin(np.radians(yaw_deg))])
    phi = float(np.arctan2(n[1], n[0]))
    uv = view.project(_line_points(view, phi, dist, np.linspace(-6, 6, 400), 0.0))
    for a, b in zip(uv[:-1], uv[1:]):
        if np.isfinite(a).all() and np.isfinite(b).all() and \
                max(abs(a).max(), abs(b).max()) < 5000:
            cv2.line(img, tuple(np.round(a).astype(int)), tuple(np.round(b).astype(int)),
                     colour, width, cv2.LINE_AA)


def tile(scenario, angle, distance, repeat, seed=5, params=None, label=""):
    cam = default_camera()
    img, gt = render_scene(make_scene(scenario, angle, distance, repeat, seed=seed))
    pose = parse_camera_pose(gt["camera_pose"])
    view = _View(cam, pose)
    res = detect_wall(img, cam, pose, params=params)
    out = img.copy()
    for r in res.details.get("rejected", []):
        _draw_floor_line(out, view, r["yaw_deg"], r["distance_m"], (0, 0, 255), 1)
    if "wall" in gt:
        w = Pose(gt["wall"]["xyz"], gt["wall"]["quat_xyzw"])
        R = w.rotation.as_matrix()
        pts = np.array([np.asarray(w.xyz) + s * R[:, 1] for s in np.linspace(-6, 6, 400)])
        uv = view.project(pts)
        for a, b in zip(uv[:-1], uv[1:]):
            if np.isfinite(a).all() and np.isfinite(b).all():
                cv2.line(out, tuple(np.round(a).astype(int)), tuple(np.round(b).astype(int)),
                         (0, 220, 0), 1, cv2.LINE_AA)
    if res:
        a, b = np.round(res.bottom_line_px).astype(int)
        cv2.line(out, tuple(a), tuple(b), (255, 128, 0), 3, cv2.LINE_AA)
    rej = res.details.get("rejected", [])
    text = [label + f"{scenario} {angle} deg {distance} m: " + ("wall, " + res.reason
                                                              if res else "no wall")]
    if rej:
        text.append("rejected: " + rej[0]["reason"][:52])
    out = cv2.resize(out, None, fx=0.5, fy=0.5, interpolation=cv2.INTER_AREA)
    band = np.full((36, out.shape[1], 3), 255, np.uint8)
    for i, t in enumerate(text):
        cv2.putText(band, t, (4, 14 + 16 * i), cv2.FONT_HERSHEY_SIMPLEX, 0.33, (0, 0, 0), 1,
                    cv2.LINE_AA)
    return np.vstack([out, band])


def main(path="docs/wall_evidence.png"):
    tiles = [tile(*t) for t in TILES]
    sheet = np.vstack([np.hstack(tiles[:2]), np.hstack(tiles[2:])])
    cv2.imwrite(path, sheet)
    return path


if __name__ == "__main__":
    print(main(*sys.argv[1:]))
