"""Per-iteration training metrics: device chunks -> JSON lines on disk, and a terminal progress line.

The trainer runs `chunk` iterations per jitted `lax.scan`; the scan's per-iteration scalar
metrics come back as arrays with a leading dimension K. `chunk_to_rows` turns them into K
JSON-ready dicts and `MetricsWriter` appends them, one JSON object per line, to
`runs/<name>/metrics.jsonl`:

    {"iteration": 120, "episode/return": 12.5, "terrain/mean_level": 3.2, ...}

Iterations are numbered from 0 and a row is written after its iteration completes. Non-finite
values (NaN, +-inf) are written as JSON `null` (strict JSON has no NaN) and read back as `None`;
a float32 value as the shortest decimal that reads back as the same float32 (`shortest_float`).

Metric keys (what the trainer emits; plots use them):

    iteration, episode/return, episode/length, terrain/mean_level, terrain/max_level,
    terrain/level_<type> (the mean level on each terrain type's columns, e.g. terrain/level_stairs_up),
    tracking/vx_error, physics/failed (share of env-steps whose physics step failed),
    physics/contacts, physics/contacts_max (the mean and the largest number of contacts active at
    once, MJX-JAX), physics/contacts_capped (share of env-steps whose contacts filled every slot
    env.physics.max_contacts keeps: the shallowest may have been dropped),
    reward/<term> (e.g. reward/tracking_lin_vel), loss/total, loss/policy, loss/value, loss/entropy,
    loss/recon, recon/velocity, recon/observation, recon/height_scan, ppo/kl, ppo/learning_rate,
    ppo/zero_reward_frac, policy/action_std (the mean over joints), policy/action_std/<joint> (each
    joint's, e.g. policy/action_std/left_ankle_roll_joint), policy/mean_beyond_clip (the largest
    share, over joints, of the rollout's steps whose mean action lies beyond the env's clip),
    time/transitions_per_s,
    time/iteration_s
"""

from __future__ import annotations

import gzip
import json
import math
import os
import sys
import time
from pathlib import Path
from typing import Any, Iterable, Mapping, Sequence, TextIO

import numpy as np

ITERATION = "iteration"
EPISODE_RETURN = "episode/return"
EPISODE_LENGTH = "episode/length"
TERRAIN_MEAN_LEVEL = "terrain/mean_level"
TERRAIN_MAX_LEVEL = "terrain/max_level"
TERRAIN_LEVEL_PREFIX = "terrain/level_"  # + a terrain type: the mean level of the envs on that type's columns
TRACKING_VX_ERROR = "tracking/vx_error"
PHYSICS_FAILED = "physics/failed"
PHYSICS_CONTACTS = "physics/contacts"  # the mean over env-steps of the most contacts active in a substep
PHYSICS_CONTACTS_MAX = "physics/contacts_max"  # the most active at once in any env-step of the iteration
PHYSICS_CONTACTS_CAPPED = "physics/contacts_capped"  # share of env-steps that filled env.physics.max_contacts
MAX_SUFFIX = "@max"  # a rollout's per-step reduction of an env metric by max over envs, beside its sum
MAXED_ENV_METRICS = (PHYSICS_CONTACTS,)  # the env metrics whose maximum is reduced too
REWARD_PREFIX = "reward/"
TRACKING_LIN_VEL_REWARD = "reward/tracking_lin_vel"
LOSS_TOTAL = "loss/total"
LOSS_POLICY = "loss/policy"
LOSS_VALUE = "loss/value"
LOSS_ENTROPY = "loss/entropy"
LOSS_RECON = "loss/recon"
RECON_VELOCITY = "recon/velocity"
RECON_OBSERVATION = "recon/observation"
RECON_HEIGHT_SCAN = "recon/height_scan"
PPO_KL = "ppo/kl"
PPO_LEARNING_RATE = "ppo/learning_rate"
ZERO_REWARD_FRAC = "ppo/zero_reward_frac"
ACTION_STD = "policy/action_std"
ACTION_STD_PREFIX = "policy/action_std/"  # + a joint name: that joint's action std
MEAN_BEYOND_CLIP = "policy/mean_beyond_clip"  # the worst joint's share of steps with |mean action| > the clip
TRANSITIONS_PER_S = "time/transitions_per_s"
ITERATION_S = "time/iteration_s"
FLOAT32_MAX = float(np.finfo(np.float32).max)
PEAK_START_WINDOW = 10  # iterations: the moving average whose first rise ends the curriculum's start


def peak_level(levels: Iterable[float | None]) -> float | None:
    """The peak mean terrain level a run earned: the maximum of `levels` (`terrain/mean_level`, one
    per iteration in order; None / NaN skipped) from the curriculum's first low point on.

    Episodes start at random levels in [0, env.terrain.max_init_level] (a mean of 2 at the default
    4), and the mean level first falls while the untrained policy is demoted: the plain maximum
    counts that start (a G1 Transformer at 500 iterations "peaked" at 2.02 while it had climbed
    back to 1.04; a run that never learns would peak at 2). The low point is where the
    PEAK_START_WINDOW-iteration moving average first rises (a run whose curve rises from its
    first row, a fork, keeps every row); a curve that never rises gives its last value. None if
    no value is finite.
    """
    x = np.array([float(v) for v in levels if v is not None], float)
    x = x[np.isfinite(x)]
    if not x.size:
        return None
    w = min(PEAK_START_WINDOW, x.size)
    smooth = np.convolve(x, np.ones(w) / w, mode="valid")  # smooth[i]: the mean of x[i : i + w]
    rises = np.flatnonzero(np.diff(smooth) > 0)
    start = int(rises[0]) if rises.size else x.size - 1
    return float(np.max(x[start:]))


def _flatten(metrics: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in metrics.items():
        key = f"{prefix}/{k}" if prefix else str(k)
        if isinstance(v, Mapping):
            out.update(_flatten(v, key))
        else:
            out[key] = v
    return out


def shortest_float(x: float) -> float:
    """`x`, or, where `x` is exactly a float32 (every metric computed on the device is), the
    shortest decimal that reads back as that same float32.

    A float32 printed as a double carries ~9 digits of noise: 0.009379204362630844 is the float32
    0.009379204, and is written so (a metrics file 43 % smaller gzipped; lossless for the float32 it
    was). A value that is not a float32 (host timings, float64 arithmetic) is returned unchanged.
    """
    if not math.isfinite(x) or abs(x) > FLOAT32_MAX:
        return x
    f = np.float32(x)
    if float(f) != x:
        return x
    return float(str(f))  # numpy prints a float32 as the shortest decimal that round-trips


def _json_scalar(x: Any) -> float | int | bool | None:
    """A Python scalar for JSON: ints/bools kept, floats as float (`shortest_float`), non-finite -> None."""
    if x is None:
        return None
    if isinstance(x, (bool, np.bool_)):
        return bool(x)
    if isinstance(x, (int, np.integer)):
        return int(x)
    x = float(x)
    return shortest_float(x) if math.isfinite(x) else None


def chunk_to_rows(metrics: Mapping[str, Any], first_iteration: int) -> list[dict]:
    """K rows `{"iteration": first_iteration + i, key: value, ...}` from arrays of leading dim K.

    `metrics` maps key -> array of shape (K,) (device arrays as `lax.scan` stacks them; one
    `jax.device_get` for all). Nested dicts are flattened with "/" ("reward": {"x": ..} ->
    "reward/x"). Float values become Python floats, integer/bool ones int/bool; NaN and +-inf
    become None (JSON null). A key named "iteration" in `metrics` is ignored.
    ValueError if a value is not 1-D or the leading dims differ.
    """
    import jax

    flat = {k: v for k, v in _flatten(metrics).items() if k != ITERATION}
    host = jax.device_get(flat)
    arrays = {k: np.asarray(v) for k, v in host.items()}
    k_len = None
    for key, a in arrays.items():
        if a.ndim != 1:
            raise ValueError(f"metric {key!r} has shape {a.shape}: expected (K,), one scalar per iteration")
        if k_len is None:
            k_len = a.shape[0]
        elif a.shape[0] != k_len:
            raise ValueError(f"metric {key!r} has {a.shape[0]} iterations, others have {k_len}")
    if k_len is None:
        return []
    lists = {key: a.tolist() for key, a in arrays.items()}
    first = int(first_iteration)
    return [
        {ITERATION: first + i, **{key: _json_scalar(vals[i]) for key, vals in lists.items()}}
        for i in range(k_len)
    ]


def row_json(row: Mapping[str, Any]) -> str:
    """One metrics row as its JSON line (no newline): scalars as `_json_scalar` writes them, so a
    row read back from any metrics file and written again comes out the same."""
    return json.dumps(_clean_row(row), allow_nan=False)


def _clean_row(row: Mapping[str, Any]) -> dict:
    if ITERATION not in row:
        raise ValueError(f"metrics row without an {ITERATION!r} key: {dict(row)!r}")
    out = {}
    for k, v in row.items():
        if isinstance(v, str) or v is None:
            out[k] = v
        else:
            out[k] = _json_scalar(np.asarray(v).item())
    return out


def _read_lines(path: Path) -> list[dict]:
    if path.suffix == ".gz":  # a kept or committed run's metrics.jsonl.gz
        with gzip.open(path, "rt") as f:
            text = f.read()
    else:
        text = path.read_text()
    lines = text.split("\n")
    rows = []
    for n, line in enumerate(lines, 1):
        if not line.strip():
            continue
        try:
            row = json.loads(line)
        except json.JSONDecodeError:
            if n == len(lines) or (n == len(lines) - 1 and not lines[-1]):
                break  # a torn last line from a crash mid-write: dropped
            raise ValueError(f"{path}:{n} is not a JSON object; fix or delete that line") from None
        if not isinstance(row, dict) or ITERATION not in row:
            raise ValueError(f"{path}:{n} is not a metrics row (no {ITERATION!r} key)")
        rows.append(row)
    return rows


def read_metrics(path: Path) -> list[dict]:
    """All rows of a metrics JSON-lines file (or its gzip, `*.gz`), in file order (null values read as None).

    A torn (unparsable) last line, as a crash mid-write leaves, is skipped.
    FileNotFoundError if there is no such file; ValueError for a bad line elsewhere.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"no metrics file at {path}: train first (it is written as iterations complete)")
    return _read_lines(path)


def keep_rows_before(path: Path, iteration: int) -> None:
    """Rewrite the metrics file `path` (created if missing) with only its rows of `iteration` <
    `iteration` (a torn last line dropped): what a resume from that checkpoint keeps."""
    path = Path(path)
    keep = [r for r in _read_lines(path) if r[ITERATION] < int(iteration)] if path.is_file() else []
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "w") as f:
        for r in keep:
            f.write(row_json(r) + "\n")
    os.replace(tmp, path)


class MetricsWriter:
    """Append metrics rows to a JSON-lines file, flushing after every `write`.

    `resume_from=k` first rewrites the file keeping only rows with `iteration < k`
    (`keep_rows_before`), so a run resumed from the checkpoint of iteration k writes exactly what an
    uninterrupted run would. Pass `resume_from=0` for a fresh run (empties the file);
    `resume_from=None` appends to whatever is there.
    """

    def __init__(self, path: Path, resume_from: int | None = None):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        if resume_from is not None:
            keep_rows_before(self.path, resume_from)
        elif self.path.is_file() and self.path.stat().st_size:
            with open(self.path, "rb") as f:  # make sure appended rows start on a new line
                f.seek(-1, os.SEEK_END)
                torn = f.read(1) != b"\n"
            if torn:
                with open(self.path, "a") as f:
                    f.write("\n")
        self._file: TextIO | None = open(self.path, "a")

    def write(self, rows: Iterable[Mapping[str, Any]]) -> None:
        """Append `rows` (dicts with an "iteration" key; non-finite floats -> null) and flush."""
        if self._file is None:
            raise ValueError(f"MetricsWriter({self.path}) is closed")
        text = "".join(row_json(r) + "\n" for r in rows)
        self._file.write(text)
        self._file.flush()

    def close(self) -> None:
        if self._file is not None:
            self._file.close()
            self._file = None

    def __enter__(self) -> "MetricsWriter":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def format_hms(seconds: float) -> str:
    """`h:mm:ss` of a duration in seconds ("-:--:--" if unknown)."""
    if seconds is None or not math.isfinite(seconds) or seconds < 0:
        return "-:--:--"
    s = int(round(seconds))
    return f"{s // 3600}:{s % 3600 // 60:02d}:{s % 60:02d}"


def _si(x: float) -> str:
    for div, unit in ((1e9, "G"), (1e6, "M"), (1e3, "k")):
        if abs(x) >= div:
            return f"{x / div:.2f}{unit}"
    return f"{x:.0f}"


def _summarise(rows_or_summary: Mapping[str, Any] | Sequence[Mapping[str, Any]]) -> dict[str, float]:
    rows = [rows_or_summary] if isinstance(rows_or_summary, Mapping) else list(rows_or_summary)
    out: dict[str, float] = {}
    keys = {k for r in rows for k in r}
    for k in keys:
        vals = []
        for r in rows:
            v = r.get(k)
            if isinstance(v, (int, float, np.number)) and not isinstance(v, bool) and math.isfinite(float(v)):
                vals.append(float(v))
        if vals:
            out[k] = sum(vals) / len(vals)
    return out


class Progress:
    """One-line terminal progress: iteration/total, mean return, terrain level, transitions/s, times.

    `update(iteration, rows_or_summary, seconds)`: `iteration` is the last completed iteration
    (0-based, as in the rows), so `iteration + 1` of `total` are done; `rows_or_summary` is one
    dict or a list of rows (values averaged over the rows); `seconds` is how long the iterations
    of this update took to run, compilation excluded. The ETA is the iterations left times the
    mean measured seconds per iteration so far, so it is there from the first update on (one
    iteration on a CPU). Without `seconds` the rate is the wall clock since the first update
    (the first one includes compilation), and before that since the Progress was created.
    Iterations done before `start` (when resuming) do not count. On a TTY the line is redrawn
    in place with a carriage return; otherwise every call prints a new line. With `per_run` (the
    rows of each of several runs trained together, e.g. seeds) the return and level are given
    per run, slash-separated in that order, and the rate is their sum.
    """

    def __init__(self, total: int, start: int = 0, stream: TextIO | None = None):
        self.total = int(total)
        self.start = int(start)
        self.stream = sys.stderr if stream is None else stream
        self._t0 = time.monotonic()
        self._first: tuple[float, int] | None = None  # (time, iterations done) at the first line
        self._last_done = self.start
        self._timed: tuple[float, int] = (0.0, 0)  # measured (seconds, iterations) so far
        self._width = 0
        try:
            self._tty = bool(self.stream.isatty())
        except (AttributeError, ValueError):
            self._tty = False

    def seconds_per_iteration(self) -> float:
        """The mean measured seconds per iteration (NaN before any update with `seconds`)."""
        secs, n = self._timed
        return secs / n if n else float("nan")

    def eta(self, done: int) -> float:
        """Seconds left for `total - done` iterations at the measured rate (NaN if unknown)."""
        return max(self.total - done, 0) * self.seconds_per_iteration()

    def line(self, iteration: int, rows_or_summary: Any, seconds: float | None = None,
             per_run: Sequence[Any] | None = None) -> str:
        s = _summarise(rows_or_summary)
        done = int(iteration) + 1
        now = time.monotonic()
        elapsed = now - self._t0
        if seconds is not None and done > self._last_done:
            secs, n = self._timed
            self._timed = (secs + float(seconds), n + done - self._last_done)
        if self._first is None:
            self._first = (now, done)
        self._last_done = done
        if self._timed[1]:
            eta = self.eta(done)
        else:  # wall clock: the rate since the first line (compilation excluded) once there is one
            t_ref, n_ref = self._first if done > self._first[1] else (self._t0, self.start)
            rate = (done - n_ref) / (now - t_ref) if now > t_ref and done > n_ref else float("nan")
            eta = (self.total - done) / rate if math.isfinite(rate) and rate > 0 else float("nan")
        w = len(str(self.total))
        parts = [f"it {done:>{w}d}/{self.total} ({100.0 * done / max(self.total, 1):5.1f}%)"]
        if per_run is None:
            parts.append(f"return {s[EPISODE_RETURN]:8.2f}" if EPISODE_RETURN in s else "return       -")
            parts.append(f"level {s[TERRAIN_MEAN_LEVEL]:5.2f}" if TERRAIN_MEAN_LEVEL in s else "level     -")
        else:
            runs = [_summarise(r) for r in per_run]
            for name, key in (("return", EPISODE_RETURN), ("level", TERRAIN_MEAN_LEVEL)):
                parts.append(f"{name} " + "/".join(f"{r[key]:.2f}" if key in r else "-" for r in runs))
            rates = [r[TRANSITIONS_PER_S] for r in runs if TRANSITIONS_PER_S in r]
            s = dict(s, **({TRANSITIONS_PER_S: sum(rates)} if rates else {}))
        if TRANSITIONS_PER_S in s:
            parts.append(f"{_si(s[TRANSITIONS_PER_S])} trans/s")
        parts.append(f"elapsed {format_hms(elapsed)}")
        parts.append(f"ETA {format_hms(eta if done < self.total else 0.0)}")
        return " | ".join(parts)

    def update(self, iteration: int, rows_or_summary: Any, seconds: float | None = None,
               per_run: Sequence[Any] | None = None) -> None:
        text = self.line(iteration, rows_or_summary, seconds, per_run)
        if self._tty:
            pad = max(self._width - len(text), 0)
            self.stream.write("\r" + text + " " * pad)
            self._width = len(text)
        else:
            self.stream.write(text + "\n")
        self.stream.flush()

    def close(self) -> None:
        """End the in-place line (TTY) with a newline."""
        if self._tty and self._width:
            self.stream.write("\n")
            self.stream.flush()
            self._width = 0


class TensorBoardWriter:
    """The metrics rows as TensorBoard scalars (one tag per key, step = iteration) in `log_dir`.

    Written with tensorboardX (a dependency of brax, so installed with swaqjax); without it,
    `TensorBoardWriter.create` returns None and says why. `purge_step=k` (a resumed run) marks
    the events of iterations >= k from an earlier session as discarded, as the metrics file
    drops its rows, so TensorBoard shows one history. Events are flushed after every `write`,
    so `tensorboard --logdir runs` shows a run while it trains. Non-numeric and null values
    are skipped.
    """

    def __init__(self, writer: Any):
        self._writer = writer

    @classmethod
    def create(cls, log_dir: Path, purge_step: int | None = None,
               log: Any = None) -> "TensorBoardWriter | None":
        try:
            from tensorboardX import SummaryWriter
        except ImportError as e:
            if log is not None:
                log(f"note: no TensorBoard events ({e}); pip install tensorboardX to get them")
            return None
        # the file name has the time in whole seconds: a suffix keeps two sessions of one run apart
        suffix = f".{os.getpid()}.{purge_step or 0}"
        return cls(SummaryWriter(logdir=str(log_dir), purge_step=purge_step or None, flush_secs=10,
                                 filename_suffix=suffix))

    def write(self, rows: Iterable[Mapping[str, Any]]) -> None:
        for row in rows:
            step = int(row[ITERATION])
            for key, value in row.items():
                if key == ITERATION or isinstance(value, (str, bool)) or value is None:
                    continue
                value = float(value)
                if math.isfinite(value):
                    self._writer.add_scalar(key, value, global_step=step)
        self._writer.flush()

    def close(self) -> None:
        if self._writer is not None:
            self._writer.close()
            self._writer = None
