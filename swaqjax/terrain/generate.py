"""Host-side curriculum heightfield (NumPy): rows of difficulty levels x columns of terrain types.

Follows legged_gym's terrain curriculum, as pure functions of a `TerrainConfig` drawn with
`np.random.default_rng(cfg.seed)`.

Conventions (MuJoCo's hfield convention, checked against `mj_ray` in tests/test_terrain.py):

* `heights[i, j]` [m] is the ground height at world
  `(x, y) = origin_xy + (j * resolution, i * resolution)`: the **row index i runs along world y,
  the column index j along world x**.
* Tile (level l, column c) spans world `x in [l * tile_size, (l + 1) * tile_size]`,
  `y in [c * tile_size, (c + 1) * tile_size]`; the flat `border` lies outside, so
  `origin_xy = (-border, -border)`. Difficulty grows along +x.
* Every tile's rim (its outer edge) is at z = 0, as is the border; its centre holds a flat
  square platform at least `platform_size` wide where robots spawn.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from swaqjax.settings import TERRAIN_TYPES, TerrainConfig

ROUGH_COARSE = 0.2  # [m] spacing of the coarse noise grid of rough tiles (legged_gym style)


@dataclasses.dataclass(frozen=True, eq=False)
class TerrainGrid:
    """A generated terrain. Units: m. L = num_levels, C = num_cols.

    heights: float32 [nrow, ncol], row along world y, column along world x.
    resolution: sample spacing [m]. origin_xy: float64 [2], world xy of sample [0, 0].
    col_types: int32 [C], index into `TERRAIN_TYPES` of each column.
    tile_centers: float32 [L, C, 3], world xyz of each tile's spawn point (centre, z = ground).
    step_height, tread: float32 [L, C] riser height and tread depth [m] (0 off stairs tiles).
    slope: float32 [L, C] grade (rise / run, >= 0; 0 off slope tiles).
    rough_amplitude: float32 [L, C] peak-to-peak noise [m] (0 off rough tiles).
    """

    heights: np.ndarray
    resolution: float
    origin_xy: np.ndarray
    num_levels: int
    num_cols: int
    tile_size: float
    col_types: np.ndarray
    tile_centers: np.ndarray
    step_height: np.ndarray
    tread: np.ndarray
    slope: np.ndarray
    rough_amplitude: np.ndarray

    @property
    def shape(self) -> tuple[int, int]:
        """(nrow, ncol) of `heights`."""
        return self.heights.shape

    @property
    def extent(self) -> np.ndarray:
        """float64 [2, 2]: world (x, y) of the first and of the last sample, rows = min, max."""
        nrow, ncol = self.heights.shape
        last = self.origin_xy + self.resolution * np.array([ncol - 1, nrow - 1])
        return np.stack([self.origin_xy, last])


def crop(grid: TerrainGrid, lo_xy, hi_xy) -> TerrainGrid:
    """The samples of `grid` within world x, y in [lo_xy, hi_xy] [m] (clipped to the grid; at
    least 2 x 2 samples), world coordinates unchanged: the same ground at the same place, for a
    render-only scene (eval's video) that need not carry the whole terrain. The tile fields are
    `grid`'s (they are world coordinates too). Raises ValueError when the window misses the grid."""
    nrow, ncol = grid.heights.shape
    lo = np.floor((np.asarray(lo_xy, np.float64) - grid.origin_xy) / grid.resolution).astype(int)
    hi = np.ceil((np.asarray(hi_xy, np.float64) - grid.origin_xy) / grid.resolution).astype(int)
    j0, i0 = np.maximum(lo, 0)
    j1, i1 = np.minimum(hi, [ncol - 1, nrow - 1])
    if j1 <= j0 or i1 <= i0:
        raise ValueError(f"crop: window {list(lo_xy)}..{list(hi_xy)} m misses the grid {grid.extent.tolist()} m")
    return dataclasses.replace(grid, heights=grid.heights[i0 : i1 + 1, j0 : j1 + 1],
                               origin_xy=grid.origin_xy + grid.resolution * np.array([j0, i0], np.float64))


def column_counts(proportions, num_cols: int) -> np.ndarray:
    """int [len(proportions)]: columns per type, largest-remainder rounding of p * num_cols.

    Every type with p > 0 gets at least one column when num_cols allows (taken from the type
    with the most columns).
    """
    p = np.asarray(proportions, dtype=np.float64)
    quota = p / p.sum() * num_cols
    counts = np.floor(quota + 1e-9).astype(int)
    order = np.argsort(-(quota - counts), kind="stable")
    for k in order[: num_cols - counts.sum()]:
        counts[k] += 1
    if num_cols >= np.count_nonzero(p > 0):
        for k in np.flatnonzero((p > 0) & (counts == 0)):
            counts[np.argmax(counts)] -= 1
            counts[k] += 1
    return counts


def column_types(cfg: TerrainConfig) -> np.ndarray:
    """int32 [num_cols]: type index of each column, types in `TERRAIN_TYPES` order, contiguous."""
    counts = column_counts(cfg.proportions, cfg.num_cols)
    return np.repeat(np.arange(len(TERRAIN_TYPES)), counts).astype(np.int32)


def difficulty(level: int, num_levels: int) -> float:
    """level / (num_levels - 1) in [0, 1]; 0 when there is a single level."""
    return level / (num_levels - 1) if num_levels > 1 else 0.0


def _lerp(lo_hi: tuple[float, float], d: float) -> float:
    return lo_hi[0] + (lo_hi[1] - lo_hi[0]) * d


def _rim_distance(u: np.ndarray, v: np.ndarray, tile: float) -> np.ndarray:
    """[m] distance from the tile rim inward, tile-local coords u, v in [0, tile] (square rings)."""
    return tile / 2 - np.maximum(np.abs(u - tile / 2), np.abs(v - tile / 2))


def stairs(u, v, tile: float, platform: float, tread: float, step: float, up: bool) -> np.ndarray:
    """Square stairs on tile-local coords u, v [m]: rings one `tread` wide counted from the rim
    (ring 0 at z = 0), each `step` m further from 0; the platform (>= `platform` wide) is the
    innermost ring. `up`: the platform is lowest (a pit: walking outwards climbs)."""
    n = max(int(math.floor((tile - platform) / (2 * tread) + 1e-9)), 0)
    ring = np.minimum(np.floor(_rim_distance(u, v, tile) / tread + 1e-9), n)
    return (-step if up else step) * ring


def pyramid_slope(u, v, tile: float, platform: float, grade: float, up: bool) -> np.ndarray:
    """Square pyramid slope of `grade` (rise / run), rim at 0, flat platform at the centre.
    `up`: centre lowest (walking outwards climbs)."""
    e = np.minimum(_rim_distance(u, v, tile), (tile - platform) / 2)
    return (-grade if up else grade) * e


def rough(u, v, tile: float, platform: float, amplitude: float, quantum: float, rng) -> np.ndarray:
    """Uniform noise U(-a/2, a/2) quantised to `quantum`, on a coarse ~0.2 m grid bilinearly
    upsampled to (u, v); coarse nodes on the rim and on the platform are 0, the platform flat."""
    n = max(int(round(tile / ROUGH_COARSE)), 1)
    h = tile / n
    coarse = rng.uniform(-amplitude / 2, amplitude / 2, size=(n + 1, n + 1))
    if quantum > 0:
        coarse = np.round(coarse / quantum) * quantum
    nodes = np.arange(n + 1) * h
    cu, cv = np.meshgrid(nodes, nodes, indexing="ij")
    coarse[_rim_distance(cu, cv, tile) >= (tile - platform) / 2 - 1e-9] = 0.0
    coarse[[0, -1], :] = 0.0
    coarse[:, [0, -1]] = 0.0
    z = _bilinear(coarse, np.clip(u / h, 0, n), np.clip(v / h, 0, n))
    return np.where(_rim_distance(u, v, tile) >= (tile - platform) / 2 - 1e-9, 0.0, z)


def _bilinear(table: np.ndarray, fa: np.ndarray, fb: np.ndarray) -> np.ndarray:
    """Bilinear lookup of table[a, b] at fractional indices fa, fb (already inside the table)."""
    a0 = np.clip(np.floor(fa).astype(int), 0, max(table.shape[0] - 2, 0))
    b0 = np.clip(np.floor(fb).astype(int), 0, max(table.shape[1] - 2, 0))
    a1 = np.minimum(a0 + 1, table.shape[0] - 1)
    b1 = np.minimum(b0 + 1, table.shape[1] - 1)
    ta, tb = fa - a0, fb - b0
    top = table[a0, b0] * (1 - tb) + table[a0, b1] * tb
    bot = table[a1, b0] * (1 - tb) + table[a1, b1] * tb
    return top * (1 - ta) + bot * ta


def height_at(heights: np.ndarray, origin_xy, resolution: float, xy: np.ndarray) -> np.ndarray:
    """[...] bilinear ground height [m] at world xy [..., 2], clamped at the grid edge (NumPy)."""
    xy = np.asarray(xy, dtype=np.float64)
    fj = np.clip((xy[..., 0] - origin_xy[0]) / resolution, 0, heights.shape[1] - 1)
    fi = np.clip((xy[..., 1] - origin_xy[1]) / resolution, 0, heights.shape[0] - 1)
    return _bilinear(heights.astype(np.float64), fi, fj)


def _tile_params(cfg: TerrainConfig, col_types: np.ndarray, rng) -> dict[str, np.ndarray]:
    """Per-tile parameters [L, C] (float32); treads are drawn for every tile, in a fixed order."""
    L, C = cfg.num_levels, cfg.num_cols
    d = np.array([difficulty(lv, L) for lv in range(L)])[:, None] * np.ones((1, C))
    tread = rng.uniform(*cfg.tread_range, size=(L, C))
    name = np.array(TERRAIN_TYPES)[col_types][None, :]
    is_stairs = np.isin(name, ("stairs_up", "stairs_down"))
    is_slope = np.isin(name, ("slope_up", "slope_down"))
    return {
        "step_height": np.where(is_stairs, _lerp(cfg.step_height_range, d), 0.0).astype(np.float32),
        "tread": np.where(is_stairs, tread, 0.0).astype(np.float32),
        "slope": np.where(is_slope, cfg.slope_max * d, 0.0).astype(np.float32),
        "rough_amplitude": np.where(name == "rough", _lerp(cfg.rough_amplitude_range, d), 0.0).astype(np.float32),
    }


def _tile_heights(cfg: TerrainConfig, kind: str, params: dict, lv: int, c: int, u, v, rng) -> np.ndarray:
    """Heights [m] of tile (lv, c) of type `kind` at tile-local coords u, v [m]."""
    t, p = cfg.tile_size, cfg.platform_size
    if kind in ("stairs_up", "stairs_down"):
        return stairs(u, v, t, p, float(params["tread"][lv, c]), float(params["step_height"][lv, c]),
                      up=kind == "stairs_up")
    if kind in ("slope_up", "slope_down"):
        return pyramid_slope(u, v, t, p, float(params["slope"][lv, c]), up=kind == "slope_up")
    if kind == "rough":
        return rough(u, v, t, p, float(params["rough_amplitude"][lv, c]), cfg.rough_step, rng)
    raise ValueError(f"unknown terrain type {kind!r}; known: {TERRAIN_TYPES}")


def generate(cfg: TerrainConfig) -> TerrainGrid:
    """Build the curriculum heightfield of `cfg` (deterministic in `cfg.seed`). See module doc."""
    rng = np.random.default_rng(cfg.seed)
    res, tile, L, C = cfg.resolution, cfg.tile_size, cfg.num_levels, cfg.num_cols
    col_types = column_types(cfg)
    params = _tile_params(cfg, col_types, rng)
    origin = np.array([-cfg.border, -cfg.border], dtype=np.float64)
    ncol = int(round((L * tile + 2 * cfg.border) / res)) + 1
    nrow = int(round((C * tile + 2 * cfg.border) / res)) + 1
    x = origin[0] + res * np.arange(ncol)
    y = origin[1] + res * np.arange(nrow)
    heights = np.zeros((nrow, ncol), dtype=np.float64)
    for lv in range(L):
        jx = np.flatnonzero((x >= lv * tile - 1e-9) & (x <= (lv + 1) * tile + 1e-9))
        for c in range(C):
            iy = np.flatnonzero((y >= c * tile - 1e-9) & (y <= (c + 1) * tile + 1e-9))
            u, v = np.meshgrid(x[jx] - lv * tile, y[iy] - c * tile, indexing="xy")  # [rows, cols]
            kind = TERRAIN_TYPES[col_types[c]]
            heights[np.ix_(iy, jx)] = _tile_heights(cfg, kind, params, lv, c, u, v, rng)
    heights = (heights + 0.0).astype(np.float32)  # + 0.0: no negative zeros
    centers_xy = np.stack(np.meshgrid((np.arange(L) + 0.5) * tile, (np.arange(C) + 0.5) * tile,
                                      indexing="ij"), axis=-1)
    centers_z = height_at(heights, origin, res, centers_xy)
    return TerrainGrid(
        heights=heights, resolution=float(res), origin_xy=origin, num_levels=L, num_cols=C,
        tile_size=float(tile), col_types=col_types,
        tile_centers=np.concatenate([centers_xy, centers_z[..., None]], axis=-1).astype(np.float32),
        **params,
    )
