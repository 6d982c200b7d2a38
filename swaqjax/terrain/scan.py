"""Device-side terrain (pure JAX, jittable, vmappable): ground height and height scans.

Same conventions as `swaqjax.terrain.generate`: `heights[i, j]` is the ground height [m] at world
`origin_xy + (j, i) * resolution` (row along y, column along x). Heights between samples are
bilinear; queries outside the grid are clamped to its edge.
"""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np
from flax import struct

from swaqjax.terrain.generate import TerrainGrid


@struct.dataclass
class TerrainArrays:
    """Pytree of a `TerrainGrid` on device. L = num_levels, C = num_cols. Units: m.

    heights: float32 [nrow, ncol] (row along y, column along x). origin_xy: float32 [2].
    tile_centers: float32 [L, C, 3] spawn points. col_types: int32 [C] (index into TERRAIN_TYPES).
    step_height, tread, slope, rough_amplitude: float32 [L, C] per-tile parameters.
    resolution, tile_size: static floats [m].
    """

    heights: jnp.ndarray
    origin_xy: jnp.ndarray
    tile_centers: jnp.ndarray
    col_types: jnp.ndarray
    step_height: jnp.ndarray
    tread: jnp.ndarray
    slope: jnp.ndarray
    rough_amplitude: jnp.ndarray
    resolution: float = struct.field(pytree_node=False, default=0.05)
    tile_size: float = struct.field(pytree_node=False, default=8.0)

    @property
    def num_levels(self) -> int:
        return self.tile_centers.shape[0]

    @property
    def num_cols(self) -> int:
        return self.tile_centers.shape[1]


def to_device(grid: TerrainGrid) -> TerrainArrays:
    """Copy a host `TerrainGrid` into a `TerrainArrays` pytree of jnp arrays."""
    f32 = lambda a: jnp.asarray(a, dtype=jnp.float32)  # noqa: E731
    return TerrainArrays(
        heights=f32(grid.heights), origin_xy=f32(grid.origin_xy), tile_centers=f32(grid.tile_centers),
        col_types=jnp.asarray(grid.col_types, dtype=jnp.int32), step_height=f32(grid.step_height),
        tread=f32(grid.tread), slope=f32(grid.slope), rough_amplitude=f32(grid.rough_amplitude),
        resolution=float(grid.resolution), tile_size=float(grid.tile_size),
    )


def terrain_height(terrain: TerrainArrays, xy: jnp.ndarray) -> jnp.ndarray:
    """Ground height [m] at world xy [..., 2] -> [...]: bilinear, clamped at the grid edge."""
    nrow, ncol = terrain.heights.shape
    f = (xy - terrain.origin_xy) / terrain.resolution
    fj = jnp.clip(f[..., 0], 0.0, ncol - 1)
    fi = jnp.clip(f[..., 1], 0.0, nrow - 1)
    i0 = jnp.clip(jnp.floor(fi).astype(jnp.int32), 0, max(nrow - 2, 0))
    j0 = jnp.clip(jnp.floor(fj).astype(jnp.int32), 0, max(ncol - 2, 0))
    i1 = jnp.minimum(i0 + 1, nrow - 1)
    j1 = jnp.minimum(j0 + 1, ncol - 1)
    ti, tj = fi - i0, fj - j0
    h = terrain.heights
    low = h[i0, j0] * (1 - tj) + h[i0, j1] * tj
    high = h[i1, j0] * (1 - tj) + h[i1, j1] * tj
    return low * (1 - ti) + high * ti


def height_scan(terrain: TerrainArrays, pos: jnp.ndarray, yaw: jnp.ndarray, points: jnp.ndarray) -> jnp.ndarray:
    """Ground height under scan points minus the base height: [P] [m] (negative below the base).

    pos: [3] world base position. yaw: [] heading [rad]. points: [P, 2] in the yaw frame
    (x forward, y left), rotated by yaw and translated by pos_xy. No clipping or scaling.
    """
    c, s = jnp.cos(yaw), jnp.sin(yaw)
    wx = pos[0] + c * points[:, 0] - s * points[:, 1]
    wy = pos[1] + s * points[:, 0] + c * points[:, 1]
    return terrain_height(terrain, jnp.stack([wx, wy], axis=-1)) - pos[2]


def scan_points(scan_x, scan_y) -> np.ndarray:
    """float32 [len(x) * len(y), 2] grid of (x, y) scan offsets [m]; x varies slowest:
    point k = (scan_x[k // len(y)], scan_y[k % len(y)])."""
    gx, gy = np.meshgrid(np.asarray(scan_x, np.float32), np.asarray(scan_y, np.float32), indexing="ij")
    return np.stack([gx.ravel(), gy.ravel()], axis=-1)
