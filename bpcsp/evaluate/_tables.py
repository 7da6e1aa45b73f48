"""Tables 6.1-6.7 of the thesis (and what it did not report) for any set of methods."""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np

from ..synth.protocol import ALL_SCENARIOS
from ._scoring import ImageRecord, RunResult
from ._thesis import THESIS_METHOD_OF, load_thesis_results

__all__ = ["tables", "to_markdown", "to_json", "SCENARIO_ORDER"]

#: Column order of the scenarios (the thesis's, then the extra ``switch`` scenario).
#: Order of the scenario columns (the renderer's, thesis scenarios first).
SCENARIO_ORDER: tuple[str, ...] = ALL_SCENARIOS

_ALL = "All"
_UNKNOWN = "n/a"

Stat = Callable[[Sequence[ImageRecord]], tuple[float | None, int]]


# --------------------------------------------------------------------------- labels


def _angle_label(a: float | None) -> str:
    return _UNKNOWN if a is None else f"{a:g}°"


def _distance_label(d: float | None) -> str:
    if d is None:
        return _UNKNOWN
    text = f"{d:.3f}".rstrip("0")
    return (text + "0" if text.endswith(".") else text) + " m"


def _scenario_label(s: str | None) -> str:
    return _UNKNOWN if s is None else str(s)


def _ordered_numbers(values: set[float | None], label: Callable[[float | None], str]) -> list[str]:
    known = sorted(v for v in values if v is not None)
    out = list(dict.fromkeys(label(v) for v in known))
    return out + ([_UNKNOWN] if None in values else [])


def _ordered_scenarios(values: set[str | None]) -> list[str]:
    known = [s for s in SCENARIO_ORDER if s in values]
    extra = sorted(str(s) for s in values if s is not None and s not in SCENARIO_ORDER)
    return known + extra + ([_UNKNOWN] if None in values else [])


# --------------------------------------------------------------------------- statistics


def _clean(x: float | None) -> float | None:
    return None if x is None or not math.isfinite(x) else float(x)


def _rate(pred: Callable[[ImageRecord], bool], *, need_target: bool) -> Stat:
    def stat(recs: Sequence[ImageRecord]) -> tuple[float | None, int]:
        pool = [r for r in recs if r.score.n_gt > 0] if need_target else list(recs)
        if not pool:
            return None, 0
        return 100.0 * sum(bool(pred(r)) for r in pool) / len(pool), len(pool)
    return stat


def _error(name: str, reduce: str, scale: float) -> Stat:
    def stat(recs: Sequence[ImageRecord]) -> tuple[float | None, int]:
        vals = np.asarray([getattr(r.score, name) for r in recs if r.score.tp], dtype=float)
        if not vals.size:
            return None, 0
        value = float(np.mean(vals) if reduce == "mean" else np.median(vals))
        return _clean(value * scale), int(vals.size)
    return stat


_TP = _rate(lambda r: r.score.tp, need_target=True)
_FP = _rate(lambda r: r.score.fp, need_target=False)
_STRICT = _rate(lambda r: r.score.strict, need_target=True)
_DEG = 180.0 / math.pi


def _grid(records: Sequence[ImageRecord], row_of: Callable[[ImageRecord], str], rows: list[str],
          col_of: Callable[[ImageRecord], str], cols: list[str],
          stat: Stat | Callable[[str, str], Stat]) -> tuple[list[list[float | None]], list[list[int]]]:
    values, counts = [], []
    for r in rows:
        vrow, nrow = [], []
        for c in cols:
            sel = [x for x in records
                   if (r == _ALL or row_of(x) == r) and (c == _ALL or col_of(x) == c)]
            value, n = stat(sel)
            vrow.append(_clean(value))
            nrow.append(n)
        values.append(vrow)
        counts.append(nrow)
    return values, counts


# --------------------------------------------------------------------------- tables


def _thesis_matrices(thesis: Mapping[str, Any], table_id: str | None, thesis_method: str | None,
                     rows: list[str], cols: list[str], decimals: int) -> tuple[Any, Any]:
    if table_id is None or thesis_method is None:
        return None, None
    table = thesis["tables"].get(table_id)
    if table is None or thesis_method not in table["data"]:
        return None, None
    data = table["data"][thesis_method]
    values, printed = [], []
    for r in rows:
        vrow, prow = [], []
        for c in cols:
            if r in table["rows"] and c in table["columns"]:
                v = data[table["rows"].index(r)][table["columns"].index(c)]
                vrow.append(v)
                prow.append("NA" if v is None else f"{v:.{table['decimals']}f}")
            else:
                vrow.append(None)
                prow.append(None)
        values.append(vrow)
        printed.append(prow)
    return values, printed


def tables(results: Mapping[str, RunResult], *,
           thesis_methods: Mapping[str, str] | None = None) -> dict[str, Any]:
    """Tables 6.1-6.7 of the thesis, and the figures it did not report, for each method.

    Parameters
    ----------
    results : dict of str to RunResult
        Method name -> scores (from :func:`evaluate_run`); the order of the dict is the
        order of the methods in the tables.
    thesis_methods : dict, keyword-only
        Our method name -> thesis method name (``Baseline``, ``BP-Priming``); default
        ``{"baseline": "Baseline", "priming": "BP-Priming"}``. Other methods are shown
        without thesis figures.

    Returns
    -------
    dict
        JSON-serialisable: ``{"methods", "thesis_methods", "thesis_source", "tables":
        {id: table}}``. Table ids: ``6.1`` ... ``6.7``, ``strict``,
        ``median_translation``, ``median_rotation``, ``mean_geodesic_rotation``,
        ``median_geodesic_rotation``, ``timing``, ``summary``. Each table has
        ``title, unit, decimals, layout, row_header, rows, columns`` and per method
        ``values`` (row x column matrices, ``None`` where undefined: no image, or no
        true positive for an error), ``n`` (images, or true positives for errors),
        ``thesis`` (numbers, ``None`` for NA or no such cell) and ``thesis_printed``
        (the thesis's text, ``"NA"``, or ``None`` where it has no such cell).

    Notes
    -----
    Rates are in percent: TP rate = images with a TP / images containing the target;
    FP rate = images with at least one FP / images. Errors are means over the TPs of a
    cell (translation in m, rotation in degrees), like the thesis; medians and the
    geodesic angle are extras. Timing is in milliseconds.
    """
    thesis = load_thesis_results()
    mapping = dict(THESIS_METHOD_OF if thesis_methods is None else thesis_methods)
    methods = list(results)
    all_records = [r for res in results.values() for r in res.records]

    angles = _ordered_numbers({r.angle_deg for r in all_records}, _angle_label)
    distances = _ordered_numbers({r.distance_m for r in all_records}, _distance_label)
    scenarios = _ordered_scenarios({r.scenario for r in all_records})

    def angle_of(r: ImageRecord) -> str:
        return _angle_label(r.angle_deg)

    def distance_of(r: ImageRecord) -> str:
        return _distance_label(r.distance_m)

    def scenario_of(r: ImageRecord) -> str:
        return _scenario_label(r.scenario)

    out_tables: dict[str, Any] = {}

    def add(tid: str, title: str, unit: str, decimals: int, layout: str, row_header: str,
            rows: list[str], cols: list[str], grid: Callable[[RunResult], tuple[Any, Any]],
            thesis_id: str | None = None, column_decimals: list[int] | None = None) -> None:
        table: dict[str, Any] = {"id": tid, "title": title, "unit": unit, "decimals": decimals,
                                 "layout": layout, "row_header": row_header, "rows": rows,
                                 "columns": cols, "thesis_id": thesis_id,
                                 "values": {}, "n": {}, "thesis": {}, "thesis_printed": {}}
        if column_decimals is not None:
            table["column_decimals"] = column_decimals
        for m in methods:
            values, n = grid(results[m])
            tvals, tprinted = _thesis_matrices(thesis, thesis_id, mapping.get(m), rows, cols, decimals)
            table["values"][m] = values
            table["n"][m] = n
            table["thesis"][m] = tvals
            table["thesis_printed"][m] = tprinted
        out_tables[tid] = table

    dist_rows, angle_cols = distances + [_ALL], angles + [_ALL]

    def by_dist_angle(stat: Stat) -> Callable[[RunResult], tuple[Any, Any]]:
        return lambda res: _grid(res.records, distance_of, dist_rows, angle_of, angle_cols, stat)

    def by_angle_scenario(stat: Stat, *, totals: bool = False) -> Callable[[RunResult], tuple[Any, Any]]:
        rows = angles + ([_ALL] if totals else [])
        cols = scenarios + ([_ALL] if totals else [])
        return lambda res: _grid(res.records, angle_of, rows, scenario_of, cols, stat)

    add("6.1", "True-positive rate by distance and angle", "%", 1, "row_major", "Distance",
        dist_rows, angle_cols, by_dist_angle(_TP), "6.1")
    add("6.2", "False-positive rate by distance and angle", "%", 1, "row_major", "Distance",
        dist_rows, angle_cols, by_dist_angle(_FP), "6.2")
    add("6.3", "True-positive rate by scenario and angle", "%", 1, "method_major", "Angle",
        angles, scenarios, by_angle_scenario(_TP), "6.3")
    add("6.4", "False-positive rate by scenario and angle", "%", 1, "method_major", "Angle",
        angles, scenarios, by_angle_scenario(_FP), "6.4")
    add("6.5", "Mean translation error by scenario and angle", "m", 3, "method_major", "Angle",
        angles, scenarios, by_angle_scenario(_error("trans_err", "mean", 1.0)), "6.5")
    add("6.6", "Mean rotation error (|Δroll|+|Δpitch|+|Δyaw|) by scenario and angle", "°", 2,
        "method_major", "Angle", angles, scenarios,
        by_angle_scenario(_error("rot_err_thesis_rad", "mean", _DEG)), "6.6")

    tpfp_rows = [f"{a} {k}" for a in angles for k in ("TP", "FP")]

    def tpfp(res: RunResult) -> tuple[Any, Any]:
        values, counts = [], []
        for a in angles:
            for stat in (_TP, _FP):
                v, n = _grid(res.records, angle_of, [a], scenario_of, scenarios, stat)
                values += v
                counts += n
        return values, counts

    add("6.7", "TP and FP rates by scenario and angle", "%", 1, "method_major", "Angle",
        tpfp_rows, scenarios, tpfp, "6.7")

    ext_rows, ext_cols = angles + [_ALL], scenarios + [_ALL]
    add("strict", "Strict accuracy (a TP within 2 cm and 2° geodesic) by scenario and angle", "%", 1,
        "method_major", "Angle", ext_rows, ext_cols, by_angle_scenario(_STRICT, totals=True))
    add("median_translation", "Median translation error by scenario and angle", "m", 3,
        "method_major", "Angle", ext_rows, ext_cols,
        by_angle_scenario(_error("trans_err", "median", 1.0), totals=True))
    add("median_rotation", "Median rotation error (|Δroll|+|Δpitch|+|Δyaw|) by scenario and angle",
        "°", 2, "method_major", "Angle", ext_rows, ext_cols,
        by_angle_scenario(_error("rot_err_thesis_rad", "median", _DEG), totals=True))
    add("mean_geodesic_rotation", "Mean geodesic rotation error by scenario and angle", "°", 2,
        "method_major", "Angle", ext_rows, ext_cols,
        by_angle_scenario(_error("rot_err_geodesic_rad", "mean", _DEG), totals=True))
    add("median_geodesic_rotation", "Median geodesic rotation error by scenario and angle", "°", 2,
        "method_major", "Angle", ext_rows, ext_cols,
        by_angle_scenario(_error("rot_err_geodesic_rad", "median", _DEG), totals=True))

    # timing: union of the stages, "total" last
    stages: dict[str, None] = {}
    for m in methods:
        stages.update(dict.fromkeys(s for s in results[m].timing_stages() if s != "total"))
    if any("total" in results[m].timing_stages() for m in methods):
        stages["total"] = None
    timing_cols = ["median", "mean", "p90"]

    def timing(res: RunResult) -> tuple[Any, Any]:
        values, counts = [], []
        for s in stages:
            arr = np.asarray([r.timing_ms[s] for r in res.records if s in r.timing_ms], dtype=float)
            if arr.size:
                values.append([_clean(float(np.median(arr))), _clean(float(np.mean(arr))),
                               _clean(float(np.percentile(arr, 90)))])
            else:
                values.append([None, None, None])
            counts.append([int(arr.size)] * 3)
        return values, counts

    add("timing", "Time per image by stage", "ms", 1, "row_major", "Stage", list(stages),
        timing_cols, timing)

    # work per image: back-projections primed and sense() time, and their ratios to the
    # first method of the run (measured in the same run on the same images)
    work_rows = ["back-projections (mean)", "sense ms (median)", "total ms (median)",
                 "back-projections: first method / this", "sense: first method / this"]
    ref = results[methods[0]] if methods else None

    def _work(recs: Sequence[ImageRecord]) -> list[float | None]:
        bps = [r.backprojections for r in recs if r.backprojections is not None]
        sense = [sum(v for k, v in r.timing_ms.items() if k not in _NOT_SENSE)
                 for r in recs if r.timing_ms]
        total = [r.timing_ms["total"] for r in recs if "total" in r.timing_ms]
        return [float(np.mean(bps)) if bps else None,
                float(np.median(sense)) if sense else None,
                float(np.median(total)) if total else None]

    def work(res: RunResult) -> tuple[Any, Any]:
        values, counts = [[None] * len(ext_cols) for _ in work_rows], []
        for j, col in enumerate(ext_cols):
            recs = [r for r in res.records if col == _ALL or scenario_of(r) == col]
            refs = [r for r in ref.records if col == _ALL or scenario_of(r) == col]
            mine, theirs = _work(recs), _work(refs)
            for i in range(3):
                values[i][j] = _clean(mine[i])
            for i, k in ((3, 0), (4, 1)):
                if mine[k] and theirs[k] is not None:
                    values[i][j] = _clean(theirs[k] / mine[k])
        counts = [[len([r for r in res.records if c == _ALL or scenario_of(r) == c])
                   for c in ext_cols] for _ in work_rows]
        return values, counts

    add("work", "Work per image by scenario (ratios: the first method of the run / this one)",
        "", 1, "method_major", "", work_rows, ext_cols, work)

    summary_cols = ["images", "errors", "TP %", "FP %", "strict %", "median trans. err (m)",
                    "median rot. err (°)", "median geodesic err (°)", "median total (ms)"]

    def summary(res: RunResult) -> tuple[Any, Any]:
        def pct(x: float | None) -> float | None:
            return None if x is None else 100.0 * x

        def deg(x: float | None) -> float | None:
            return None if x is None else x * _DEG

        row = [float(res.n_images), float(res.n_errors), pct(res.tp_rate), pct(res.fp_rate),
               pct(res.strict_rate), res.median_trans_err, deg(res.median_rot_err_thesis_rad),
               deg(res.median_rot_err_geodesic_rad), res.timing_median_ms().get("total")]
        return [[_clean(v) for v in row]], [[res.n_images] * len(row)]

    add("summary", "Summary", "", 1, "method_major", "", [_ALL], summary_cols, summary,
        column_decimals=[0, 0, 1, 1, 1, 3, 2, 2, 1])
    # the thesis's overall TP and FP rates: the All/All cells of tables 6.1 and 6.2
    summ = out_tables["summary"]
    for m in methods:
        tm = mapping.get(m)
        overall = [thesis["tables"][tid]["data"].get(tm) if tm else None for tid in ("6.1", "6.2")]
        if all(o is None for o in overall):
            continue
        values: list[float | None] = [None] * len(summary_cols)
        printed: list[str | None] = [None] * len(summary_cols)
        for tid, col, data in (("6.1", "TP %", overall[0]), ("6.2", "FP %", overall[1])):
            if data is not None:
                v = data[-1][-1]
                values[summary_cols.index(col)] = v
                printed[summary_cols.index(col)] = f"{v:.{thesis['tables'][tid]['decimals']}f}"
        summ["thesis"][m], summ["thesis_printed"][m] = [values], [printed]

    return {"methods": methods,
            "thesis_methods": {m: mapping.get(m) for m in methods},
            "thesis_source": thesis["source"],
            "tables": out_tables}


# --------------------------------------------------------------------------- output


#: timing keys outside sense(): everything else a record times is a sense() stage
_NOT_SENSE = frozenset({"read", "prime", "wall", "total", "setup", "write"})


def _fmt(value: float | None, decimals: int, *, undefined: str) -> str:
    return undefined if value is None else f"{value:.{decimals}f}"


_ORDER = ("summary", "6.1", "6.2", "6.3", "6.4", "6.5", "6.6", "6.7", "strict",
          "median_translation", "median_rotation", "mean_geodesic_rotation",
          "median_geodesic_rotation", "work", "timing")


def _table_markdown(t: Mapping[str, Any], methods: list[str]) -> list[str]:
    unit = f" ({t['unit']})" if t["unit"] else ""
    heading = (f"### Table {t['id']} — {t['title']}{unit}" if t.get("thesis_id")
               else f"### {t['title']}{unit}")
    lines = [heading, ""]
    if not methods or not t["columns"]:
        return lines + ["(no data)", ""]
    decs = t.get("column_decimals") or [t["decimals"]] * len(t["columns"])
    error_table = t["unit"] in ("m", "°")
    row_header = t["row_header"]
    single = t["rows"] == [_ALL] and not row_header  # one row per method: no row label
    if single:
        head = ["Method"]
        order = [(0, m) for m in methods]
    elif t["layout"] == "row_major":
        head = [row_header, "Method"]
        order = [(i, m) for i in range(len(t["rows"])) for m in methods]
    else:
        head = ["Method", row_header]
        order = [(i, m) for m in methods for i in range(len(t["rows"]))]
    lines.append("| " + " | ".join(head + [str(c) for c in t["columns"]]) + " |")
    lines.append("|" + "|".join([":---"] * len(head) + ["---:"] * len(t["columns"])) + "|")
    for i, m in order:
        cells = []
        printed = t["thesis_printed"].get(m)
        for j, _ in enumerate(t["columns"]):
            v = t["values"][m][i][j]
            n = t["n"][m][i][j]
            undefined = "NA" if (error_table and n == 0 and v is None) else "–"
            text = _fmt(v, decs[j], undefined=undefined)
            if printed is not None and printed[i][j] is not None:
                text += f" ({printed[i][j]})"
            cells.append(text)
        if single:
            label = [m]
        else:
            row = f"**{_ALL}**" if t["rows"][i] == _ALL else t["rows"][i]
            label = [row, m] if t["layout"] == "row_major" else [m, row]
        lines.append("| " + " | ".join(label + cells) + " |")
    return lines + [""]


def to_markdown(tables: Mapping[str, Any]) -> str:
    """Render :func:`tables` as Markdown (GitHub tables), ours beside the thesis.

    In each cell: our figure, then the thesis figure in parentheses exactly as printed,
    where the method maps to a thesis method and the thesis has that cell. ``NA``: no
    true positive to average; ``–``: no image.
    """
    methods = list(tables.get("methods", []))
    mapping = tables.get("thesis_methods", {})
    out = ["## Results", ""]
    run = tables.get("run")
    if run:
        params = ", ".join(f"{k}={v}" for k, v in run.items() if not isinstance(v, (dict, list)))
        out += [f"Run: {params}.", ""]
    mapped = [f"`{m}` ↔ {mapping[m]}" for m in methods if mapping.get(m)]
    note = ("Each cell: ours, then in parentheses the thesis figure as printed "
            f"(source: {tables.get('thesis_source', 'the thesis')}). ")
    note += (("Thesis methods: " + ", ".join(mapped) + ". ") if mapped
             else "No method maps to a thesis method. ")
    note += ("Rates in percent of images (TP: at least one detection within 0.3 m of ground truth; "
             "FP: at least one detection outside it, or a second one inside); errors are over the "
             "true positives; NA: no true positive; –: no image.")
    out += [note, ""]
    known = tables.get("tables", {})
    for tid in list(_ORDER) + [k for k in known if k not in _ORDER]:
        if tid in known:
            out += _table_markdown(known[tid], methods)
    return "\n".join(out).rstrip() + "\n"


def to_json(tables: Mapping[str, Any], *, indent: int | None = 2) -> str:
    """Serialise :func:`tables` as JSON (standard JSON: no NaN)."""
    return json.dumps(tables, indent=indent, ensure_ascii=False, allow_nan=False) + "\n"
