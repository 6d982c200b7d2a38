"""Probe results of several runs side by side (SWAQ against its ablations and the baselines).

Reads each run's `analysis/probes.json` (written by `python -m swaqjax.analysis probes`) and
draws, per target, the held-out R^2 of every run at its action layer (the last layer before
the action: SWAQ's hidden2, the MLP's and DWAQ's hidden3, the Transformer's hidden1): in each
run's slot the ground truth as a filled bar and, beside it, the run's own reconstruction (where
it has one) hatched.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Sequence

import numpy as np

from swaqjax.analysis.probes import SCHEMA as PROBES_SCHEMA
from swaqjax.analysis.targets import ROBOT_TARGETS, TERRAIN_TARGETS
from swaqjax.plots import save_figure


def load_probes(run_dir: Path | str) -> dict:
    """The probes.json of a run; FileNotFoundError / ValueError saying how to make it."""
    path = Path(run_dir) / "analysis" / "probes.json"
    if not path.exists():
        raise FileNotFoundError(f"{path} does not exist: run python -m swaqjax.analysis probes --run {run_dir} first")
    report = json.loads(path.read_text())
    if report.get("schema") != PROBES_SCHEMA:
        raise ValueError(f"{path} is not a probes report of this version (schema {report.get('schema')!r}, "
                         f"expected {PROBES_SCHEMA!r}): run the probes again")
    return report


def action_layer_r2(report: dict, kind: str) -> dict[str, float]:
    """target -> R^2 at the report's action layer for `kind` (absent targets left out)."""
    got = report["results"][report["action_layer"]].get(kind, {})
    return {name: (np.nan if v["r2"] is None else float(v["r2"])) for name, v in got.items()}


def label(report: dict) -> str:
    return f"{report['method']} ({Path(report['run_dir']).name})"


def plot_compare(reports: Sequence[dict], path: Path) -> Path:
    """Grouped bars: targets on x, one bar per run (module docstring)."""
    from matplotlib.figure import Figure

    names = [t for t in ROBOT_TARGETS + TERRAIN_TARGETS if any(t in r["targets"]["robot"] + r["targets"]["terrain"]
                                                              for r in reports)]
    width = 0.8 / len(reports)
    fig = Figure(figsize=(max(7.0, 0.75 * len(names) * max(len(reports), 2) / 2 + 2), 4.2), dpi=110,
                 layout="constrained")
    ax = fig.subplots()
    for i, (report, color) in enumerate(zip(reports, _colors(len(reports)))):
        x = np.arange(len(names)) + (i - (len(reports) - 1) / 2) * width
        for kind, style in (("ground_truth", {}), ("reconstructed", {"hatch": "///", "alpha": 0.55})):
            r2 = action_layer_r2(report, kind)
            values = np.array([r2.get(n, np.nan) for n in names])
            shift = -width / 4 if kind == "ground_truth" else width / 4  # two halves of the run's slot
            ax.bar(x + shift, np.clip(values, -0.2, 1.0), width / 2, color=color, edgecolor="white", lw=0.3,
                   label=f"{label(report)}, {kind.replace('_', ' ')}" if np.isfinite(values).any() else None,
                   **style)
    ax.axhline(0.0, color="k", lw=0.6)
    ax.set_xticks(range(len(names)), [n.replace("_", "\n") for n in names], fontsize=7)
    ax.set_ylim(-0.2, 1.05)
    ax.set_ylabel("held-out R² at the action layer (clipped at −0.2)", fontsize=8)
    ax.legend(fontsize=7, ncol=2)
    ax.set_title("ridge probes of the layer before the action, per run", fontsize=10)
    return save_figure(fig, path)


def _colors(n: int) -> list:
    base = ("tab:red", "tab:blue", "tab:green", "tab:orange", "tab:purple", "tab:brown", "tab:pink", "tab:gray")
    return [base[i % len(base)] for i in range(n)]
