"""``bpcsp synth``: render the thesis test protocol (and the extra families) with ground
truth; ``--sequence KIND`` writes ROS bags of a drive past the wall instead."""

from __future__ import annotations

__all__ = ["register", "run"]


def register(sub) -> None:
    s = sub.add_parser("synth", help="render the thesis test protocol with ground truth")
    s.add_argument("--out", required=True)
    s.add_argument("--seed", type=int, default=0)
    s.add_argument("--scenarios", help="comma-separated: easy,decoy,low-contrast,occlusion,"
                                       "challenge,switch,switch-high; rooms: room,"
                                       "room-furniture,room-clutter,room-plates; walls: "
                                       "wall-nobase,wall-samecolour,wall-darkfloor,"
                                       "wall-darkwall; no wall: nowall-floor,nowall-card")
    s.add_argument("--lens", default="default", choices=["default", "wide"],
                   help="wide: f = 470 px, k1 = -0.1 (640 x 480)")
    s.add_argument("--per-position", type=int, default=10)
    from ._sequence import add_sequence_args

    add_sequence_args(s)
    s.set_defaults(func=run)


def run(args) -> int:
    from ..synth import write_dataset

    if args.sequence:
        from ._sequence import cmd_synth_sequence

        return cmd_synth_sequence(args)

    kwargs = {"seed": args.seed, "per_position": args.per_position}
    if args.scenarios:
        kwargs["scenarios"] = tuple(args.scenarios.split(","))
    if args.lens != "default":
        kwargs["lens"] = args.lens
    out = write_dataset(args.out, **kwargs)
    print(f"wrote {out}")
    return 0
