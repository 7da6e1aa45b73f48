"""``bpcsp track``'s per-frame time on a bag against the floor of the same frames.

    PYTHONPATH=. python tests/_track_bag_measure.py BAG TRUTH.json OUT_DIR [--cpu]

Runs :func:`bpcsp.stream.run_track` over ``open_source(BAG)`` (decode, tf, prime,
sense, fuse, write); a wrapper around the source measures the floor (gray + blur +
Canny + findContours, bpcsp.evaluate.floor_ms) of every decoded frame and its own time
is taken out of that frame's "read" time.  Prints the ratio and the map against the
truth written with the bag (bpcsp.synth sequences).  ``--cpu``: every clock (the
floor's, the tracker's, run_track's) is the process's CPU time, OpenCV on one thread
-- on a machine shared with other processes the wall clock measures them too.
"""

from __future__ import annotations

import json
import sys
import time

import numpy as np

from bpcsp.evaluate import floor_ms
from bpcsp.io import open_source
from bpcsp.stream import run_track


def main(bag, truth_path, out):
    floors, spent = [], []

    def source():
        for f in open_source(bag):
            t0 = time.perf_counter()
            floors.append(floor_ms(f.image) if f.image is not None else np.nan)
            spent.append((time.perf_counter() - t0) * 1e3)
            yield f

    summary = run_track(source(), out, ("wall", "outlet", "light_switch"), "odom")
    lines = [json.loads(x) for x in open(f"{out}/frames.jsonl")]
    totals = np.array([ln["timing_ms"]["total"] for ln in lines]) - np.array(spent)
    floors = np.array(floors)
    truth = json.load(open(truth_path))
    m = json.load(open(f"{out}/map.json"))
    rows = []
    for g in truth["objects"]:
        c = [o for o in m["objects"] if o["entity"] == g["entity"] and
             np.linalg.norm(np.subtract(o["xyz"], g["xyz"])) < 0.3]
        row = {"truth": g["id"], "n_mapped": len(c)}
        if c:
            e = np.subtract(c[0]["xyz"], g["xyz"])
            row.update(id=c[0]["id"], err_mm=round(float(np.linalg.norm(e)) * 1e3, 2),
                       yaw_err_deg=round(float(np.degrees(np.angle(np.exp(
                           1j * (c[0]["rpy"][2] - g["rpy"][2]))))), 3))
        rows.append(row)
    first = next((i for i, ln in enumerate(lines)
                  if any(d["entity"] != "wall" for d in ln["detections"])), None)
    print(json.dumps({"summary": summary, "objects": rows,
                      "false_objects": len(m["objects"]) - sum(r["n_mapped"] > 0 for r in rows),
                      "median_ms": round(float(np.median(totals)), 2),
                      "median_floor_ms": round(float(np.median(floors)), 3),
                      "ratio_of_medians": round(float(np.median(totals) / np.median(floors)), 2),
                      "median_ratio": round(float(np.median(totals / floors)), 2),
                      "median_read_ms": round(float(np.median(
                          [ln["timing_ms"]["read"] for ln in lines]) - np.median(spent)), 2),
                      "first_detection_frame": first,
                      "first_frames_ms": [round(float(v), 1) for v in totals[:3]]}))


if __name__ == "__main__":
    if "--cpu" in sys.argv:
        import cv2

        cv2.setNumThreads(1)
        time.perf_counter = time.process_time
    main(*[a for a in sys.argv[1:] if a != "--cpu"][:3])
