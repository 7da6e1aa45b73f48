"""docs/wall_colour.png: the colour retry and the floor-on-both-sides test, before and
after (``python docs/make_wall_colour_sheet.py [WALLS_DIR]``, default /work/ref/walls).

Left the detector with ``colour_retry=False, surface_evidence=False``, right the
defaults.  Thin green the true foot, thick blue the wall found (its floor line), the
reason below each tile."""

from __future__ import annotations

import sys
from pathlib import Path

import cv2
import numpy as np

from bpcsp.detectors import WallParams, detect_wall
from bpcsp.evaluate._wall_measure import dataset_frames
from bpcsp.geometry import Pose

FRAMES = ("wall-nobase/wall-nobase_a00_d2.25_r00.png",
          "wall-darkwall/wall-darkwall_a00_d1.50_r00.png",
          "nowall-floor/nowall-floor_a00_d1.50_r00.png",
          "nowall-card/nowall-card_a45_d2.25_r00.png")


def _true_foot(gt, camera, cam_pose):
    w = gt.get("wall")
    if not w:
        return None
    pose = Pose(w["xyz"], w["quat_xyzw"])
    y = pose.rotation.as_matrix()[:, 1]
    pts = np.asarray(w["xyz"])[None] + np.linspace(-4, 4, 400)[:, None] * y[None]
    q = (pts - np.asarray(cam_pose.xyz)) @ cam_pose.rotation.as_matrix()
    return camera.project_points(q[q[:, 2] > 0.05])


def _tile(img, gt, camera, cam_pose, params, label):
    out = img.copy()
    foot = _true_foot(gt, camera, cam_pose)
    if foot is not None:
        ok = np.isfinite(foot).all(1)
        cv2.polylines(out, [np.round(foot[ok]).astype(np.int32)], False, (0, 200, 0), 1,
                      cv2.LINE_AA)
    r = detect_wall(img, camera, cam_pose, params=params)
    if r:
        cv2.line(out, tuple(int(v) for v in np.round(r.bottom_line_px[0])),
                 tuple(int(v) for v in np.round(r.bottom_line_px[1])), (255, 80, 0), 3,
                 cv2.LINE_AA)
    text = (f"{label}: {r.reason}" if r else f"{label}: no wall")[:70]
    bar = np.full((40, out.shape[1], 3), 255, np.uint8)
    cv2.putText(bar, text, (6, 26), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (0, 0, 0), 1,
                cv2.LINE_AA)
    if not r and r.reason:
        cv2.putText(bar, r.reason[:90], (6, 38), cv2.FONT_HERSHEY_SIMPLEX, 0.3,
                    (60, 60, 60), 1, cv2.LINE_AA)
    return np.vstack([out, bar])


def main(root="/work/ref/walls", out="docs/wall_colour.png"):
    before = WallParams(colour_retry=False, surface_evidence=False)
    after = WallParams()
    rows = []
    for rt, m, gt, _, camera, cam_pose in dataset_frames(root):
        if m["image"] not in FRAMES:
            continue
        img = cv2.imread(str(Path(rt) / m["image"]), cv2.IMREAD_COLOR)
        rows.append(np.hstack([_tile(img, gt, camera, cam_pose, before, "before"),
                               _tile(img, gt, camera, cam_pose, after, "after")]))
    sheet = np.vstack(rows)
    sheet = cv2.resize(sheet, None, fx=0.5, fy=0.5, interpolation=cv2.INTER_AREA)
    cv2.imwrite(out, sheet)
    print(f"wrote {out} ({len(rows)} rows)")


if __name__ == "__main__":
    main(*sys.argv[1:])
