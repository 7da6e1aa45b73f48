"""Acceptance numbers of issue 15 for the tracker on rendered sequences.

    PYTHONPATH=. python tests/_track_measure.py [--frames 30] [--scenarios easy,switch,...]

For each sequence: the map against the truth (each object once, within 5 mm and 0.5°;
objects that are not there), the per-frame detection rate once an object is mapped
(overall and for views beyond 80°), and the per-frame time against the floor (gray +
blur + Canny + findContours of the same frame, measured just before it in the same run).
"""

from __future__ import annotations

import argparse
import json
import pickle
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from _track_sequences import render_sequence, viewpoints  # noqa: E402

from bpcsp.evaluate import floor_ms  # noqa: E402
from bpcsp.stream import Tracker  # noqa: E402


def in_view(f, models) -> dict:
    """entity -> [bool]: the object's whole outline inside the image, in front."""
    out = {}
    inv = f.camera_in_fixed.inverse()
    for entity, poses in f.truth.items():
        for pose in poses:
            pc = inv.compose(pose).apply(models[entity].points)
            uv = f.camera.project_points(pc)
            ok = bool(np.all(pc[:, 2] > 0.1) and np.all(np.isfinite(uv)) and uv.min() >= 1
                      and np.all(uv.max(0) <= [f.camera.width - 2, f.camera.height - 2]))
            out.setdefault(entity, []).append(ok)
    return out


CPU = {"on": False}


def _clock():
    return time.process_time() if CPU["on"] else time.perf_counter()


def evaluate(frames, views, match_m=0.3, repeats=1):
    """Run ``repeats`` fresh trackers over the frames; accuracy and rates from the
    first, per-frame times (and floors, each measured just before its frame) as the
    median over the runs (robust to other processes' load spikes)."""
    runs = []
    for _ in range(max(1, repeats)):
        tracker = Tracker(targets=("wall", "outlet", "light_switch"))
        per = []
        for f, (ang, dist) in zip(frames, views):
            t0 = _clock()
            floor_ms(f.image)
            t1 = _clock()
            r = tracker.update(f.image, f.camera, f.camera_in_fixed, f.stamp, f.name)
            t2 = _clock()
            fl = (t1 - t0) * 1e3
            r.timing_ms["total"] = (t2 - t1) * 1e3        # the same clock as the floor
            mapped = {t.id for t in tracker.map.mapped_objects}
            per.append((f, ang, r, fl, mapped))
        runs.append((tracker, per))
    tracker, per = runs[0]
    for f in frames:
        f.visible = in_view(f, tracker.models)
    totals_runs = np.array([[r.timing_ms["total"] for _, _, r, _, _ in pr] for _, pr in runs])
    floors_runs = np.array([[fl for _, _, _, fl, _ in pr] for _, pr in runs])
    truth = frames[0].truth
    m = tracker.map.to_dict()
    out = {"objects": [], "false_objects": [], "frames": len(frames)}
    used = set()
    for entity, poses in truth.items():
        for k, tp in enumerate(poses):
            cands = [o for o in m["objects"] if o["entity"] == entity and
                     np.linalg.norm(np.array(o["xyz"]) - tp.xyz) < match_m]
            row = {"entity": entity, "n_mapped": len(cands)}
            if cands:
                o = min(cands, key=lambda o: np.linalg.norm(np.array(o["xyz"]) - tp.xyz))
                used.update(c["id"] for c in cands)
                err = np.array(o["xyz"]) - tp.xyz
                dyaw = np.degrees(np.angle(np.exp(1j * (o["rpy"][2] - tp.euler[0]))))
                sd = np.sqrt(np.diag(np.reshape(o["covariance"], (6, 6))))
                row.update(id=o["id"], err_mm=round(float(np.linalg.norm(err)) * 1e3, 2),
                           err_xyz_mm=[round(float(v) * 1e3, 2) for v in err],
                           yaw_err_deg=round(float(dyaw), 3),
                           sigma_xyz_mm=[round(float(v) * 1e3, 2) for v in sd[:3]],
                           n_frames=o["n_frames"],
                           ok=bool(np.linalg.norm(err) <= 0.005 and abs(dyaw) <= 0.5))
                # detection rate once mapped, where in view
                hits = tot = hits80 = tot80 = 0
                mapped_at = None
                for i, (f, ang, r, fl, mp) in enumerate(per):
                    if mapped_at is None:
                        if o["id"] in mp:
                            mapped_at = i
                        continue
                    if not f.visible[entity][k]:
                        continue
                    seen = any(d.get("track") == o["id"] for d in r.detections)
                    tot += 1
                    hits += seen
                    if ang > 80:
                        tot80 += 1
                        hits80 += seen
                row.update(mapped_at_frame=mapped_at, in_view_after=tot,
                           detected_after=hits,
                           rate=round(hits / tot, 3) if tot else None,
                           in_view_after_80deg=tot80, detected_after_80deg=hits80)
            out["objects"].append(row)
    out["false_objects"] = [o["id"] for o in m["objects"] if o["id"] not in used]
    totals = np.median(totals_runs, axis=0)
    floors = np.median(floors_runs, axis=0)
    first_det = next((i for i, (_, _, r, _, _) in enumerate(per)
                      if any(d["entity"] != "wall" for d in r.detections)), len(per))
    out["timing"] = {
        "median_ms": round(float(np.median(totals)), 2),
        "median_floor_ms": round(float(np.median(floors)), 3),
        "ratio_of_medians": round(float(np.median(totals) / np.median(floors)), 2),
        "median_ratio": round(float(np.median(totals / floors)), 2),
        "frames_before_first_detection": first_det,
        "before_first_detection_ms": [round(float(v), 1) for v in totals[:first_det + 1]],
        "wall_detector_frames": int(sum(r.counts.get("wall_detector", False)
                                        for _, _, r, _, _ in per)),
        "search_frames": int(sum(bool(r.counts.get("searched")) for _, _, r, _, _ in per)),
        "tracking_only_median_ms": round(float(np.median(
            [t for t, (_, _, r, _, _) in zip(totals, per)
             if not r.counts.get("searched") and not r.counts.get("wall_detector")]
            or [np.nan])), 2),
        "repeats": len(runs),
    }
    out["walls"] = [{"id": w["id"], "n_frames": w["n_frames"],
                     "yaw_deg": round(float(np.degrees(w["line"]["yaw"])), 3),
                     "rho_mm": round(w["line"]["rho"] * 1e3, 2)} for w in m["walls"]]
    return out


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--frames", type=int, default=30)
    ap.add_argument("--scenarios", default="easy,switch,decoy,low-contrast,challenge")
    ap.add_argument("--kinds", default="approach,driveby")
    ap.add_argument("--out", default=None)
    ap.add_argument("--cache", default=None, help="keep rendered sequences here")
    ap.add_argument("--repeats", type=int, default=1, help="timed runs per sequence")
    ap.add_argument("--cpu", action="store_true",
                    help="time with the process's CPU clock (OpenCV on one thread): less "
                         "sensitive to other processes on a shared machine")
    args = ap.parse_args(argv)
    if args.cpu:
        import cv2

        cv2.setNumThreads(1)
        CPU["on"] = True
    results = {}
    for sc in args.scenarios.split(","):
        for kind in args.kinds.split(","):
            views = viewpoints(kind, args.frames)
            t0 = time.perf_counter()
            cached = Path(args.cache) / f"{sc}_{kind}_{args.frames}.pkl" if args.cache \
                else None
            if cached is not None and cached.exists():
                frames = pickle.loads(cached.read_bytes())
            else:
                frames = render_sequence(sc, kind, args.frames, views=views)
                if cached is not None:
                    cached.parent.mkdir(parents=True, exist_ok=True)
                    cached.write_bytes(pickle.dumps(frames))
            t_r = time.perf_counter() - t0
            res = evaluate(frames, views, repeats=args.repeats)
            res["render_s"] = round(t_r, 1)
            results[f"{sc}/{kind}"] = res
            print(f"{sc}/{kind}:", json.dumps(res), flush=True)
    if args.out:
        Path(args.out).write_text(json.dumps(results, indent=1))


if __name__ == "__main__":
    main()
