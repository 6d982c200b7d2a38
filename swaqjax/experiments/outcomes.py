"""The headline numbers of one run, from its metrics rows (the Table's columns, per seed).

    peak_level         max of `terrain/mean_level` from the curriculum's first low point on
                       (`metrics.peak_level`: the start levels are not counted; the paper's
                       "peak mean terrain level")
    vx_error_last100   mean of `tracking/vx_error` over the last 100 rows [m/s] (the paper's column;
                       the same numbers as swaqjax.eval's `training` summary)
    return_last100     mean of `episode/return` over the last 100 rows (iterations where no
                       episode ended are skipped): the "final return" the paper compares
    tracking_last100   mean of `reward/tracking_lin_vel` over the last 100 rows [reward / s]
    train_time_s       sum of `time/iteration_s`: the training time, compilation excluded
    iterations         rows (iterations) the run has trained

Null values are skipped; an outcome with no finite value is None.
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np

from swaqjax import metrics as M

LAST = 100  # the paper's "last 100 iter."
# the metrics keys the outcomes and the figures read (swaqjax.experiments.keep keeps at least these)
OUTCOME_KEYS = (M.ITERATION, M.TERRAIN_MEAN_LEVEL, M.TRACKING_VX_ERROR, M.EPISODE_RETURN,
                M.TRACKING_LIN_VEL_REWARD, M.ITERATION_S)


def series(rows: Sequence[dict], key: str) -> np.ndarray:
    """The values of `key` over `rows` as floats (NaN where null or missing)."""
    return np.array([float(v) if isinstance(v, (int, float)) and not isinstance(v, bool) else np.nan
                     for v in (r.get(key) for r in rows)], float)


def _mean(x: np.ndarray) -> float | None:
    x = x[np.isfinite(x)]
    return float(np.mean(x)) if x.size else None


def run_outcomes(rows: Sequence[dict], last: int = LAST) -> dict:
    """The module docstring's numbers for `rows` (sorted by iteration)."""
    secs = series(rows, M.ITERATION_S)
    return {
        "peak_level": M.peak_level(series(rows, M.TERRAIN_MEAN_LEVEL)),
        "vx_error_last100": _mean(series(rows, M.TRACKING_VX_ERROR)[-last:]),
        "return_last100": _mean(series(rows, M.EPISODE_RETURN)[-last:]),
        "tracking_last100": _mean(series(rows, M.TRACKING_LIN_VEL_REWARD)[-last:]),
        "train_time_s": float(np.sum(secs[np.isfinite(secs)])) if np.isfinite(secs).any() else None,
        "iterations": len(rows),
    }


def seconds_per_iteration(rows: Sequence[dict], last: int = LAST) -> float | None:
    """The median `time/iteration_s` of the last `last` rows (None if none is recorded)."""
    secs = series(rows, M.ITERATION_S)[-last:]
    secs = secs[np.isfinite(secs) & (secs > 0)]
    return float(np.median(secs)) if secs.size else None


def format_duration(seconds: float | None) -> str:
    """"2 h 51 min", "14 min", "38 s" (the paper's style); "-" for None."""
    if seconds is None or not math.isfinite(seconds):
        return "-"
    s = int(round(seconds))
    if s < 60:
        return f"{s} s"
    h, m = divmod(int(round(seconds / 60)), 60)
    return f"{h} h {m:02d} min" if h else f"{m} min"
