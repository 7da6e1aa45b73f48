"""What several commands share: camera and ontology options, the fallback choice, a
progress bar."""

from __future__ import annotations

import argparse
import sys

from ..errors import BpcspError

__all__ = ["add_camera_args", "camera_from_args", "ontology_from_args", "add_fallback_arg",
           "progress"]


def ontology_from_args(args):
    from ..constraints import load_ontology

    extra = getattr(args, "ontology", None) or []
    return load_ontology("residential", *extra)


def add_camera_args(p: argparse.ArgumentParser) -> None:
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


def camera_from_args(args):
    from ..geometry import FrameTree
    from ..io import parse_camera_pose, read_camera_info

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


def add_fallback_arg(parser, scope: str = "") -> None:
    # bpcsp.detectors.FALLBACKS, spelled out: the parser is built without importing it
    parser.add_argument("--fallback", choices=("own-wall", "no-wall", "always", "never"), default="own-wall",
                        help="when to search a target on its unbound pose space" + scope +
                             ": own-wall (default): when no wall is found or the target is "
                             "not on it, each candidate then kept only on a wall found "
                             "under it; no-wall: only when no wall is found; always: also "
                             "when it is not found on the wall; never")


def progress(items, enabled, desc):
    if not enabled:
        return items
    try:
        from tqdm import tqdm
    except ImportError:  # pragma: no cover
        return items
    return tqdm(items, desc=desc, unit="img", file=sys.stderr)
