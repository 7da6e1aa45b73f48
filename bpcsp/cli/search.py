"""``bpcsp search``: the hierarchical search, the wall first, then its objects."""

from __future__ import annotations

import json

from ._common import (add_camera_args, add_fallback_arg, camera_from_args, check_picture_out,
                      ontology_from_args, write_picture)

__all__ = ["register", "run"]


def register(sub) -> None:
    se = sub.add_parser("search", help="hierarchical search: wall first, then its objects")
    se.add_argument("image")
    add_camera_args(se)
    se.add_argument("--targets", default="wall,outlet")
    add_fallback_arg(se)
    se.add_argument("--json", action="store_true")
    se.add_argument("--draw", metavar="OUT.png")
    se.set_defaults(func=run)


def run(args) -> int:
    from ..engine import SenseResult
    from ..io import read_image
    from ..search import search

    if args.draw:
        check_picture_out(args.draw, args.image, args.camera, args.urdf, *(args.ontology or []))
    camera, pose = camera_from_args(args)
    # in colour, as detect reads it: the wall detector reads chroma
    image = read_image(args.image, size=(camera.width, camera.height))
    targets = [t.strip() for t in args.targets.split(",") if t.strip()]
    if not targets:
        from ..errors import InputError

        raise InputError(f"expected at least one target, got {args.targets!r}",
                         field="--targets")
    res = search(image, camera, pose, targets=targets, ontology=ontology_from_args(args),
                 fallback=args.fallback)
    rec = {"image": args.image, "detections": res.to_dicts(),
           "backprojections": res.backprojections,
           "timing_ms": {k: round(v, 3) for k, v in res.times_ms.items()}}
    if args.json:
        print(json.dumps(rec, indent=2))
    else:
        import math

        if "wall" in targets:
            if res.wall:
                x, y, _ = res.wall.pose.xyz
                print(f"wall: through ({x:.3f}, {y:.3f}) m, yaw "
                      f"{math.degrees(res.wall.pose.euler[0]):.1f} deg")
            else:
                print(f"wall: not found ({getattr(res.wall, 'reason', '')})")
        for t, r in res.results.items():
            ps = res.pose_spaces[t]
            extra = (f" (pose space empty: {ps.reason})" if ps.empty else
                     " (no back-projection of it is in view)" if not res.backprojections[t]
                     else "")
            print(f"{t}: {len(r.detections)} detection(s) from {res.backprojections[t]} "
                  f"back-projections{extra}")
            for d in r.detections:
                x, y, z = d.pose_base.xyz
                print(f"  xyz=({x:.3f}, {y:.3f}, {z:.3f}) m, yaw "
                      f"{math.degrees(d.pose_base.euler[0]):.1f} deg, score={d.score:.2f}")
            for d in r.rejected[:3]:
                print(f"  rejected: {d.reason}")
    if args.draw:
        from ._draw import draw_result

        rej = [d for r in res.results.values() for d in r.rejected]
        feats = next(iter(res.results.values())).image_features if res.results else None
        merged = SenseResult(res.detections, rej, {}, {}, feats)
        write_picture(args.draw, draw_result(image, merged, camera=camera,
                                             walls=[res.wall] if res.wall else []))
    return 0
