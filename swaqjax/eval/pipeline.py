"""`evaluate()`: one evaluation, step by step -- open the run or policy folder (load.py), build
the trainer, eval env and jitted rollout (kept between calls: `clear_cache` drops them), take
the deployed actor variables, roll out the env layout (tiles.py, rollout.py), assemble the report
(report.py), render the video and write eval.json and the plots (plots.py).
"""

from __future__ import annotations

import dataclasses
import json
import math
import time
from pathlib import Path
from typing import Any, Callable, NamedTuple, Sequence

import jax
import jax.numpy as jnp
import numpy as np

from swaqjax import config as C
from swaqjax.complexity import network_complexity, param_count
from swaqjax.env import LocomotionEnv
from swaqjax.env.backend import with_default_impl, raise_on_overflow
from swaqjax.eval import report as R
from swaqjax.eval.load import find_checkpoint, load_policy, load_run, restore_params, with_eval_overrides
from swaqjax.eval.plots import render_episode, write_plots
from swaqjax.eval.rollout import _Segmented, episode_keys
from swaqjax.eval.tiles import (DEFAULT_COMMAND, DEFAULT_EPISODES, DEFAULT_MAX_SECONDS, EnvLayout, env_layout,
                                eval_env_config, max_envs, parse_types, parse_video_tile, resolve_levels,
                                resolve_types, type_columns)
from swaqjax.networks.swaq import deployed_params, is_training_only_name


class _Prepared(NamedTuple):
    tr: Any  # swaqjax.train.Trainer (training env: restore target)
    env: LocomotionEnv  # eval env (fixed command)
    run: _Segmented  # the jitted rollout, in segments with progress lines


class _Source(NamedTuple):
    """What is evaluated: a run's checkpoint or a policy folder, as `_open_source` found it."""

    cfg: C.TrainConfig  # with the overrides, for this machine
    iteration: int | None  # the checkpoint (a policy folder's: the one it was exported from)
    run_dir: Path | None  # None for a policy folder
    label: Path  # the run dir or the policy folder (log lines, errors)
    out_dir: Path
    shipped: tuple | None  # (config, deployed actor variables, contract) of a policy folder


_CACHE: dict[tuple, _Prepared] = {}


def _prepare(cfg: C.TrainConfig, command: float, max_seconds: float, randomization: bool,
             num_envs: int, sample: float | None = None, hold_heading: bool = False) -> _Prepared:
    """Trainer, eval env (for at most `num_envs` envs: MJX-Warp sizes its contact array by them)
    and the jitted rollout; the last one is kept, so evaluating several checkpoints of one run
    (or the same one twice) in one process compiles once."""
    from swaqjax.train import build_trainer

    device = jax.local_devices()[0]
    key = (json.dumps(C.to_dict(cfg), sort_keys=True), float(command), float(max_seconds), bool(randomization),
           str(device), int(num_envs), sample, bool(hold_heading))
    if key in _CACHE:
        return _CACHE[key]
    tr = build_trainer(cfg, devices=[device])
    env_cfg = dataclasses.replace(eval_env_config(cfg.env, command, max_seconds, randomization, hold_heading),
                                  num_envs=num_envs)
    env = LocomotionEnv(tr.env.robot, env_cfg, grid=tr.env.grid)
    steps = max(int(round(max_seconds / env.dt)), 1)
    run = _Segmented(env, tr.policy.actor, tr.policy.method, steps, sample=sample)
    _CACHE.clear()
    _CACHE[key] = _Prepared(tr, env, run)
    return _CACHE[key]


def action_sample(stochastic: bool, max_action_std: float) -> float | None:
    """The rollout's `sample`: None (the mean action), or the bound on each joint's std of the
    drawn actions (math.inf: none). ValueError for a negative bound, or a bound without `stochastic`."""
    if max_action_std < 0:
        raise ValueError(f"--max-action-std must be >= 0 (0: the policy's own std), got {max_action_std:g}")
    if not stochastic:
        if max_action_std:
            raise ValueError("--max-action-std bounds the noise of --stochastic: pass both, or neither for the "
                             "deployed mean action")
        return None
    return float(max_action_std) if max_action_std > 0 else math.inf


def clear_cache() -> None:
    """Drop the trainer / env / compiled rollout kept between `evaluate` calls."""
    _CACHE.clear()


def _check_arguments(run_dir: Any, policy: Any, checkpoint: int | None, episodes_per_tile: int,
                     max_seconds: float) -> None:
    """ValueError for arguments that contradict each other or are out of range (before any loading)."""
    if (run_dir is None) == (policy is None):
        raise ValueError("evaluate: give a run directory (--run) or a policy folder (--policy), not both or neither")
    if int(episodes_per_tile) < 1:
        raise ValueError(f"episodes_per_tile = {episodes_per_tile}: must be at least 1")
    if not float(max_seconds) > 0:
        raise ValueError(f"max_seconds = {max_seconds}: must be > 0")
    if policy is not None and checkpoint is not None:
        raise ValueError("--checkpoint goes with --run: a policy folder holds one checkpoint")


def _open_source(run_dir: Path | str | None, policy: Path | str | None, checkpoint: int | None,
                 out_dir: Path | str | None, overrides: Sequence[str]) -> _Source:
    """The config (overridden, for this machine), checkpoint and output folder of what is evaluated."""
    if policy is not None:
        folder = Path(policy)
        shipped = load_policy(folder)
        out = Path(out_dir) if out_dir is not None else Path("runs") / f"{folder.name}_eval"
        cfg = C.validate(with_eval_overrides(with_default_impl(shipped[0]), overrides))
        return _Source(cfg, shipped[2]["source"].get("checkpoint"), None, folder, out, shipped)
    run_dir = Path(run_dir)
    out = Path(out_dir) if out_dir is not None else run_dir
    cfg = C.validate(with_eval_overrides(with_default_impl(load_run(run_dir)), overrides))
    return _Source(cfg, find_checkpoint(run_dir, cfg, checkpoint), run_dir, run_dir, out, None)


def _deployed_actor(tr: Any, src: _Source) -> tuple[dict, int]:
    """(the actor variables that are evaluated, the number of training-only params removed)."""
    if src.shipped is None:
        params = restore_params(tr, src.run_dir, src.iteration)
        actor_vars = deployed_params(params["actor"])
        n_removed = param_count(params["actor"]) - param_count(actor_vars)
    else:  # placed as restore_params places them, so the rollout compiled for the run is reused
        replicated = jax.sharding.NamedSharding(tr.mesh, jax.sharding.PartitionSpec())
        actor_vars = jax.device_put(src.shipped[1], replicated)
        n_removed = int(src.shipped[2]["source"].get("params_removed") or 0)
    leaked = _training_only(actor_vars)
    if leaked:  # deployed_params must have dropped them; fail loudly rather than evaluate a training net
        raise RuntimeError(f"training-only params {leaked} survived deployed_params: refusing to evaluate them")
    return actor_vars, n_removed


def _training_only(actor_vars: dict) -> list[str]:
    """The training-only submodules (decoder_*, logvar_*) among the actor's params."""
    return sorted(k for k in actor_vars.get("params", actor_vars) if is_training_only_name(k))


def _timing(t0, t1, t2, t3, t4) -> dict[str, float]:
    return {"build_s": t1 - t0, "restore_s": t2 - t1, "rollout_s": t3 - t2, "video_s": t4 - t3,
            "total_s": time.perf_counter() - t0}


def _roll_out(prep: _Prepared, actor_vars: dict, layout: EnvLayout, seed: int, num_levels: int, where: str,
              log) -> tuple[dict[str, np.ndarray], np.ndarray, np.ndarray]:
    """The envs of `layout` rolled out: (`_Stats` as numpy arrays [N], video qpos [T+1, nq],
    whether the video episode runs [T+1]). CapacityOverflow if MJX-Warp dropped contacts."""
    type_idx, col_arr, lvl_arr, ep_arr = layout.arrays()
    stats, frames, alive, overflow = prep.run(
        actor_vars, episode_keys(seed, type_idx, lvl_arr, ep_arr), jnp.asarray(lvl_arr), jnp.asarray(col_arr),
        jnp.asarray(layout.video_index, jnp.int32), layout.tiles(num_levels), log)
    raise_on_overflow(overflow, prep.env.em.capacity, prep.env.em.capacity_bound, where)
    stats = {k: np.asarray(v) for k, v in jax.device_get(stats)._asdict().items()}
    return stats, np.asarray(frames), np.asarray(alive)


def _training(src: _Source) -> dict | None:
    """eval.json's "training": the run's metrics.jsonl summary, or the one a policy folder carries."""
    if src.shipped is None:
        return R.training_summary(src.run_dir / "metrics.jsonl")
    return src.shipped[2]["source"].get("training")


def evaluate(
    run_dir: Path | str | None = None,
    checkpoint: int | None = None,
    levels: Any = None,
    types: Any = None,
    episodes_per_tile: int = DEFAULT_EPISODES,
    command: float = DEFAULT_COMMAND,
    max_seconds: float = DEFAULT_MAX_SECONDS,
    randomization: bool = True,
    seed: int = 0,
    video: Path | str | None = None,
    video_tile: str | None = None,
    frames_png: Path | str | None = None,
    plots: bool = True,
    out_dir: Path | str | None = None,
    write: bool = True,
    overrides: Sequence[str] = (),
    log: Callable[[str], Any] = lambda s: None,
    policy: Path | str | None = None,
    stochastic: bool = False,
    max_action_std: float = 0.0,
    hold_heading: bool = False,
) -> dict:
    """Evaluate checkpoint `checkpoint` (latest if None) of `run_dir`; return the eval.json dict.
    (Long for its signature and this docstring; the body is the named steps, in order.)

    Or, with `policy` instead of `run_dir`, the policy folder `policy` (python -m swaqjax.export:
    its config.json and params.npz; no run directory, checkpoint or optimiser state needed);
    `out_dir` then defaults to runs/<folder name>_eval and there are no training curves.

    `levels`: None (DEFAULT_NUM_LEVELS spread over the grid), "all", "0,3" or a list of ints.
    `types`: None (every terrain type of the grid), "stairs_up,stairs_down" or a list of names.
    With `write`, writes `eval.json` and (with `plots`) `eval_success.png` into `out_dir`
    (default `run_dir`) and the training curves into `run_dir`. `video`: path of an mp4 of one
    episode (`video_tile` "TYPE:LEVEL", default stairs_up at the middle evaluated level);
    `frames_png`: that episode as one PNG contact sheet (`render.contact_sheet`, a frame every 2 s).
    `overrides`: "env.physics.solver_iterations=2"-style changes to the run's env (physics,
    terrain, randomisation, noise only; see `with_eval_overrides`), e.g. to test a policy under
    other solver settings or friction ranges.
    `stochastic`: actions drawn as in training (mean + std * N(0, 1), what the curriculum
    promotes and demotes on) instead of the deployed mean; `max_action_std` (> 0) bounds each
    joint's std of that draw, as `ppo.max_action_std` would have in training.
    `hold_heading`: the yaw-rate command steers each robot back to its spawn heading, as
    training's heading commands do (`eval_env_config`), instead of a fixed 0.
    Raises FileNotFoundError (no run dir), CheckpointError (no config / no checkpoint / no such
    iteration / corrupt checkpoint), ValueError (bad levels, types, episodes, video tile).
    """
    t_start = time.perf_counter()
    _check_arguments(run_dir, policy, checkpoint, episodes_per_tile, max_seconds)
    sample = action_sample(stochastic, max_action_std)
    src = _open_source(run_dir, policy, checkpoint, out_dir, overrides)
    num_levels = src.cfg.env.terrain.num_levels
    level_list = resolve_levels(levels, num_levels)
    type_list = parse_types(types)
    rendered = video is not None or frames_png is not None
    vtile = parse_video_tile(video_tile, level_list, num_levels) if rendered else None

    prep = _prepare(src.cfg, command, max_seconds, randomization, max_envs(level_list, episodes_per_tile), sample,
                    hold_heading)
    tr, env = prep.tr, prep.env
    t_built = time.perf_counter()
    actor_vars, n_removed = _deployed_actor(tr, src)
    t_restored = time.perf_counter()

    cols = type_columns(env.grid.col_types)
    layout = env_layout(cols, level_list, episodes_per_tile, vtile, type_list)
    steps = prep.run.num_steps
    log(f"evaluating {src.label} checkpoint {src.iteration}: {len(layout.present)} terrain types x levels "
        f"{level_list} x {episodes_per_tile} episode(s) = {len(layout.rows)} envs, {steps} steps "
        f"({steps * env.dt:g} s), command v_x = {command:g} m/s{', the spawn heading held' if hold_heading else ''}, randomization {'on' if randomization else 'off'}, "
        f"physics MJX-{env.impl}, {R.actions_text(sample)}")
    stats, frames, alive = _roll_out(prep, actor_vars, layout, seed, num_levels, f"evaluating {src.label}", log)
    t_rolled = time.perf_counter()

    results, summary = R.tile_results(stats, layout, cols, level_list, env.dt)
    complexity = network_complexity(src.cfg.method, src.cfg.network, env.action_size, env.observation_size,
                                    env.target_dims)
    report = R.new_report(
        src.cfg, str(src.run_dir) if src.shipped is None else src.shipped[2]["source"].get("run"),
        None if src.shipped is None else str(src.label), src.iteration,
        R.settings(src.cfg, env, level_list, episodes_per_tile, command, max_seconds, randomization, seed,
                   len(layout.rows), overrides, sample, layout.present, resolve_types(None, cols)),
        R.deployed_policy(type(tr.policy.actor).__name__, param_count(actor_vars), n_removed,
                          len(_training_only(actor_vars)), complexity, deterministic=sample is None),
        results, summary, _training(src), complexity)
    if vtile is not None:
        report["video"] = render_episode(env, frames, alive, video, vtile, log, sheet=frames_png)
    t_video = time.perf_counter()

    if write:
        src.out_dir.mkdir(parents=True, exist_ok=True)
        if plots:
            report["plots"] = write_plots(report, src.run_dir, src.out_dir, log)
    report["timing"] = _timing(t_start, t_built, t_restored, t_rolled, t_video)  # total_s: the plots included
    if write:
        report["json"] = str(R.write_eval_json(report, src.out_dir))
    return report
