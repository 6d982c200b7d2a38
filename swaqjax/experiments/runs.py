"""The runs of an experiment grid on disk: names, status, training sessions, and reading them back.

Two places hold runs:

    runs/<robot>_<method>_s<seed>[_<tag>]/        a training run (swaqjax.train's layout) plus
        sessions.jsonl                            one line per event of a grid training session
    results/<robot>/<same name>/                  a kept run (swaqjax.experiments.keep): a policy
                                                  folder (config.json, params.npz, policy.onnx,
                                                  policy.json), metrics.jsonl.gz, sessions.jsonl,
                                                  eval.json (if there was one), kept.json

`sessions.jsonl` (written around every training call, by the grid and by `python -m
swaqjax.train`): a "start" line {"event": "start", "session", "time", "from_iteration", "device",
"backend", "devices", "host", "processes_on_device", "commit", "command", "group"} and an "end" line {"event": "end",
"session", "time", "to_iteration", "wall_s", "status"} per session; a session killed from
outside leaves only its start line; a fork's first line is {"event": "fork", "source",
"iteration", "changed", "command"}; a renamed run's (`rename_run`) carries {"event": "rename", "from",
"to", "why"} where it changed its name. The card a run trained on is read from here (a run trained
before train recorded sessions has none: "unknown"). `processes_on_device`: how many training
processes shared the card (SHARED_ENV, which experiments/gpu/pair.sh sets; 1 where unset): the
iteration times of a session on a shared card are not the method's (`alone_rows`).

`load_runs` reads both places; for a run in both, the kept copy wins if it is finished or has
trained at least as far, else the run directory (which has trained further since it was kept).
"""

from __future__ import annotations

import json
import math
import os
import platform
import subprocess
import time
from pathlib import Path
from typing import Any, Iterable, Mapping, NamedTuple, Sequence

from swaqjax import metrics as M
from swaqjax.checkpoint import CONFIG_FILE, Checkpointer, CheckpointError, read_config

RUNS_DIR = Path("runs")
RESULTS_DIR = Path("results")
SESSIONS_FILE = "sessions.jsonl"
METRICS_FILE = "metrics.jsonl"
KEPT_METRICS_FILE = "metrics.jsonl.gz"
KEPT_MANIFEST = "kept.json"
RESUME_FILE = "resume.tar.xz"
EVAL_FILE = "eval.json"
UNKNOWN_DEVICE = "unknown"
SHARED_ENV = "SWAQJAX_PROCESSES_ON_DEVICE"  # training processes on this card (pair.sh sets it)


def run_name(robot: str, method: str, seed: int, tag: str = "") -> str:
    """The grid's name of a run: `<robot>_<method>_s<seed>`, `_<tag>` appended if given."""
    return f"{robot}_{method}_s{int(seed)}" + (f"_{tag}" if tag else "")


def results_dir_for(results_root: Path, robot: str) -> Path:
    """Where the kept runs of `robot` live: `<results_root>/<robot>`."""
    return Path(results_root) / robot


def checkpoint_iterations(run_dir: Path) -> list[int]:
    """The iterations with a complete checkpoint in `run_dir` (ascending; [] if none)."""
    with Checkpointer(run_dir, keep=1) as ckpt:
        return ckpt.all_iterations()


# ----------------------------------------------------------------------------------- sessions


def read_sessions(path: Path) -> list[dict]:
    """The lines of a sessions.jsonl ([] if there is none; a torn last line is dropped)."""
    path = Path(path)
    if not path.is_file():
        return []
    out = []
    for line in path.read_text().splitlines():
        try:
            row = json.loads(line)
        except json.JSONDecodeError:
            continue
        if isinstance(row, dict):
            out.append(row)
    return out


def processes_on_device(environ: Mapping[str, str] | None = None) -> int:
    """The training processes sharing this card, from SHARED_ENV (1 where unset); ValueError
    for a value that is not a positive integer."""
    raw = (os.environ if environ is None else environ).get(SHARED_ENV, "").strip()
    if not raw:
        return 1
    try:
        n = int(raw)
    except ValueError:
        n = 0
    if n < 1:
        raise ValueError(f"{SHARED_ENV}={raw!r}: the number of training processes on this card, a positive integer "
                         "(unset it for a run alone)")
    return n


def device_info() -> dict:
    """The card this process trains on: {"device", "backend", "devices", "host", "processes_on_device"}."""
    import jax

    devs = jax.devices()
    return {"device": devs[0].device_kind, "backend": jax.default_backend(), "devices": len(devs),
            "host": platform.node(), "processes_on_device": processes_on_device()}


def git_commit() -> str | None:
    """HEAD of the working tree ("+dirty" if it has changes); None outside git."""
    try:
        head = subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True, timeout=10, check=True)
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], capture_output=True,
                               text=True, timeout=10, check=True)
    except (OSError, subprocess.SubprocessError):
        return None
    return head.stdout.strip() + ("+dirty" if dirty.stdout.strip() else "")


def append_session(run_dir: Path, row: dict) -> None:
    """Append one event line to `run_dir/sessions.jsonl` (created if missing)."""
    run_dir = Path(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    with open(run_dir / SESSIONS_FILE, "a") as f:
        f.write(json.dumps({"time": time.strftime("%Y-%m-%dT%H:%M:%S"), **row}, sort_keys=True) + "\n")


def record_session_start(run_dir: Path, session: str, from_iteration: int, info: dict, commit: str | None,
                         command: str, group: Sequence[str]) -> None:
    """The "start" line of a training call (module docstring): `info` is `device_info()`, `group`
    the names of the runs trained together in it."""
    append_session(run_dir, {"event": "start", "session": session, "from_iteration": from_iteration, **info,
                             "commit": commit, "command": command, "group": list(group)})


def record_session_end(run_dir: Path, session: str, to_iteration: int, wall_s: float, status: str) -> None:
    """The "end" line of a training call: where it stopped, its wall time [s] and how it ended."""
    append_session(run_dir, {"event": "end", "session": session, "to_iteration": to_iteration,
                             "wall_s": round(wall_s, 3), "status": status})


def rename_run(run_dir: Path, name: str, why: str) -> Path:
    """Move the run directory `run_dir` to `name` beside it and append a "rename" line {"event":
    "rename", "from", "to", "why"} to its sessions.jsonl; returns the new directory. For a run that
    belongs to another grid than its name says: a protocol changed under it (the grid refuses to
    resume it), or a one-off run that is the grid's start (e.g. g1_sf_s0 becoming g1_swaq_s0).
    ValueError for a name with '/' or spaces, a directory that is no run (no config.json), or a
    name that is taken; its kept folder (results/<robot>/<old name>), if any, stays: keep the run
    again and remove it."""
    run_dir = Path(run_dir)
    if not name or "/" in name or any(c.isspace() for c in name):
        raise ValueError(f"--to {name!r}: a run name without '/' or spaces")
    if not (run_dir / CONFIG_FILE).is_file():
        raise ValueError(f"{run_dir} holds no {CONFIG_FILE}: not a run directory")
    if not why.strip():
        raise ValueError("--why: say why the run changes its name (it is recorded in its sessions.jsonl)")
    dest = run_dir.parent / name
    if dest.exists():
        raise ValueError(f"{dest} exists: pick another name, or remove it first")
    os.replace(run_dir, dest)
    append_session(dest, {"event": "rename", "from": run_dir.name, "to": name, "why": why.strip()})
    return dest


def alone_rows(rows: Sequence[dict], sessions: Sequence[dict]) -> tuple[list[dict], list[dict], int]:
    """(rows of iterations trained alone on their card, rows trained on a shared one, the most
    processes that shared it): by the sessions' `processes_on_device` (absent: alone) over the
    iterations each trained, from its `from_iteration` to its `to_iteration` (a session that
    never ended: to the next session's start, or on)."""
    spans = [s for s in session_spans(sessions) if s.get("from_iteration") is not None]
    shared = []  # (first, end, processes) of the sessions on a shared card
    for k, s in enumerate(spans):
        end = s.get("to_iteration")
        if end is None:
            end = spans[k + 1]["from_iteration"] if k + 1 < len(spans) else math.inf
        if int(s.get("processes_on_device") or 1) > 1:
            shared.append((int(s["from_iteration"]), end, int(s["processes_on_device"])))

    alone, on_shared, most = [], [], 1
    for r in rows:
        n = max((n for a, b, n in shared if a <= r["iteration"] < b), default=1)
        (alone if n == 1 else on_shared).append(r)
        most = max(most, n)
    return alone, on_shared, most


def session_devices(sessions: Sequence[dict]) -> list[str]:
    """The distinct devices a run's sessions ran on, in order of first use."""
    out: list[str] = []
    for s in sessions:
        if s.get("event") == "start":
            d = s.get("device") or UNKNOWN_DEVICE
            if d not in out:
                out.append(d)
    return out


def session_spans(sessions: Sequence[dict]) -> list[dict]:
    """One dict per session: the start line's fields with `to_iteration`, `wall_s`, `status`
    of its end line (None if the session never ended cleanly)."""
    starts: dict[str, dict] = {}
    for s in sessions:
        sid = s.get("session")
        if s.get("event") == "start":
            starts[sid] = {**s, "to_iteration": None, "wall_s": None, "status": None}
        elif s.get("event") == "end" and sid in starts:
            starts[sid].update({k: s.get(k) for k in ("to_iteration", "wall_s", "status")})
    return list(starts.values())


# ----------------------------------------------------------------------------------- run records


class RunRecord(NamedTuple):
    """One run as the report sees it, from a run directory or a kept folder.

    rows: the metrics rows sorted by iteration (a kept run's keys are `keep.KEPT_KEYS`);
    done: the latest checkpointed iteration (None: no checkpoint); finished: done >= the
    config's `iterations`; source: "runs" or "results".
    """

    name: str
    path: Path
    source: str
    config: dict
    rows: list
    sessions: list
    eval: dict | None
    done: int | None

    @property
    def robot(self) -> str:
        return self.config["robot"]

    @property
    def method(self) -> str:
        return self.config["method"]

    @property
    def seed(self) -> int:
        return int(self.config["seed"])

    @property
    def iterations(self) -> int:
        return int(self.config["iterations"])

    @property
    def finished(self) -> bool:
        return self.done is not None and self.done >= self.iterations

    @property
    def devices(self) -> list[str]:
        return session_devices(self.sessions) or [UNKNOWN_DEVICE]


def _read_json(path: Path) -> dict | None:
    if not path.is_file():
        return None
    try:
        data = json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
        raise ValueError(f"{path} is not valid JSON ({e}); delete it or restore it") from None
    return data if isinstance(data, dict) else None


def read_gz_metrics(path: Path) -> list[dict]:
    """The rows of a gzipped metrics JSON-lines file (a kept run's metrics.jsonl.gz)."""
    return sorted(M.read_metrics(path), key=lambda r: r[M.ITERATION])


def read_run_dir(run_dir: Path) -> RunRecord:
    """A training run directory (config.json, metrics.jsonl, checkpoints/, sessions.jsonl)."""
    run_dir = Path(run_dir)
    cfg = read_config(run_dir)
    path = run_dir / METRICS_FILE
    rows = sorted(M.read_metrics(path), key=lambda r: r[M.ITERATION]) if path.is_file() else []
    steps = checkpoint_iterations(run_dir)
    return RunRecord(run_dir.name, run_dir, "runs", cfg, rows, read_sessions(run_dir / SESSIONS_FILE),
                     _read_json(run_dir / EVAL_FILE), steps[-1] if steps else None)


def read_kept_manifest(kept_dir: Path) -> dict:
    """The kept.json of a kept folder; CheckpointError if it has none."""
    manifest = _read_json(Path(kept_dir) / KEPT_MANIFEST)
    if manifest is None:
        raise CheckpointError(f"{kept_dir} has no {KEPT_MANIFEST}: not a kept run (python -m swaqjax.experiments keep)")
    return manifest


def read_kept_dir(kept_dir: Path) -> RunRecord:
    """A kept folder (swaqjax.experiments.keep): its manifest gives the checkpoint it was kept at."""
    kept_dir = Path(kept_dir)
    manifest = read_kept_manifest(kept_dir)
    return RunRecord(kept_dir.name, kept_dir, "results", read_config(kept_dir), read_gz_metrics(kept_dir / KEPT_METRICS_FILE),
                     read_sessions(kept_dir / SESSIONS_FILE), _read_json(kept_dir / EVAL_FILE), manifest.get("checkpoint"))


def _grid_named(record: RunRecord, tag: str) -> bool:
    return record.name == run_name(record.robot, record.method, record.seed, tag)


def _candidates(parent: Path, marker: str) -> Iterable[Path]:
    if not Path(parent).is_dir():
        return []
    return sorted(p for p in Path(parent).iterdir() if p.is_dir() and (p / marker).is_file())


def load_other_kept(robot: str, results_root: Path = RESULTS_DIR, tag: str = "") -> list[RunRecord]:
    """The kept runs of `robot` under `results_root/<robot>` that the grid does not name (one-off
    experiments and forks, e.g. a run forked from another with a changed setting): listed by the
    report beside the grid, never aggregated. Sorted by name."""
    out = [read_kept_dir(p) for p in _candidates(results_dir_for(results_root, robot), KEPT_MANIFEST)]
    return sorted((r for r in out if r.robot == robot and not _grid_named(r, tag)), key=lambda r: r.name)


def load_runs(robot: str, runs_dir: Path = RUNS_DIR, results_root: Path = RESULTS_DIR, tag: str = "",
              log: Any = None) -> list[RunRecord]:
    """Every run of `robot` named by the grid (`run_name(..., tag)`) under `runs_dir` and
    `results_root/<robot>`, one record per name (see the module docstring for which copy wins),
    sorted by method and seed. Runs with other names are left out (e.g. one-off experiments)."""
    kept = {}
    for p in _candidates(results_dir_for(results_root, robot), KEPT_MANIFEST):
        r = read_kept_dir(p)
        if r.robot == robot and _grid_named(r, tag):
            kept[r.name] = r
    live = {}
    for p in _candidates(runs_dir, CONFIG_FILE):
        try:
            cfg = read_config(p)
        except CheckpointError as e:
            if log:
                log(f"note: skipped {p}: {e}")
            continue
        if cfg.get("robot") != robot or p.name not in (run_name(robot, cfg.get("method", ""), cfg.get("seed", 0), tag),):
            continue
        live[p.name] = read_run_dir(p)
    out = []
    for name in sorted(set(kept) | set(live)):
        k, r = kept.get(name), live.get(name)
        newer = k is not None and r is not None and (k.done if k.done is not None else -1) >= (r.done if r.done is not None else -1)
        out.append(k if k is not None and (k.finished or r is None or newer) else r)
    return sorted(out, key=lambda r: (r.method, r.seed))
