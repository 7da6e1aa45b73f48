"""Read a ROS 2 bag without ROS and write a recording Foxglove opens.

The user story: a robot recorded ``/camera/image_raw/compressed``, ``/camera/camera_info``
and tf while driving up to a wall.  This script reads that bag (the bundled
``examples/data/approach_easy`` by default) frame by frame with the camera pose of each
stamp looked up in tf, projects the objects of the bag's ground truth into each image,
and writes ``OUT.mcap`` with the image, the projected outlines, the camera's transform
and the objects as boxes.  (``bpcsp track --record`` writes the same topics with what
it found instead of the truth.)

    pip install ".[ros,viz]"
    python examples/record_bag.py --out /tmp/approach.mcap
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from bpcsp.geometry import Pose
from bpcsp.io import open_source
from bpcsp.model import ObjectModel
from bpcsp.stream import Recorder

DATA = Path(__file__).resolve().parent / "data"
COLOURS = {"outlet": (0.1, 0.8, 0.3, 0.8), "light_switch": (0.9, 0.8, 0.3, 0.8)}


def record(bag: Path, truth_file: Path, out: Path, *, frames: int | None = None) -> dict:
    """Write the recording; returns counts for the caller to check."""
    truth = json.loads(truth_file.read_text())
    objects = []
    for o in truth["objects"]:
        model = ObjectModel.load(o["model"])
        objects.append((o["id"], o["entity"], Pose(o["xyz"], o["quat_xyzw"]), model))
    n = outlines = 0
    with open_source(bag, fixed_frame=truth["fixed_frame"]) as src, \
            Recorder(out, overwrite=True) as rec:
        for frame in src:
            if frames is not None and n >= frames:
                break
            if not frame.ok:
                print(f"{frame.name}: {frame.error}")
                continue
            world_to_cam = frame.camera_in_fixed.inverse()
            polys = []
            for _oid, _entity, pose, model in objects:
                uv = frame.camera.project(model.points, world_to_cam.compose(pose))
                if np.all(np.isfinite(uv)):
                    polys.append(uv)
            transforms = {frame.camera_frame: (frame.fixed_frame, frame.camera_in_fixed)}
            if frame.base_in_fixed is not None:
                transforms["base_link"] = (frame.fixed_frame, frame.base_in_fixed)
            boxes = []
            for oid, entity, pose, model in objects:   # the plate: thickness behind its face
                t = float(model.thickness) or 0.006
                boxes.append((oid, frame.fixed_frame, pose.compose(Pose([-t / 2, 0.0, 0.0])),
                              (t, float(model.size[1]), float(model.size[2])),
                              COLOURS.get(entity, (0.5, 0.5, 0.9, 0.8))))
            rec.write_frame(frame.stamp, frame.image, polys, [], transforms, boxes,
                            camera=frame.camera)
            n += 1
            outlines += len(polys)
    return {"frames": n, "outlines": outlines}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--bag", default=str(DATA / "approach_easy"))
    ap.add_argument("--truth", help="ground truth JSON (default <bag>_truth.json)")
    ap.add_argument("--out", required=True, help="the .mcap to write")
    ap.add_argument("--frames", type=int, help="stop after this many frames")
    args = ap.parse_args(argv)
    bag = Path(args.bag)
    truth = Path(args.truth) if args.truth else bag.with_name(bag.name + "_truth.json")
    counts = record(bag, truth, Path(args.out), frames=args.frames)
    print(f"wrote {args.out}: {counts['frames']} frames, {counts['outlines']} outlines")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
