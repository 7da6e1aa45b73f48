"""``bpcsp synth --sequence KIND --out DIR``: the CLI's hook into the sequences.

The synth command's parser calls :func:`add_sequence_args`; its handler starts with
``if args.sequence: return cmd_synth_sequence(args)``.  ``--scenarios`` and ``--seed``
are the synth command's own flags (``--scenarios`` default ``easy`` here).
"""

from __future__ import annotations

import sys
from pathlib import Path

from ..errors import InputError
from ..geometry import Camera
from ..synth import SEQUENCE_KINDS, default_camera, make_sequence, write_sequence_bag

__all__ = ["add_sequence_args", "cmd_synth_sequence"]


def add_sequence_args(parser) -> None:
    """Add ``--sequence``, ``--frames``, ``--rate``, ``--storage``, ``--raw-images``,
    ``--image-size`` to the synth parser."""
    g = parser.add_argument_group("sequences (ROS bags with ground truth)")
    g.add_argument("--sequence", metavar="KIND[,KIND]",
                   help=f"write bags of a drive instead of the protocol's images: "
                        f"{', '.join(SEQUENCE_KINDS)}")
    g.add_argument("--frames", type=int, default=40, help="frames per sequence (10 Hz)")
    g.add_argument("--rate", type=float, default=10.0, help="image rate, Hz")
    g.add_argument("--storage", default="mcap",
                   help="mcap or sqlite3 (ROS 2), or ros1 for a ROS 1 .bag")
    g.add_argument("--raw-images", action="store_true",
                   help="sensor_msgs/Image bgr8 instead of JPEG CompressedImage")
    g.add_argument("--image-size", default="640x480", metavar="WxH",
                   help="camera size (60 deg horizontal field of view)")


def _size(text: str) -> Camera:
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError as exc:
        raise InputError(f"expected WIDTHxHEIGHT, got {text!r}", field="--image-size") from exc
    if not (16 <= w <= 4096 and 16 <= h <= 4096):
        raise InputError(f"expected 16 to 4096 pixels a side, got {text!r}",
                         field="--image-size")
    return default_camera() if (w, h) == (640, 480) else Camera.from_fov(w, h, 60.0)


def cmd_synth_sequence(args) -> int:
    """Write ``DIR/<kind>_<scenario>`` bags and their ``_truth.json`` files."""
    kinds = [k for k in args.sequence.split(",") if k]
    scenarios = [s for s in (getattr(args, "scenarios", None) or "easy").split(",") if s]
    bad = [k for k in kinds if k not in SEQUENCE_KINDS]
    if bad or not kinds:
        raise InputError(f"unknown sequence {','.join(bad)!r}; expected one of "
                         f"{', '.join(SEQUENCE_KINDS)}", field="--sequence")
    if args.storage not in ("mcap", "sqlite3", "ros1"):
        raise InputError(f"unknown storage {args.storage!r}; expected mcap, sqlite3 or ros1",
                         field="--storage")
    camera = _size(args.image_size)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    storage = "mcap" if args.storage == "ros1" else args.storage
    for kind in kinds:
        for scenario in scenarios:
            seq = make_sequence(kind, scenario, n_frames=args.frames, rate_hz=args.rate,
                                seed=getattr(args, "seed", 0), camera=camera)
            name = f"{kind}_{scenario}" + (".bag" if args.storage == "ros1" else "")
            path = out / name
            if path.exists():
                raise InputError("exists already; not overwriting", source=str(path))

            def progress(i, n, name=name):
                if getattr(args, "progress", True):
                    print(f"\r{name}: frame {i + 1}/{n}", end="", file=sys.stderr)

            res = write_sequence_bag(path, seq, storage=storage,
                                     compressed=not args.raw_images, progress=progress)
            print(file=sys.stderr)
            print(f"wrote {res['bag']} ({res['frames']} frames) and {res['truth']}")
    return 0
