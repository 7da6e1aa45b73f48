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


def _line(name: str, recs) -> str:
    n = len(recs)
    tp = sum(r.score.tp for r in recs)
    fp = sum(r.score.n_fp > 0 for r in recs)
    strict = sum(r.score.strict for r in recs)
    errs = sorted(r.score.trans_err for r in recs if r.score.tp and r.score.trans_err is not None)
    med = f"{errs[len(errs) // 2] * 1000:.1f} mm" if errs else "-"
    return (f"{name:24s} images {n:4d}  TP {100 * tp / n:5.1f}%  FP {100 * fp / n:5.1f}%  "
            f"strict {100 * strict / n:5.1f}%  median translation error of TPs {med}")


def run(args) -> int:
    from ..evaluate import evaluate_run

    r = evaluate_run(args.manifest, args.detections, method_name="score", missing="miss")
    recs = list(r.records)
    if not recs:
        print("no images")
        return 0
    print(_line("all", recs))
    if args.cells:
        cells = defaultdict(list)
        for rec in recs:
            cells[(str(rec.scenario), rec.angle_deg)].append(rec)
        for (scenario, angle), rs in sorted(cells.items(), key=lambda kv: (kv[0][0], kv[0][1] or 0)):
            label = f"{scenario} {angle:.0f} deg" if angle is not None else scenario
            print(_line(label, rs))
    errors = sum(rec.status != "ok" for rec in recs)
    if errors:
        print(f"{errors} image(s) with an error line or no line (scored as misses)")
    return 0
