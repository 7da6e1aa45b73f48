"""Render the contact sheet docs/rooms.png of the room scenarios (``python
docs/make_rooms_sheet.py``): seed 0, half-size tiles, the ground truth drawn on top
(outlet green, switch magenta, decoy plates red, the wall's visible floor line cyan)."""

import sys

import cv2
import numpy as np

from bpcsp.synth import lens_camera, make_scene, render_scene

TILES = [("room", 0, 2.0, 0), ("room", 45, 1.75, 1), ("room", 85, 1.5, 2),
         ("room-furniture", 45, 1.75, 1), ("room-clutter", 0, 2.25, 1),
         ("room-plates", 45, 2.0, 0), ("wall-darkwall", 45, 2.0, 0),
         ("nowall-card", 0, 2.0, 0)]


def tile(scenario, angle, distance, repeat, lens="default"):
    img, gt = render_scene(make_scene(scenario, angle, distance, repeat, seed=0,
                                      camera=lens_camera(lens)))
    colour = {"outlet": (0, 220, 0), "light_switch": (255, 0, 255)}
    for o in gt["objects"]:
        cv2.polylines(img, [np.round(o["corners_px"]).astype(np.int32)], True,
                      colour.get(o["entity"], (255, 255, 0)), 1, cv2.LINE_AA)
    for d in gt["decoys"]:
        if all(p is not None for p in d["corners_px"]):
            cv2.polylines(img, [np.round(d["corners_px"]).astype(np.int32)], True,
                          (0, 0, 255), 1, cv2.LINE_AA)
    main = next((w for w in gt.get("walls", []) if w["name"] == "main"), None)
    if main and main["floor_line"]["image_px"]:
        a, b = np.round(main["floor_line"]["image_px"]).astype(int)
        cv2.line(img, tuple(a), tuple(b), (255, 255, 0), 1, cv2.LINE_AA)
    img = cv2.resize(img, (320, 240), interpolation=cv2.INTER_AREA)
    cv2.rectangle(img, (0, 0), (320, 16), (0, 0, 0), -1)
    cv2.putText(img, f"{scenario} {angle:g} deg {distance:g} m", (4, 12),
                cv2.FONT_HERSHEY_SIMPLEX, 0.4, (255, 255, 255), 1, cv2.LINE_AA)
    return img


def main(out="docs/rooms.png"):
    tiles = [tile(*t) for t in TILES]
    rows = [np.hstack(tiles[i:i + 4]) for i in range(0, len(tiles), 4)]
    cv2.imwrite(out, np.vstack(rows))
    print(f"wrote {out}")


if __name__ == "__main__":
    main(*sys.argv[1:])
