"""What several commands share: camera and ontology options, the fallback choice, a
progress bar."""

from __future__ import annotations

import argparse
import sys

from ..errors import BpcspError

__all__ = ["add_camera_args", "camera_from_args", "ontology_from_args", "add_fallback_arg",
           "progress", "check_picture_out", "write_picture"]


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
    if args.camera_pose is not None:           # "" is a malformed pose, not "no pose"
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


def check_picture_out(path, *inputs, flag: str = "--draw", cv2_writer: bool = True) -> None:
    """Refuse a picture output before any work: one that is an input (symlinks and hard
    links followed), not a plain file, or (``cv2_writer``) whose extension OpenCV cannot
    write."""
    import os

    import cv2

    from .._files import same_file
    from ..errors import InputError

    try:
        st = os.stat(path)
    except (OSError, ValueError):
        st = None
    if st is not None:
        import stat

        if not stat.S_ISREG(st.st_mode):
            raise InputError(f"{flag} is not a regular file", source=path)
        for p in inputs:
            if p and same_file(st, p):
                raise InputError(f"{flag} is an input ({p}); refusing to overwrite it",
                                 source=path)
    parent = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(parent):
        raise InputError(f"{flag}: no such folder {parent}", source=path)
    if cv2_writer and not cv2.haveImageWriter(path):
        raise InputError(f"{flag}: no image writer for this file name (give .png or .jpg)",
                         source=path)


def write_picture(path, picture, flag: str = "--draw") -> None:
    """cv2.imwrite with its failures as one-line errors naming the file."""
    import cv2

    from ..errors import InputError

    try:
        ok = cv2.imwrite(path, picture)
    except cv2.error as exc:
        raise InputError(f"{flag}: cannot write the picture ({str(exc).strip().splitlines()[-1]})",
                         source=path) from None
    if not ok:
        raise InputError(f"{flag}: cannot write the picture", source=path)
