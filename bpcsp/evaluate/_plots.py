"""Plots of an experiment: TP rates beside the thesis, error distributions (PNG)."""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from ._scoring import STRICT_ROTATION_RAD, STRICT_TRANSLATION_M, RunResult

__all__ = ["plot_tp_rates", "plot_errors"]

_COLORS = ("#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#e377c2", "#7f7f7f")


def _color(i: int) -> str:
    return _COLORS[i % len(_COLORS)]


def plot_tp_rates(tables: Mapping[str, Any], path: str | Path, *, dpi: int = 120) -> Path:
    """Grouped bar chart of the TP rate by scenario, one panel per viewing angle.

    Each method's bars (solid) stand beside the thesis's figures for the method it maps
    to (hatched, same colour), taken from Table 6.3 of :func:`tables`.

    Parameters
    ----------
    tables : dict
        Output of :func:`tables`.
    path : path
        PNG file to write (its folder is created).

    Returns
    -------
    Path
        ``path``.
    """
    from matplotlib.figure import Figure

    path = Path(path)
    t = tables["tables"]["6.3"]
    methods = list(tables["methods"])
    angles, scenarios = list(t["rows"]), list(t["columns"])
    series = []  # (label, row-matrix, colour, hatched)
    for i, m in enumerate(methods):
        series.append((m, t["values"][m], _color(i), False))
        if t["thesis"].get(m) is not None:
            series.append((f"{tables['thesis_methods'][m]} (thesis)", t["thesis"][m], _color(i), True))
    n_panels = max(1, len(angles))
    fig = Figure(figsize=(max(4.5, 1.1 * len(scenarios) + 1.5) * n_panels, 4.2), layout="constrained")
    axes = fig.subplots(1, n_panels, sharey=True, squeeze=False)[0]
    x = np.arange(len(scenarios))
    width = 0.8 / max(1, len(series))
    for k, ax in enumerate(axes):
        if k < len(angles):
            ax.set_title(f"viewing angle {angles[k]}")
        for s, (label, matrix, color, hatched) in enumerate(series):
            if k >= len(angles):
                break
            heights = [np.nan if v is None else v for v in matrix[k]]
            ax.bar(x - 0.4 + width * (s + 0.5), np.nan_to_num(heights, nan=0.0), width,
                   label=label if k == 0 else None, color="white" if hatched else color,
                   edgecolor=color, hatch="///" if hatched else None, linewidth=1.0)
        ax.set_xticks(x)
        ax.set_xticklabels(scenarios, rotation=30, ha="right")
        ax.set_ylim(0, 105)
        ax.grid(axis="y", alpha=0.3)
    axes[0].set_ylabel("true-positive rate (%)")
    if series and angles:
        fig.legend(loc="outside lower center", ncols=min(4, len(series)), frameon=False)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi)
    return path


def plot_errors(results: Mapping[str, RunResult], path: str | Path, *, dpi: int = 120) -> Path:
    """Box plots of the true positives' translation and geodesic rotation errors per method.

    Dashed lines mark the strict-accuracy thresholds (2 cm, 2°); each box is labelled
    with its number of true positives.

    Parameters
    ----------
    results : dict of str to RunResult
    path : path
        PNG file to write (its folder is created).

    Returns
    -------
    Path
        ``path``.
    """
    from matplotlib.figure import Figure

    path = Path(path)
    methods = list(results)
    panels = [
        ("translation error (cm)", [100.0 * results[m].errors("trans_err") for m in methods],
         100.0 * STRICT_TRANSLATION_M),
        ("geodesic rotation error (°)",
         [np.degrees(results[m].errors("rot_err_geodesic_rad")) for m in methods],
         math.degrees(STRICT_ROTATION_RAD)),
    ]
    fig = Figure(figsize=(max(6.0, 2.0 + 1.6 * len(methods)), 4.2), layout="constrained")
    axes = fig.subplots(1, 2, squeeze=False)[0]
    for ax, (label, data, threshold) in zip(axes, panels):
        positions = [i + 1 for i, d in enumerate(data) if d.size]
        if positions:
            box = ax.boxplot([data[p - 1] for p in positions], positions=positions, widths=0.6,
                             patch_artist=True, showfliers=True)
            for patch, p in zip(box["boxes"], positions):
                patch.set_facecolor(_color(p - 1))
                patch.set_alpha(0.5)
        for i, d in enumerate(data):
            ax.annotate(f"n={d.size}" if d.size else "no TP", xy=(i + 1, 1.0),
                        xycoords=("data", "axes fraction"), xytext=(0, -12),
                        textcoords="offset points", ha="center", fontsize=8)
        ax.axhline(threshold, color="0.4", linestyle="--", linewidth=1.0)
        ax.set_xticks(range(1, len(methods) + 1))
        ax.set_xticklabels(methods)
        ax.set_xlim(0.4, len(methods) + 0.6)
        ax.set_ylabel(label)
        ax.set_ylim(bottom=0)
        ax.grid(axis="y", alpha=0.3)
    fig.suptitle("Pose error of the true positives")
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi)
    return path
