"""The ``bpcsp`` command line: detect | synth | experiment | show.

User mistakes print one line ``bpcsp: error: ...`` and exit with status 2.
"""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np
from pathlib import Path

from .errors import BpcspError

__all__ = ["main"]


def _ontology(args):
    from .pipeline import load_ontology

    extra = getattr(args, "ontology", None) or []
    return load_ontology("residential", *extra)


def _camera_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--camera", metavar="CAMERA_INFO.yaml", help="ROS camera_info YAML file")
    p.add_argument("--ontology", action="append", metavar="FILE.yaml",
                   help="extra ontology file merged onto the bundled residential one "
                        "(new entities defined in YAML); repeatable")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--camera-pose", metavar='"x y z qx qy qz qw"',
                   help="pose of the camera frame in base_link")
    g.add_argument("--urdf", metavar="ROBOT.urdf",
                   help="robot URDF; the camera pose is base_link -> camera_optical_frame")
    p.add_argument("--camera-frame", default="camera_optical_frame",
                   choices=["camera_optical_frame", "camera_link"],
                   help="which frame --camera-pose gives (default camera_optical_frame)")
    p.add_argument("--joint", action="append", default=[], metavar="NAME=VALUE",
                   help="URDF joint position (m or rad); repeatable")


def _camera_from_args(args):
    from .geometry import FrameTree
    from .io import read_camera_info
    from .pipeline import parse_camera_pose

    if not args.camera:
        raise BpcspError("--camera CAMERA_INFO.yaml is required")
    camera = read_camera_info(args.camera)
    if args.camera_pose:
        pose = parse_camera_pose(args.camera_pose, frame=args.camera_frame, source="--camera-pose")
    else:
        joints = {}
        for j in args.joint:
            name, sep, value = j.partition("=")
            try:
                joints[name] = float(value)
            except ValueError:
                sep = ""
            if not sep:
                raise BpcspError(f"--joint: expected NAME=VALUE, got {j!r}")
        tree = FrameTree.from_urdf(args.urdf) if args.urdf else FrameTree.from_urdf()
        for name, value in joints.items():
            tree.set_joint(name, value)
        pose = tree.lookup("base_link", "camera_optical_frame")
    return camera, pose


def _fallback_arg(parser, scope: str = "") -> None:
    parser.add_argument("--fallback", choices=("no-wall", "always", "never"), default="no-wall",
                        help="when to search a target on its unbound pose space" + scope +
                             ": only when no wall is found (default), also when it is not "
                             "found on the wall, or never")


def _cmd_detect(args) -> int:
    from .io import read_image
    from .pipeline import Detector, output_line, read_manifest

    if args.batch:
        if args.image or not args.out:
            raise BpcspError("--batch MANIFEST.jsonl needs --out DETECTIONS.jsonl and no IMAGE")
        from .pipeline import run_batch

        lines = read_manifest(args.batch)
        base = Path(args.batch).resolve().parent
        n_err = 0
        records = run_batch(lines, base, method=args.method, jobs=args.jobs,
                            scheduler=args.scheduler, timing=not args.no_timing,
                            ontology=tuple(args.ontology or ()), fallback=args.fallback)
        with open(args.out, "w") as out:
            for rec in _progress(records, args.progress, "detect"):
                n_err += "error" in rec
                out.write(json.dumps(rec) + "\n")
                out.flush()
        print(f"{len(lines)} images, {n_err} errors -> {args.out}")
        return 0
    if not args.image:
        raise BpcspError("give an IMAGE or --batch MANIFEST.jsonl")
    if args.method == "priming+wall":
        args.targets = f"wall,{args.target}"
        return _cmd_search(args)
    camera, pose = _camera_from_args(args)
    image = read_image(args.image)
    det = Detector(args.target, camera, pose, method=args.method, ontology=_ontology(args))
    if args.method != "baseline":
        det.prime()
    result = det.detect(image)
    rec = output_line(args.image, result, timing={"prime": det.prime_ms})
    if args.json:
        rec["record"] = result.record()
        print(json.dumps(rec, indent=2))
    else:
        print(f"{args.image}: {len(result.detections)} detection(s) "
              f"[{args.method}, {rec['timing_ms']['total']:.0f} ms]")
        for d in result.detections:
            x, y, z = d.pose_base.xyz
            r, p_, yw = d.pose_base.rpy
            import math
            print(f"  {d.entity}: xyz=({x:.3f}, {y:.3f}, {z:.3f}) m in base_link, "
                  f"rpy=({math.degrees(r):.1f}, {math.degrees(p_):.1f}, {math.degrees(yw):.1f}) deg, "
                  f"score={d.score:.2f}, {d.n_features} features")
        if result.counts.get("empty_pose_space"):
            print(f"  pose space empty: {result.counts['empty_pose_space']}")
        for d in result.rejected[:5]:
            print(f"  rejected: {d.reason}")
    if args.draw:
        import cv2

        from .draw import draw_result

        cv2.imwrite(args.draw, draw_result(image, result, camera=camera, primed=det.primed))
    return 0


def _cmd_search(args) -> int:
    from .io import read_image
    from .search import search

    camera, pose = _camera_from_args(args)
    image = read_image(args.image)
    targets = [t.strip() for t in args.targets.split(",") if t.strip()]
    res = search(image, camera, pose, targets=targets, ontology=_ontology(args),
                 fallback=args.fallback)
    if args.json:
        print(json.dumps({"image": args.image, "detections": res.to_dicts(),
                          "backprojections": res.backprojections,
                          "timing_ms": {k: round(v, 3) for k, v in res.times_ms.items()}},
                         indent=2))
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
        import cv2

        from .draw import draw_result
        from .engine import SenseResult

        dets = res.detections
        rej = [d for r in res.results.values() for d in r.rejected]
        feats = next(iter(res.results.values())).image_features if res.results else None
        merged = SenseResult(dets, rej, {}, {}, feats)
        img = draw_result(image, merged, camera=camera)
        if res.wall is not None and getattr(res.wall, "image_line", None) is not None:
            line = np.asarray(res.wall.image_line, float).reshape(-1, 2) * 2
            for a, b in zip(line[::2], line[1::2]):
                cv2.line(img, tuple(int(v) for v in a), tuple(int(v) for v in b),
                         (255, 160, 0), 2, cv2.LINE_AA)
        cv2.imwrite(args.draw, img)
    return 0


def _progress(items, enabled, desc):
    if not enabled:
        return items
    try:
        from tqdm import tqdm
    except ImportError:  # pragma: no cover
        return items
    return tqdm(items, desc=desc, unit="img", file=sys.stderr)


def _cmd_synth(args) -> int:
    from .synth import write_dataset

    kwargs = {"seed": args.seed, "per_position": args.per_position}
    if args.scenarios:
        kwargs["scenarios"] = tuple(args.scenarios.split(","))
    out = write_dataset(args.out, **kwargs)
    print(f"wrote {out}")
    return 0


def _cmd_experiment(args) -> int:
    from .evaluate import run_experiment

    run_experiment(out_dir=args.out, methods=tuple(args.methods.split(",")),
                            quick=args.quick, jobs=args.jobs, seed=args.seed,
                            progress=not args.no_progress,
                            scenarios=tuple(args.scenarios.split(",")) if args.scenarios
                            else None, scheduler=args.scheduler)
    md = Path(args.out) / "tables.md"
    if md.exists():
        print(md.read_text())
    return 0


def _cmd_show(args) -> int:
    import cv2

    from .draw import draw_backprojections
    from .engine import prime, thesis_pose_samples
    from .model import ObjectModel

    camera, pose = _camera_from_args(args)
    image = cv2.imread(args.image) if args.image else None
    if args.image and image is None:
        raise BpcspError(f"{args.image}: cannot read image")
    if args.what == "backprojections":
        model = ObjectModel.load(args.model)
        primed = prime(model, camera, pose, thesis_pose_samples(pose))
        cv2.imwrite(args.out, draw_backprojections(image, primed))
        print(f"{len(primed)} back-projections of {model.name} -> {args.out}")
        return 0
    # pose-space: the target's live pose space, optionally after binding a detected wall
    from .constraints import SceneGraph
    from .draw import plot_pose_space
    from .pipeline import load_ontology

    onto = load_ontology()
    scene = SceneGraph(onto, camera, pose)
    if args.wall:
        if image is None:
            raise BpcspError("--wall needs --image to detect the wall in")
        from .wall import detect_wall

        wall = detect_wall(image, camera, pose)
        if not wall:
            raise BpcspError(f"no wall found: {getattr(wall, 'reason', '')}")
        scene.bind("wall", wall.pose)
    ps = scene.pose_space(args.target)
    if ps.empty:
        print(f"{args.target}: pose space empty: {ps.reason}")
        return 0
    samples = ps.sample(fraction=args.fraction)
    primed = prime(ps.model, camera, pose, samples)
    plot_pose_space(ps, primed, args.out, image=image)
    print(f"{args.target}: free {ps.free}, bounds {ps.bounds}, {len(samples)} samples, "
          f"{len(primed)} back-projections -> {args.out}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="bpcsp", description=(
        "Back-projective priming: find objects and their 3-D pose from one calibrated "
        "camera, guided by scene constraints."))
    sub = ap.add_subparsers(dest="command", required=True)

    d = sub.add_parser("detect", help="detect a target in an image (or a batch manifest)")
    d.add_argument("image", nargs="?", help="image file")
    _camera_args(d)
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
    _fallback_arg(d, " (with --method priming+wall)")
    d.set_defaults(func=_cmd_detect)

    se = sub.add_parser("search", help="hierarchical search: wall first, then its objects")
    se.add_argument("image")
    _camera_args(se)
    se.add_argument("--targets", default="wall,outlet")
    _fallback_arg(se)
    se.add_argument("--json", action="store_true")
    se.add_argument("--draw", metavar="OUT.png")
    se.set_defaults(func=_cmd_search)

    s = sub.add_parser("synth", help="render the thesis test protocol with ground truth")
    s.add_argument("--out", required=True)
    s.add_argument("--seed", type=int, default=0)
    s.add_argument("--scenarios", help="comma-separated: easy,decoy,low-contrast,occlusion,"
                                       "challenge,switch")
    s.add_argument("--per-position", type=int, default=10)
    s.set_defaults(func=_cmd_synth)

    e = sub.add_parser("experiment", help="reproduce the thesis experiment (tables 6.1-6.7)")
    e.add_argument("--quick", action="store_true", help="a tenth of the data set")
    e.add_argument("--methods", default="priming,baseline")
    e.add_argument("--out", default="runs/experiment")
    e.add_argument("--jobs", type=int, default=1)
    e.add_argument("--seed", type=int, default=0)
    e.add_argument("--no-progress", action="store_true")
    e.add_argument("--scheduler", metavar="ADDRESS",
                   help="run the detections on a Dask distributed scheduler")
    e.add_argument("--scenarios", help="comma-separated scenario families (default: the "
                                       "thesis's five; 'switch' for light switches)")
    e.set_defaults(func=_cmd_experiment)

    from .evaluate._bench import add_bench_parser

    add_bench_parser(sub)

    from .stream._cli import add_track_parser

    add_track_parser(sub)

    sh = sub.add_parser("show", help="draw back-projections or a target's pose space "
                                     "(thesis fig. 4.1)")
    sh.add_argument("what", choices=["backprojections", "pose-space"])
    sh.add_argument("--model", default="outlet_cover", help="(backprojections)")
    sh.add_argument("--target", default="outlet", help="(pose-space)")
    sh.add_argument("--wall", action="store_true",
                    help="(pose-space) detect the wall in --image and bind it first")
    sh.add_argument("--fraction", type=float, default=0.5, help="(pose-space) sampler density")
    sh.add_argument("--image")
    sh.add_argument("--out", default="backprojections.png")
    _camera_args(sh)
    sh.set_defaults(func=_cmd_show)
    return ap


def main(argv=None) -> int:
    ap = build_parser()
    args = ap.parse_args(argv)
    try:
        return args.func(args)
    except (BpcspError, ValueError, OSError) as exc:
        msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        print(f"bpcsp: error: {msg}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:  # pragma: no cover
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
