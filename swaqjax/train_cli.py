"""The command line of `python -m swaqjax.train` (swaqjax/train.py runs `main` from here).

`parse_args` (the flags), `config_from_args` (a fresh run: the preset plus the overrides; a
resumed one: its saved config plus them; a fork: its source run's), `run_dir_for` (runs/NAME or
a path), `fork_source` and `start_fork` (`--init-from SRC[@ITER]`: the new run written as SRC
stood at checkpoint ITER, which a resume then continues), and `main`: the refusals that need no
training (--preset with --resume, --seed with --seeds, a finished run, a fork's refused
settings), then `train` or `train_seeds` between a "start" and an "end" line in each run's
sessions.jsonl (`session_start`, `session_end`: the card, commit and command of every call, as the
grid records its own), and the end-of-run summary of each run dir (`console.summary`).
Errors print `error: ...` and return 2; Ctrl-C returns 130 after the checkpoint.
"""

from __future__ import annotations

import argparse
import os
import shlex
import shutil
import sys
import time
import uuid
from functools import partial
from pathlib import Path
from typing import Any, Sequence

import jax
import jax.numpy as jnp

from swaqjax import config as C
from swaqjax import console
from swaqjax import loop
from swaqjax import seeds as S
from swaqjax.checkpoint import Checkpointer, CheckpointError, read_config
from swaqjax.env.backend import CapacityOverflow, configure_warp
from swaqjax.experiments import runs as R
from swaqjax.interrupt import EXIT_INTERRUPTED
from swaqjax.loop import TrainingDiverged, TrainingInterrupted
from swaqjax.train import RUNS_DIR, branch_run, check_fork_config, train, train_seeds

DESCRIPTION = "Training: python -m swaqjax.train --robot go1 [--method swaq] [--preset paper|smoke] ..."



def parse_args(argv: Sequence[str] | None = None) -> argparse.Namespace:
    p = argparse.ArgumentParser(prog="python -m swaqjax.train", description=DESCRIPTION)
    p.add_argument("--robot", help="go1 (default) or g1")
    p.add_argument("--method", help="swaq (default), see swaqjax/methods.py")
    p.add_argument("--preset", help="paper (default) or smoke")
    p.add_argument("--num-envs", type=int)
    p.add_argument("--iterations", type=int)
    p.add_argument("--seed", type=int)
    p.add_argument("--seeds", type=int, nargs="+", metavar="SEED",
                   help="several independent runs, one per seed, in one program: --run NAME writes NAME_s<SEED>")
    p.add_argument("--run", help="run name under runs/ (or a path); default robot_method_sSEED_time "
                                 "(with --seeds: robot_method_time, each seed's run NAME_s<SEED>)")
    p.add_argument("--resume", action="store_true", help="continue the run from its latest checkpoint")
    p.add_argument("--init-from", metavar="SRC[@ITER]",
                   help="fork: start the new --run from run SRC's checkpoint ITER (default its latest) with its "
                        "params, optimiser, normaliser, PRNG key, envs and curriculum, and its metrics rows before "
                        "ITER, under SRC's config.json plus --set (no --preset, --resume, --seeds). A fork may change "
                        "env.rewards.*, env.commands.*, env.randomization.* (pushes, domain randomisation), the "
                        "env.noise levels, env.tilt_termination, env.fall_height_over, env.edge_margin, the solver's "
                        "iterations and the feet's contact time constant (env.physics.solver_iterations, "
                        "ls_iterations, contact_timeconst), ppo.* but num_steps (a new ppo.learning_rate restarts "
                        "the adapted one), iterations; it refuses robot, method, seed, network.*, env.num_envs, "
                        "ppo.num_steps, the rest of env.physics.*, env.terrain.* (but spawn_jitter), the "
                        "observation scales (docs/TRAINING.md, 'Forking a run')")
    p.add_argument("--time-limit-min", type=float, help="stop and checkpoint after this many minutes")
    p.add_argument("--set", nargs="*", default=[], metavar="PATH=VALUE",
                   help="config overrides by dotted path, e.g. ppo.learning_rate=3e-4")
    return p.parse_args(argv)


def _overrides(args: argparse.Namespace) -> list[str]:
    """The dotted overrides the command line asks for explicitly."""
    out = [f"{k}={v}" for k, v in (("robot", args.robot), ("method", args.method), ("seed", args.seed))
           if v is not None]
    if args.num_envs is not None:
        out.append(f"env.num_envs={args.num_envs}")
    if args.iterations is not None:
        out.append(f"iterations={args.iterations}")
    return out + list(args.set)


def config_from_args(args: argparse.Namespace, saved: C.TrainConfig | None = None) -> C.TrainConfig:
    """A fresh run: the preset plus the overrides. A resumed run: its saved config plus the
    overrides (those that change the numbers are then refused by `check_resume_config`). A fork:
    its source run's config plus them (`train.check_fork_config` refuses what it cannot change)."""
    base = saved if saved is not None else C.preset(args.robot or "go1", args.method or "swaq", args.preset or "paper")
    return C.validate(C.apply_overrides(base, _overrides(args)))


def run_path(name: str) -> Path:
    """A run named on the command line: runs/NAME for a bare name, else the path as given."""
    path = Path(name)
    return path if (path.is_absolute() or path.parent != Path(".")) else RUNS_DIR / path


def run_dir_for(args: argparse.Namespace) -> Path:
    if args.run:
        return run_path(args.run)
    if args.resume:
        raise ValueError("--resume needs --run NAME: the run to continue (a name under runs/, or a path)")
    name = f"{args.robot or 'go1'}_{args.method or 'swaq'}" + ("" if args.seeds else f"_s{args.seed or 0}")
    return RUNS_DIR / f"{name}_{time.strftime('%Y%m%d-%H%M%S')}"


def check_fork_args(args: argparse.Namespace) -> None:
    """ValueError for the flags `--init-from` cannot take: --resume, --preset, --seeds, no --run."""
    if args.resume:
        raise ValueError("--init-from starts a new run (a fork) and --resume continues one: continue a fork "
                         "with --resume --run NEW alone")
    if args.preset is not None:
        raise ValueError("--preset cannot be combined with --init-from: the source run's config.json fixes it")
    if args.seeds is not None:
        raise ValueError("--init-from forks one run, not --seeds: fork each seed's run on its own")
    if not args.run:
        raise ValueError("--init-from needs --run NEW: the fork's name (a name under runs/, or a path)")


def fork_source(text: str, dest: Path) -> tuple[Path, int, C.TrainConfig]:
    """`--init-from SRC[@ITER]` for the new run `dest` -> (SRC's run dir, ITER: its latest checkpoint
    if not given, SRC's config). Refused, saying what to do: a bad ITER, a missing SRC, one without
    that checkpoint (naming those it has), a `dest` that exists (a fork already started: --resume)."""
    name, at, it = text.rpartition("@")
    if at and not it.isdigit():
        raise ValueError(f"--init-from {text}: ITER after '@' is a checkpoint's iteration, e.g. {name}@1000")
    src, iteration = run_path(name if at else text), int(it) if at else None
    if not src.is_dir():
        raise FileNotFoundError(f"--init-from: run directory {src} does not exist")
    saved = C.from_dict(C.TrainConfig, read_config(src))
    steps = R.checkpoint_iterations(src)
    if not steps:
        raise CheckpointError(f"--init-from: {src} has no checkpoint to fork from yet: train it first")
    if iteration is not None and iteration not in steps:
        raise CheckpointError(f"--init-from {text}: {src} has no checkpoint of iteration {iteration}; its "
                              f"checkpoints: {', '.join(map(str, steps))}")
    if dest.exists():
        forks = [s for s in R.read_sessions(dest / R.SESSIONS_FILE) if s.get("event") == "fork"]
        if forks:
            raise FileExistsError(f"{dest} is a fork of {forks[0]['source']} at iteration {forks[0]['iteration']} "
                                  f"already started: continue it with --resume --run {dest}")
        raise FileExistsError(f"--init-from: {dest} exists already: name the fork with another --run")
    return src, steps[-1] if iteration is None else iteration, saved


def start_fork(src: Path, iteration: int, dest: Path, cfg: C.TrainConfig, changed: dict, command: str,
               log: Any) -> None:
    """Write the fork `dest` (train.branch_run, in a temporary dir moved into place, so a failure
    leaves nothing), with SRC's TensorBoard events (the resume's purge step drops those from
    `iteration` on) and the fork's record in its sessions.jsonl: {"event": "fork", "source",
    "iteration", "changed": {setting: [source value, fork value]}, "command"}; log it."""
    tmp = dest.with_name(f".{dest.name}.fork")
    shutil.rmtree(tmp, ignore_errors=True)
    try:
        branch_run(src, iteration, tmp, cfg)
        for events in src.glob("events.out.tfevents.*"):
            shutil.copy2(events, tmp / events.name)
        R.append_session(tmp, {"event": "fork", "source": str(src), "iteration": iteration,
                               "changed": {k: list(v) for k, v in changed.items()}, "command": command})
        os.replace(tmp, dest)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    what = ", ".join(f"{k} {a} -> {b}" for k, (a, b) in changed.items()) or "no setting changed"
    log(f"forked {dest} from {src} at iteration {iteration}: {what} (recorded in {dest / R.SESSIONS_FILE})")


def _latest(run_dir: Path) -> int:
    done = R.checkpoint_iterations(run_dir)
    return done[-1] if done else 0


def session_start(dirs: Sequence[Path], command: str) -> tuple[str, float]:
    """Append the "start" line of this training call to each run's sessions.jsonl (the card, the
    commit, the command, the latest checkpoint it starts from; a fork's is its iteration), as the
    grid does for its calls; (the session id, the monotonic start time) for `session_end`."""
    session, info, commit = uuid.uuid4().hex[:12], R.device_info(), R.git_commit()
    for d in dirs:
        R.record_session_start(d, session, _latest(d), info, commit, command, [Path(x).name for x in dirs])
    return session, time.monotonic()


def session_end(dirs: Sequence[Path], session: str, t0: float, iterations: int, status: str) -> None:
    """Append the "end" line: the latest checkpoint, the wall time, and how it ended ("finished"
    when the run reached `iterations`, else `status`: stopped, interrupted, diverged, failed)."""
    for d in dirs:
        to = _latest(d)
        R.record_session_end(d, session, to, time.monotonic() - t0, "finished" if to >= iterations else status)


def maybe_initialize_distributed() -> None:
    """Join a multi-host job when the standard JAX variables name a coordinator."""
    if os.environ.get("JAX_COORDINATOR_ADDRESS"):
        jax.distributed.initialize()


def _summary(run_dir: Path, cfg: C.TrainConfig, done: int, stopped: str | None, log: Any) -> None:
    """Plot the curves of `run_dir` and print where everything is (`console.summary`)."""
    from swaqjax.metrics import read_metrics
    from swaqjax.plots import plot_training_curves

    try:
        rows = len(read_metrics(run_dir / "metrics.jsonl"))
        plots = plot_training_curves(run_dir / "metrics.jsonl", run_dir) if rows else []
    except (OSError, ValueError) as e:
        log(f"warning: no training curves ({e})")
        rows, plots = 0, []
    with Checkpointer(run_dir, keep=cfg.keep_checkpoints) as ckpt:
        steps = ckpt.all_iterations()
    events = sorted(run_dir.glob("events.out.tfevents.*"))
    log("\n" + "\n".join(console.summary(run_dir, done, cfg.iterations, stopped, steps, plots, events, rows)))


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    args = parse_args(argv)
    maybe_initialize_distributed()
    log = partial(print, flush=True)
    try:
        if args.resume and args.preset is not None:
            raise ValueError("--preset cannot be combined with --resume: the run's config.json fixes it")
        if args.init_from is not None:
            check_fork_args(args)
        if args.seeds is not None and args.seed is not None:
            raise ValueError("--seed and --seeds cannot be combined: --seeds lists every seed, e.g. --seeds 0 1 2")
        seeds = S.check_seeds(args.seeds) if args.seeds is not None else None
        run_dir = run_dir_for(args)
        dirs = S.run_dirs(run_dir, seeds) if seeds else [run_dir]
        saved = None
        if args.init_from is not None:
            src, start, saved = fork_source(args.init_from, run_dir)
        if args.resume:
            S.check_dirs_exist(dirs, seeds) if seeds else loop.require_run_dir(run_dir)
            saved = C.from_dict(C.TrainConfig, read_config(dirs[0]))
        cfg = config_from_args(args, saved)
        if args.init_from is not None:
            changed = check_fork_config(saved, cfg)
            if cfg.iterations <= start:
                raise ValueError(f"--init-from: the fork starts at iteration {start} and iterations = "
                                 f"{cfg.iterations}: pass --iterations N with N > {start}")
        if args.resume:
            finished = console.finished_message(run_dir, cfg, seeds)
            if finished:
                log(finished)
                return 0
        configure_warp()  # Warp's kernel cache under runs/ (before the first Warp model is built)
        log(f"run director{'ies' if seeds else 'y'}: {', '.join(map(str, dirs))}")
        command = "python -m swaqjax.train " + shlex.join(argv)
        if args.init_from is not None:
            start_fork(src, start, run_dir, cfg, changed, command, log)
        limit = None if args.time_limit_min is None else 60.0 * args.time_limit_min
        session = session_start(dirs, command)
        status = "failed"
        try:
            if seeds:
                ts = train_seeds(cfg, seeds, dirs, resume=args.resume, log=log, time_limit_s=limit)
            else:
                ts = train(cfg, run_dir, resume=args.resume or args.init_from is not None, log=log, time_limit_s=limit)
            status = "stopped"
        except (TrainingInterrupted, KeyboardInterrupt):
            status = "interrupted"
            raise
        except TrainingDiverged:
            status = "diverged"
            raise
        finally:
            session_end(dirs, *session, cfg.iterations, status)
    except TrainingInterrupted as stop:
        for d in stop.run_dirs:
            _summary(d, cfg, stop.iteration, "interrupted", log)
        return EXIT_INTERRUPTED
    except KeyboardInterrupt:  # before the handler was installed, or after it was removed
        print("\ninterrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except (ValueError, FileNotFoundError, FileExistsError, CheckpointError, TrainingDiverged,
            CapacityOverflow) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    done = int(jnp.max(ts.iteration))  # [S] for several seeds, all at one iteration
    for d in dirs:
        _summary(d, cfg, done, None if done >= cfg.iterations else "stopped at the time limit", log)
    return 0


