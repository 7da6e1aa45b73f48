"""``bpcsp experiment``: the thesis experiment (tables 6.1-6.7) on rendered protocol
images."""

from __future__ import annotations

from pathlib import Path

__all__ = ["register", "run"]


def register(sub) -> None:
    e = sub.add_parser("experiment", help="reproduce the thesis experiment (tables 6.1-6.7)")
    e.add_argument("--quick", action="store_true", help="a tenth of the data set")
    e.add_argument("--methods", default="priming+wall,priming,baseline",
                   help="comma-separated (default priming+wall,priming,baseline; "
                        "priming+wall is detect's default)")
    e.add_argument("--out", default="runs/experiment")
    e.add_argument("--jobs", type=int, default=1)
    e.add_argument("--seed", type=int, default=0)
    e.add_argument("--no-progress", action="store_true")
    e.add_argument("--scheduler", metavar="ADDRESS",
                   help="run the detections on a Dask distributed scheduler")
    e.add_argument("--scenarios", help="comma-separated scenario families (default: the "
                                       "thesis's five; 'switch' for light switches)")
    e.add_argument("--lens", choices=("default", "wide"), default="default",
                   help="the camera of the rendered data set (wide: f = 470 px, k1 = -0.1)")
    e.set_defaults(func=run)


def run(args) -> int:
    from ..evaluate import run_experiment

    run_experiment(out_dir=args.out, methods=tuple(args.methods.split(",")),
                   quick=args.quick, jobs=args.jobs, seed=args.seed,
                   progress=not args.no_progress,
                   scenarios=tuple(args.scenarios.split(",")) if args.scenarios else None,
                   scheduler=args.scheduler, lens=args.lens)
    md = Path(args.out) / "tables.md"
    if md.exists():
        print(md.read_text())
    return 0
