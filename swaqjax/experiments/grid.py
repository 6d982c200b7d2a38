"""The run grid: every (method, seed) run of the paper protocol, trained or resumed in order.

    plan = plan_grid("g1", ["swaq", "dwaq"], [0, 1, 2])         # what exists, what is left
    result = run_grid(plan, time_limit_s=3600, log=print)       # train it, as far as the time allows

`plan_grid` names each run `runs/<robot>_<method>_s<seed>[_<tag>]` (swaqjax.experiments.runs),
orders the methods by the paper's priority (`paper.PRIORITY`: SWAQ, DWAQ, height-map PPO-LSTM,
PPO-MLP, causal Transformer, the ablations) and the seeds within a method, and looks at each run
directory: no checkpoint -> "new", a checkpoint short of `iterations` -> "resume", else "finished".
A run whose saved config differs from the planned one (other than `train.RESUME_MAY_CHANGE`) is
refused before anything trains: it would mix protocols in one table.

`run_grid` skips finished runs and trains the others in plan order, in groups
(`group_runs`): a group is trained by ONE call of `train_group`: one run, or with
`seeds_together` the runs of one method that start from the same iteration, trained as several
seeds in one program (`swaqjax.train.train_seeds`). Around each call the grid writes the sessions of its
runs (`runs.sessions.jsonl`: card, commit, command), and after it keeps every run that finished
(`keep.keep_run`, into results/). A time limit for the whole grid is passed down as what is left of
it: a run stops after the chunk that crosses it, with a checkpoint (train's `time_limit_s`), and
no run starts whose measured start-up (env build + compile, from its method's earlier sessions
on this card) would not fit in the time left; so every run stays resumable and the same command
continues the grid. Progress: before each group the grid prints which run, how many are done, and
the grid's ETA from measured rates (`estimate`).
"""

from __future__ import annotations

import dataclasses
import time
import uuid
from pathlib import Path
from typing import Any, Callable, NamedTuple, Sequence

from swaqjax import config as C
from swaqjax.checkpoint import check_resume_config
from swaqjax.experiments import outcomes as O
from swaqjax.experiments import paper as P
from swaqjax.experiments import runs as R
from swaqjax.metrics import format_hms, read_metrics
from swaqjax.methods import METHODS


@dataclasses.dataclass(frozen=True)
class PlannedRun:
    """One (method, seed) run of the grid: its config, directory, latest checkpoint, and the
    checkpoint it is kept at in results/ (a run finished on another machine)."""

    name: str
    method: str
    seed: int
    run_dir: Path
    cfg: C.TrainConfig
    done: int | None  # latest checkpointed iteration in run_dir; None: no checkpoint
    kept: int | None = None  # the checkpoint its kept folder holds; None: not kept
    kept_dir: Path | None = None  # its kept folder (results/<robot>/<name>)
    waiting: str | None = None  # why it cannot train here: kept further than this machine has its checkpoint

    @property
    def state(self) -> str:
        """"finished" (trained, here or in a kept folder, to `iterations`), "waiting" (kept further
        than here, its checkpoint not on this machine: `waiting` says how to bring it), "resume" (a
        checkpoint short of `iterations`) or "new" (no checkpoint)."""
        if max(self.done or 0, self.kept or 0) >= self.cfg.iterations:
            return "finished"
        if self.waiting:
            return "waiting"
        return "new" if self.done is None else "resume"

    @property
    def trainable(self) -> bool:
        """Whether the grid trains it on this machine ("new" or "resume")."""
        return self.state in ("new", "resume")

    @property
    def left(self) -> int:
        """Iterations still to train."""
        return self.cfg.iterations - (self.done or 0) if self.trainable else 0

    def refreshed(self) -> "PlannedRun":
        """The same run with its latest checkpoint read again."""
        steps = R.checkpoint_iterations(self.run_dir) if self.run_dir.is_dir() else []
        return dataclasses.replace(self, done=steps[-1] if steps else None)


def order_methods(methods: Sequence[str]) -> list[str]:
    """`methods` (duplicates dropped) in the paper's priority order; others after, as given.
    ValueError naming an unknown method."""
    bad = [m for m in methods if m not in METHODS]
    if bad:
        raise ValueError(f"unknown method(s) {bad}; known methods: {', '.join(METHODS)}")
    unique = list(dict.fromkeys(methods))
    rank = {m: i for i, m in enumerate(P.PRIORITY)}
    return sorted(unique, key=lambda m: (rank.get(m, len(rank)), unique.index(m)))


def planned_config(robot: str, method: str, seed: int, preset: str = "paper",
                   overrides: Sequence[str] = ()) -> C.TrainConfig:
    """The config of one grid run: the preset for (robot, method) with `seed` and `overrides`, its
    physics impl resolved for this machine as train records it."""
    from swaqjax.env.backend import with_resolved_impl

    return with_resolved_impl(C.validate(C.apply_overrides(C.preset(robot, method, preset),
                                                           [f"seed={int(seed)}", *overrides])))


def _check_saved(run: PlannedRun, where: Path) -> None:
    """ValueError if the config saved in `where` (the run dir or its kept folder) is another protocol.
    The physics impl is no protocol: a run finished on Warp counts on a machine without it (a
    resume on another impl is refused by the trainer itself)."""
    from swaqjax.train import RESUME_MAY_CHANGE

    try:
        check_resume_config(where, C.to_dict(run.cfg), ignore=(*RESUME_MAY_CHANGE, "env.physics.impl"),
                            complete=lambda saved: C.to_dict(C.from_dict(C.TrainConfig, saved)))
    except ValueError as e:
        raise ValueError(f"{e}\n(the grid trains one protocol per run name: pass the run's original --set / --preset, "
                         "or --tag NAME to start a separate grid of runs)") from None


def _kept_checkpoint(results_root: Path | None, robot: str, name: str) -> tuple[Path | None, int | None]:
    """(the kept folder, the checkpoint it holds) of a run, or (None, None) if it is not kept."""
    if results_root is None:
        return None, None
    path = R.results_dir_for(results_root, robot) / name
    if not (path / R.KEPT_MANIFEST).is_file():
        return None, None
    return path, R.read_kept_dir(path).done


def _restored(run: PlannedRun, kept_dir: Path, kept: int, log: Any) -> PlannedRun:
    """`run`, kept at checkpoint `kept` further than its run dir has trained, with the kept
    checkpoint restored into its run dir (`keep.restore_run`); ValueError if the kept folder has
    no resume pack of that checkpoint."""
    from swaqjax.experiments.keep import restore_run

    resume = R.read_kept_manifest(kept_dir).get("resume") or {}
    if resume.get("checkpoint") != kept:
        raise ValueError(
            f"{run.name} is kept at iteration {kept} in {kept_dir}, short of iterations = {run.cfg.iterations}, "
            f"without its checkpoint, and {run.run_dir} has no checkpoint that far: keep it with "
            f"`python -m swaqjax.experiments keep --resumable --run DIR` where it trained (or bring its latest "
            f"checkpoint back to {run.run_dir}/checkpoints: experiments/gpu/pack_run.sh) to train it further, or "
            f"pass --iterations {kept}")
    restore_run(kept_dir, run.run_dir.parent, force=True, log=log)
    return run.refreshed()


def plan_grid(robot: str, methods: Sequence[str], seeds: Sequence[int], preset: str = "paper",
              overrides: Sequence[str] = (), runs_dir: Path = R.RUNS_DIR, tag: str = "",
              results_root: Path | None = R.RESULTS_DIR, log: Any = print) -> list[PlannedRun]:
    """The grid's runs in training order (module docstring); a run kept finished in
    `results_root` (trained on another machine) counts as finished, and one kept resumable
    (`keep --resumable`) further than `runs_dir` holds it is restored there first (logged). A
    run kept further than `runs_dir` holds it without its checkpoint (kept without `--resumable`,
    or its pack moved out of the tree) is "waiting": logged with how to bring the checkpoint, not
    trained, the other runs go on. ValueError for an unknown method or robot, a bad override,
    repeated seeds, or an existing (or kept) run trained with other settings."""
    if not seeds:
        raise ValueError("--seeds: give at least one seed")
    if len(set(seeds)) != len(seeds):
        raise ValueError(f"--seeds {list(seeds)}: a seed is repeated")
    if tag and ("/" in tag or tag != tag.strip()):
        raise ValueError(f"--tag {tag!r}: a run-name suffix without '/' or spaces")
    plan = []
    for method in order_methods(methods):
        for seed in seeds:
            cfg = planned_config(robot, method, seed, preset, overrides)
            name = R.run_name(robot, method, seed, tag)
            kept_dir, kept = _kept_checkpoint(results_root, robot, name)
            run = PlannedRun(name, method, int(seed), Path(runs_dir) / name, cfg, None, kept, kept_dir).refreshed()
            if run.done is not None:
                _check_saved(run, run.run_dir)
            if kept_dir is not None:
                _check_saved(run, kept_dir)
                if run.state != "finished" and (run.done or 0) < kept:
                    try:
                        run = _restored(run, kept_dir, kept, log)
                    except (ValueError, FileNotFoundError) as e:
                        run = dataclasses.replace(run, waiting=str(e))
                        log(f"grid: {name} waits (not trained here): {e}")
            plan.append(run)
    return plan


def group_runs(runs: Sequence[PlannedRun], seeds_in_one_program: bool = False) -> list[list[PlannedRun]]:
    """The unfinished `runs` as groups for `train_group`, in plan order: one run per group, or
    with several seeds in one program, the runs of one method that start from the same iteration."""
    together = seeds_in_one_program
    groups: list[list[PlannedRun]] = []
    for run in (r for r in runs if r.trainable):
        last = groups[-1][-1] if groups else None
        if together and last is not None and last.method == run.method and last.done == run.done:
            groups[-1].append(run)
        else:
            groups.append([run])
    return groups


def train_group(runs: Sequence[PlannedRun], time_limit_s: float | None, log: Any) -> None:
    """Train (or resume) the runs of one group, each up to its config's iterations.

    A group of one run is `swaqjax.train.train`; a group of several (`group_runs` with
    `seeds_in_one_program`: one method, configs that differ only in the seed, all at the same
    checkpoint) is ONE `swaqjax.train.train_seeds` program. `time_limit_s` is what is left of the
    grid's limit (None: no limit): the runs stop after the chunk that crosses it, with a
    checkpoint. Ctrl-C raises swaqjax.train.TrainingInterrupted (after the checkpoint) out of here.
    """
    from swaqjax.train import train, train_seeds

    if len(runs) == 1:
        run = runs[0]
        train(run.cfg, run.run_dir, resume=run.state == "resume", log=log, time_limit_s=time_limit_s)
        return
    train_seeds(runs[0].cfg, [r.seed for r in runs], [r.run_dir for r in runs], resume=runs[0].state == "resume",
                log=log, time_limit_s=time_limit_s)


# ----------------------------------------------------------------------------------- rates and ETA


class Rate(NamedTuple):
    """Seconds per iteration of a method and the start-up seconds of a training session
    (env build, restore, compile; None if unknown). `how`: "measured", "measured on DEVICE"
    (another card than this one) or "guessed" (from the paper's training-time ratio)."""

    seconds_per_iteration: float
    startup_s: float | None
    how: str


def _session_startup(sessions: Sequence[dict], rows: Sequence[dict], device: str) -> list[float]:
    """Start-up seconds of the `sessions` of a run on `device`: wall time minus the iterations'
    time (`time/iteration_s` of `rows`) of the iterations the session trained."""
    out = []
    secs = {r["iteration"]: r.get("time/iteration_s") for r in rows}
    for s in R.session_spans(sessions):
        if s.get("device") != device or s.get("wall_s") is None or s.get("to_iteration") is None:
            continue
        trained = [secs.get(i) for i in range(int(s.get("from_iteration") or 0), int(s["to_iteration"]))]
        if trained and all(isinstance(x, (int, float)) for x in trained):
            out.append(max(float(s["wall_s"]) - float(sum(trained)), 0.0))
    return out


def _history(run: PlannedRun) -> tuple[list, list]:
    """(metrics rows, sessions) of a run: from its run directory, else from its kept folder."""
    if (run.run_dir / R.METRICS_FILE).is_file():
        return read_metrics(run.run_dir / R.METRICS_FILE), R.read_sessions(run.run_dir / R.SESSIONS_FILE)
    if run.kept_dir is not None:
        return R.read_gz_metrics(run.kept_dir / R.KEPT_METRICS_FILE), R.read_sessions(run.kept_dir / R.SESSIONS_FILE)
    return [], []


def measure_rates(plan: Sequence[PlannedRun], device: str) -> dict[str, Rate]:
    """A `Rate` per method of `plan`: measured from its runs' metrics (the median
    `time/iteration_s` of each run's last 100 rows trained alone on their card, averaged over
    runs; a run trained only beside others on one card (pair.sh) counts its time divided by
    their number; runs whose last session was on `device` preferred), else guessed from the
    measured methods and the paper's training-time ratios (`paper.train_time_ratio`; methods the
    paper lacks count as SWAQ)."""
    measured: dict[str, Rate] = {}
    for method in dict.fromkeys(r.method for r in plan):
        here, elsewhere, startup, other, shared_by = [], [], [], None, 1
        for run in (r for r in plan if r.method == method):
            rows, sessions = _history(run)
            alone, shared, n = R.alone_rows(rows, sessions)
            rate = O.seconds_per_iteration(alone)
            if rate is None:
                rate = O.seconds_per_iteration(shared)
                if rate is None:
                    continue
                rate, shared_by = rate / n, max(shared_by, n)
            devices = R.session_devices(sessions)
            last = devices[-1] if devices else R.UNKNOWN_DEVICE
            (here if last == device else elsewhere).append(rate)
            other = other or (last if last != device else None)
            startup += _session_startup(sessions, rows, device)
        boot = sum(startup) / len(startup) if startup else None
        note = "" if shared_by == 1 else f" on a card shared by {shared_by}, / {shared_by}"
        if here:
            measured[method] = Rate(sum(here) / len(here), boot, "measured" + note)
        elif elsewhere:
            measured[method] = Rate(sum(elsewhere) / len(elsewhere), boot, f"measured on {other}" + note)
    out = dict(measured)
    ratio = lambda m: P.train_time_ratio(m) or 1.0  # noqa: E731
    if measured:
        for method in dict.fromkeys(r.method for r in plan):
            if method not in measured:
                guess = [m.seconds_per_iteration * ratio(method) / ratio(k) for k, m in measured.items()]
                boots = [m.startup_s for m in measured.values() if m.startup_s is not None]
                out[method] = Rate(sum(guess) / len(guess), max(boots) if boots else None, "guessed")
    return out


def estimate(runs: Sequence[PlannedRun], rates: dict[str, Rate],
             seeds_in_one_program: bool = False) -> tuple[float | None, list[str]]:
    """(seconds to train the unfinished `runs` at `rates`, including their start-ups where
    measured; None if no method has a rate yet) and the methods whose rate is guessed. With
    `seeds_in_one_program` a group counts once: its runs' rows record the group's iteration time."""
    pending = [r for r in runs if r.trainable]
    if not pending:
        return 0.0, []
    if not rates:
        return None, []
    total = 0.0
    for group in group_runs(pending, seeds_in_one_program):
        rate = rates[group[0].method]
        total += max(r.left for r in group) * rate.seconds_per_iteration + (rate.startup_s or 0.0)
    return total, sorted({r.method for r in pending if rates[r.method].how == "guessed"})


def eta_text(runs: Sequence[PlannedRun], rates: dict[str, Rate], seeds_in_one_program: bool = False) -> str:
    """"grid ETA 3:12:00 (swaq 0.74 s/it measured; dwaq 0.76 s/it guessed)" or why there is none."""
    seconds, _ = estimate(runs, rates, seeds_in_one_program)
    if seconds is None:
        return "grid ETA after the first run has trained (no rate measured yet)"
    methods = dict.fromkeys(r.method for r in runs if r.trainable)
    parts = [f"{m} {rates[m].seconds_per_iteration:.3g} s/it {rates[m].how}" for m in methods]
    return f"grid ETA {format_hms(seconds)}" + (f" ({'; '.join(parts)})" if parts else "")


# ----------------------------------------------------------------------------------- the grid




class GridResult(NamedTuple):
    """What a `run_grid` call left: the plan refreshed, the runs that failed (name -> why),
    and why it stopped early (None: it ran everything)."""

    plan: list
    failed: dict
    stopped: str | None


def summary_text(plan: Sequence[PlannedRun]) -> str:
    """"3 finished, 1 to resume (g1_swaq_s2 at 1200/6000), 4 to start[, 1 waiting (g1_dwaq_s0 kept
    at 500 elsewhere)]"."""
    fin = [r for r in plan if r.state == "finished"]
    res = [r for r in plan if r.state == "resume"]
    new = [r for r in plan if r.state == "new"]
    wait = [r for r in plan if r.state == "waiting"]
    text = f"{len(fin)} finished, {len(res)} to resume"
    if res:
        text += " (" + ", ".join(f"{r.name} at {r.done}/{r.cfg.iterations}" for r in res) + ")"
    text += f", {len(new)} to start"
    if wait:
        text += f", {len(wait)} waiting (" + ", ".join(f"{r.name} kept at {r.kept}, its checkpoint not here"
                                                      for r in wait) + ")"
    return text


def _sessions_start(group: Sequence[PlannedRun], session: str, info: dict, commit: str | None, command: str) -> None:
    for run in group:
        R.record_session_start(run.run_dir, session, run.done or 0, info, commit, command, [r.name for r in group])


def _sessions_end(group: Sequence[PlannedRun], session: str, wall_s: float, status: str) -> list[PlannedRun]:
    after = [r.refreshed() for r in group]
    for run in after:
        R.record_session_end(run.run_dir, session, run.done or 0, wall_s,
                             "finished" if run.state == "finished" else status)
    return after


def diverged_before(run: PlannedRun) -> bool:
    """Whether the last training session of `run` ended at a NaN (resuming would repeat it)."""
    spans = R.session_spans(R.read_sessions(run.run_dir / R.SESSIONS_FILE))
    return bool(spans) and spans[-1].get("status") == "diverged"


def _keep_finished(runs: Sequence[PlannedRun], results_root: Path | None, log: Any) -> list[PlannedRun]:
    """Keep (`keep.keep_run`) every run finished in its run directory whose kept copy is missing
    or older; returns the runs with `kept` brought up to date. A run that cannot be kept (the
    deploy extra missing, an export that fails its parity check) is said so and stays in runs/:
    nothing trained is lost, and `experiments keep --run` keeps it later."""
    from swaqjax.experiments.keep import keep_run

    out = []
    for run in runs:
        if results_root is not None and run.done is not None and run.done >= run.cfg.iterations \
                and run.kept != run.done:
            try:
                keep_run(run.run_dir, results_root, log=log)
            except RuntimeError as e:
                log(f"grid: {run.name} finished but is not kept: {e}")
                out.append(run)
                continue
            run = dataclasses.replace(run, kept=run.done, kept_dir=R.results_dir_for(results_root, run.cfg.robot) / run.name)
        out.append(run)
    return out


def run_grid(plan: Sequence[PlannedRun], time_limit_s: float | None = None, log: Any = print,
             results_root: Path | None = R.RESULTS_DIR, command: str = "", start_guard: bool = True,
             trainer: Callable[[Sequence[PlannedRun], float | None, Any], None] = train_group,
             seeds_in_one_program: bool = False) -> GridResult:
    """Train the unfinished runs of `plan` in order (module docstring) and return what is left.

    `results_root`: keep finished runs there (None: keep nothing). `command`: the command line,
    recorded in the sessions and printed to continue. `start_guard`: start no run whose measured
    start-up exceeds the time left. `trainer`: `train_group` (a test passes a fake).
    `seeds_in_one_program`: train the seeds of a method that start together as one program. A NaN
    (swaqjax.train.TrainingDiverged) fails that run and the grid goes on; Ctrl-C stops the grid
    after the running chunk (TrainingInterrupted propagates, the sessions recorded)."""
    from swaqjax.train import TrainingDiverged

    t_start = time.monotonic()
    info, commit = R.device_info(), R.git_commit()
    plan = [r.refreshed() for r in plan]
    rates = measure_rates(plan, info["device"])
    log(f"grid: {len(plan)} runs on {info['devices']} x {info['device']}: {summary_text(plan)}; {eta_text(plan, rates, seeds_in_one_program)}")
    plan = _keep_finished(plan, results_root, log)
    failed: dict[str, str] = {}
    stopped = None
    groups = group_runs(plan, seeds_in_one_program)
    for group in groups:
        if diverged_before(group[0]):
            failed.update({r.name: "diverged in an earlier session" for r in group})
            log(f"grid: skipping {', '.join(r.name for r in group)}: its last session stopped at a NaN; delete "
                f"{group[0].run_dir} (or its newest checkpoints) to train it again")
            continue
        left = None if time_limit_s is None else time_limit_s - (time.monotonic() - t_start)
        boot = rates.get(group[0].method, Rate(0.0, None, "")).startup_s
        if left is not None and (left <= 0 or (start_guard and boot is not None and boot > left)):
            stopped = (f"time limit of {format_hms(time_limit_s)} reached" if left <= 0 else
                       f"{format_hms(left)} left of the time limit, less than a {group[0].method} start-up "
                       f"({format_hms(boot)} measured)")
            break
        index = [r.name for r in plan].index(group[0].name) + 1
        names = ", ".join(f"{r.name} ({'resume from ' + str(r.done) if r.done else 'new'}, {r.cfg.iterations} it.)"
                          for r in group)
        limit = "" if left is None else f" | time left {format_hms(left)}"
        log(f"\ngrid [{index}/{len(plan)}] {names} | {eta_text(plan, rates, seeds_in_one_program)}{limit}")
        session = uuid.uuid4().hex[:12]
        _sessions_start(group, session, info, commit, command)
        t0 = time.monotonic()
        status = "stopped"
        try:
            trainer(group, left, log)
        except TrainingDiverged as e:
            status = "diverged"
            failed.update({r.name: str(e) for r in group})
            log(f"grid: {', '.join(r.name for r in group)} diverged: {e}; the grid goes on")
        except KeyboardInterrupt:
            _sessions_end(group, session, time.monotonic() - t0, "interrupted")
            raise
        except BaseException as e:
            _sessions_end(group, session, time.monotonic() - t0, f"error: {type(e).__name__}")
            raise
        after = _keep_finished(_sessions_end(group, session, time.monotonic() - t0, status), results_root, log)
        plan = [next((a for a in after if a.name == r.name), r) for r in plan]
        rates = measure_rates(plan, info["device"])
        if any(r.trainable for r in after) and status != "diverged":
            stopped = f"time limit of {format_hms(time_limit_s)} reached" if time_limit_s is not None else "stopped early"
            break
    todo = [r for r in plan if r.trainable and r.name not in failed]
    log(f"\ngrid: {summary_text(plan)}" + (f"; {len(failed)} failed: {', '.join(failed)}" if failed else ""))
    if todo:
        log(f"grid: {stopped or 'stopped'}; every run is resumable: continue with: {command or 'the same command'}")
    for r in (r for r in plan if r.state == "waiting"):
        log(f"grid: {r.name} waits: {r.waiting}")
    return GridResult(plan, failed, stopped if todo else None)
