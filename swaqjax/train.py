"""Training: `python -m swaqjax.train --robot go1 [--method swaq] [--preset paper|smoke] ...`.

The loop reads like prose (rsl_rl): rollout -> GAE -> update -> log -> checkpoint.

* `iteration(trainer, ts)`: one jitted PPO iteration (rollout of T steps of N envs, GAE,
  `num_epochs` x `num_minibatches` updates), returning the new `TrainState` and scalar metrics.
* `make_chunk_fn`: `jax.lax.scan` of `iteration` over a chunk of iterations inside ONE jit, with
  the state buffers donated, compiled ahead of time (timed apart, so the first chunk's time is an
  honest ETA); the host only logs, checkpoints and times between chunks (swaqjax.loop). A chunk
  is 1 iteration on a CPU and 10 on a GPU unless `chunk` is set (`resolve_chunk`).
* `train(cfg, run_dir)` trains one run; `train_seeds(cfg, seeds, run_dirs)` (`--seeds 0 1 2`)
  trains one independent run per seed in ONE program: their states stacked on a leading [S]
  axis (swaqjax.seeds) and the chunk's scan vmapped over it, each run in its own run dir.
* `branch_run(src, iteration, dest, cfg)`: a run dir written as run `src` stood at a checkpoint,
  which a resume continues: a fork under changed settings (`--init-from`, `FORK_MAY_CHANGE`,
  `check_fork_config`) or a portable copy (`experiments keep --resumable`).
* Ctrl-C (swaqjax.interrupt): compiling, chunks and saves run in a worker thread, so the main
  thread takes the signal at once: the first stops after the running chunk with a checkpoint,
  a second quits at once. The messages and the end-of-run summary are in swaqjax.console.
* Envs are sharded over all local devices along the batch axis (`jax.sharding`), parameters
  replicated; XLA inserts the gradient reduction.
"""

from __future__ import annotations

import dataclasses
import math
import shutil
import sys
import time
from functools import partial, reduce
from pathlib import Path
from typing import Any, NamedTuple, Sequence

import jax
import jax.numpy as jnp
import numpy as np
from jax.sharding import Mesh, NamedSharding, PartitionSpec

from swaqjax import config as C
from swaqjax import console
from swaqjax import loop
from swaqjax import metrics as M
from swaqjax import seeds as S
from swaqjax._mjx import warp_notice
from swaqjax.algo import update as U
from swaqjax.algo.gae import compute_gae, normalize
from swaqjax.algo.losses import RunningStats
from swaqjax.algo.rollout import Policy, RolloutCarry, bootstrap_value, rollout
from swaqjax.checkpoint import PORTABLE, Checkpointer, config_diff, read_config, write_config
from swaqjax.env import LocomotionEnv
from swaqjax.env.locomotion import ACTION_CLIP
from swaqjax.env.observations import yaw_of
from swaqjax.env.backend import (overflow_flags, raise_on_overflow, resolve_impl,
                                 with_resolved_impl)
from swaqjax.interrupt import Interrupts
# the host loop's public names, also importable from here as before it moved to swaqjax.loop
from swaqjax.loop import TrainingDiverged, TrainingInterrupted, clipped_reward_warning, resolve_chunk  # noqa: F401
from swaqjax.methods import get_method, make_networks, target_slices
from swaqjax.networks.cudnn_lstm import on_cuda
from swaqjax.robots import get_robot
from swaqjax.types import TrainState

RUNS_DIR = console.RUNS_DIR


class Trainer(NamedTuple):
    """Everything static about a run: config, env, networks, optimiser, device mesh."""

    cfg: C.TrainConfig
    env: LocomotionEnv
    policy: Policy
    optimizer: Any
    recon_index: np.ndarray  # [Y'] indices of the method's targets in y
    recon_groups: dict  # group -> indices into y
    mesh: Mesh


def build_trainer(cfg: C.TrainConfig, devices: Sequence[jax.Device] | None = None, seeds: int = 1) -> Trainer:
    """Validate `cfg` and build the env (terrain, MJX model), networks and optimiser. `seeds`: how
    many runs the program steps together (`train_seeds`), whose envs share MJX-Warp's contact array."""
    C.validate(cfg)
    devices = list(devices if devices is not None else jax.devices())
    if resolve_impl(cfg.env.physics.impl) == "warp" and len(devices) > 1:
        raise ValueError(f"config env.physics.impl = warp runs on one device, not {len(devices)}: MJX-Warp's "
                         "contact array is shared by all envs; use env.physics.impl=jax (or one device)")
    if cfg.ppo.recurrence == "cudnn" and seeds > 1:
        raise ValueError("config ppo.recurrence = 'cudnn' cannot run several seeds in one program (cuDNN's LSTM "
                         "has no vmap rule): use ppo.recurrence=fused or scan with --seeds")
    if cfg.ppo.recurrence == "cudnn" and not on_cuda():
        raise ValueError(f"config ppo.recurrence = 'cudnn' needs a CUDA GPU (this JAX backend is "
                         f"{jax.default_backend()!r}): use ppo.recurrence=scan or fused")
    if cfg.env.num_envs % len(devices):
        raise ValueError(f"config env.num_envs = {cfg.env.num_envs} must be a multiple of the "
                         f"{len(devices)} devices it is sharded over")
    robot, method = get_robot(cfg.robot), get_method(cfg.method)
    env = LocomotionEnv(robot, cfg.env, worlds=seeds * cfg.env.num_envs)
    dims = env.target_dims
    actor, critic = make_networks(method, cfg.network, env.action_size, dims, env.observation_size)
    all_slices = target_slices(get_method("swaq"), dims)
    groups = {g: np.arange(s.start, s.stop) for g, s in all_slices.items()}
    mine = target_slices(method, dims)
    index = np.concatenate([groups[g] for g in mine]) if mine else np.zeros(0, np.int32)
    mesh = Mesh(np.array(devices), ("envs",))
    return Trainer(cfg, env, Policy(actor, critic, method), U.make_optimizer(cfg.ppo), index, groups, mesh)


def init_state(tr: Trainer, key: jax.Array, tiles: tuple[jax.Array, jax.Array] | None = None) -> TrainState:
    """Fresh parameters, optimiser, target statistics, N reset envs and zero recurrent state.
    `tiles` ([N] levels, [N] columns): env i starts on tile (level[i], col[i]) instead of a
    random one at a level up to `max_init_level` (a portable checkpoint's curriculum)."""
    cfg, n = tr.cfg, tr.cfg.env.num_envs
    k_env, k_len, k_actor, k_critic, k_run = jax.random.split(key, 5)
    keys = jax.random.split(k_env, n)
    env_state = jax.vmap(tr.env.reset)(keys) if tiles is None else jax.vmap(tr.env.reset_on)(keys, *tiles)
    # rsl_rl's init_at_random_ep_len: spread the first time-outs over an episode, so resets
    # (and the curriculum) do not all happen in the same iteration. Those shortened first episodes
    # do not move the curriculum (`LocoInfo.judged`): legged_gym's rule would demote them for the
    # distance a whole episode asks for (after a portable restore: ~0.3 levels for ~100 iterations)
    steps = jax.random.randint(k_len, (n,), 0, cfg.env.physics.episode_steps)
    env_state = env_state.replace(info=env_state.info.replace(step=steps, judged=steps == 0))
    obs_dim = {k: v.shape[-1] for k, v in env_state.obs.items()}
    a_carry = tr.policy.actor.initialize_carry(n)
    c_carry = tr.policy.critic.initialize_carry(n)
    first = jnp.ones((1, n), bool)
    actor_in = jnp.zeros((1, n, sum(obs_dim[k] for k in tr.policy.method.actor_inputs)))
    params = {
        "actor": tr.policy.actor.init(k_actor, a_carry, actor_in, first),
        "critic": tr.policy.critic.init(k_critic, c_carry, jnp.zeros((1, n, obs_dim["critic"])), first),
    }
    return TrainState(
        params=params,
        opt_state=tr.optimizer.init(params),
        target_stats=RunningStats.create(env_state.target.shape[-1]),
        learning_rate=jnp.asarray(cfg.ppo.learning_rate, jnp.float32),
        env_state=env_state,
        actor_carry=a_carry,
        critic_carry=c_carry,
        is_first=jnp.ones((n,), bool),
        rng=k_run,
        iteration=jnp.zeros((), jnp.int32),
    )


def init_program(tr: Trainer):
    """`init_state(tr, key)` as one jitted program: key -> TrainState. Eagerly, its ~400 small ops
    compile one at a time (17 s a process on a 2-core CPU, against 5-10 s for the program)."""
    return jax.jit(partial(init_state, tr))


def seed_axis(ts: TrainState) -> bool:
    """Whether `ts` holds several seeds' states stacked on a leading [S] axis (`train_seeds`):
    its iteration counter is then [S], not a scalar."""
    return len(ts.iteration.shape) == 1


def shardings(tr: Trainer, ts: TrainState) -> TrainState:
    """Per-leaf shardings: env-batched leaves split over the `envs` axis, the rest replicated.

    For a state stacked over seeds the env axis is axis 1 (PartitionSpec(None, "envs")): every
    device holds its envs of every seed. Zero-size leaves (the unused mjx.Data fields, e.g. `act`
    [N, 0]) are replicated: XLA returns them replicated whatever they came in as, and a chunk
    whose output shardings differ from its input shardings is compiled a second time when the
    next chunk is called with its output. For the same reason a replicated PRNG key array of
    rank >= 1 (the seeds' keys [S]) is spelled PartitionSpec(None,), as JAX gives it back.
    MJX-Warp's shared buffers (`seeds.shared_leaves`) have no seed axis: split as in one run.
    """
    one_run = NamedSharding(tr.mesh, PartitionSpec("envs"))
    env_axis = NamedSharding(tr.mesh, PartitionSpec(None, "envs")) if seed_axis(ts) else one_run
    replicated = NamedSharding(tr.mesh, PartitionSpec())
    batched = {"env_state", "actor_carry", "critic_carry", "is_first"}

    def leaf(x, shared: bool, split: bool):
        if split and math.prod(x.shape):
            return one_run if shared else env_axis
        if jnp.issubdtype(x.dtype, jax.dtypes.prng_key) and x.shape:  # the seeds' keys [S]
            return NamedSharding(tr.mesh, PartitionSpec(*(None,) * len(x.shape)))
        return replicated

    shared = S.shared_leaves(ts)
    return TrainState(**{
        f.name: jax.tree.map(partial(leaf, split=f.name in batched), getattr(ts, f.name), getattr(shared, f.name))
        for f in dataclasses.fields(ts)
    })


def place(tr: Trainer, ts: TrainState) -> TrainState:
    """Put `ts` on the mesh. Leaves are copied first: the chunk donates its input, and XLA refuses
    to donate one buffer twice (e.g. an LSTM carry whose c and h are the same zeros)."""
    return jax.device_put(jax.tree.map(lambda x: jnp.array(x, copy=True), ts), shardings(tr, ts))


def env_metrics(sums: dict[str, jax.Array], n: int, dt: float) -> dict[str, jax.Array]:
    """Per-iteration scalars from the per-step env sums [T] of the rollout."""
    steps = sums["episode/done"].shape[0] * n
    done = jnp.sum(sums["episode/done"])
    finished = lambda k: jnp.where(done > 0, jnp.sum(sums[k]) / jnp.maximum(done, 1.0), jnp.nan)  # noqa: E731
    out = {k: jnp.sum(v) / steps / dt for k, v in sums.items() if k.startswith("reward/")}
    out["episode/return"] = finished("episode/return")
    out["episode/length"] = finished("episode/length")
    out["episode/terminated_frac"] = jnp.sum(sums["episode/terminated"]) / jnp.maximum(done, 1.0)
    out["episode/finished"] = done
    out["tracking/vx_error"] = jnp.sum(sums["tracking/vx_error"]) / steps
    out[M.PHYSICS_FAILED] = jnp.sum(sums["physics/failed"]) / steps
    out[M.PHYSICS_CONTACTS] = jnp.sum(sums[M.PHYSICS_CONTACTS]) / steps
    out[M.PHYSICS_CONTACTS_MAX] = jnp.max(sums[M.PHYSICS_CONTACTS + M.MAX_SUFFIX])
    out[M.PHYSICS_CONTACTS_CAPPED] = jnp.sum(sums[M.PHYSICS_CONTACTS_CAPPED]) / steps
    return out


def levels_by_type(levels: jax.Array, cols: jax.Array, col_types: np.ndarray) -> dict[str, jax.Array]:
    """{`terrain/level_<type>`: the mean curriculum level of the envs on that type's columns} for
    each terrain type the grid has (levels, cols [N] int; col_types [C], indices into
    TERRAIN_TYPES). Which type holds the mean level down shows here, not in the mean."""
    types = jnp.asarray(col_types)[cols]
    out = {}
    for t in np.unique(col_types):
        on = types == t
        out[M.TERRAIN_LEVEL_PREFIX + C.TERRAIN_TYPES[t]] = (jnp.sum(jnp.where(on, levels, 0)).astype(jnp.float32)
                                                         / jnp.maximum(jnp.sum(on), 1))
    return out


def zero_reward_frac(reward: jax.Array, terminated: jax.Array) -> jax.Array:
    """Share of the non-terminal transitions whose step reward is exactly 0 (reward, terminated [T, N]).

    Under `env.rewards.only_positive_total` these are the steps whose penalties outweighed the
    tracking terms, so the clip removed them: PPO learns nothing from them but falls. Without
    the clip a reward of exactly 0 does not occur, and the share is ~0."""
    alive = ~terminated
    return jnp.sum((reward == 0) & alive) / jnp.maximum(jnp.sum(alive), 1)


def mean_beyond_clip(mean: jax.Array, clip: float) -> jax.Array:
    """The largest share, over joints, of the rollout's steps whose mean action lies beyond the
    env's clip (mean [T, N, A]). A joint above ~0.5 is held at one end of its range by the deployed
    policy (the mean) whatever it observes, while training's draws still move it: the mean drifts
    there when every draw is clipped and its gradient is noise (the Go1's hind calves without
    `ppo.max_action_std`, docs/RESULTS.md, twenty-first session)."""
    return jnp.max(jnp.mean((jnp.abs(mean) > clip).astype(jnp.float32), axis=(0, 1)))


def collect(tr: Trainer, ts: TrainState, key: jax.Array):
    """Rollout of T steps from `ts` -> (carry after, Transition [T, N], env metric sums [T], V(s_T) [N])."""
    start = RolloutCarry(ts.env_state, ts.actor_carry, ts.critic_carry, ts.is_first, key)
    end, traj, sums = rollout(tr.policy, ts.params, jax.vmap(tr.env.step), start, tr.cfg.ppo.num_steps)
    return end, traj, sums, bootstrap_value(tr.policy, ts.params, end)


def learn(tr: Trainer, ts: TrainState, traj, last_value: jax.Array, key: jax.Array):
    """GAE, target statistics and the PPO + reconstruction update on one rollout.

    Returns (UpdateCarry after, new target statistics, mean loss metrics, per-dim recon error [Y]).
    """
    cfg = tr.cfg
    adv, returns = compute_gae(traj.reward, traj.value, traj.terminated, traj.truncated, last_value,
                               cfg.ppo.gamma, cfg.ppo.gae_lambda)
    stats = ts.target_stats.update(traj.target)
    weight = stats.weights(cfg.ppo.target_norm_eps)[tr.recon_index]
    batch = U.Batch(traj, normalize(adv), returns, ts.actor_carry, ts.critic_carry)
    with jax.default_matmul_precision(cfg.ppo.matmul_precision):
        upd, loss_metrics, recon_err = U.update(
            U.UpdateCarry(ts.params, ts.opt_state, ts.learning_rate, key), batch, tr.policy, tr.optimizer,
            jnp.asarray(tr.recon_index), weight, cfg.ppo)
    return upd, stats, loss_metrics, recon_err


def iteration(tr: Trainer, ts: TrainState) -> tuple[TrainState, dict[str, jax.Array]]:
    """One PPO iteration: rollout -> GAE -> target statistics -> update. Pure; jit it."""
    n = tr.cfg.env.num_envs
    rng, k_roll, k_upd = jax.random.split(ts.rng, 3)
    end, traj, sums, last_value = collect(tr, ts, k_roll)
    upd, stats, loss_metrics, recon_err = learn(tr, ts, traj, last_value, k_upd)

    levels = end.env_state.info.level
    metrics = env_metrics(sums, n, tr.env.dt)
    metrics.update(loss_metrics)
    metrics["terrain/mean_level"] = jnp.mean(levels.astype(jnp.float32))
    metrics["terrain/max_level"] = jnp.max(levels).astype(jnp.float32)
    metrics.update(levels_by_type(levels, end.env_state.info.col, tr.env.grid.col_types))
    metrics["value/mean"] = jnp.mean(traj.value)
    std = jnp.exp(upd.params["actor"]["params"]["log_std"])
    metrics[M.ACTION_STD] = jnp.mean(std)
    metrics.update({M.ACTION_STD_PREFIX + name: std[j] for j, name in enumerate(tr.env.robot.joint_names)})
    metrics[M.ZERO_REWARD_FRAC] = zero_reward_frac(traj.reward, traj.terminated)
    metrics[M.MEAN_BEYOND_CLIP] = mean_beyond_clip(traj.mean, ACTION_CLIP)
    for g, idx in tr.recon_groups.items():
        if np.isin(idx, tr.recon_index).all():
            metrics[f"recon/{g}"] = jnp.mean(recon_err[idx])
    new = TrainState(
        params=upd.params, opt_state=upd.opt_state, target_stats=stats, learning_rate=upd.learning_rate,
        env_state=end.env_state, actor_carry=end.actor_carry, critic_carry=end.critic_carry,
        is_first=end.is_first, rng=rng, iteration=ts.iteration + 1,
    )
    return new, metrics


def make_chunk_fn(tr: Trainer, length: int):
    """A jitted `ts -> (ts, metrics [length])` running `length` iterations in one `lax.scan`.

    Given a state stacked over seeds (`seed_axis`), the scan is vmapped over that axis:
    `ts [S] -> (ts [S], metrics [S, length])`, every seed with its own parameters, optimiser,
    learning rate, target statistics, envs and key; the env model, terrain and networks are shared.
    """

    def scan(ts: TrainState):
        return jax.lax.scan(lambda s, _: iteration(tr, s), ts, None, length=length)

    def chunk(ts: TrainState):
        ts, metrics = (jax.vmap(scan) if seed_axis(ts) else scan)(ts)
        # the output state keeps the input's shardings (see `shardings`): else the next call recompiles
        return jax.lax.with_sharding_constraint(ts, shardings(tr, ts)), metrics

    return jax.jit(chunk, donate_argnums=0)


# mjx.Data fields that carry state between steps; all others are recomputed by the next mjx.step
SIM_FIELDS = ("qpos", "qvel", "qacc_warmstart", "ctrl", "act", "qfrc_applied", "xfrc_applied", "time")


def checkpoint_view(ts: TrainState) -> TrainState:
    """`ts` with the env's mjx.Data cut to `SIM_FIELDS` (non-empty ones): what a checkpoint stores.

    The derived fields (kinematics, contacts, constraint Jacobians) are recomputed from these at
    the start of every physics step, so dropping them loses nothing and keeps checkpoints small.
    """
    data = ts.env_state.data
    sim = {k: getattr(data, k) for k in SIM_FIELDS if getattr(data, k).size}
    return ts.replace(env_state=ts.env_state.replace(data=sim))


def from_checkpoint_view(tr: Trainer, view: TrainState) -> TrainState:
    """Inverse of `checkpoint_view`: fresh batched mjx.Data with the stored fields put back."""
    n = tr.cfg.env.num_envs
    template = jax.jit(jax.vmap(lambda _: tr.env.make_data()))(jnp.arange(n))
    return view.replace(env_state=view.env_state.replace(data=template.replace(**view.env_state.data)))


def portable_view(ts: TrainState) -> dict:
    """What a portable checkpoint stores (`experiments keep --resumable`): the learner (params,
    optimiser state, target statistics, learning rate), the PRNG key, the iteration, and each env's
    curriculum tile ("level", "col": [N] int32) -- not the envs' physics state, observations or
    recurrent state, which are two thirds of a full checkpoint at the paper's 4096 envs."""
    info = ts.env_state.info
    return {"params": ts.params, "opt_state": ts.opt_state, "target_stats": ts.target_stats,
            "learning_rate": ts.learning_rate, "rng": ts.rng, "iteration": ts.iteration,
            "level": info.level, "col": info.col}


def from_portable_view(tr: Trainer, view: dict) -> TrainState:
    """A train state from a portable view: its learner, key and iteration, every env on a new
    episode of its stored tile with zero recurrent state (as at the start of a run, episode
    lengths spread, and those first episodes not judged by the curriculum; rsl_rl's resume does
    the same, without the tiles)."""
    k_env, k_run = jax.random.split(view["rng"])
    fresh = init_state(tr, k_env, tiles=(view["level"], view["col"]))
    return fresh.replace(params=view["params"], opt_state=view["opt_state"], target_stats=view["target_stats"],
                         learning_rate=view["learning_rate"], rng=k_run, iteration=view["iteration"])


def check_overflow(tr: Trainer, ts: TrainState, where: str, labels: Sequence[str] = ()) -> None:
    """CapacityOverflow if MJX-Warp dropped contacts or constraint rows in any env of `ts` (its
    flags are sticky: a check after a chunk sees every step of it); nothing for the JAX impl.
    For a state stacked over seeds the message names the seeds whose envs overflowed
    (`labels[k]`: seed k, e.g. "seed 1 (runs/g1_s1)") and counts their envs."""
    flags = overflow_flags(ts.env_state.data)
    if flags is None:
        return
    flags = np.asarray(jax.device_get(flags))
    if seed_axis(ts):
        bad = [k for k in range(flags.shape[0]) if flags[k].any()]
        if not bad:
            return
        where, flags = f"{where}, {', '.join(labels[k] for k in bad)}", flags[bad]
    raise_on_overflow(flags, tr.env.em.capacity, tr.env.em.capacity_bound, where)


def _with_shardings(abstract: Any, sh: Any) -> Any:
    return jax.tree.map(lambda a, s: jax.ShapeDtypeStruct(a.shape, a.dtype, sharding=s), abstract, sh)


# ----------------------------------------------------------------------------------- training API


def train(cfg: C.TrainConfig, run_dir: Path, resume: bool = False, log: Any = print,
          progress_stream=None, time_limit_s: float | None = None) -> TrainState:
    """Train `cfg` into `run_dir` (metrics.jsonl, TensorBoard events, config.json, checkpoints/).

    With `resume`, continue from the latest checkpoint of `run_dir`; the config must match the
    saved one (bar `iterations`), and the metrics file is cut back to the checkpoint so a
    resumed run writes what an uninterrupted one would. With `time_limit_s`, stop (and save a
    checkpoint) after the first chunk that ends past the limit: a time-boxed job resumes later.
    Returns the final state. Ctrl-C (main thread only; see swaqjax.interrupt): the first stops
    after the running chunk, saves a checkpoint and raises TrainingInterrupted; a second, or
    one before any iteration ran, exits the process at once (status 130).
    """
    return _train(cfg, [cfg.seed], [Path(run_dir)], resume, log, progress_stream, time_limit_s, group=False)


def train_seeds(cfg: C.TrainConfig, seeds: Sequence[int], run_dirs: Sequence[Path], resume: bool = False,
                log: Any = print, progress_stream=None, time_limit_s: float | None = None) -> TrainState:
    """Train one independent run of `cfg` per seed, all in ONE jitted program; returns their final
    states stacked on a leading [S] axis (`seeds.select(ts, k)` is seed k's).

    Run k is `cfg` with `seed = seeds[k]`, written to `run_dirs[k]` as `train` writes a run
    (its config.json records its own seed), so eval, plots and a single run's `--resume` read
    it; `seeds.run_dirs(base, seeds)` gives the CLI's names (runs/NAME_s0, runs/NAME_s1, ...).
    Seed k's numbers equal `train` of that seed up to float rounding (the vmapped program sums
    in another order; tests/test_train.py). With `resume`, every run continues from its latest
    checkpoint: every run dir must exist and all must be at one iteration (FileNotFoundError or
    ValueError saying what to do). Ctrl-C, the time limit and a NaN in any run's loss stop
    every run at the same iteration, every checkpoint saved (see `train`).
    """
    seeds = S.check_seeds(seeds)
    run_dirs = [Path(d) for d in run_dirs]
    if len(run_dirs) != len(seeds):
        raise ValueError(f"{len(seeds)} seeds but {len(run_dirs)} run directories: one run directory per seed")
    return _train(cfg, seeds, run_dirs, resume, log, progress_stream, time_limit_s, group=True)


def _base_yaw(env_state) -> jax.Array:
    """[...] rad: each env's base heading, from the (cut) data's free-joint quaternion."""
    return yaw_of(jnp.moveaxis(env_state.data["qpos"][..., 3:7], -1, 0))  # yaw_of reads q[0] .. q[3]


def _judged(env_state) -> jax.Array:
    """[...] bool, all True: the episodes of a checkpoint written before `judged` existed are
    judged as they were when it was written."""
    return jnp.ones_like(env_state.info["step"], bool)


# `LocoInfo` fields added after full checkpoints were written, and how a restore fills each from
# the restored env state: the heading an env steers to is the one its robot faces (it walks on
# straight until its next command resample draws one; unused where env.commands.heading is off);
# every episode is judged
LATER_INFO_FIELDS = {"heading": _base_yaw, "judged": _judged}


def restore_view(tr: Trainer, ckpt: Checkpointer, iteration: int | None = None) -> TrainState | dict:
    """Checkpoint `iteration` (latest if None) of `ckpt` as stored: a `checkpoint_view` state (a
    full checkpoint) or a `portable_view` dict (a portable one); `restored_params` reads either.

    A full checkpoint written before the env gained a metric (e.g. `physics/failed`) restores
    with the new metric's per-env values at 0: `env_state.metrics` are the last step's outputs,
    which the next step overwrites before anything reads them. One written before the env's
    task state gained a field of `LATER_INFO_FIELDS` restores with it filled as that says. Any
    other difference is refused."""
    if ckpt.kind(iteration) == PORTABLE:
        return ckpt.restore(jax.eval_shape(lambda: portable_view(init_state(tr, jax.random.key(0)))), iteration)
    target = jax.eval_shape(lambda: checkpoint_view(init_state(tr, jax.random.key(0))))
    metrics, info = target.env_state.metrics, target.env_state.info
    stored = ckpt.stored_keys(("env_state", "metrics"), iteration)
    if stored is not None and stored <= set(metrics):  # restore what it has (a key it lacks is refused)
        target = target.replace(env_state=target.env_state.replace(metrics={k: metrics[k] for k in stored}))
    fields = {f.name for f in dataclasses.fields(info)}
    stored_info = ckpt.stored_keys(("env_state", "info"), iteration)
    later = fields - stored_info if stored_info is not None and stored_info <= fields else set()
    if later and later <= set(LATER_INFO_FIELDS):
        target = target.replace(env_state=target.env_state.replace(info={k: getattr(info, k) for k in stored_info}))
    view = ckpt.restore(_with_shardings(target, shardings(tr, target)), iteration)
    kept = view.env_state.metrics
    full = {k: kept[k] if k in kept else jnp.zeros(v.shape, v.dtype) for k, v in metrics.items()}
    view = view.replace(env_state=view.env_state.replace(metrics=full))
    if isinstance(view.env_state.info, dict):
        filled = {**view.env_state.info, **{k: LATER_INFO_FIELDS[k](view.env_state) for k in later}}
        view = view.replace(env_state=view.env_state.replace(info=type(info)(**filled)))
    return view


def restored_params(view: TrainState | dict) -> dict:
    """The `params` of what `restore_view` returned."""
    return view["params"] if isinstance(view, dict) else view.params


def branch_run(src: Path, iteration: int, dest: Path, cfg: C.TrainConfig, portable: bool = False) -> Path:
    """Write run directory `dest` as run `src` stood at its checkpoint `iteration`, under `cfg`
    (`src`'s own config, or a fork's: `FORK_MAY_CHANGE`): config.json, the metrics rows before
    `iteration` (`metrics.keep_rows_before`) and that checkpoint, of its own kind or, with
    `portable`, as a portable one (`experiments keep --resumable`). A fork's new
    `ppo.learning_rate` replaces the carried (adapted) one. `train(cfg, dest, resume=True)` goes
    on from there; CheckpointError if the stored state does not fit `cfg`'s trainer. Returns `dest`."""
    src, dest, config = Path(src), Path(dest), C.to_dict(cfg)
    tr = build_trainer(cfg)
    with Checkpointer(src, keep=1) as ckpt:
        kind = PORTABLE if portable else ckpt.kind(iteration)
        view = jax.device_get(restore_view(tr, ckpt, iteration))
    if portable and not isinstance(view, dict):
        view = portable_view(view)
    if cfg.ppo.learning_rate != C.from_dict(C.TrainConfig, read_config(src)).ppo.learning_rate:
        lr = np.asarray(cfg.ppo.learning_rate, np.float32)
        view = {**view, "learning_rate": lr} if isinstance(view, dict) else view.replace(learning_rate=lr)
    write_config(dest, config)
    if (src / "metrics.jsonl").is_file():
        shutil.copy2(src / "metrics.jsonl", dest / "metrics.jsonl")
    M.keep_rows_before(dest / "metrics.jsonl", iteration)
    with Checkpointer(dest, keep=1, config=config) as ckpt:
        ckpt.save(iteration, view, kind=kind)
    return dest


def _restore(tr: Trainer, ckpt: Checkpointer) -> TrainState:
    """The latest checkpoint of `ckpt` as a full train state (mjx.Data rebuilt; a portable
    checkpoint's envs on new episodes of their tiles: `from_portable_view`)."""
    view = restore_view(tr, ckpt)
    return from_portable_view(tr, view) if isinstance(view, dict) else from_checkpoint_view(tr, view)


def _train(cfg: C.TrainConfig, seeds: Sequence[int], dirs: Sequence[Path], resume: bool, log: Any, progress_stream,
           time_limit_s: float | None, group: bool) -> TrainState:
    """`train` (one run, `group` False) and `train_seeds` (one vmapped program): check, build,
    initialise or restore, then `loop.run`."""
    t_start = time.perf_counter()
    cfg = with_resolved_impl(cfg)  # every config.json records the impl used ("auto" -> "jax" | "warp")
    configs = [dataclasses.replace(cfg, seed=s) for s in seeds]
    dicts = [C.to_dict(c) for c in configs]
    loop.check_run_dirs(dirs, dicts, seeds if group else None, resume, RESUME_MAY_CHANGE)
    C.validate(cfg)
    backend = jax.default_backend()
    chunk = resolve_chunk(cfg, backend)
    runs = [loop.Run(d, Checkpointer(d, keep=cfg.keep_checkpoints, config=c), f"seed {s}" if group else "")
            for d, c, s in zip(dirs, dicts, seeds)]
    try:
        latest = [r.ckpt.latest_iteration() for r in runs] if resume else [None]
        start = S.common_checkpoint(latest, dirs) if group else latest[0]
        for line in console.plan(cfg, jax.devices(), backend, chunk, seeds=seeds if group else ()):
            log(line)
        if cfg.env.physics.impl == "warp" and warp_notice():
            log(warp_notice())
        resume_command = console.group_resume_command(dirs, seeds) if group else console.resume_command(dirs[0])
        state = {"saved": start}  # the checkpoints on disk: what an abort keeps
        progress: list = []
        stop = Interrupts(log, kept=lambda: loop.kept_text(runs, state["saved"], resume_command),
                          before_exit=lambda: [p.close() for p in progress])
        with stop:
            for d, c in zip(dirs, dicts):
                d.mkdir(parents=True, exist_ok=True)
                write_config(d, c)
            t = cfg.env.terrain
            log(f"building the env: {cfg.robot} MJX model, terrain {t.num_levels} levels x {t.num_cols} columns "
                f"of {t.tile_size:g} m tiles")
            tr = build_trainer(cfg, seeds=len(seeds))
            log(f"{'restoring' if resume else 'initialising'} the train state ({cfg.env.num_envs} envs"
                + (f" x {len(seeds)} seeds)" if group else ")"))
            init = init_program(tr)
            states = [_restore(tr, r.ckpt) if resume else init(jax.random.key(c.seed))
                      for r, c in zip(runs, configs)]
            if resume:
                log(f"resumed {', '.join(map(str, dirs))} at iteration {int(states[0].iteration)}")
                if any(r.ckpt.kind() == PORTABLE for r in runs):
                    log("  from a portable checkpoint (experiments keep --resumable): every env begins a new "
                        "episode on its curriculum tile, so the next iterations' episodes are shorter")
            ts = place(tr, S.stack(states) if group else states[0])
            del states
            program = loop.Program(make_chunk=partial(make_chunk_fn, tr),
                                   split=partial(S.unstack, count=len(seeds)) if group else (lambda tree: [tree]),
                                   view=checkpoint_view, resume_command=resume_command,
                                   check=partial(check_overflow, tr, labels=[f"{r.label} ({r.dir})" for r in runs]))
            return loop.run(cfg, ts, int(start or 0), runs, program, stop, state, progress, chunk, resume, log,
                            progress_stream, t_start, time_limit_s)
    finally:
        for r in runs:
            r.ckpt.close()


# no effect on the numbers (MJX-Warp's buffer sizes only decide whether an overflow error stops the run)
RESUME_MAY_CHANGE = ("iterations", "chunk", "checkpoint_every", "keep_checkpoints", "env.physics.nconmax",
                     "env.physics.njmax", "ppo.recurrence", "ppo.scan_unroll", "ppo.hoist_input",
                     "ppo.cudnn_max_segments")


# what a fork (`--init-from`, `branch_run`) may change besides those: what the task and the learner
# do from its iteration on, on which no stored array's shape or meaning depends. Not the robot,
# method, network (the parameters' and carries' shapes), seed (the PRNG key is carried),
# env.num_envs and ppo.num_steps (what one iteration is: curves would not align), the physics but
# the solver's iteration counts and the feet's contact time constant (how far a step converges and
# how soft a contact is, not the shape of the carried MJX data), the terrain (the stored bodies and
# curriculum tiles are of that grid and model), the observation scales (what the policy's inputs mean)
FORK_MAY_CHANGE = RESUME_MAY_CHANGE + (
    "env.physics.solver_iterations", "env.physics.ls_iterations", "env.physics.contact_timeconst",
    "env.rewards", "env.commands", "env.randomization", "env.tilt_termination", "env.fall_height_over",
    "env.edge_margin",
    "env.terrain.spawn_jitter", "env.noise.level", "env.noise.ang_vel", "env.noise.gravity", "env.noise.joint_pos",
    "env.noise.joint_vel") + tuple(f"ppo.{f.name}" for f in dataclasses.fields(C.PPOConfig) if f.name != "num_steps")


def check_fork_config(source: C.TrainConfig, cfg: C.TrainConfig) -> dict[str, tuple[Any, Any]]:
    """{dotted setting: (its value in `source`, in the fork `cfg`)} for each one that differs, all
    in FORK_MAY_CHANGE; ValueError naming every one outside it, with both values."""
    a, b = C.to_dict(source), C.to_dict(cfg)
    changed = {p: tuple(reduce(lambda d, k: d[k], p.split("."), d) for d in (a, b))
               for p in config_diff(a, b, ignore=())}
    refused = config_diff(a, b, ignore=FORK_MAY_CHANGE)
    if refused:
        lines = "\n".join(f"  {p}: {changed[p][0]!r} in the source run, {changed[p][1]!r} asked" for p in refused)
        raise ValueError(f"--init-from: {', '.join(refused)} cannot change in a fork: the carried state (network "
                         "shapes, PRNG key, what an iteration is, the physics and terrain it stands on, what the "
                         f"observations mean) depends on it:\n{lines}\na fork may change env.rewards.*, "
                         "env.commands.*, env.randomization.*, the env.noise levels, the solver's iterations, the feet's "
                         "contact time constant, env.tilt_termination, env.fall_height_over, "
                         "env.edge_margin, env.terrain.spawn_jitter, ppo.* but ppo.num_steps, and what --resume may "
                         "change (iterations, chunk, ...; docs/TRAINING.md, 'Forking a run')")
    return changed


def main(argv: Sequence[str] | None = None) -> int:
    """The command line (swaqjax/train_cli.py); `python -m swaqjax.train` runs it."""
    from swaqjax.train_cli import main as cli_main

    return cli_main(argv)


if __name__ == "__main__":
    sys.exit(main())
