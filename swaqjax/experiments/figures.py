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


def plot_methods(groups: Mapping[str, Sequence[Sequence[dict]]], methods: Sequence[str], path: Path, title: str,
                 smooth: int = SMOOTH) -> Path:
    """Write the three panels for `methods` (those in `groups`: method -> the rows of each of its
    runs) to `path`; a method without runs is left out, a panel no run has gets a note."""
    from matplotlib.figure import Figure
    from matplotlib.ticker import MaxNLocator

    fig = Figure(figsize=(4.4 * len(PAPER_PANELS), 3.4), dpi=_DPI, layout="constrained")
    axes = fig.subplots(1, len(PAPER_PANELS), squeeze=False).ravel()
    shown = [m for m in methods if groups.get(m)]
    for ax, (key, name, ylabel) in zip(axes, PAPER_PANELS):
        ax.set_title(name, fontsize=10)
        drawn = False
        for i, method in enumerate(shown):
            b = method_band(groups[method], key, smooth)
            if not np.isfinite(b.mean).any():
                continue
            color = f"C{list(methods).index(method)}"
            n = len(groups[method])
            ax.plot(b.iterations, b.mean, color=color, linewidth=1.5, label=f"{P.label(method)} (n={n})")
            if np.isfinite(b.lo).any():
                ax.fill_between(b.iterations, b.lo, b.hi, color=color, alpha=0.2, linewidth=0)
            drawn = True
        if not drawn:
            ax.text(0.5, 0.5, f"no run has '{key}'", ha="center", va="center", transform=ax.transAxes,
                    fontsize=9, color="0.4")
            ax.set_xticks([])
            ax.set_yticks([])
            continue
        ax.set_xlabel("iteration", fontsize=8)
        ax.set_ylabel(ylabel, fontsize=8)
        ax.xaxis.set_major_locator(MaxNLocator(integer=True))
        ax.tick_params(labelsize=7)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=6)
    fig.suptitle(f"{title} (mean over seeds, 95 % t band; {smooth}-iteration moving average)", fontsize=10)
    return save_figure(fig, path, _DPI)
