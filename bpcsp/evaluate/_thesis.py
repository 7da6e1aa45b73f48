"""The thesis's published figures (tables 6.1-6.7), loaded from ``thesis_results.yaml``."""

from __future__ import annotations

import copy
import functools
from importlib import resources
from typing import Any

import yaml

from ..errors import InputError

__all__ = ["load_thesis_results", "thesis_value", "THESIS_METHOD_OF", "THESIS_TABLE_IDS"]

#: Our method names that correspond to a method of the thesis.
THESIS_METHOD_OF: dict[str, str] = {"baseline": "Baseline", "priming": "BP-Priming"}

THESIS_TABLE_IDS: tuple[str, ...] = ("6.1", "6.2", "6.3", "6.4", "6.5", "6.6", "6.7")

_RESOURCE = "thesis_results.yaml"


@functools.lru_cache(maxsize=1)
def _load() -> dict[str, Any]:
    text = resources.files(__package__).joinpath(_RESOURCE).read_text(encoding="utf-8")
    raw = yaml.safe_load(text)
    out: dict[str, Any] = {"source": raw["source"], "methods": list(raw["methods"]), "tables": {}}
    for tid, table in raw["tables"].items():
        rows, cols = list(table["rows"]), list(table["columns"])
        data: dict[str, list[list[float | None]]] = {}
        for method, matrix in table["data"].items():
            if len(matrix) != len(rows) or any(len(r) != len(cols) for r in matrix):
                raise InputError(f"table {tid}, method {method}: expected a {len(rows)}x{len(cols)} "
                                 "matrix", source=_RESOURCE, field="data")
            data[method] = [[None if v == "NA" else float(v) for v in r] for r in matrix]
        out["tables"][str(tid)] = {"title": table["title"], "unit": table["unit"],
                                   "decimals": int(table["decimals"]), "rows": rows,
                                   "columns": cols, "data": data}
    return out


def load_thesis_results() -> dict[str, Any]:
    """The thesis's tables 6.1-6.7 as printed.

    Returns
    -------
    dict
        ``{"source", "methods": ["Baseline", "BP-Priming"], "tables": {table_id: {"title",
        "unit", "decimals", "rows": [row labels], "columns": [column labels],
        "data": {thesis_method: [[value or None, ...] per row]}}}}``. Rates are in
        percent, translation errors in metres, rotation errors in degrees; ``None``
        where the thesis prints "NA". ``decimals`` is the precision the thesis prints.
        A fresh copy each call.

    Example
    -------
    >>> load_thesis_results()["tables"]["6.7"]["data"]["BP-Priming"][0][0]
    100.0
    """
    return copy.deepcopy(_load())


def thesis_value(table_id: str, thesis_method: str, row: str, column: str) -> float | None:
    """One published figure, or ``None`` if the thesis has no such cell (or prints NA)."""
    table = _load()["tables"].get(table_id)
    if table is None or thesis_method not in table["data"]:
        return None
    try:
        i, j = table["rows"].index(row), table["columns"].index(column)
    except ValueError:
        return None
    return table["data"][thesis_method][i][j]
