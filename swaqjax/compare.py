"""Compare training runs that differ in one setting: block means as a Markdown table, curves overlaid.

    python -m swaqjax.compare clip=docs/bench/.../metrics.jsonl.gz noclip=runs/g1_noclip/metrics.jsonl \
        --every 100 --out runs/compare_g1_reward

A run is `LABEL=PATH` (or a PATH, labelled by its folder), PATH a `metrics.jsonl`, its gzip, or a
run directory. For each run and each block of `--every` iterations the table gives the mean of
every `--keys` metric over the block's iterations (nulls left out; "-" where a block has no
value), so one table shows when each run learned what. `--out DIR` also writes `compare.md`,
`compare.json` ({label: [{"iterations": [lo, hi], key: mean, ...}]}) and `compare.png` (the
`LEARNING_PANELS` overlaid, smoothed as the training plots are).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Mapping, Sequence

from swaqjax import metrics as M
from swaqjax.plots import LEARNING_PANELS, plot_comparison

DEFAULT_KEYS = (M.EPISODE_RETURN, M.EPISODE_LENGTH, "episode/terminated_frac", M.TRACKING_VX_ERROR,
                M.TERRAIN_MEAN_LEVEL, M.ACTION_STD, M.ZERO_REWARD_FRAC, M.TRACKING_LIN_VEL_REWARD,
                "reward/tracking_ang_vel")


def metrics_path(path: Path | str) -> Path:
    """The metrics file of `path`: itself, or a run directory's metrics.jsonl (or .jsonl.gz)."""
    path = Path(path)
    if path.is_dir():
        for name in ("metrics.jsonl", "metrics.jsonl.gz"):
            if (path / name).is_file():
                return path / name
        raise FileNotFoundError(f"{path} holds no metrics.jsonl or metrics.jsonl.gz: is it a run directory?")
    if not path.is_file():
        raise FileNotFoundError(f"no metrics file at {path}")
    return path


def parse_runs(items: Sequence[str]) -> dict[str, Path]:
    """["label=path", "path", ...] -> {label: metrics file}; a bare path is labelled by its run folder."""
    runs: dict[str, Path] = {}
    for item in items:
        label, _, path = item.rpartition("=") if "=" in item else ("", "", item)
        file = metrics_path(path)
        label = label or (file.parent.name if file.name.startswith("metrics") else file.stem)
        if label in runs:
            raise ValueError(f"two runs are labelled {label!r}: name them, e.g. a={path}")
        runs[label] = file
    return runs


def block_means(rows: Sequence[Mapping], keys: Sequence[str], every: int) -> list[dict]:
    """[{"iterations": [lo, hi], key: mean over the block's finite values or None}] per block of
    `every` iterations (lo = k * every, hi = the block's last iteration present), in order."""
    if every < 1:
        raise ValueError(f"--every must be a positive number of iterations, got {every}")
    blocks: dict[int, list[Mapping]] = {}
    for r in rows:
        blocks.setdefault(int(r[M.ITERATION]) // every, []).append(r)
    out = []
    for b in sorted(blocks):
        its = [int(r[M.ITERATION]) for r in blocks[b]]
        entry: dict = {"iterations": [b * every, max(its)]}
        for k in keys:
            vals = [float(r[k]) for r in blocks[b] if isinstance(r.get(k), (int, float)) and math.isfinite(r[k])]
            entry[k] = sum(vals) / len(vals) if vals else None
        out.append(entry)
    return out


def _cell(x: float | None) -> str:
    if x is None:
        return "-"
    return f"{x:.3g}" if abs(x) < 1000 else f"{x:,.0f}"


def markdown(table: Mapping[str, Sequence[Mapping]], keys: Sequence[str]) -> str:
    """One Markdown table: a row per (block, run), a column per key."""
    lines = ["| iterations | run | " + " | ".join(f"`{k}`" for k in keys) + " |",
             "|---|---|" + "---|" * len(keys)]
    n = max((len(v) for v in table.values()), default=0)
    for i in range(n):
        for label, blocks in table.items():
            if i < len(blocks):
                lo, hi = blocks[i]["iterations"]
                lines.append(f"| {lo}–{hi} | {label} | " + " | ".join(_cell(blocks[i][k]) for k in keys) + " |")
    return "\n".join(lines)


def compare(runs: Mapping[str, Path], keys: Sequence[str] = DEFAULT_KEYS, every: int = 100,
            out: Path | None = None, smooth: int = 20, title: str = "") -> dict[str, list[dict]]:
    """Block means of each run (see `block_means`) of the `keys` some run has (the others are left
    out); with `out`, compare.md/.json/.png written there."""
    if not runs:
        raise ValueError("compare needs at least one run (LABEL=PATH)")
    rows = {label: M.read_metrics(path) for label, path in runs.items()}
    empty = [label for label, r in rows.items() if not r]
    if empty:
        raise ValueError(f"runs without metrics rows: {', '.join(empty)}")
    present = {k for rs in rows.values() for r in rs for k in r}
    keys = [k for k in keys if k in present]  # e.g. ppo/zero_reward_frac, which older runs lack: no column
    if not keys:
        raise ValueError(f"no run has any of the metrics asked for; keys present: {sorted(present)}")
    table = {label: block_means(r, keys, every) for label, r in rows.items()}
    if out is not None:
        out = Path(out)
        out.mkdir(parents=True, exist_ok=True)
        (out / "compare.md").write_text(markdown(table, keys) + "\n")
        (out / "compare.json").write_text(json.dumps({"every": every, "runs": {k: str(v) for k, v in runs.items()},
                                                      "blocks": table}, indent=1))
        plot_comparison(runs, out / "compare.png", title=title or " vs ".join(runs), smooth=smooth,
                        panels=LEARNING_PANELS)
    return table


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("runs", nargs="+", metavar="[LABEL=]PATH", help="metrics.jsonl(.gz) files or run directories")
    p.add_argument("--every", type=int, default=100, help="iterations per block (default 100)")
    p.add_argument("--keys", nargs="+", default=list(DEFAULT_KEYS), help="metrics to tabulate")
    p.add_argument("--out", type=Path, help="write compare.md, compare.json and compare.png here")
    p.add_argument("--smooth", type=int, default=20, help="moving-average window of the curves (iterations)")
    p.add_argument("--title", default="", help="the figure's title (default: the labels)")
    a = p.parse_args(argv)
    try:
        runs = parse_runs(a.runs)
        table = compare(runs, a.keys, a.every, a.out, a.smooth, a.title)
    except (ValueError, FileNotFoundError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    keys = [k for k in a.keys if k in next(iter(table.values()))[0]]
    dropped = [k for k in a.keys if k not in keys]
    if dropped:
        print(f"note: no run has {', '.join(dropped)}", file=sys.stderr)
    print(markdown(table, keys))
    if a.out:
        print(f"\nwrote {a.out}/compare.md, compare.json, compare.png")
    return 0


if __name__ == "__main__":
    sys.exit(main())
