"""Where the true wall foot is lost in the wall detector (issue 16): an analysis script.

For each image of a synthesized set with the main wall's foot in view, the renderer's
true foot line (phi, rho) is *given* to the detector as one more candidate (the
"oracle": the best any candidate generator could do), and the script prints how many
walls are then bound true / wrong, next to the detector as it is, and at which stage
the true foot drops out when it is not the wall returned:

- ``bottom-run``: its primed line search's run fails min_run_px / min_bottom_fraction /
  min_run_m (the foot seen in pieces between furniture legs);
- ``step-ratio``: not a step edge;
- ``merged or not verified``: a near-duplicate candidate (1.5 deg / 3 cm) with more
  support was kept, or it was not among the max_verify best supported (--max-verify
  tells them apart);
- ``no top, run < 1 m`` / ``no top, floor texture`` / ``ambiguous``: dropped before
  scoring (no baseboard top verified and too short a run for a boundary-only wall,
  floor texture above it, or its foot could be out of view);
- ``rejected``: the occlusion / order evidence turned it down (reason printed);
- ``outranked``: scored, passed, but another hypothesis ranks first;
- ``no wall``: every hypothesis below min_confidence.

    PYTHONPATH=. python docs/foot_oracle.py /work/ref/rooms4 [--max-verify N] [-v]

It replaces ``bpcsp.detectors._wall_boundary._candidates`` and wraps three private helpers to
watch the given line: it reads the detector, it is not part of it.
"""

from __future__ import annotations

import argparse
import json
import math
from collections import Counter
from pathlib import Path

import bpcsp.detectors.wall as W
from bpcsp.evaluate._wall_measure import boundary_in_view, wall_errors
from bpcsp.geometry import Pose
from bpcsp.io import read_camera_info, read_image, read_manifest


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("data")
    ap.add_argument("--max-verify", type=int, default=None)
    ap.add_argument("-v", action="store_true")
    a = ap.parse_args(argv)
    root = Path(a.data)
    params = W.WallParams() if a.max_verify is None else W.WallParams(max_verify=a.max_verify)
    given, seen = [], {}
    orig_cands, orig_sense, orig_top, orig_score = (W._candidates, W._sense_bottoms,
                                                    W._sense_top, W._score)

    def is_given(phi, rho):
        return bool(given) and abs(phi - given[0][0]) < 1e-12 and abs(rho - given[0][1]) < 1e-12

    def cands(*x, **k):
        return orig_cands(*x, **k) + list(given)

    def sense(view, band, thr, cs, p, step=3.0, step_ratio=True):
        out = orig_sense(view, band, thr, cs, p, step, step_ratio)
        if step_ratio and given and "bottom" not in seen:
            for c, b in zip(cs, out):
                if is_given(c[0], c[1]):
                    seen["bottom"] = b
        return out

    def top(view, band, thr, phi, rho, *x, **k):
        out = orig_top(view, band, thr, phi, rho, *x, **k)
        if is_given(phi, rho):
            seen["top"] = out
        return out

    def score(c, p):
        orig_score(c, p)
        if is_given(c["phi"], c["rho"]):
            seen["scored"] = c

    cam = read_camera_info(root / "camera_info.yaml")
    totals = {}
    for mode in ("as is", "oracle"):
        W._candidates, W._sense_bottoms, W._sense_top, W._score = (
            (cands, sense, top, score) if mode == "oracle" else
            (orig_cands, orig_sense, orig_top, orig_score))
        fate = Counter()
        n = ok = wrong = 0
        for m in read_manifest(root / "manifest.jsonl"):
            gt = json.load(open(root / m["ground_truth"]))
            if "wall" not in gt or not boundary_in_view(gt):
                continue
            cp = Pose(gt["camera_pose"]["xyz"], gt["camera_pose"]["quat_xyzw"])
            view = W._View(cam, cp)
            truth = Pose(gt["wall"]["xyz"], gt["wall"]["quat_xyzw"])
            phi, rho, _ = W._plane_floor_line(view, truth)
            rho -= 0.015 if gt.get("baseboard_visible", True) else 0.0
            given[:] = [(phi, rho, 1e6)] if mode == "oracle" else []
            seen.clear()
            res = W.detect_wall(read_image(root / m["image"]), cam, cp, params=params)
            good = False
            if res:
                e = wall_errors(res.pose, truth, cp)
                good = math.degrees(e[0]) <= 1.0 and e[1] <= 0.02
            n += 1
            ok += good
            wrong += bool(res) and not good
            if mode != "oracle":
                continue
            b, p = seen.get("bottom"), params
            if good:
                stage = "true wall"
            elif b is None:
                stage = "not sensed"
            elif b["run_px"] < p.min_run_px or b["frac"] < p.min_bottom_fraction or \
                    abs(b["s1"] - b["s0"]) < p.min_run_m:
                stage = "bottom-run"
            elif b["step_ratio"] < p.min_step_ratio:
                stage = "step-ratio"
            elif "top" not in seen:
                stage = "merged or not verified"
            elif "scored" not in seen:
                t = seen["top"]
                c = dict(phi=phi, rho=rho, bottom=b)
                if t is not None and t["ok"]:
                    stage = "dropped with a top edge"
                elif W._foot_hidden(view, c, p):
                    stage = "ambiguous"
                elif abs(b["s1"] - b["s0"]) < p.min_run_boundary_only_m:
                    stage = "no top, run < 1 m"
                else:
                    stage = "no top, floor texture"
            else:
                mine = seen["scored"]["bottom"]["n_sup"]
                rej = [r["reason"] for r in (res.details.get("rejected") or [])
                       if abs(r["supported_px"] - mine) < 1e-6]
                stage = ("rejected: " + rej[0]) if rej else ("outranked" if res else "no wall")
            fate[stage.split(":")[0]] += 1
            if a.v:
                print(f"  {m['image']:50s} {stage}")
        totals[mode] = (n, ok, wrong)
        print(f"{mode:7s}: {n} images, true wall {ok}, wrong wall {wrong}")
        if mode == "oracle":
            print("  the given true foot, when not returned: " +
                  ", ".join(f"{k} {v}" for k, v in fate.most_common() if k != "true wall"))
    return totals


if __name__ == "__main__":
    main()
