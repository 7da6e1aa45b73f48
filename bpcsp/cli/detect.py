"""``bpcsp detect``: one image, or every line of a manifest (``--batch``)."""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

from ..errors import BpcspError
from ._common import (add_camera_args, add_fallback_arg, camera_from_args, check_picture_out,
                      ontology_from_args, progress, write_picture)

__all__ = ["register", "run", "print_summary"]


def register(sub) -> None:
    d = sub.add_parser("detect", help="detect a target in an image (or a batch manifest)")
    d.add_argument("image", nargs="?", help="image file")
    add_camera_args(d)
    d.add_argument("--target", default="outlet")
    d.add_argument("--method", default=None,
                   choices=["priming+wall", "priming", "priming-thesis", "baseline"],
                   help="priming+wall (the default for targets on a wall): the hierarchical "
                        "search, the wall first, then the target on the wall's line; "
                        "priming: the unbound pose space")
    d.add_argument("--json", action="store_true", help="print JSON with the step record")
    d.add_argument("--draw", metavar="OUT.png", help="write an annotated picture")
    d.add_argument("--batch", metavar="MANIFEST.jsonl", help="run every line of a manifest")
    d.add_argument("--out", metavar="DETECTIONS.jsonl", help="batch output")
    d.add_argument("--resume", action="store_true",
                   help="batch: keep the records already in --out (cutting a torn last "
                        "line) and run the rest of the manifest")
    d.add_argument("--force", action="store_true",
                   help="batch: replace an existing --out (it is refused otherwise)")
    d.add_argument("--progress", action="store_true", help="progress bar in batch mode")
    d.add_argument("--jobs", type=int, default=1, help="batch: local worker processes")
    d.add_argument("--scheduler", metavar="ADDRESS",
                   help="batch: run on a Dask distributed scheduler (tcp://host:port)")
    d.add_argument("--no-timing", action="store_true",
                   help="batch: leave timing_ms out (byte-reproducible output)")
    add_fallback_arg(d, " (with --method priming+wall)")
    d.set_defaults(func=run)


class _Terminated(BaseException):
    """SIGTERM (or SIGHUP: the terminal closed), raised in the main thread so the batch
    stops between two records."""


def _run_batch(args) -> int:
    """detect --batch: records in manifest order, one complete line each, resumable."""
    import itertools
    import signal

    from ..io import BatchOutput, iter_manifest
    from .._files import open_regular

    if args.image or not args.out:
        raise BpcspError("--batch MANIFEST.jsonl needs --out DETECTIONS.jsonl and no IMAGE")
    if args.resume and args.force:
        raise BpcspError("--resume and --force exclude each other")
    open_regular(args.batch, "manifest", what="manifest")[0].close()   # before slow imports
    out = BatchOutput(args.out, args.batch, resume=args.resume, force=args.force,
                      inputs=args.ontology or ())
    done = out.open()
    from ..search import run_batch

    base = Path(args.batch).resolve().parent
    lines = (line for _n, line in itertools.islice(iter_manifest(args.batch), done, None))
    records = run_batch(lines, base, method=args.method, jobs=args.jobs,
                        scheduler=args.scheduler, timing=not args.no_timing,
                        ontology=tuple(args.ontology or ()), fallback=args.fallback)

    def _term(signum, frame):
        raise _Terminated(signum)

    stops = [s for s in (signal.SIGTERM, getattr(signal, "SIGHUP", None)) if s is not None]
    previous = {s: signal.signal(s, _term) for s in stops}
    try:
        for rec in progress(records, args.progress, "detect"):
            out.write(rec)
    except _Terminated as exc:
        print(f"bpcsp: terminated: {out.done + out.written} records in {args.out}; "
              "--resume continues", file=sys.stderr)
        return 128 + int(exc.args[0] if exc.args else signal.SIGTERM)
    finally:
        for s in stops:
            signal.signal(s, signal.SIG_IGN)            # the cleanup is not interrupted
        records.close()                                 # stops the workers
        out.close()
        for s, handler in previous.items():
            signal.signal(s, handler)
    print(f"{out.done + out.written} images, {out.errors} errors -> {args.out}"
          + (f" ({out.done} kept from the earlier run)" if out.done else ""))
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
    from ..detectors import default_wall_params
    from ..io import output_line, read_image

    default_wall_params()   # a bad BPCSP_WALL_SEARCH_SCALE: exit 2 before any image
    if args.batch:
        return _run_batch(args)
    if not args.image:
        raise BpcspError("give an IMAGE or --batch MANIFEST.jsonl")

    if args.draw:
        check_picture_out(args.draw, args.image, args.camera, args.urdf, *(args.ontology or []))
    camera, pose = camera_from_args(args)
    # in colour: the wall detector reads the floor's and the wall's chroma (a foot the gray
    # level does not show, floor on both sides of a seam); a gray file stays gray
    image = read_image(args.image, size=(camera.width, camera.height), gray=False)
    from ..detectors import Detector       # after the inputs are checked (a slow import)
    from ..search import snapped_pose

    # the pose --batch detects with (its cell's representative, within 0.09 mm and
    # about 0.001 deg):
    # one image gives the record its line in a batch gives
    pose = snapped_pose(pose)
    det = Detector(args.target, camera, pose, method=args.method,
                   ontology=ontology_from_args(args), fallback=args.fallback)
    timing = {}
    if det.method in ("priming", "priming-thesis"):
        det.prime()
        timing["prime"] = det.prime_ms
    result = det.detect(image)
    rec = output_line(args.image, result, timing=timing)
    note = f" (no wall: {result.counts['no_wall']})" if result.counts.get("no_wall") else ""
    if args.json:
        rec["record"] = result.record()
        print(json.dumps(rec, indent=2))
    else:
        print_summary(rec, result.rejected, method=det.method, note=note)
        if result.counts.get("empty_pose_space"):
            print(f"  pose space empty: {result.counts['empty_pose_space']}")
    if args.draw:
        from ._draw import draw_result

        write_picture(args.draw, draw_result(image, result, camera=camera,
                                             walls=[result.wall] if result.wall else []))
    return 0
