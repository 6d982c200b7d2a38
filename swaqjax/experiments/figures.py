"""The training-curve figures of the report: the paper's three panels, mean over seeds with a band.

Each run's curve is smoothed first (`plots.smooth_curve`, a centred moving average of `smooth`
iterations), then the runs of a method are averaged per iteration with the Student t interval
over seeds as a band (`stats.band`; no band where fewer than two runs reach an iteration).
Drawn with matplotlib's object API on an Agg canvas (no pyplot), as swaqjax.plots does.
"""

from __future__ import annotations

from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

from swaqjax import metrics as M
from swaqjax.experiments import outcomes as O
from swaqjax.experiments import paper as P
from swaqjax.experiments import stats as S
from swaqjax.plots import PAPER_PANELS, save_figure, smooth_curve

SMOOTH = 50  # iterations of the moving average (the paper's curves are 6000 iterations long)
_DPI = 110


def method_band(runs_rows: Sequence[Sequence[dict]], key: str, smooth: int = SMOOTH) -> S.Band:
    """The band over runs of `key`, each run's curve smoothed over `smooth` iterations first."""
    curves = []
    for rows in runs_rows:
        y = O.series(rows, key)
        if np.isfinite(y).any():
            curves.append((np.array([r[M.ITERATION] for r in rows], int), smooth_curve(y, smooth)))
    return S.band(curves)


def panel_curves(groups: Mapping[str, Sequence[Sequence[dict]]], methods: Sequence[str], key: str,
                 smooth: int = SMOOTH, others: Sequence[tuple[str, str, Sequence[dict]]] = ()) -> list[dict]:
    """What one panel of `key` draws, in order: per method of `methods` with runs in `groups` its
    band over seeds (`solid`), then each of `others` (label, method, rows: a run not in the
    Table: a kept run outside the grid, or a grid run short of the protocol) whose method is in `methods`, alone and smoothed the same way (`dashed`, never averaged
    in). Each curve: {"label", "method", "dashed", "band"}; curves with no finite value are left out."""
    curves = []
    for method in methods:
        if groups.get(method):
            b = method_band(groups[method], key, smooth)
            curves.append({"label": f"{P.label(method)} (n={len(groups[method])})", "method": method,
                           "dashed": False, "band": b})
    for label, method, rows in others:
        if method in methods:
            curves.append({"label": label, "method": method, "dashed": True,
                           "band": method_band([rows], key, smooth)})
    return [c for c in curves if np.isfinite(c["band"].mean).any()]


DASHES = ("--", ":", "-.", (0, (5, 1, 1, 1, 1, 1)))  # the dashed runs of one method, in turn


def plot_methods(groups: Mapping[str, Sequence[Sequence[dict]]], methods: Sequence[str], path: Path, title: str,
                 smooth: int = SMOOTH, others: Sequence[tuple[str, str, Sequence[dict]]] = ()) -> Path:
    """Write the three panels for `methods` (those in `groups`: method -> the rows of each of its
    runs; `others` dashed, as `panel_curves` says) to `path`; a panel no run has gets a note."""
    from matplotlib.figure import Figure
    from matplotlib.ticker import MaxNLocator

    fig = Figure(figsize=(4.4 * len(PAPER_PANELS), 3.4), dpi=_DPI, layout="constrained")
    axes = fig.subplots(1, len(PAPER_PANELS), squeeze=False).ravel()
    dashed_any = False
    for ax, (key, name, ylabel) in zip(axes, PAPER_PANELS):
        ax.set_title(name, fontsize=10)
        curves = panel_curves(groups, methods, key, smooth, others)
        if not curves:
            ax.text(0.5, 0.5, f"no run has '{key}'", ha="center", va="center", transform=ax.transAxes,
                    fontsize=9, color="0.4")
            ax.set_xticks([])
            ax.set_yticks([])
            continue
        dashed_of: dict[str, int] = {}  # method -> its dashed curves drawn so far in this panel
        for c in curves:
            b, color = c["band"], f"C{list(methods).index(c['method'])}"
            style = "-"
            if c["dashed"]:  # one method's runs apart, each its own dash pattern
                k = dashed_of[c["method"]] = dashed_of.get(c["method"], -1) + 1
                style = DASHES[k % len(DASHES)]
            ax.plot(b.iterations, b.mean, color=color, linewidth=1.0 if c["dashed"] else 1.5,
                    linestyle=style, label=c["label"])
            if not c["dashed"] and np.isfinite(b.lo).any():
                ax.fill_between(b.iterations, b.lo, b.hi, color=color, alpha=0.2, linewidth=0)
            dashed_any |= c["dashed"]
        ax.set_xlabel("iteration", fontsize=8)
        ax.set_ylabel(ylabel, fontsize=8)
        ax.xaxis.set_major_locator(MaxNLocator(integer=True))
        ax.tick_params(labelsize=7)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=6)
    note = "; dashed: runs not in the Table, one run each" if dashed_any else ""
    fig.suptitle(f"{title} (mean over seeds, 95 % t band; {smooth}-iteration moving average{note})", fontsize=10)
    return save_figure(fig, path, _DPI)
