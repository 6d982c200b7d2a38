"""Typed pytrees that flow through swaqjax: env state, transitions, training state.

All are `flax.struct` dataclasses, updated with `.replace`; no positional tuples.
Shapes are per environment unless a leading `[N]` (envs) or `[T, N]` (time, envs) is given.
"""

from __future__ import annotations

from typing import Any

import jax
from flax import struct

from swaqjax._mjx import mjx


@struct.dataclass
class DomainParams:
    """Per-env physical parameters drawn at reset (see `env/randomize.py`)."""

    geom_friction: jax.Array  # [ngeom, 3] MuJoCo geom friction (slide, spin, roll)
    body_mass: jax.Array  # [nbody] kg
    body_inertia: jax.Array  # [nbody, 3] kg m^2
    dof_armature: jax.Array  # [nv] kg m^2
    kp: jax.Array  # [nj] N m / rad
    kd: jax.Array  # [nj] N m s / rad
    joint_friction: jax.Array  # [nj] N m, Coulomb friction torque in the actuator model


@struct.dataclass
class LocoInfo:
    """Per-env task state carried between control steps."""

    rng: jax.Array  # PRNG key
    step: jax.Array  # int32, control steps since the episode began
    command: jax.Array  # [3] (v_x m/s, v_y m/s, yaw rate rad/s) in the base yaw frame
    command_steps_left: jax.Array  # int32, control steps until the next command resample
    heading: jax.Array  # [] rad, world heading the yaw-rate command steers to (CommandConfig.heading)
    gait_phase: jax.Array  # [] in [0, 1): global gait clock
    level: jax.Array  # int32 terrain level (row of the grid)
    col: jax.Array  # int32 terrain column; its type is terrain.col_types[col]
    origin: jax.Array  # [3] spawn point of this episode (world, m)
    push_steps_left: jax.Array  # int32, control steps until the next push
    force_steps_left: jax.Array  # int32, control steps the current push wrench is still applied
    push_wrench: jax.Array  # [6] force (N) and torque (N m) on the base, world frame
    last_action: jax.Array  # [nj]
    last_joint_vel: jax.Array  # [nj] rad/s, for the joint-acceleration term
    feet_air_time: jax.Array  # [nf] s since each foot last touched the ground
    episode_return: jax.Array  # [] sum of rewards so far in this episode
    domain: DomainParams
    # [] bool: the curriculum moves this env's level when the episode ends. False for an episode
    # that began part-way through (a run's start or a portable restore spreads the first time-outs):
    # judged against the distance a whole episode's commands ask for, it would be demoted for the
    # time it never had
    judged: jax.Array


@struct.dataclass
class EnvState:
    """Brax-style env state: `reset(rng) -> EnvState`, `step(state, action) -> EnvState`.

    `target` is the reconstruction target y_{t+1} of the transition that produced this state,
    measured after the physics step and **before** any auto-reset. `terminated` (a fall) and
    `truncated` (time limit / edge of the terrain) are kept apart. `metrics` holds per-env
    scalars of this step (every reward term, episode statistics of envs that just finished).
    """

    data: mjx.Data
    obs: dict[str, jax.Array]  # "policy" [O] noisy, "critic" [C] privileged, "height_scan" [P]
    reward: jax.Array  # []
    terminated: jax.Array  # [] bool
    truncated: jax.Array  # [] bool
    target: jax.Array  # [Y] = [v_b (3), o_clean (O), height scan (P)]
    metrics: dict[str, jax.Array]
    info: LocoInfo

    @property
    def done(self) -> jax.Array:
        return self.terminated | self.truncated


@struct.dataclass
class Transition:
    """One control step of a rollout, time-major when stacked: every leaf is [T, N, ...].

    `is_first[t]` is True when obs[t] is the first observation of an episode (the recurrent
    state must be reset before consuming it).
    """

    obs: dict[str, jax.Array]
    is_first: jax.Array  # bool
    action: jax.Array  # [A]
    log_prob: jax.Array  # []
    value: jax.Array  # []
    mean: jax.Array  # [A] policy mean at collection (for the KL)
    reward: jax.Array
    terminated: jax.Array
    truncated: jax.Array
    target: jax.Array  # [Y]


@struct.dataclass
class TrainState:
    """Everything a run needs to continue: checkpointed whole."""

    params: Any  # {"actor": ..., "critic": ...}
    opt_state: Any
    target_stats: Any  # RunningStats of the reconstruction target
    learning_rate: jax.Array  # [] current (adaptive) learning rate
    env_state: EnvState  # batched [N]
    actor_carry: Any  # LSTM carry [N, H] (or ())
    critic_carry: Any
    is_first: jax.Array  # [N] bool: the current obs starts an episode
    rng: jax.Array
    iteration: jax.Array  # int32
