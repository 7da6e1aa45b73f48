"""``bpcsp detect``: one image, or every line of a manifest (``--batch``)."""

from __future__ import annotations

import json
import math
from pathlib import Path

from ..errors import BpcspError
from ._common import (add_camera_args, add_fallback_arg, camera_from_args, ontology_from_args,
                      progress)

__all__ = ["register", "run", "print_summary"]


def register(sub) -> None:
    d = sub.add_parser("detect", help="detect a target in an image (or a batch manifest)")
    d.add_argument("image", nargs="?", help="image file")
    add_camera_args(d)
    d.add_argument("--target", default="outlet")
    d.add_argument("--method", default="priming",
                   choices=["priming", "priming-thesis", "baseline", "priming+wall"],
                   help="priming+wall: the hierarchical search, wall first (as bpcsp search "
                        "with --targets wall,TARGET)")
    d.add_argument("--json", action="store_true", help="print JSON with the step record")
    d.add_argument("--draw", metavar="OUT.png", help="write an annotated picture")
    d.add_argument("--batch", metavar="MANIFEST.jsonl", help="run every line of a manifest")
    d.add_argument("--out", metavar="DETECTIONS.jsonl", help="batch output")
    d.add_argument("--progress", action="store_true", help="progress bar in batch mode")
    d.add_argument("--jobs", type=int, default=1, help="batch: local worker processes")
    d.add_argument("--scheduler", metavar="ADDRESS",
                   help="batch: run on a Dask distributed scheduler (tcp://host:port)")
    d.add_argument("--no-timing", action="store_true",
                   help="batch: leave timing_ms out (byte-reproducible output)")
    add_fallback_arg(d, " (with --method priming+wall)")
    d.set_defaults(func=run)


def _run_batch(args) -> int:
    from ..search import read_manifest, run_batch

    if args.image or not args.out:
        raise BpcspError("--batch MANIFEST.jsonl needs --out DETECTIONS.jsonl and no IMAGE")
    lines = read_manifest(args.batch)
    base = Path(args.batch).resolve().parent
    n_err = 0
    records = run_batch(lines, base, method=args.method, jobs=args.jobs,
                        scheduler=args.scheduler, timing=not args.no_timing,
                        ontology=tuple(args.ontology or ()), fallback=args.fallback)
    with open(args.out, "w") as out:
        for rec in progress(records, args.progress, "detect"):
            n_err += "error" in rec
            out.write(json.dumps(rec) + "\n")
            out.flush()
    print(f"{len(lines)} images, {n_err} errors -> {args.out}")
    return 0


def print_summary(rec: dict, rejected=(), *, method: str, note: str = "") -> None:
    """The human-readable form of an output line (``--json`` prints the line itself)."""
    dets = rec["detections"]
    objects = [d for d in dets if d["entity"] != "wall"]
    print(f"{rec['image']}: {len(objects)} detection(s) "
          f"[{method}, {rec['timing_ms']['total']:.0f} ms]{note}")
    for d in dets:
        x, y, z = d["xyz"]
        r, p, yw = (math.degrees(v) for v in d["rpy"])
        if d["entity"] == "wall":
            print(f"  wall: through ({x:.3f}, {y:.3f}) m in {d['frame']}, yaw {yw:.1f} deg, "
                  f"score={d['score']:.2f}, {d['n_features']} features")
            continue
        on = f", on {d['parent']}" if d.get("parent") else ""
        print(f"  {d['entity']}: xyz=({x:.3f}, {y:.3f}, {z:.3f}) m in {d['frame']}, "
              f"rpy=({r:.1f}, {p:.1f}, {yw:.1f}) deg, score={d['score']:.2f}, "
              f"{d['n_features']} features{on}")
    for d in list(rejected)[:5]:
        print(f"  rejected: {d.reason}")


def run(args) -> int:
    from ..detectors import Detector
    from ..io import output_line, read_image

    if args.batch:
        return _run_batch(args)
    if not args.image:
        raise BpcspError("give an IMAGE or --batch MANIFEST.jsonl")
    camera, pose = camera_from_args(args)
    image = read_image(args.image)
    note = ""
    if args.method == "priming+wall":
        from ..search import search

        res = search(image, camera, pose, targets=("wall", args.target),
                     ontology=ontology_from_args(args), fallback=args.fallback)
        result, primed = res.results[args.target], None
        rec = res.output_line(args.image, args.target, timing={"wall": res.times_ms.get(
            "wall", 0.0)})
        walls = [res.wall] if res.wall else []
        if not res.wall:
            note = f" (no wall: {res.wall.reason})" if res.wall is not None else ""
    else:
        det = Detector(args.target, camera, pose, method=args.method,
                       ontology=ontology_from_args(args))
        if args.method != "baseline":
            det.prime()
        result, primed, walls = det.detect(image), det.primed, []
        rec = output_line(args.image, result, timing={"prime": det.prime_ms})
    if args.json:
        rec["record"] = result.record()
        print(json.dumps(rec, indent=2))
    else:
        print_summary(rec, result.rejected, method=args.method, note=note)
        if result.counts.get("empty_pose_space"):
            print(f"  pose space empty: {result.counts['empty_pose_space']}")
    if args.draw:
        import cv2

        from ._draw import draw_result

        cv2.imwrite(args.draw, draw_result(image, result, camera=camera, primed=primed,
                                           walls=walls))
    return 0
