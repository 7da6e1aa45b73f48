"""Render docs/wall_order.png (``python docs/make_wall_order_sheet.py``): the wall
detector without (left) and with (right) the order / repetition evidence of
``bpcsp.detectors._wall_order`` on synthesized rooms and bare floors.  Drawn as in
docs/wall_evidence.png: the ground-truth wall foot thin green, the wall found thick
blue, the candidates turned down red, the first reason written below."""

import os
import sys
from dataclasses import replace

import cv2
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from make_wall_evidence_sheet import tile  # noqa: E402

from bpcsp.detectors import WallParams  # noqa: E402

OFF = replace(WallParams(), order_evidence=False, min_confidence=0.0)
# (scenario, angle, distance, repeat, seed): a table's shadow on a wood floor, a plank
# seam with the next seam as its "baseboard top", a baseboard top taken for the foot
TILES = [("room-furniture", 0, 2.0, 0, 3), ("nowall-floor", 0, 1.75, 0, 5),
         ("room-plates", 45, 1.75, 0, 3)]


def main(path="docs/wall_order.png"):
    rows = []
    for sc, a, d, r, seed in TILES:
        rows.append(np.hstack([tile(sc, a, d, r, seed=seed, params=OFF, label="before: "),
                               tile(sc, a, d, r, seed=seed, label="after: ")]))
    cv2.imwrite(path, np.vstack(rows))
    return path


if __name__ == "__main__":
    print(main(*sys.argv[1:]))
