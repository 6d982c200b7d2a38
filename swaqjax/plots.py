"""Training-curve figures from a `metrics.jsonl` (see `swaqjax.metrics` for the keys).

Figures are drawn with matplotlib's object API on an Agg canvas (no pyplot, no display, no
global backend change). Each curve is the raw per-iteration value drawn faint, with a centred
moving average (`smooth` iterations, NaN-aware, shrinking at the ends) on top.

    plot_training_curves(Path("runs/go1/metrics.jsonl"), Path("runs/go1/plots"))
    plot_comparison({"swaq": "runs/a/metrics.jsonl", "mlp": "runs/b/metrics.jsonl"}, "cmp.png")
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

from swaqjax import metrics as M

# The paper's three panels: (key, title, y label). `reward/<term>` is a rate: weight x mean term
# value per second of simulated time (see swaqjax.metrics); a return is a sum of step rewards.
PAPER_PANELS = (
    (M.EPISODE_RETURN, "Mean episode return", "return (sum of step rewards)"),
    (M.TERRAIN_MEAN_LEVEL, "Mean terrain level", "level"),
    (M.TRACKING_LIN_VEL_REWARD, "Linear-velocity tracking reward", "reward / s of sim time"),
)
REWARD_UNIT = "reward / s"
# what a one-change comparison of runs looks at (`swaqjax.compare`): did it learn to stay up, to
# track, to climb, and is the exploration noise under control
LEARNING_PANELS = (
    (M.EPISODE_LENGTH, "Episode length", "control steps"),
    ("episode/terminated_frac", "Episodes ending in a fall", "share"),
    (M.TRACKING_VX_ERROR, "Forward-velocity error", "m/s"),
    (M.TERRAIN_MEAN_LEVEL, "Mean terrain level", "level"),
    (M.ACTION_STD, "Action std (mean over joints)", "std"),
    (M.TRACKING_LIN_VEL_REWARD, "Linear-velocity tracking reward", "reward / s of sim time"),
)

# what a key whose values are all null means (instead of "no such key")
EMPTY_MEANING = {
    M.EPISODE_RETURN: "no episode has ended yet\n(episode/return is the mean over the episodes\nthat end in an iteration)",
    M.EPISODE_LENGTH: "no episode has ended yet",
}

# losses.png: (title, keys overlaid, log-y)
LOSS_PANELS = (
    ("Total loss", (M.LOSS_TOTAL,), False),
    ("Policy loss", (M.LOSS_POLICY,), False),
    ("Value loss", (M.LOSS_VALUE,), False),
    ("Entropy", (M.LOSS_ENTROPY,), False),
    ("Reconstruction loss", (M.LOSS_RECON, M.RECON_VELOCITY, M.RECON_OBSERVATION, M.RECON_HEIGHT_SCAN), False),
    ("Approx. KL", (M.PPO_KL,), True),
    ("Learning rate", (M.PPO_LEARNING_RATE,), True),
    ("Transitions / s", (M.TRANSITIONS_PER_S,), False),
    ("Action std (mean over joints, and each joint's)", (M.ACTION_STD,), False),
    ("Step rewards clipped to 0", (M.ZERO_REWARD_FRAC,), False),
)

_DPI = 110


def smooth_curve(y: np.ndarray, window: int) -> np.ndarray:
    """Centred moving average of `y` over `window` samples, ignoring NaNs (NaN where none).

    Near the ends the window shrinks symmetrically (half-width min(window // 2, i, n - 1 - i)),
    so a trend is not biased at the edges and the first/last points are the raw values.
    """
    y = np.asarray(y, dtype=float)
    n, half = y.size, int(window) // 2
    if half < 1 or n == 0:
        return y.copy()
    valid = np.isfinite(y)
    csum = np.concatenate([[0.0], np.cumsum(np.where(valid, y, 0.0))])
    ccnt = np.concatenate([[0], np.cumsum(valid)])
    i = np.arange(n)
    h = np.minimum(half, np.minimum(i, n - 1 - i))
    lo, hi = i - h, i + h + 1
    total, count = csum[hi] - csum[lo], ccnt[hi] - ccnt[lo]
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(count > 0, total / np.maximum(count, 1), np.nan)


def _absent(key: str, keys: set[str]) -> str:
    """The note of a panel without data: the key is missing, or present with only null values."""
    if key in keys:
        return EMPTY_MEANING.get(key, f"'{key}' has no finite value yet")
    return f"no '{key}' in metrics"


def _load(metrics_path: Path) -> tuple[np.ndarray, dict[str, np.ndarray], set[str]]:
    """(iterations, key -> values with at least one finite one, every key in the file)."""
    metrics_path = Path(metrics_path)
    rows = M.read_metrics(metrics_path)
    if not rows:
        raise ValueError(f"metrics file {metrics_path} has no rows: nothing to plot (train for an iteration first)")
    rows = sorted(rows, key=lambda r: r[M.ITERATION])
    it = np.array([r[M.ITERATION] for r in rows], dtype=float)
    keys = sorted({k for r in rows for k in r if k != M.ITERATION})
    series = {}
    for k in keys:
        vals = [r.get(k) for r in rows]
        arr = np.array([float(v) if isinstance(v, (int, float)) and v is not None else np.nan for v in vals])
        if np.isfinite(arr).any():
            series[k] = arr
    return it, series, set(keys)


def _figure(nrows: int, ncols: int, panel_w: float, panel_h: float):
    from matplotlib.figure import Figure

    fig = Figure(figsize=(panel_w * ncols, panel_h * nrows), dpi=_DPI, layout="constrained")
    axes = fig.subplots(nrows, ncols, squeeze=False).ravel()
    return fig, axes


def _curve(ax, x: np.ndarray, y: np.ndarray, window: int, color=None, label: str | None = None) -> None:
    (raw,) = ax.plot(x, y, color=color, alpha=0.25, linewidth=0.8)
    ax.plot(x, smooth_curve(y, window), color=raw.get_color(), linewidth=1.6, label=label)


def _with_parts(ax, it: np.ndarray, series: dict[str, np.ndarray], key: str, prefix: str, smooth: int) -> bool:
    """Draw the mean `key` in black over its parts `prefix<part>` (each terrain type's level, each
    joint's std), smoothed, with a legend; False (nothing drawn) where the metrics have no parts."""
    parts = sorted(k for k in series if k.startswith(prefix))
    if key not in series or not parts:
        return False
    from matplotlib import colormaps

    colors = colormaps["tab20"].colors[: len(parts)] if len(parts) > 10 else [None] * len(parts)
    for k, c in zip(parts, colors):
        ax.plot(it, smooth_curve(series[k], smooth), linewidth=1.0, color=c, label=k[len(prefix):].removesuffix("_joint"))
    _curve(ax, it, series[key], smooth, color="k", label="mean")
    ax.legend(fontsize=5 if len(parts) > 6 else 6, ncol=2 if len(parts) > 6 else 1)
    return True


def _note(ax, title: str, text: str) -> None:
    ax.set_title(title, fontsize=10)
    ax.text(0.5, 0.5, text, ha="center", va="center", transform=ax.transAxes, fontsize=9, color="0.4", wrap=True)
    ax.set_xticks([])
    ax.set_yticks([])


def _style(ax, title: str, ylabel: str | None = None, log: bool = False) -> None:
    from matplotlib.ticker import MaxNLocator

    ax.set_title(title, fontsize=10)
    ax.set_xlabel("iteration", fontsize=8)
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))  # iterations are whole numbers
    if ylabel:
        ax.set_ylabel(ylabel, fontsize=8)
    if log:
        ax.set_yscale("log")
    ax.tick_params(which="both", labelsize=7)
    ax.grid(True, alpha=0.3)


def save_figure(fig, path: Path | str, dpi: float | None = None) -> Path:
    """Write `fig` to `path` (its folder made). A PNG is stored with a 256-colour palette: the
    figures are lines, text and colour maps, which look the same in it, at a third of the bytes
    (figures are committed as evidence, and the repository travels to the GPU machine whole)."""
    import io

    from PIL import Image

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    if path.suffix.lower() != ".png":
        fig.savefig(path, dpi=dpi)
        return path
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    rgb = Image.open(buf).convert("RGB")
    rgb.quantize(colors=256, method=Image.Quantize.MEDIANCUT, dither=Image.Dither.NONE).save(path, optimize=True)
    return path


def training_figures(metrics_path: Path, title: str = "", smooth: int = 20) -> dict:
    """The figures of `plot_training_curves`, by file name ("curves.png": Figure, ...).

    curves.png: the paper's panels (mean episode return, mean terrain level, `reward/tracking_lin_vel`)
    against iteration; the level panel also draws each terrain type's mean level
    (`terrain/level_<type>`, smoothed) where the metrics have them. losses.png: total/policy/value/entropy/reconstruction losses, KL, learning
    rate, throughput, action std and the share of step rewards clipped to 0. rewards.png: every
    `reward/*` term in a grid (reward-table order, then others). `smooth` is the moving-average
    window in iterations. A metric absent from the file, or one with only null values (e.g.
    `episode/return` before any episode has ended), leaves its panel with a note saying which.
    Iteration ticks are whole numbers. ValueError if the file has no rows; FileNotFoundError if
    it does not exist.
    """
    it, series, keys = _load(metrics_path)
    suffix = f" - {title}" if title else ""
    figures = {}

    fig, axes = _figure(1, len(PAPER_PANELS), 4.2, 3.2)
    for ax, (key, name, ylabel) in zip(axes, PAPER_PANELS):
        if key == M.TERRAIN_MEAN_LEVEL and _with_parts(ax, it, series, key, M.TERRAIN_LEVEL_PREFIX, smooth):
            _style(ax, name, ylabel)  # the mean, and each terrain type's
        elif key in series:
            _curve(ax, it, series[key], smooth)
            _style(ax, name, ylabel)
        else:
            _note(ax, name, _absent(key, keys))
    fig.suptitle(f"Training curves{suffix}")
    figures["curves.png"] = fig

    fig, axes = _figure(2, math.ceil(len(LOSS_PANELS) / 2), 3.4, 2.7)
    for ax, (name, panel_keys, log) in zip(axes, LOSS_PANELS):
        present = [k for k in panel_keys if k in series]
        if not present:
            _note(ax, name, "\n".join(_absent(k, keys) for k in panel_keys))
            continue
        if present == [M.ACTION_STD] and _with_parts(ax, it, series, M.ACTION_STD, M.ACTION_STD_PREFIX, smooth):
            _style(ax, name)  # the mean, and each joint's
            continue
        for k in present:
            y = series[k]
            if log and not (y[np.isfinite(y)] > 0).all():
                log = False
            _curve(ax, it, y, smooth, label=k if len(present) > 1 else None)
        _style(ax, name, log=log)
        if len(present) > 1:
            ax.legend(fontsize=6)
    fig.suptitle(f"Losses and optimiser{suffix}")
    figures["losses.png"] = fig

    from swaqjax.settings import ALL_REWARD_TERMS, EXTRA_REWARD_TERMS

    order = {f"{M.REWARD_PREFIX}{t}": n for n, t in enumerate(ALL_REWARD_TERMS)}  # the paper's table order, then the extras
    unused = {k for k in (f"{M.REWARD_PREFIX}{t}" for t in EXTRA_REWARD_TERMS)  # an extra term at weight 0: no panel
              if k in series and not np.any(series[k][np.isfinite(series[k])])}
    terms = sorted((k for k in series if k.startswith(M.REWARD_PREFIX) and k not in unused),
                   key=lambda k: (order.get(k, len(order)), k))
    ncols = min(5, max(len(terms), 1))
    nrows = max(math.ceil(len(terms) / ncols), 1)
    fig, axes = _figure(nrows, ncols, 2.9, 2.2)
    if not terms:
        _note(axes[0], "Reward terms", f"no '{M.REWARD_PREFIX}*' keys in metrics")
    for ax, k in zip(axes, terms):
        _curve(ax, it, series[k], smooth)
        _style(ax, k[len(M.REWARD_PREFIX):], REWARD_UNIT)
    for ax in axes[len(terms) if terms else 1:]:
        ax.set_axis_off()
    fig.suptitle(f"Reward terms (weight x term, per second of simulated time){suffix}")
    figures["rewards.png"] = fig
    return figures


def plot_training_curves(metrics_path: Path, out_dir: Path, title: str = "", smooth: int = 20) -> list[Path]:
    """Write `curves.png`, `losses.png`, `rewards.png` (`training_figures`) into `out_dir`; return
    their paths."""
    return [save_figure(fig, Path(out_dir) / name, _DPI) for name, fig in training_figures(metrics_path, title, smooth).items()]


def plot_comparison(
    runs: Mapping[str, Path | str], out_path: Path, title: str = "", smooth: int = 20,
    panels: Sequence[tuple[str, str, str]] = PAPER_PANELS,
) -> Path:
    """Overlay several runs (label -> metrics.jsonl) on `panels` ((key, title, y label) each: the
    paper's three by default, `LEARNING_PANELS` for a one-change comparison); write `out_path`.

    A run lacking a metric is left out of that panel (a panel no run has gets a note). ValueError
    if `runs` is empty or any run's file has no rows.
    """
    if not runs:
        raise ValueError("plot_comparison needs at least one run (label -> metrics.jsonl)")
    data = {label: _load(Path(p)) for label, p in runs.items()}
    ncols = min(len(panels), 3)
    fig, axes = _figure(math.ceil(len(panels) / ncols), ncols, 4.2, 3.2)
    colors = [f"C{i}" for i in range(len(data))]
    for ax in axes[len(panels):]:
        ax.set_visible(False)
    for ax, (key, name, ylabel) in zip(axes, panels):
        drawn = False
        for color, (label, (it, series, _)) in zip(colors, data.items()):
            if key in series:
                _curve(ax, it, series[key], smooth, color=color, label=label)
                drawn = True
        if drawn:
            _style(ax, name, ylabel)
            ax.legend(fontsize=7)
        else:
            _note(ax, name, f"no run has '{key}'")
    fig.suptitle(title or "Comparison")
    return save_figure(fig, out_path, _DPI)


def _main(argv: Sequence[str] | None = None) -> None:
    import argparse

    p = argparse.ArgumentParser(description="Plot training curves from metrics.jsonl files.")
    p.add_argument("metrics", nargs="+", help="metrics.jsonl (one: curves; several as label=path: comparison)")
    p.add_argument("--out", required=True, help="output dir (one run) or PNG path (comparison)")
    p.add_argument("--smooth", type=int, default=20)
    p.add_argument("--title", default="")
    a = p.parse_args(argv)
    if len(a.metrics) == 1 and "=" not in a.metrics[0]:
        for path in plot_training_curves(Path(a.metrics[0]), Path(a.out), a.title, a.smooth):
            print(path)
    else:
        runs = dict(m.split("=", 1) if "=" in m else (Path(m).parent.name, m) for m in a.metrics)
        print(plot_comparison(runs, Path(a.out), a.title, a.smooth))


if __name__ == "__main__":
    _main()
