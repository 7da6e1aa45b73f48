"""docs/wall_variants.png: walls seen edge-on (85°), before / after the face test and
the two-edge duplicates (docs/wall_evidence.md, "Walls seen edge-on").

Each row one rendered scene (seed 5 or 21, as in /work/ref/walls and the held-out
walls); left the detector with ``min_top_prominence=0, keep_apart_duplicates=False``
(the rules before), right the defaults.  Thin green: the true wall's foot (the
baseboard's front face where there is one); red: the foot found; yellow: the top edge
found (none: boundary only).  Crops around the middle of the foot, 4x.

    python docs/make_wall_variants_sheet.py [OUT.png]
"""

from __future__ import annotations

import sys

import cv2
import numpy as np

from bpcsp.detectors import WallParams, detect_wall
from bpcsp.detectors import wall as W
from bpcsp.evaluate._wall_measure import wall_errors
from bpcsp.geometry import Pose
from bpcsp.io import parse_camera_pose
from bpcsp.synth import default_camera, make_scene, render_scene

SCENES = [("wall-nobase", 85.0, 1.5, 0, 21, "bare wall: a 'top' in its shading ramp"),
          ("wall-samecolour", 85.0, 1.5, 0, 21, "baseboard like the wall: its lit top kept"),
          ("wall-darkfloor", 85.0, 1.5, 0, 5, "a real top over a dark floor (kept)")]
BEFORE = WallParams(min_top_prominence=0.0, keep_apart_duplicates=False)
AFTER = WallParams()


def _draw(img, cam, pose, res, gt, crop):
    view = W._View(cam, pose)
    out = img.copy()
    truth = Pose(gt["wall"]["xyz"], gt["wall"]["quat_xyzw"])
    off = [w for w in gt["walls"] if w["name"] == "main"][0]["floor_line"]["boundary_offset_m"]
    n = truth.rotation.as_matrix()[:, 0]
    s = np.linspace(-6, 6, 400)
    u = np.cross([0, 0, 1.0], n)
    pts = np.array(truth.xyz) + off * n + s[:, None] * u
    uv = view.project(pts)
    for a, b in zip(uv[:-1], uv[1:]):
        if np.isfinite(a).all() and np.isfinite(b).all():
            cv2.line(out, tuple(np.int32(a)), tuple(np.int32(b)), (0, 200, 0), 1, cv2.LINE_AA)
    label = "no wall"
    if res:
        for line, col in ((res.bottom_line_px, (0, 0, 255)), (res.top_line_px, (0, 220, 255))):
            if line is not None and np.isfinite(line).all():
                cv2.line(out, tuple(np.int32(line[0])), tuple(np.int32(line[1])), col, 1,
                         cv2.LINE_AA)
        yaw, d = wall_errors(res.pose, truth, pose)
        label = f"{res.reason}: {d * 1000:.1f} mm, {np.degrees(yaw):.2f} deg"
    x0, y0, x1, y1 = crop
    tile = cv2.resize(out[y0:y1, x0:x1], None, fx=4, fy=4, interpolation=cv2.INTER_NEAREST)
    cv2.rectangle(tile, (0, 0), (tile.shape[1], 22), (255, 255, 255), -1)
    cv2.putText(tile, label, (4, 16), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (0, 0, 0), 1,
                cv2.LINE_AA)
    return tile


def main(out="docs/wall_variants.png"):
    cam = default_camera()
    rows = []
    for scen, ang, dist, rep, seed, title in SCENES:
        img, gt = render_scene(make_scene(scen, ang, dist, rep, seed=seed))
        pose = parse_camera_pose(gt["camera_pose"])
        res = [detect_wall(img, cam, pose, params=p) for p in (BEFORE, AFTER)]
        ref = next((r for r in res if r), None)
        c = np.int32(np.mean(ref.bottom_line_px, 0)) if ref else np.int32([320, 300])
        x0 = int(np.clip(c[0] - 60, 0, cam.width - 120))
        y0 = int(np.clip(c[1] - 40, 0, cam.height - 80))
        crop = (x0, y0, x0 + 120, y0 + 80)
        tiles = [_draw(img, cam, pose, r, gt, crop) for r in res]
        head = np.full((24, tiles[0].shape[1] * 2, 3), 255, np.uint8)
        cv2.putText(head, f"{scen} {ang:.0f} deg {dist} m (seed {seed}): {title}", (4, 17),
                    cv2.FONT_HERSHEY_SIMPLEX, 0.5, (0, 0, 0), 1, cv2.LINE_AA)
        rows.append(np.vstack([head, np.hstack(tiles)]))
    sheet = np.vstack(rows)
    cv2.imwrite(out, sheet)
    print(out, sheet.shape)


if __name__ == "__main__":
    main(*sys.argv[1:])
