"""``bpcsp track BAG|VIDEO|MANIFEST --out DIR``: walls and objects through a bag, a video
or a stamped manifest; frames.jsonl, a fused map.json and an optional recording.

User errors raise :class:`~bpcsp.errors.InputError`, which the CLI prints as one line,
exit status 2.  The stream machinery is imported when the command runs, not when the
command line is parsed.
"""

from __future__ import annotations

import json
import sys

from ..errors import InputError

__all__ = ["register", "run"]


def register(subparsers):
    t = subparsers.add_parser(
        "track", help="track walls and objects through a ROS bag, a video or a stamped "
                      "manifest; write frames.jsonl and a fused map.json")
    t.add_argument("source", help="ROS 2 bag (directory, .mcap, .db3), ROS 1 .bag, video "
                                  "file or JSONL manifest of stamped frames")
    t.add_argument("--out", required=True, metavar="DIR")
    t.add_argument("--targets", default="wall,outlet,light_switch",
                   help="comma-separated: wall and ontology entities (default %(default)s)")
    t.add_argument("--fixed-frame", default="odom",
                   help="where the map lives: odom or map (default %(default)s)")
    t.add_argument("--image-topic", metavar="TOPIC")
    t.add_argument("--camera-info-topic", metavar="TOPIC")
    t.add_argument("--camera", metavar="CAMERA_INFO.yaml",
                   help="intrinsics of a video (or overriding a bag's camera_info)")
    t.add_argument("--camera-pose", metavar="'x y z qx qy qz qw'",
                   help="a fixed camera pose (video / manifest without poses)")
    t.add_argument("--poses", metavar="POSES.jsonl", help="a video's stamped camera poses")
    t.add_argument("--ontology", action="append", metavar="FILE.yaml",
                   help="extra ontology file merged onto the bundled residential one")
    t.add_argument("--record", metavar="OUT.mcap",
                   help="write an MCAP recording for Foxglove / rerun (needs bpcsp[viz])")
    t.add_argument("--progress", action="store_true", help="one line per frame on stderr")
    t.set_defaults(func=run)
    return t


def _targets(text: str) -> tuple:
    out = tuple(t.strip() for t in text.split(",") if t.strip())
    if not out:
        raise InputError("expected at least one target", field="--targets")
    return out


def _refuse_out_over_inputs(args) -> None:
    """--out DIR gets frames.jsonl and map.json: refuse a DIR that is the bag directory
    itself, or where either file is (symlinks, hard links followed) an input."""
    import os

    from .._files import same_file

    out = args.out
    inputs = [p for p in (args.source, args.camera, args.poses, *(args.ontology or []))
              if p]
    try:
        st = os.stat(out)
    except (OSError, ValueError):
        return                                   # made fresh: nothing in it to lose
    if os.path.isdir(args.source) and same_file(st, args.source):
        raise InputError("--out is the source directory; refusing to write into it",
                         source=out)
    for name in ("frames.jsonl", "map.json"):
        try:
            fst = os.stat(os.path.join(out, name))
        except (OSError, ValueError):
            continue
        for p in inputs:
            if same_file(fst, p):
                raise InputError(f"--out/{name} is an input ({p}); refusing to overwrite it",
                                 source=out)


def run(args) -> int:
    from ..constraints import Ontology
    from ..io import open_source
    from ..stream import run_track

    targets = _targets(args.targets)
    _refuse_out_over_inputs(args)
    onto = Ontology.load("residential", *(args.ontology or []))
    if args.fixed_frame in ("", None):
        raise InputError("expected a frame name", field="--fixed-frame")
    source = open_source(args.source, fixed_frame=args.fixed_frame,
                         image_topic=args.image_topic,
                         camera_info_topic=args.camera_info_topic,
                         camera_info=args.camera, camera_pose=args.camera_pose,
                         poses=args.poses)
    for w in getattr(source, "warnings", ()):
        print(f"bpcsp: warning: {w}", file=sys.stderr)
    summary = run_track(source, args.out, targets, args.fixed_frame, record=args.record,
                        progress=args.progress, ontology=onto)
    print(json.dumps(summary))
    return 0
