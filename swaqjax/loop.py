"""The host loop of training: compile, run chunks, write metrics, checkpoint, stop.

`run` drives one jitted program that advances S >= 1 runs together: one run
(`swaqjax.train.train`) or several seeds vmapped in one program (`swaqjax.train.train_seeds`).
It knows nothing of what the program computes; `Program` says how to build a chunk of it and
how to cut its state and metrics into the runs'. Between two chunks the host only

* writes every run's `metrics.jsonl` rows and TensorBoard events (`chunk_to_rows` of its slice),
* prints one progress line for the group (iteration, ETA, per-run return and terrain level),
* warns, once per run and session, when nearly every step reward was clipped to 0 or the
  action std has doubled (a reward that carries no signal), or when physics steps failed,
* checkpoints every run at the same iteration (each run dir is a normal single run's),
* stops every run at the same iteration, checkpoint saved, on Ctrl-C (swaqjax.interrupt), at the
  time limit, or on a NaN in any run's loss; and every run, keeping nothing of the chunk, on an
  error of `Program.check` (MJX-Warp dropped contacts in any run's envs: CapacityOverflow).

Compiling, chunks and saves run in the Interrupts worker thread, so Ctrl-C is taken at once.
Before a session `check_run_dirs` refuses what would spoil a run dir (a resume with another
config or of a missing dir, a fresh start over checkpoints).
"""

from __future__ import annotations

import dataclasses
import math
import time
from pathlib import Path
from typing import Any, Callable, NamedTuple, Sequence

import jax
import numpy as np

from swaqjax import config as C
from swaqjax import console
from swaqjax import metrics as M
from swaqjax import seeds as S
from swaqjax.checkpoint import Checkpointer, check_resume_config
from swaqjax.interrupt import Interrupts
from swaqjax.metrics import MetricsWriter, Progress, TensorBoardWriter, chunk_to_rows


class TrainingDiverged(RuntimeError):
    pass


class TrainingInterrupted(KeyboardInterrupt):
    """Ctrl-C: training stopped after the running iteration and saved a checkpoint there
    (in every run dir of the group)."""

    def __init__(self, iteration: int, run_dirs: Sequence[Path]):
        self.iteration, self.run_dirs, self.run_dir = iteration, list(run_dirs), Path(run_dirs[0])
        super().__init__(f"interrupted at iteration {iteration}: checkpoint saved in "
                         + ", ".join(map(str, self.run_dirs)))


@dataclasses.dataclass
class Run:
    """One run directory driven by the loop: its checkpoints and, once the loop starts, its writers.
    `label` names it in a group's messages ("seed 1"; "" for a run on its own)."""

    dir: Path
    ckpt: Checkpointer
    label: str = ""
    writer: MetricsWriter | None = None
    board: TensorBoardWriter | None = None
    warned: set[str] = dataclasses.field(default_factory=set)  # the warnings given ("clipped", "std", "physics")


class Program(NamedTuple):
    """What the loop runs: `make_chunk(length)` is a jitted `state -> (state, metrics)` of `length`
    iterations (metrics [length] per key for one run, [S, length] for a group); `split(tree)`
    cuts a state or metrics pytree into one per run, in `Run` order; `view(state)` is what one
    run's checkpoint stores; `resume_command` says how to continue the group; `check(state,
    where)` raises if a chunk's state must not be kept (MJX-Warp's CapacityOverflow), `where`
    naming its iterations."""

    make_chunk: Callable[[int], Any]
    split: Callable[[Any], list]
    view: Callable[[Any], Any]
    resume_command: str
    check: Callable[[Any, str], None] = lambda state, where: None


def require_run_dir(run_dir: Path) -> None:
    """For `--resume` of one run: FileNotFoundError if `run_dir` is missing, naming the group of
    seeds (`run_dir`_s0, ...) it may have meant and its `--seeds`."""
    if run_dir.is_dir():
        return
    seeds = S.group_seeds(run_dir)
    if seeds:
        listed = ", ".join(map(str, S.run_dirs(run_dir, seeds)))
        raise FileNotFoundError(f"--resume: run directory {run_dir} does not exist, but the runs of a group of seeds "
                                f"do ({listed}): resume them with --seeds {' '.join(map(str, seeds))}")
    raise FileNotFoundError(f"--resume: run directory {run_dir} does not exist; start it without --resume")


def check_run_dirs(dirs: Sequence[Path], dicts: Sequence[dict], seeds: Sequence[int] | None, resume: bool,
                   may_change: Sequence[str]) -> None:
    """Refuse, before anything is written: a resume whose dirs are missing (`seeds`: those of a
    group) or whose configs `dicts` differ from the saved ones outside `may_change`, or a fresh
    start in a dir that holds checkpoints."""
    if resume:
        S.check_dirs_exist(dirs, seeds) if seeds else require_run_dir(dirs[0])
    for d, cfg_dict in zip(dirs, dicts):
        if resume:
            check_resume_config(d, cfg_dict, ignore=may_change,
                                complete=lambda saved: C.to_dict(C.from_dict(C.TrainConfig, saved)))
        elif (d / "checkpoints").exists() and any((d / "checkpoints").iterdir()):
            raise FileExistsError(f"{d} already holds checkpoints: pass --resume to continue it, "
                                  "or choose another --run name")


def resolve_chunk(cfg: C.TrainConfig, backend: str) -> int:
    """Iterations per jitted call: `cfg.chunk`, or for `chunk = 0` one per call on a CPU (where a
    paper-protocol iteration takes minutes: progress and Ctrl-C then come every iteration) and
    10 on an accelerator (where one takes well under a second)."""
    if cfg.chunk:
        return cfg.chunk
    return 1 if backend == "cpu" else 10


def schedule(start: int, total: int, chunk: int, every: int) -> list[int]:
    """Chunk lengths from iteration `start` to `total`, never crossing a checkpoint boundary."""
    out, i = [], start
    while i < total:
        nxt = min(i + chunk, (i // every + 1) * every, total)
        out.append(nxt - i)
        i = nxt
    return out


# the share of clipped step rewards, past this iteration, above which training warns once
CLIPPED_WARN_FRAC, CLIPPED_WARN_AFTER = 0.95, 100


def clipped_reward_warning(rows: Sequence[dict]) -> str | None:
    """The warning to log when a chunk's rows show that nearly every step reward is clipped to 0
    (mean `ppo/zero_reward_frac` >= CLIPPED_WARN_FRAC, past iteration CLIPPED_WARN_AFTER), else None."""
    fracs = [r[M.ZERO_REWARD_FRAC] for r in rows if r.get(M.ZERO_REWARD_FRAC) is not None]
    frac = float(np.mean(fracs)) if fracs else 0.0
    if rows[-1]["iteration"] < CLIPPED_WARN_AFTER or frac < CLIPPED_WARN_FRAC:
        return None
    std = rows[-1].get(M.ACTION_STD)
    return (f"\nwarning: {frac:.0%} of the step rewards of iterations {rows[0]['iteration']}-"
            f"{rows[-1]['iteration']} were clipped to 0 (env.rewards.only_positive_total): the penalties outweigh "
            "the tracking terms, so the policy learns from falls alone and the entropy bonus drives its action std "
            f"up{f' (now {std:.2f})' if std is not None else ''}. See docs/TRAINING.md, 'When most rewards are clipped'.")


# the action std, as a multiple of its initial exp(network.init_log_std), above which training warns once
STD_WARN_FACTOR = 2.0


def action_std_warning(rows: Sequence[dict], initial_std: float, entropy_coef: float) -> str | None:
    """The warning to log when a chunk ends with the policy's action std at or above
    STD_WARN_FACTOR x its initial value, else None. A policy that learns narrows its std (the
    Go1 on a GPU: 1.0 -> 1.3 -> 0.8); one that climbs is driven by the entropy bonus alone."""
    std = rows[-1].get(M.ACTION_STD)
    if std is None or not math.isfinite(std) or std < STD_WARN_FACTOR * initial_std:
        return None
    joints = {k[len(M.ACTION_STD_PREFIX):]: v for k, v in rows[-1].items()
              if k.startswith(M.ACTION_STD_PREFIX) and v is not None and v >= STD_WARN_FACTOR * initial_std}
    where = (" (mean over joints; it climbs in " + ", ".join(f"{j} {v:.2f}" for j, v in
             sorted(joints.items(), key=lambda kv: -kv[1])) + ": where the torque limits saturate a joint's "
             "noise, more of it costs nothing the gradient sees)") if joints else ""
    return (f"\nwarning: the policy's action std is {std:.2f} at iteration {rows[-1]['iteration']}{where}, "
            f"{std / initial_std:.1f} x its initial {initial_std:.2f}: the policy gradient no longer holds it "
            f"against the entropy bonus (ppo.entropy_coef={entropy_coef:g}), so more and more of each action is "
            "noise. The reward carries little signal: read reward/* and ppo/zero_reward_frac, and see "
            "docs/TRAINING.md, 'When most rewards are clipped' (a smaller ppo.entropy_coef and a bound, "
            "ppo.max_action_std, are two of its knobs).")


# the worst joint's share of steps with its mean action beyond the clip above which training warns once
MEAN_CLIP_WARN_FRAC = 0.5


def mean_beyond_clip_warning(rows: Sequence[dict]) -> str | None:
    """The warning to log when a chunk ends with some joint's mean action beyond the env's clip at
    more than MEAN_CLIP_WARN_FRAC of the rollout's steps (`policy/mean_beyond_clip`), else None."""
    frac = rows[-1].get(M.MEAN_BEYOND_CLIP)
    if frac is None or not math.isfinite(frac) or frac <= MEAN_CLIP_WARN_FRAC:
        return None
    return (f"\nwarning: at iteration {rows[-1]['iteration']} the mean action of at least one joint lies beyond the "
            f"action clip at {frac:.0%} of the rollout's steps: the deployed policy (the mean) holds that joint at one "
            "end of its range whatever it observes, while training's draws still move it, so what you deploy is not "
            "what was rewarded. Where every draw is clipped the gradient on the mean is noise and it drifts; a bound "
            "on the std (ppo.max_action_std, on by default) keeps the draws inside the clip. python -m swaqjax.sim2sim "
            "--policy DIR names the joint.")


# the share of failed physics env-steps (`physics/failed`) in a chunk above which training warns once
PHYSICS_WARN_FRAC = 1e-4


def physics_failure_warning(rows: Sequence[dict]) -> str | None:
    """The warning to log when a chunk's rows show more than PHYSICS_WARN_FRAC of the env-steps
    with a failed physics step (NaN, or a speed above env.physics.max_speed), else None."""
    fracs = [r[M.PHYSICS_FAILED] for r in rows if r.get(M.PHYSICS_FAILED) is not None]
    frac = float(np.mean(fracs)) if fracs else 0.0
    if frac <= PHYSICS_WARN_FRAC:
        return None
    return (f"\nwarning: {frac:.2%} of the env-steps of iterations {rows[0]['iteration']}-{rows[-1]['iteration']} "
            "failed in the physics (a NaN, or a joint or base speed above env.physics.max_speed): each was reset as a "
            "termination, so they cost episodes, not the reward's scale. MJX-Warp's capsule-heightfield collider "
            "does this now and then (docs/RESULTS.md, fourteenth session); env.physics.impl=jax does not. "
            "Read physics/failed in metrics.jsonl.")


# the share of env-steps whose contacts filled env.physics.max_contacts (`physics/contacts_capped`)
# in a chunk above which training warns once
CAPPED_WARN_FRAC = 1e-4


def contacts_capped_warning(rows: Sequence[dict], max_contacts: int) -> str | None:
    """The warning to log when a chunk's rows show more than CAPPED_WARN_FRAC of the env-steps with
    every contact slot `env.physics.max_contacts` keeps active (its shallowest contacts may have
    been dropped), else None."""
    fracs = [r[M.PHYSICS_CONTACTS_CAPPED] for r in rows if r.get(M.PHYSICS_CONTACTS_CAPPED) is not None]
    frac = float(np.mean(fracs)) if fracs else 0.0
    if max_contacts <= 0 or frac <= CAPPED_WARN_FRAC:
        return None
    return (f"\nwarning: {frac:.2%} of the env-steps of iterations {rows[0]['iteration']}-{rows[-1]['iteration']} "
            f"had all {max_contacts} contact slots of env.physics.max_contacts active: MJX-JAX may have dropped the "
            "shallowest contacts there (fewer contact points than the scene makes, so other contact forces than "
            f"uncapped). Set env.physics.max_contacts={2 * max_contacts} or more (0 keeps every slot; a new run: the "
            "data's shapes change), or measure what the terrain needs with `python -m swaqjax.eval --run RUN --set "
            "env.physics.max_contacts=0` (its contacts line). Read physics/contacts_capped in metrics.jsonl.")


def kept_text(runs: Sequence[Run], saved: int | None, resume_command: str) -> str:
    """What an abort keeps: the checkpoint(s) of iteration `saved`, and how to go on."""
    if saved is None:
        return "no checkpoint was written yet; start again with the same command"
    if len(runs) == 1:
        where = f"the checkpoint of iteration {saved} in {runs[0].dir / 'checkpoints'} is kept"
    else:
        where = (f"the checkpoints of iteration {saved} in "
                 f"{', '.join(str(r.dir / 'checkpoints') for r in runs)} are kept")
    return f"{where}; continue with: {resume_command}"


def _diverged_text(runs: Sequence[Run], bad: dict[int, int]) -> str:
    """The TrainingDiverged message; `bad` maps a run's index to its first non-finite iteration."""
    first = min(bad.values())
    last = runs[0].ckpt.latest_iteration()
    good = "iteration " + str(last) if last is not None else "none"
    fix = "Lower ppo.learning_rate or check the env (per-term rewards in metrics.jsonl)."
    if len(runs) == 1:
        return (f"NaN/inf in the loss at iteration {first}: training stopped; the last good checkpoint is "
                f"{good} in {runs[0].dir / 'checkpoints'}. {fix}")
    which = ", ".join(f"{runs[i].label} ({runs[i].dir}) at iteration {it}" for i, it in sorted(bad.items()))
    return (f"NaN/inf in the loss of {which}: training stopped for all {len(runs)} seeds at iteration {first}; "
            f"the last good checkpoint of every seed is {good}. {fix} The other seeds go on without the "
            "diverged one(s) if you leave them out of --seeds when resuming.")


def _timed_rows(metrics: Any, first: int, seconds: float, length: int, batch: int) -> list[dict]:
    rows = chunk_to_rows(metrics, first)
    for r in rows:
        r[M.ITERATION_S] = seconds / length
        r[M.TRANSITIONS_PER_S] = batch * length / seconds  # this run's own transitions per wall second
    return rows


def _run_chunk(step: Any, ts: Any) -> tuple[Any, dict]:
    """One compiled chunk on `ts` (donated) -> (new state on device, metrics on the host)."""
    new_ts, metrics = step(ts)
    return new_ts, jax.device_get(metrics)


def _open_writers(runs: Sequence[Run], start: int, resume: bool, log: Any) -> None:
    """Each run's metrics file (cut back to `start` on a resume) and TensorBoard events."""
    for r in runs:
        r.writer = MetricsWriter(r.dir / "metrics.jsonl", resume_from=start if resume else 0)
        r.board = TensorBoardWriter.create(r.dir, purge_step=start if resume else None,
                                           log=log if r is runs[0] else None)


def _close_writers(runs: Sequence[Run]) -> None:
    for r in runs:
        if r.writer is not None:
            r.writer.close()
        if r.board is not None:
            r.board.close()


def _stop_if_diverged(runs: Sequence[Run], per_run: Sequence[list[dict]]) -> None:
    """TrainingDiverged if any run's loss is NaN/inf in this chunk, after writing every run's
    rows before the first such iteration (what an uninterrupted run to there wrote)."""
    bad = {i: next(r["iteration"] for r in rows if r.get(M.LOSS_TOTAL) is None)
           for i, rows in enumerate(per_run) if any(r.get(M.LOSS_TOTAL) is None for r in rows)}
    if not bad:
        return
    for r, rows in zip(runs, per_run):
        r.writer.write([row for row in rows if row["iteration"] < min(bad.values())])
    raise TrainingDiverged(_diverged_text(runs, bad))


def _record(runs: Sequence[Run], per_run: Sequence[list[dict]]) -> None:
    """Each run's rows to its metrics file and TensorBoard events."""
    for r, rows in zip(runs, per_run):
        r.writer.write(rows)
        if r.board is not None:
            r.board.write(rows)


def _warn(cfg: C.TrainConfig, runs: Sequence[Run], per_run: Sequence[list[dict]], log: Any) -> None:
    """The clipped-reward, action-std, physics-failure, mean-beyond-clip and capped-contacts warnings, each once per run (naming
    the run in a group)."""
    initial_std = math.exp(cfg.network.init_log_std)
    checks = {"clipped": clipped_reward_warning,
              "std": lambda rows: action_std_warning(rows, initial_std, cfg.ppo.entropy_coef),
              "physics": physics_failure_warning, "mean_clip": mean_beyond_clip_warning,
              "capped": lambda rows: contacts_capped_warning(rows, cfg.env.physics.max_contacts)}
    for r, rows in zip(runs, per_run):
        for name, check in checks.items():
            warning = None if name in r.warned else check(rows)
            if warning:
                log(warning.replace("\nwarning:", f"\nwarning ({r.label}, {r.dir}):") if r.label else warning)
                r.warned.add(name)


def run(cfg: C.TrainConfig, ts: Any, start: int, runs: Sequence[Run], program: Program, stop: Interrupts,
        state: dict, progress: list, chunk: int, resume: bool, log: Any, progress_stream, t_start: float,
        time_limit_s: float | None) -> Any:
    """Train `ts` (all runs at iteration `start`) to `cfg.iterations`; returns the final state.

    `state["saved"]` is kept at the iteration of the checkpoints on disk (what an abort keeps);
    `progress` receives the Progress (for `Interrupts.before_exit`). Raises TrainingDiverged on
    a NaN/inf loss (every run's rows before it written), what `program.check` raises (that
    chunk's rows unwritten, no checkpoint of it) and TrainingInterrupted on Ctrl-C.
    """
    backend = jax.default_backend()
    _open_writers(runs, start, resume, log)
    progress.append(Progress(cfg.iterations, start=start, stream=progress_stream))
    compiled: dict[int, Any] = {}
    compile_s = 0.0
    it = start

    def save() -> None:
        stop.run(lambda: [r.ckpt.save(it, program.view(x)) for r, x in zip(runs, program.split(ts))])
        state["saved"] = it
        stop.pending = False

    def halt(why: str) -> None:
        """Stop here: checkpoint what is not saved yet, say how to continue; raise on a Ctrl-C."""
        if stop.pending:
            save()
        progress[0].close()
        what = "checkpoint" if len(runs) == 1 else f"the checkpoints of the {len(runs)} seeds"
        log(f"\n{why}: saved {what} at iteration {it}; continue with: {program.resume_command}")
        if stop.requested:
            raise TrainingInterrupted(it, [r.dir for r in runs])

    try:
        for length in schedule(start, cfg.iterations, chunk, cfg.checkpoint_every):
            if length not in compiled:
                t0 = time.perf_counter()
                log(f"compiling the {length}-iteration training step"
                    + (f" of {len(runs)} seeds" if len(runs) > 1 else "")
                    + (" (a minute or two on a CPU)" if backend == "cpu" and not compiled else ""))
                fn = program.make_chunk(length)
                compiled[length] = stop.run(lambda: fn.lower(ts).compile())
                compile_s = time.perf_counter() - t0
            if stop.requested:  # a Ctrl-C between two chunks (or while compiling one): no new chunk
                stop.announce()
                halt("interrupted")
            step = compiled[length]
            stop.pending = True
            t0 = time.perf_counter()
            new_ts, metrics = stop.run(lambda: _run_chunk(step, ts))
            seconds = time.perf_counter() - t0
            per_run = [_timed_rows(m, it, seconds, length, cfg.batch_size) for m in program.split(metrics)]
            _stop_if_diverged(runs, per_run)
            program.check(new_ts, f"iterations {it}-{it + length - 1}")  # nothing of this chunk is kept
            first = it == start
            ts, it = new_ts, it + length
            _record(runs, per_run)
            progress[0].update(it - 1, per_run[0], seconds, per_run=per_run if len(runs) > 1 else None)
            if first:
                progress[0].close()
                log(console.first_timing(cfg, seconds / length, compile_s, cfg.iterations - it, backend,
                                         runs=len(runs)))
            _warn(cfg, runs, per_run, log)
            if it % cfg.checkpoint_every == 0 or it == cfg.iterations:
                save()
            stop.announce()
            if stop.requested:
                halt("interrupted")
            if time_limit_s is not None and time.perf_counter() - t_start > time_limit_s:
                halt(f"time limit of {time_limit_s:.0f} s reached")
                break
    finally:
        progress[0].close()
        _close_writers(runs)
    return ts
