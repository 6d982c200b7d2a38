"""Terrain curriculum (pure jnp): legged_gym's promote / demote rule on difficulty levels."""

from __future__ import annotations

import jax
import jax.numpy as jnp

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
