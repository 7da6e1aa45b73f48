"""``bpcsp synth``: render the thesis test protocol (and the extra families) with ground
truth."""

from __future__ import annotations

__all__ = ["register", "run"]


def register(sub) -> None:
    s = sub.add_parser("synth", help="render the thesis test protocol with ground truth")
    s.add_argument("--out", required=True)
    s.add_argument("--seed", type=int, default=0)
    s.add_argument("--scenarios", help="comma-separated: easy,decoy,low-contrast,occlusion,"
                                       "challenge,switch")
    s.add_argument("--per-position", type=int, default=10)
    s.set_defaults(func=run)


def run(args) -> int:
    from ..synth import write_dataset

    kwargs = {"seed": args.seed, "per_position": args.per_position}
    if args.scenarios:
        kwargs["scenarios"] = tuple(args.scenarios.split(","))
    out = write_dataset(args.out, **kwargs)
    print(f"wrote {out}")
    return 0
