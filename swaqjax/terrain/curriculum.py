"""Terrain curriculum (pure jnp): legged_gym's promote / demote rule on difficulty levels, and
the long-run mean level it settles at for given promotion and demotion rates (numpy)."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from swaqjax.terrain.scan import TerrainArrays


def update_levels(key: jax.Array, levels: jnp.ndarray, distance: jnp.ndarray, command_distance: jnp.ndarray,
                  reset: jnp.ndarray, *, tile_size: float, num_levels: int) -> jnp.ndarray:
    """New int32 levels [N] for envs that `reset` [N] bool; others unchanged.

    distance [N] [m]: xy distance walked from the spawn point this episode. command_distance [N]
    [m]: distance the commands asked for (|v_cmd_xy| * episode length). Up one level if
    distance > tile_size / 2; else down one if distance < 0.5 * command_distance. A level past
    the top (>= num_levels) becomes uniform in [0, num_levels); never below 0.
    """
    levels = jnp.asarray(levels, jnp.int32)
    up = distance > tile_size / 2
    down = (distance < 0.5 * command_distance) & ~up
    new = levels + up.astype(jnp.int32) - down.astype(jnp.int32)
    rand = jax.random.randint(key, levels.shape, 0, num_levels, dtype=jnp.int32)
    new = jnp.where(new >= num_levels, rand, jnp.maximum(new, 0))
    return jnp.where(reset, new, levels)


def initial_levels(key: jax.Array, n: int, max_init_level: int) -> jnp.ndarray:
    """int32 [n] levels uniform in [0, max_init_level] (inclusive)."""
    return jax.random.randint(key, (n,), 0, max_init_level + 1, dtype=jnp.int32)


def initial_cols(key: jax.Array, n: int, num_cols: int) -> jnp.ndarray:
    """int32 [n] terrain columns uniform in [0, num_cols)."""
    return jax.random.randint(key, (n,), 0, num_cols, dtype=jnp.int32)


def spawn_point(terrain: TerrainArrays, level: jnp.ndarray, col: jnp.ndarray) -> jnp.ndarray:
    """World xyz [..., 3] [m] of the centre of tile (level, col) (int arrays of any shape);
    z is the ground height there. Jitter is the caller's business."""
    return terrain.tile_centers[level, col]


def equilibrium_mean_level(p_up: float, p_down: float, num_levels: int) -> float:
    """The long-run mean level of envs whose every episode goes up with probability `p_up` and
    down with `p_down` (else stays), whatever the level: the stationary distribution of
    `update_levels`' chain (down from 0 stays at 0; up from the top is uniform in [0,
    num_levels)). With p_up = 1 it is sum_j j (j + 1) / sum_j (j + 1) over j < num_levels (6.0 for
    10 levels): the ceiling of the mean terrain level, reached only by a policy that is promoted
    at every episode."""
    if not (0 <= p_up <= 1 and 0 <= p_down <= 1 and p_up + p_down <= 1 + 1e-12):
        raise ValueError(f"p_up = {p_up}, p_down = {p_down}: probabilities in [0, 1] with p_up + p_down <= 1")
    if p_up == 0 and p_down == 0:
        raise ValueError("p_up = p_down = 0: every level distribution is stationary, the mean is the initial one")
    L = int(num_levels)
    P = np.zeros((L, L))
    for lv in range(L):
        P[lv, lv] += 1 - p_up - p_down
        P[lv, max(lv - 1, 0)] += p_down
        if lv + 1 < L:
            P[lv, lv + 1] += p_up
        else:
            P[lv] += p_up / L
    # the stationary distribution: pi P = pi, sum pi = 1 (least squares on the stacked system)
    A = np.vstack([P.T - np.eye(L), np.ones((1, L))])
    pi, *_ = np.linalg.lstsq(A, np.r_[np.zeros(L), 1.0], rcond=None)
    return float(pi @ np.arange(L))
