"""``bpcsp score MANIFEST DETECTIONS.jsonl``: score a ``detect --batch`` output against the
ground truth of a data set written by ``bpcsp synth`` (thesis 5.5's TP / FP rules)."""

from __future__ import annotations

from collections import defaultdict

__all__ = ["register", "run"]


def register(sub) -> None:
    s = sub.add_parser("score", help="TP, FP and strict rates of a detect --batch output on "
                                     "a data set written by bpcsp synth")
    s.add_argument("manifest", metavar="MANIFEST.jsonl")
    s.add_argument("detections", metavar="DETECTIONS.jsonl")
    s.add_argument("--cells", action="store_true", help="also per scenario and angle")
    s.set_defaults(func=run)


def _line(name: str, score) -> str:
    """One line of a run's score (:func:`~bpcsp.evaluate.evaluate_run`): the TP and
    strict rates over the images that hold a target, the FP rate over all."""
    def pct(v):
        return "    -" if v is None else f"{100 * v:5.1f}"

    med = score.median_trans_err
    med = f"{med * 1000:.1f} mm" if med is not None else "-"
    return (f"{name:24s} images {score.n_images:4d}  TP {pct(score.tp_rate)}%  "
            f"FP {pct(score.fp_rate)}%  strict {pct(score.strict_rate)}%  "
            f"median translation error of TPs {med}")


def run(args) -> int:
    from dataclasses import replace

    from ..evaluate import evaluate_run

    r = evaluate_run(args.manifest, args.detections, method_name="score", missing="miss")
    if not r.records:
        print("no images")
        return 0
    print(_line("all", r))
    if args.cells:
        cells = defaultdict(list)
        for rec in r.records:
            cells[(str(rec.scenario), rec.angle_deg)].append(rec)
        for (scenario, angle), rs in sorted(cells.items(), key=lambda kv: (kv[0][0], kv[0][1] or 0)):
            label = f"{scenario} {angle:.0f} deg" if angle is not None else scenario
            print(_line(label, replace(r, records=tuple(rs))))
    if r.n_errors or r.n_missing:
        print(f"{r.n_errors + r.n_missing} image(s) with an error line or no line "
              "(scored as misses)")
    return 0
