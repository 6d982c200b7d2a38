"""What the trainer tells its user: the plan, the CPU notice, the commands to go on, the summary.

Pure text functions (no I/O but reading a run directory), so that the wording is tested and
the training loop stays about training. Commands are given in the form that works in a fresh
shell from the repository root: `make resume RUN=NAME` for a run under `runs/` when there is a
Makefile, else the interpreter that runs this process (`.venv/bin/python -m swaqjax...`).
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any, Sequence

from swaqjax import config as C
from swaqjax import seeds as S
from swaqjax.checkpoint import Checkpointer

RUNS_DIR = Path("runs")
# the measured GPU reference: SWAQ, the paper protocol on one H100 at solver 2 / 4, per robot:
# (transitions/s, minutes for 6000 iterations); docs/RESULTS.md, the twenty-sixth (Go1) and
# twenty-third (G1) sessions, trained under the update's plain scan and the G1 on capsule feet
# (today's defaults, not yet measured on an H100, are faster: the update 9 % an iteration, the
# G1's sphere feet 1.37x, both on an H200, thirtieth and thirty-first sessions)
H100_REFERENCE = {"go1": (290_000, 34), "g1": (160_000, 61)}
# below this batch, per-call overhead dominates a CPU's rate: no extrapolation to the paper's batch
MIN_BATCH_TO_EXTRAPOLATE = 4096
POLICIES_DIR = Path(__file__).resolve().parent.parent / "policies"
# fields that say how a run is carried out, not what it computes: left out of the protocol diff
# how a run is carried out, not which protocol it follows (the physics backend is named on the plan's device line)
_HOW = ("seed", "iterations", "chunk", "checkpoint_every", "keep_checkpoints", "robot", "method", "env.physics.impl",
        "env.physics.nconmax", "env.physics.njmax")


def python_command() -> str:
    """The interpreter of this process as a user would type it from the current directory."""
    exe = Path(sys.executable)
    try:
        return str(exe.relative_to(Path.cwd()))
    except ValueError:
        return "python" if not exe.is_absolute() else str(exe)


def _make_name(run_dir: Path) -> str | None:
    """NAME if `run_dir` is runs/NAME (relative or under the cwd) and a Makefile is here."""
    run_dir = Path(run_dir)
    if not Path("Makefile").is_file():
        return None
    try:
        rel = run_dir.resolve().relative_to((Path.cwd() / RUNS_DIR).resolve())
    except ValueError:
        return None
    return str(rel) if len(rel.parts) == 1 else None


def resume_command(run_dir: Path, iterations: int | None = None, seeds: Sequence[int] | None = None) -> str:
    """How to continue `run_dir` (optionally to `iterations`); with `seeds`, the group of runs
    `run_dir`_s<seed> (`train --seeds`)."""
    name = _make_name(run_dir)
    listed = " ".join(map(str, seeds or ()))
    if name is not None:
        return (f"make resume RUN={name}" + (f" ITERS={iterations}" if iterations else "")
                + (f' SEEDS="{listed}"' if seeds else ""))
    more = (f" --iterations {iterations}" if iterations else "") + (f" --seeds {listed}" if seeds else "")
    return f"{python_command()} -m swaqjax.train --resume --run {run_dir}{more}"


def group_resume_command(dirs: Sequence[Path], seeds: Sequence[int]) -> str:
    """How to continue the runs `dirs` of `seeds` together (`resume_command` of their group)."""
    base = S.group_base(dirs, seeds)
    if base is None:  # not named NAME_s<seed>: no --run names them
        return f"train_seeds(cfg, {list(seeds)}, run_dirs, resume=True) with the same run directories"
    return resume_command(base, seeds=seeds)


def finished_message(run_dir: Path, cfg: C.TrainConfig, seeds: Sequence[int] | None = None) -> str | None:
    """For `--resume` of `run_dir` (with `seeds`: of its group): None if it has iterations left;
    the message if it has none. ValueError if `--iterations` is below its latest checkpoint, or
    if the seeds' latest checkpoints differ (`seeds.common_checkpoint`)."""
    dirs = S.run_dirs(run_dir, seeds) if seeds else [run_dir]
    latest = []
    for d in dirs:
        with Checkpointer(d, keep=cfg.keep_checkpoints) as ckpt:
            latest.append(ckpt.latest_iteration())
    done = S.common_checkpoint(latest, dirs)
    if done is None or done < cfg.iterations:
        return None  # no checkpoint: train() says so
    what, its, it = (f"the {len(dirs)} seeds of {run_dir}", "their", "them") if seeds else (str(run_dir), "its", "it")
    if done > cfg.iterations:
        raise ValueError(f"--iterations {cfg.iterations} is below the latest checkpoint of {what} (iteration "
                         f"{done}): pass a larger --iterations to train {it} longer")
    return (f"{what} {'have' if seeds else 'has'} finished: {its} latest checkpoint is iteration {done} of iterations "
            f"= {cfg.iterations}, so there is nothing to resume. To train {it} longer pass a larger --iterations, "
            f"e.g. {resume_command(run_dir, 2 * done, seeds)}; to evaluate {it}: {eval_command(dirs[0])}"
            + (" (and the same for each seed's run dir)" if seeds else ""))


def eval_command(run_dir: Path) -> str:
    """How to evaluate the latest checkpoint of `run_dir`."""
    name = _make_name(run_dir)
    if name is not None:
        return f"make eval RUN={name}"
    return f"{python_command()} -m swaqjax.eval --run {run_dir}"


def protocol(cfg: C.TrainConfig) -> str:
    """"paper protocol" / "smoke preset", or the nearest preset and the settings that differ."""
    from swaqjax.checkpoint import config_diff

    now = C.to_dict(cfg)
    best: tuple[int, str, list[str]] | None = None
    for name in C.PRESETS:
        diffs = config_diff(C.to_dict(C.preset(cfg.robot, cfg.method, name)), now, ignore=_HOW)
        if best is None or len(diffs) < best[0]:
            best = (len(diffs), name, diffs)
    _, name, diffs = best
    label = "paper protocol" if name == "paper" else f"{name} preset"
    if not diffs:
        return label
    shown = ", ".join(f"{p}={_value(now, p)}" for p in diffs[:4])
    return f"{label} with {len(diffs)} change(s): {shown}" + (", ..." if len(diffs) > 4 else "")


def _value(d: dict, path: str) -> Any:
    for part in path.split("."):
        d = d.get(part) if isinstance(d, dict) else None
    return ",".join(map(str, d)) if isinstance(d, (list, tuple)) else d


def plan(cfg: C.TrainConfig, devices: Sequence[Any], backend: str, chunk: int, start: int = 0,
         seeds: Sequence[int] = ()) -> list[str]:
    """The lines printed before anything is built: what will run, how much, where (and, with
    several `seeds`, that they run as one program)."""
    kinds = sorted({d.device_kind for d in devices})
    left = cfg.iterations - start
    lines = [
        f"plan: {cfg.robot} / {cfg.method}, {protocol(cfg)}",
        f"  batch {cfg.env.num_envs} envs x {cfg.ppo.num_steps} steps = {cfg.batch_size:,} transitions per "
        f"iteration; {cfg.iterations} iterations" + (f" ({left} to go from {start})" if start else "")
        + f", a checkpoint every {cfg.checkpoint_every}",
        f"  device: {len(devices)} x {', '.join(kinds)} ({backend}); physics MJX-{cfg.env.physics.impl}; "
        f"{chunk} iteration(s) per jitted call",
    ]
    if seeds:
        lines.append(f"  seeds {', '.join(map(str, seeds))}: {len(seeds)} independent runs in one program (vmapped), "
                     f"{len(seeds) * cfg.batch_size:,} transitions per iteration in all; the progress line gives "
                     "return and level per seed in this order")
    if backend == "cpu":
        smoke = C.to_dict(cfg)["env"] == C.to_dict(C.preset(cfg.robot, cfg.method, "smoke"))["env"]
        lines.append(
            "  no accelerator: JAX runs on the CPU. Compiling takes a minute or two, then the first iteration "
            "gives the time estimate" + ("" if smoke else ". For a check that takes minutes: make train PRESET=smoke")
            + policies_hint())
    return lines


def policies_hint() -> str:
    """A pointer to the shipped policies, if the repository has any ("" otherwise)."""
    if not POLICIES_DIR.is_dir():
        return ""
    names = sorted(p.name for p in POLICIES_DIR.iterdir() if p.is_dir() and not p.name.startswith("."))
    if not names:
        return ""
    return f"; or look at a trained policy without training: policies/ holds {', '.join(names)}"


def first_timing(cfg: C.TrainConfig, seconds_per_iteration: float, compile_s: float, iterations_left: int,
                 backend: str, runs: int = 1) -> str:
    """The estimate from the first measured iteration(s): rate, time left, and on a CPU what
    the paper protocol and one GPU would take. `runs` > 1: an iteration of that many seeds
    (the rate is then theirs in all)."""
    rate = runs * cfg.batch_size / max(seconds_per_iteration, 1e-9)
    from swaqjax.metrics import format_hms

    text = (f"timing: compiled in {compile_s:.0f} s; one iteration{f' of the {runs} seeds' if runs > 1 else ''} "
            f"takes {seconds_per_iteration:.2f} s ({rate:,.0f} transitions/s{' in all' if runs > 1 else ''}): "
            f"the {iterations_left} iterations left need ~"
            f"{format_hms(iterations_left * seconds_per_iteration)} (h:mm:ss)")
    if backend == "cpu":
        paper = C.TrainConfig()
        if cfg.batch_size >= MIN_BATCH_TO_EXTRAPOLATE and cfg.batch_size != paper.batch_size:
            hours = runs * paper.iterations * paper.batch_size / rate / 3600
            text += (f"; the paper protocol ({paper.iterations} x {paper.batch_size:,}"
                     f"{f' for each of the {runs} seeds' if runs > 1 else ''}) would need ~{hours:,.0f} h here")
        if cfg.robot in H100_REFERENCE:
            per_s, minutes = H100_REFERENCE[cfg.robot]
            text += (f". One H100 trains the {cfg.robot}'s paper protocol at ~{per_s // 1000}k transitions/s in "
                     f"{minutes} min (docs/RESULTS.md; pip install -e \".[cuda]\")")
        text += ". Ctrl-C stops after the running iteration, with a checkpoint."
    return text


def summary(run_dir: Path, done: int, total: int, stopped: str | None, checkpoints: Sequence[int],
            plots: Sequence[Path], events: Sequence[Path], rows: int) -> list[str]:
    """Where everything of a run is, and how to evaluate it. `stopped`: why it stopped early
    (None: it finished; the trainer has printed the resume command already)."""
    run_dir = Path(run_dir)
    head = (f"finished: {done} iterations" if stopped is None
            else f"{stopped}: {done} of {total} iterations done")
    lines = [
        head,
        f"  run dir      {run_dir}",
        f"  config       {run_dir / 'config.json'}",
        f"  metrics      {run_dir / 'metrics.jsonl'} ({rows} rows)",
        f"  checkpoints  {run_dir / 'checkpoints'}/ " + (
            f"(iterations {', '.join(map(str, checkpoints))})" if checkpoints else "(none)"),
    ]
    if plots:
        lines.append(f"  plots        {', '.join(str(p) for p in plots)}")
    if events:
        lines.append(f"  TensorBoard  {run_dir}/events.out.tfevents.* (view: tensorboard --logdir {run_dir.parent})")
    if checkpoints:
        lines.append(f"evaluate: {eval_command(run_dir)}")
    return lines
