"""Velocity commands and the gait clock (pure functions)."""

from __future__ import annotations

import jax
import jax.numpy as jnp

from swaqjax.settings import CommandConfig


def sample_command(key: jax.Array, cfg: CommandConfig) -> jax.Array:
    """[3] = (v_x m/s, v_y m/s, yaw rate rad/s), uniform in the configured ranges.

    Planar commands with |v_xy| < `zero_below` are zeroed (legged_gym), so standing is trained.
    """
    lo = jnp.array([cfg.lin_vel_x[0], cfg.lin_vel_y[0], cfg.ang_vel_yaw[0]])
    hi = jnp.array([cfg.lin_vel_x[1], cfg.lin_vel_y[1], cfg.ang_vel_yaw[1]])
    cmd = jax.random.uniform(key, (3,), minval=lo, maxval=hi)
    small = jnp.linalg.norm(cmd[:2]) < cfg.zero_below
    return cmd.at[:2].set(jnp.where(small, 0.0, cmd[:2]))


def sample_heading(key: jax.Array) -> jax.Array:
    """[] world heading [rad] U(-pi, pi) for the yaw-rate command to steer to (`steer`)."""
    return jax.random.uniform(key, (), minval=-jnp.pi, maxval=jnp.pi)


def steer(command: jax.Array, heading: jax.Array, yaw: jax.Array, cfg: CommandConfig) -> jax.Array:
    """[3] `command` with its yaw rate steering the base's `yaw` [rad] to `heading` [rad] where
    `cfg.heading` (legged_gym's heading_command): clip(heading_stiffness * wrap(heading - yaw),
    ang_vel_yaw); unchanged otherwise."""
    if not cfg.heading:
        return command
    error = jnp.arctan2(jnp.sin(heading - yaw), jnp.cos(heading - yaw))  # wrapped to (-pi, pi]
    rate = jnp.clip(cfg.heading_stiffness * error, cfg.ang_vel_yaw[0], cfg.ang_vel_yaw[1])
    return command.at[2].set(rate)


def resample_steps(cfg: CommandConfig, ctrl_dt: float) -> int:
    return max(int(round(cfg.resample_s / ctrl_dt)), 1)


def advance_phase(phase: jax.Array, ctrl_dt: float, period: float) -> jax.Array:
    """Gait clock in [0, 1), advanced by one control step."""
    return jnp.mod(phase + ctrl_dt / period, 1.0)


def phase_features(phase: jax.Array) -> jax.Array:
    """[2] = (sin 2 pi phase, cos 2 pi phase): the observation's gait-phase signal."""
    angle = 2.0 * jnp.pi * phase
    return jnp.stack([jnp.sin(angle), jnp.cos(angle)])


def desired_contact(phase: jax.Array, offsets: jax.Array, stance: float, kappa: float) -> jax.Array:
    """[nf] smoothed desired-contact probability of each foot (Margolis & Agrawal 2023).

    A foot with phase phi_i = (phase + offset_i) mod 1 is in stance for phi_i < stance; the
    step edges are smoothed with a normal CDF of width `kappa`.
    """
    phi = jnp.mod(phase + offsets, 1.0)
    cdf = jax.scipy.stats.norm.cdf
    # stance on [0, stance) and, periodically, [1, 1 + stance); swing in between
    c = cdf(phi / kappa) * (1 - cdf((phi - stance) / kappa))
    c = c + cdf((phi - 1.0) / kappa) * (1 - cdf((phi - 1.0 - stance) / kappa))
    return c
