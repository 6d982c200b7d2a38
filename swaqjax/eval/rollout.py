"""The eval rollout: the DEPLOYED policy (`actor.apply(..., method="policy")`, mean actions) on
N envs in parallel, each env's FIRST episode reduced to `_Stats` as it runs (success, fall,
steps, |v_x - command| sum, largest distance from spawn, the most contacts active at once and
whether they filled `env.physics.max_contacts`), plus the qpos of one env for a video.
With `sample` (eval --stochastic) the actions are drawn as in training instead, mean + std * N(0, 1)
with each joint's std bounded by `sample` (math.inf: the policy's own): what the curriculum sees.

`_make_rollout` is the whole rollout as one function to jit; `_Segmented` runs the same steps
in jitted segments of `segment_length` steps with a progress line between them (what
`evaluate` uses: the same numbers, in the same order). `episode_keys` gives one PRNG key per
env from (type, level, episode).
"""

from __future__ import annotations

import math
import time
from typing import Any, Callable, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from swaqjax import metrics as M
from swaqjax.env import LocomotionEnv
from swaqjax.env.backend import overflow_flags
from swaqjax.methods import actor_obs


class _Stats(NamedTuple):
    alive: jax.Array  # [N] bool: the first episode is still running
    success: jax.Array  # [N] bool
    fell: jax.Array  # [N] bool
    steps: jax.Array  # [N] int32 control steps of the first episode
    vx_error: jax.Array  # [N] sum of |v_x - command| over them (finite values only)
    vx_steps: jax.Array  # [N] int32 steps summed in vx_error (a NaN blow-up's last step is left out)
    distance: jax.Array  # [N] max xy distance from the spawn point
    contacts: jax.Array  # [N] int32 the most contacts active at once (MJX-JAX; 0 on MJX-Warp)
    capped: jax.Array  # [N] bool: a step filled every slot env.physics.max_contacts keeps


def _action(out: Any, key: jax.Array, sample: float | None) -> jax.Array:
    """[N, A] the action of the actor's output `out` (mean [1, N, A], log_std [A]): its mean, or with
    `sample` a draw mean + min(std, sample) * N(0, 1) (training's distribution, std bounded)."""
    mean = out.mean[0]
    if sample is None:
        return mean
    return mean + jnp.minimum(jnp.exp(out.log_std), sample) * jax.random.normal(key, mean.shape)


def _rollout_parts(env: LocomotionEnv, actor: Any, method: Any, sample: float | None = None) -> tuple[Callable, Callable]:
    """`start(keys [N], levels [N], cols [N]) -> carry` and `advance(actor_params, carry,
    video_index, num_steps) -> (carry, frames [K, nq], alive [K])`: `_make_rollout` in pieces,
    so that a long rollout can run in segments (and report progress between them). The carry
    holds the key of the action noise (`sample`), drawn from the first env's key."""
    half_tile = env.grid.tile_size / 2
    step_env = jax.vmap(env.step)

    def start(keys, levels, cols):
        state = jax.vmap(env.reset_on)(keys, levels, cols)
        n = keys.shape[0]
        zeros = jnp.zeros((n,), jnp.float32)
        count = jnp.zeros((n,), jnp.int32)
        no = jnp.zeros((n,), bool)
        stats = _Stats(jnp.ones((n,), bool), no, no, count, zeros, count, zeros, count, no)
        noise_key = jax.random.fold_in(keys[0], 1)
        return state, actor.initialize_carry(n), jnp.ones((n,), bool), stats, noise_key, state.info.origin[:, :2]

    def advance(actor_params, carry, video_index, num_steps):
        origin = carry[-1]

        def one_step(carry, _):
            state, a_carry, first, st, key = carry
            key, k_noise = jax.random.split(key)
            obs = actor_obs(method, state.obs)[None]
            a_carry, out = actor.apply(actor_params, a_carry, obs, first[None], method="policy")
            nxt = step_env(state, _action(out, k_noise, sample))
            done = nxt.terminated | nxt.truncated
            # qpos after a step is the physics result unless the env was just reset (done)
            dist = jnp.linalg.norm(nxt.data.qpos[:, :2] - origin, axis=-1)
            moving = st.alive & ~done
            vx = nxt.metrics["tracking/vx_error"]
            vx_ok = st.alive & jnp.isfinite(vx)
            success = st.success | (moving & (dist > half_tile))
            new = _Stats(
                alive=st.alive & ~done,
                success=success,
                fell=st.fell | (st.alive & nxt.terminated & ~st.success),
                steps=st.steps + st.alive.astype(jnp.int32),
                vx_error=st.vx_error + jnp.where(vx_ok, vx, 0.0),
                vx_steps=st.vx_steps + vx_ok.astype(jnp.int32),
                distance=jnp.where(moving, jnp.maximum(st.distance, dist), st.distance),
                contacts=jnp.where(st.alive, jnp.maximum(st.contacts, nxt.metrics[M.PHYSICS_CONTACTS].astype(jnp.int32)),
                                   st.contacts),
                capped=st.capped | (st.alive & (nxt.metrics[M.PHYSICS_CONTACTS_CAPPED] > 0)),
            )
            return (nxt, a_carry, done, new, key), (nxt.data.qpos[video_index], new.alive[video_index])

        inner, (frames, alive) = jax.lax.scan(one_step, carry[:5], None, length=num_steps)
        return (*inner, origin), frames, alive

    return start, advance


def _make_rollout(env: LocomotionEnv, actor: Any, method: Any, num_steps: int,
                  sample: float | None = None) -> Callable:
    """`run(actor_params, keys [N], levels [N], cols [N], video_index) -> (stats, frames, alive, overflow)`.

    Deployed path only: `actor.apply(..., method="policy")` with the mean action (or, with
    `sample`, an action drawn as `_action` says). `frames`
    [T+1, nq] is the qpos of env `video_index` at reset and after every step (the state an
    auto-reset leaves on the step its episode ends), `alive` [T+1] whether its first episode
    is still running then; `overflow` [N] MJX-Warp's dropped-contact flags of the last state
    (zeros on MJX-JAX). (`_Segmented` runs the same steps in segments.)
    """
    start, advance = _rollout_parts(env, actor, method, sample)

    def run(actor_params, keys, levels, cols, video_index):
        carry = start(keys, levels, cols)
        state = carry[0]
        carry, frames, alive = advance(actor_params, carry, video_index, num_steps)
        frames = jnp.concatenate([state.data.qpos[video_index][None], frames])
        alive = jnp.concatenate([jnp.ones((1,), bool), alive])
        return carry[3], frames, alive, _overflow(carry[0])

    return run


# a progress line at most this often (and after the first segment and the last)
PROGRESS_EVERY_S = 10.0
SEGMENT_STEPS = 50  # control steps per jitted call of the eval rollout (1 s of simulated time)


def segment_length(num_steps: int, target: int = SEGMENT_STEPS) -> int:
    """The largest divisor of `num_steps` <= `target` (one compiled segment serves them all);
    `num_steps` itself if that divisor is below target / 5 (too many calls for the progress)."""
    best = max(d for d in range(1, min(target, num_steps) + 1) if num_steps % d == 0)
    return best if best * 5 >= min(target, num_steps) else num_steps


class _Segmented:
    """The jitted rollout of `_make_rollout`, run `segment` steps per call, with progress lines.

    `__call__(actor_params, keys, levels, cols, video_index, tiles, log)`: `tiles` [N] is the
    tile (type, level) index of each env (-1: not counted), for the "tiles done" count.
    Returns what `_make_rollout`'s `run` returns (the same numbers: the same steps in order).
    """

    def __init__(self, env: LocomotionEnv, actor: Any, method: Any, num_steps: int, segment: int | None = None,
                 sample: float | None = None):
        start, advance = _rollout_parts(env, actor, method, sample)
        self.num_steps, self.dt = num_steps, env.dt
        self.segment = segment or segment_length(num_steps)
        if num_steps % self.segment:
            raise ValueError(f"segment {self.segment} does not divide the {num_steps} steps")
        self._start = jax.jit(start)
        self._advance = jax.jit(advance, static_argnums=3)
        self._compiled: dict[int, Any] = {}  # number of envs -> compiled segment

    def __call__(self, actor_params, keys, levels, cols, video_index, tiles: np.ndarray, log) -> tuple:
        carry = self._start(keys, levels, cols)
        first_qpos = carry[0].data.qpos[video_index][None]
        n = int(keys.shape[0])
        if n not in self._compiled:
            t0 = time.perf_counter()
            log(f"compiling the evaluation rollout ({self.segment} steps per call)")
            self._compiled[n] = self._advance.lower(actor_params, carry, video_index, self.segment).compile()
            log(f"compiled in {time.perf_counter() - t0:.0f} s")
        step = self._compiled[n]
        frames, alive = [first_qpos], [jnp.ones((1,), bool)]
        counted = tiles >= 0
        n_tiles = len(np.unique(tiles[counted]))
        t_run, last_line, done = 0.0, -math.inf, 0
        while done < self.num_steps:
            t0 = time.perf_counter()
            carry, f, a = step(actor_params, carry, video_index)
            running = np.asarray(jax.device_get(carry[3].alive))
            t_run += time.perf_counter() - t0
            done += self.segment
            frames.append(f)
            alive.append(a)
            if t_run - last_line >= PROGRESS_EVERY_S or done == self.segment or done == self.num_steps:
                last_line = t_run
                open_tiles = len(np.unique(tiles[counted & running]))
                eta = (self.num_steps - done) * t_run / done
                log(f"eval: {done * self.dt:g}/{self.num_steps * self.dt:g} s simulated ({done}/{self.num_steps} "
                    f"steps); tiles done {n_tiles - open_tiles}/{n_tiles} (all their episodes ended), "
                    f"episodes ended {int(np.sum(counted & ~running))}/{int(np.sum(counted))} | "
                    f"elapsed {M.format_hms(t_run)} | ETA {M.format_hms(eta)}")
        return carry[3], jnp.concatenate(frames), jnp.concatenate(alive), _overflow(carry[0])


def _overflow(state) -> jax.Array:
    """[N] MJX-Warp's (sticky) dropped-contact flags of an env state; zeros on MJX-JAX."""
    flags = overflow_flags(state.data)
    return jnp.zeros(state.terminated.shape, jnp.int32) if flags is None else flags


def episode_keys(seed: int, type_idx: np.ndarray, levels: np.ndarray, episodes: np.ndarray) -> jax.Array:
    """One key per env from (type, level, episode): an env's randomness does not depend on
    which other tiles are evaluated alongside it."""
    base = jax.random.key(seed)

    def one(t, lv, e):
        return jax.random.fold_in(jax.random.fold_in(jax.random.fold_in(base, t), lv), e)

    return jax.vmap(one)(jnp.asarray(type_idx), jnp.asarray(levels), jnp.asarray(episodes))
