"""``bpcsp measure-wall DIR``: the wall detector's accuracy on a synthesized data set."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from ..errors import InputError

__all__ = ["register", "run"]


def register(sub) -> None:
    m = sub.add_parser("measure-wall", help="accuracy of the wall detector on a data set "
                                            "written by bpcsp synth")
    m.add_argument("data", metavar="DIR", help="data set folder (or its manifest.jsonl)")
    m.add_argument("--verbose", "-v", action="store_true", help="one line per image")
    m.add_argument("--baseboard-depth", type=float, default=None,
                   help="baseboard protrusion in metres (default 0.015)")
    m.add_argument("--no-baseboard", action="store_true",
                   help="ignore the baseboard's top edge (boundary-only evidence)")
    m.add_argument("--search", action="store_true",
                   help="also run the default target search twice per image, with the wall "
                        "it detects and with the true wall given, and sort its misses into "
                        "the wall's and the target sensing's")
    m.add_argument("--records", metavar="OUT.jsonl", default=None,
                   help="also score the wall each record's search bound (the wall detection "
                        "written by bpcsp detect --batch) besides the wall detector's best")
    m.set_defaults(func=run)


def run(args) -> int:
    from ..detectors import WallParams
    from ..evaluate import measure_wall

    if args.records and not Path(args.records).is_file():
        raise InputError("no such file (the records of bpcsp detect --batch)",
                         source=args.records)
    params = WallParams()
    if args.baseboard_depth is not None:
        params = replace(params, baseboard_depth=args.baseboard_depth)
    if args.no_baseboard:
        params = replace(params, use_top_edge=False)
    measure_wall(args.data, params=params, verbose=args.verbose)
    if args.records:
        from ..evaluate import measure_bound_wall

        print()
        measure_bound_wall(args.data, args.records)
    if args.search:
        from ..evaluate import search_with_true_wall

        print()
        search_with_true_wall(args.data, verbose=args.verbose)
    return 0
