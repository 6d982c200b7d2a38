"""Terrain: generated geometry, device height queries, curriculum rule, MuJoCo hfield layout."""

from __future__ import annotations

import dataclasses
import math

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import pytest

from swaqjax.config import TERRAIN_TYPES, TerrainConfig
from swaqjax.terrain import (
    add_hfield, column_counts, crop, equilibrium_mean_level, generate, height_scan, initial_cols, initial_levels,
    scan_points, spawn_point, terrain_height, to_device, update_levels,
)

CFG = TerrainConfig(num_levels=5, num_cols=9, tile_size=4.0, resolution=0.05, border=1.0,
                    platform_size=1.0, seed=3)
STAIRS_UP, STAIRS_DOWN, ROUGH, SLOPE_UP, SLOPE_DOWN = (
    TERRAIN_TYPES.index(k) for k in ("stairs_up", "stairs_down", "rough", "slope_up", "slope_down"))


@pytest.fixture(scope="module")
def grid():
    return generate(CFG)


@pytest.fixture(scope="module")
def terrain(grid):
    return to_device(grid)


def _index(grid, x, y):
    """(row, col) of the sample at world (x, y)."""
    return (int(round((y - grid.origin_xy[1]) / grid.resolution)),
            int(round((x - grid.origin_xy[0]) / grid.resolution)))


def _profile(grid, level, col, direction):
    """Heights [m] and distances [m] from the tile centre outwards to the rim, along +-x / +-y."""
    cx, cy = (level + 0.5) * grid.tile_size, (col + 0.5) * grid.tile_size
    i, j = _index(grid, cx, cy)
    n = int(round(grid.tile_size / 2 / grid.resolution))
    k = np.arange(n + 1)
    di, dj = {"+x": (0, 1), "-x": (0, -1), "+y": (1, 0), "-y": (-1, 0)}[direction]
    return grid.heights[i + di * k, j + dj * k].astype(np.float64), k * grid.resolution


def _cols_of(grid, kind):
    return np.flatnonzero(grid.col_types == kind)


@pytest.mark.parametrize("kind", [STAIRS_UP, STAIRS_DOWN])
def test_stairs_treads_and_risers(grid, kind):
    half, res = grid.tile_size / 2, grid.resolution
    for level in (1, 2, grid.num_levels - 1):
        for col in _cols_of(grid, kind):
            step, tread = float(grid.step_height[level, col]), float(grid.tread[level, col])
            d = level / (grid.num_levels - 1)
            assert step == pytest.approx(CFG.step_height_range[1] * d, abs=1e-6)
            assert CFG.tread_range[0] <= tread <= CFG.tread_range[1]
            rings = math.floor((grid.tile_size - CFG.platform_size) / (2 * tread))
            for direction in ("+x", "-x", "+y", "-y"):
                h, r = _profile(grid, level, col, direction)
                jumps = np.flatnonzero(np.abs(np.diff(h)) > 1e-6)
                risers = np.diff(h)[jumps]
                sign = 1.0 if kind == STAIRS_UP else -1.0  # walking outwards climbs stairs_up
                np.testing.assert_allclose(risers, sign * step, atol=1e-5)
                assert len(jumps) == rings
                edges = (r[jumps] + r[jumps + 1]) / 2  # riser positions from the centre
                np.testing.assert_allclose(np.diff(edges), tread, atol=res + 1e-6)
                np.testing.assert_allclose(edges, half - tread * np.arange(rings, 0, -1), atol=res / 2 + 1e-6)
                assert abs(h[-1]) < 1e-6  # rim
                assert (r[jumps[0]] + res) >= CFG.platform_size / 2  # platform at least as wide


@pytest.mark.parametrize("kind", [SLOPE_UP, SLOPE_DOWN])
def test_slope_grade(grid, kind):
    half, plat = grid.tile_size / 2, CFG.platform_size / 2
    for level in range(1, grid.num_levels):
        col = _cols_of(grid, kind)[0]
        grade = CFG.slope_max * level / (grid.num_levels - 1)
        assert float(grid.slope[level, col]) == pytest.approx(grade, abs=1e-6)
        for direction in ("+x", "-y"):
            h, r = _profile(grid, level, col, direction)
            ramp = (r > plat + 1e-6) & (r < half - 1e-6)
            fit = np.polyfit(r[ramp], h[ramp], 1)[0]
            assert fit == pytest.approx(grade if kind == SLOPE_UP else -grade, abs=1e-4)
            np.testing.assert_allclose(h[r <= plat + 1e-6], h[0], atol=1e-6)  # flat platform


def test_rough_amplitude_and_platform(grid):
    col = _cols_of(grid, ROUGH)[0]
    t = grid.tile_size
    for level in range(1, grid.num_levels):
        a = float(grid.rough_amplitude[level, col])
        assert a == pytest.approx(CFG.rough_amplitude_range[1] * level / (grid.num_levels - 1), abs=1e-6)
        i0, j0 = _index(grid, level * t, col * t)
        n = int(round(t / grid.resolution))
        tile = grid.heights[i0:i0 + n + 1, j0:j0 + n + 1]
        assert np.abs(tile).max() <= a / 2 + 1e-6 and tile.std() > a / 20
        c, p = n // 2, int(round(CFG.platform_size / 2 / grid.resolution))
        np.testing.assert_allclose(tile[c - p:c + p + 1, c - p:c + p + 1], 0.0, atol=1e-6)


def test_level0_flat_default_config():
    g = generate(TerrainConfig())
    nt = int(round(g.tile_size / g.resolution))
    j0 = int(round(-g.origin_xy[0] / g.resolution))
    np.testing.assert_allclose(g.heights[:, : j0 + nt + 1], 0.0, atol=1e-6)  # border + level 0
    assert g.heights.shape == (1601, 1761)
    np.testing.assert_array_equal(np.bincount(g.col_types, minlength=5), [3, 3, 1, 1, 1])


def test_column_proportions():
    p = TerrainConfig().proportions
    assert column_counts(p, 9).tolist() == [3, 3, 1, 1, 1]
    assert column_counts(p, 18).tolist() == [6, 6, 2, 2, 2]
    assert column_counts(p, 5).tolist() == [1, 1, 1, 1, 1]  # at least one per type
    assert column_counts(p, 3).tolist() == [1, 1, 1, 0, 0]  # too few columns for all
    assert column_counts((0.5, 0.5, 0, 0, 0), 3).tolist() == [2, 1, 0, 0, 0]
    assert column_counts((0, 0, 1, 0, 0), 4).tolist() == [0, 0, 4, 0, 0]
    for n in range(1, 20):
        assert column_counts(p, n).sum() == n


def test_rims_and_border_at_zero(grid):
    t, L, C = grid.tile_size, grid.num_levels, grid.num_cols
    x = grid.origin_xy[0] + grid.resolution * np.arange(grid.shape[1])
    y = grid.origin_xy[1] + grid.resolution * np.arange(grid.shape[0])
    on_x = np.isclose(np.mod(x + 1e-9, t), 0, atol=1e-6) | (x < 0) | (x > L * t)
    on_y = np.isclose(np.mod(y + 1e-9, t), 0, atol=1e-6) | (y < 0) | (y > C * t)
    assert on_x.sum() > L and on_y.sum() > C
    np.testing.assert_array_equal(grid.heights[:, on_x], 0.0)
    np.testing.assert_array_equal(grid.heights[on_y, :], 0.0)


def test_tile_centers(grid, terrain):
    t = grid.tile_size
    assert grid.tile_centers.shape == (grid.num_levels, grid.num_cols, 3)
    np.testing.assert_allclose(grid.tile_centers[2, 4, :2], [2.5 * t, 4.5 * t])
    z = terrain_height(terrain, jnp.asarray(grid.tile_centers[..., :2]))
    np.testing.assert_allclose(grid.tile_centers[..., 2], z, atol=1e-6)
    np.testing.assert_allclose(grid.tile_centers[0, :, 2], 0.0, atol=1e-6)
    col = _cols_of(grid, STAIRS_DOWN)[0]
    assert grid.tile_centers[-1, col, 2] > 1.0  # pyramid top


def _ref_height(h, origin, res, x, y):
    nrow, ncol = h.shape
    fj = min(max((x - origin[0]) / res, 0.0), ncol - 1)
    fi = min(max((y - origin[1]) / res, 0.0), nrow - 1)
    i0, j0 = min(int(math.floor(fi)), nrow - 2), min(int(math.floor(fj)), ncol - 2)
    ti, tj = fi - i0, fj - j0
    return ((1 - ti) * ((1 - tj) * h[i0, j0] + tj * h[i0, j0 + 1])
            + ti * ((1 - tj) * h[i0 + 1, j0] + tj * h[i0 + 1, j0 + 1]))


def test_height_scan_matches_numpy_reference(grid, terrain):
    rng = np.random.default_rng(0)
    pts = scan_points(np.linspace(-0.8, 0.8, 5), np.linspace(-0.5, 0.5, 4))
    assert pts.shape == (20, 2) and tuple(pts[1]) == (-0.8, pytest.approx(-0.5 + 1 / 3))
    n = 16
    lo, hi = grid.extent[0] - 1.0, grid.extent[1] + 1.0  # some poses off the grid: clamping
    pos = np.concatenate([rng.uniform(lo, hi, size=(n, 2)), rng.uniform(-1, 2, size=(n, 1))], axis=1)
    yaw = rng.uniform(-np.pi, np.pi, size=n)
    scan = jax.jit(jax.vmap(height_scan, in_axes=(None, 0, 0, None)))(terrain, pos, yaw, pts)
    assert scan.shape == (n, 20)
    h = grid.heights.astype(np.float64)
    for e in range(n):
        c, s = math.cos(yaw[e]), math.sin(yaw[e])
        for k, (px, py) in enumerate(pts.astype(np.float64)):
            wx, wy = pos[e, 0] + c * px - s * py, pos[e, 1] + s * px + c * py
            ref = _ref_height(h, grid.origin_xy, grid.resolution, wx, wy) - pos[e, 2]
            assert float(scan[e, k]) == pytest.approx(ref, abs=2e-5)


def _ray_heights(model, data, xy, top):
    geomid = np.zeros(1, np.int32)
    out = []
    for x, y in xy:
        dist = mujoco.mj_ray(model, data, np.array([x, y, top]), np.array([0.0, 0.0, -1.0]), None, 1, -1, geomid)
        assert dist >= 0, (x, y)
        out.append(top - dist)
    return np.array(out)


def test_hfield_matches_terrain_height(grid, terrain):
    spec = mujoco.MjSpec()
    add_hfield(spec, grid)
    model = spec.compile()
    assert model.nhfield == 1 and model.hfield_nrow[0] == grid.shape[0] and model.hfield_ncol[0] == grid.shape[1]
    g = model.geom("terrain")
    assert (g.contype[0], g.conaffinity[0], g.condim[0]) == (0, 1, 3)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    rng = np.random.default_rng(1)
    # grid samples, biased to tiles with relief (rows along y, columns along x)
    i = rng.integers(0, grid.shape[0], size=150)
    j = rng.integers(grid.shape[1] // 4, grid.shape[1], size=150)
    xy = grid.origin_xy + grid.resolution * np.stack([j, i], axis=1)
    # arbitrary points on flat ground: tile platforms and level-0 tiles
    centers = grid.tile_centers[..., :2].reshape(-1, 2)
    plat = centers[rng.integers(0, len(centers), 30)] + rng.uniform(-0.45, 0.45, size=(30, 2))
    lvl0 = rng.uniform([0.0, 0.0], [grid.tile_size, grid.num_cols * grid.tile_size], size=(20, 2))
    xy = np.concatenate([xy, plat, lvl0])
    ray = _ray_heights(model, data, xy, top=float(grid.heights.max()) + 1.0)
    ours = np.asarray(terrain_height(terrain, jnp.asarray(xy)))
    np.testing.assert_allclose(ray, ours, atol=1e-4)
    assert np.ptp(ours) > 1.0  # the comparison saw real relief


def test_crop_keeps_the_ground_where_it_was(grid, terrain):
    """A cropped grid in MuJoCo (eval's video scene) has the full grid's heights at the same world
    points, over a window of relief, and is clipped to the grid at its edges."""
    lo, hi = np.array([3.21, 4.12]), np.array([13.68, 9.87])  # inside: levels 1-3, columns 1-2 (stairs, slopes)
    part = crop(grid, lo, hi)
    assert part.heights.shape == (117, 211)  # samples 102-218 (y) x 84-294 (x), both ends included
    first, last = part.extent
    assert np.all(first <= lo) and np.all(last >= hi) and np.all(first > lo - grid.resolution)
    spec = mujoco.MjSpec()
    add_hfield(spec, part)
    model = spec.compile()
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    ij = np.random.default_rng(2).integers(1, np.subtract(part.heights.shape, 1), size=(200, 2))  # samples (MuJoCo's
    xy = part.origin_xy + part.resolution * ij[:, ::-1]  # triangles and our bilinear agree only there)
    ray = _ray_heights(model, data, xy, top=float(grid.heights.max()) + 1.0)
    ours = np.asarray(terrain_height(terrain, jnp.asarray(xy)))
    np.testing.assert_allclose(ray, ours, atol=1e-4)
    assert np.ptp(ours) > 0.3  # the window holds relief
    edge = crop(grid, np.array([-50.0, -50.0]), np.array([1.0, 1.0]))
    np.testing.assert_array_equal(edge.origin_xy, grid.origin_xy)
    assert edge.heights.shape == (41, 41)
    with pytest.raises(ValueError, match="misses the grid"):
        crop(grid, np.array([500.0, 0.0]), np.array([510.0, 1.0]))


@pytest.mark.parametrize(
    "level, distance, command_distance, reset, expected",
    [
        (2, 2.5, 4.0, True, 3),    # promote: walked more than half a tile (2 m)
        (2, 1.0, 4.0, True, 1),    # demote: less than half the commanded distance
        (2, 1.5, 2.0, True, 2),    # stay
        (0, 0.1, 4.0, True, 0),    # level 0 is not demoted below 0
        (2, 2.5, 10.0, True, 3),   # promotion wins over demotion
        (2, 0.0, 4.0, False, 2),   # no reset: unchanged
        (4, 3.0, 1.0, False, 4),   # no reset at the top: unchanged
        # boundaries (the rule is strict both ways: docs of update_levels)
        (2, 2.0, 3.0, True, 2),    # exactly half a tile: not promoted
        (2, 2.001, 3.0, True, 3),  # just past it: promoted
        (2, 1.5, 3.0, True, 2),    # exactly half the commanded distance: not demoted
        (2, 1.499, 3.0, True, 1),  # just short of it: demoted
    ],
)
def test_update_levels_table(level, distance, command_distance, reset, expected):
    out = update_levels(jax.random.PRNGKey(0), jnp.array([level]), jnp.array([distance]),
                        jnp.array([command_distance]), jnp.array([reset]), tile_size=4.0, num_levels=5)
    assert out.dtype == jnp.int32 and int(out[0]) == expected


def test_update_levels_onto_and_at_the_top_level():
    """Promoted onto the top level (4 of 0..4): every env stays there (no wrap, whatever the key);
    at the top with neither rule firing: stays; the top level is demoted like any other."""
    n = 64

    def levels(level, distance, command_distance):
        return np.asarray(update_levels(jax.random.PRNGKey(2), jnp.full(n, level), jnp.full(n, distance),
                                        jnp.full(n, command_distance), jnp.ones(n, bool), tile_size=4.0, num_levels=5))

    np.testing.assert_array_equal(levels(3, 2.5, 0.0), 4)
    np.testing.assert_array_equal(levels(4, 1.5, 2.0), 4)
    np.testing.assert_array_equal(levels(4, 0.5, 2.0), 3)


def test_update_levels_past_top_is_random_level():
    n = 400
    fn = jax.jit(update_levels, static_argnames=("tile_size", "num_levels"))
    out = fn(jax.random.PRNGKey(1), jnp.full(n, 4), jnp.full(n, 3.0), jnp.zeros(n), jnp.ones(n, bool),
             tile_size=4.0, num_levels=5)
    assert int(out.min()) >= 0 and int(out.max()) < 5
    assert len(np.unique(np.asarray(out))) == 5


def test_initial_levels_cols_and_spawn(terrain):
    lv = initial_levels(jax.random.PRNGKey(0), 500, 2)
    cols = initial_cols(jax.random.PRNGKey(1), 500, terrain.num_cols)
    assert set(np.unique(np.asarray(lv)).tolist()) == {0, 1, 2}
    assert set(np.unique(np.asarray(cols)).tolist()) == set(range(terrain.num_cols))
    xyz = jax.jit(spawn_point)(terrain, lv, cols)
    assert xyz.shape == (500, 3)
    np.testing.assert_allclose(xyz[:, 0], (np.asarray(lv) + 0.5) * terrain.tile_size)
    np.testing.assert_allclose(xyz[:, 1], (np.asarray(cols) + 0.5) * terrain.tile_size)


def _tile(grid, level, col):
    n = int(round(grid.tile_size / grid.resolution))
    i0, j0 = _index(grid, level * grid.tile_size, col * grid.tile_size)
    return grid.heights[i0:i0 + n + 1, j0:j0 + n + 1]


def test_seeded():
    small = dataclasses.replace(CFG, num_levels=3, num_cols=4, proportions=(0.5, 0, 0.5, 0, 0))
    a, b = generate(small), generate(small)
    c = generate(dataclasses.replace(small, seed=small.seed + 1))
    np.testing.assert_array_equal(a.heights, b.heights)
    np.testing.assert_array_equal(a.tread, b.tread)
    stairs, rough = _cols_of(a, STAIRS_UP)[0], _cols_of(a, ROUGH)[0]
    assert not np.array_equal(a.tread[:, stairs], c.tread[:, stairs])
    assert not np.array_equal(_tile(a, 2, rough), _tile(c, 2, rough))


def test_equilibrium_mean_level_against_hand_values():
    """Promoted every episode, 10 levels: sum j (j + 1) / sum (j + 1) = 330 / 55 = 6. Two levels,
    up 0.5 and down 0.25: pi_1 (0.5 / 2 + 0.25) = pi_0 0.5 gives a mean of pi_1 = 0.5; never up: 0."""
    assert equilibrium_mean_level(1.0, 0.0, 10) == pytest.approx(6.0)
    assert equilibrium_mean_level(0.5, 0.25, 2) == pytest.approx(0.5)
    assert equilibrium_mean_level(0.0, 0.3, 10) == pytest.approx(0.0, abs=1e-9)
    assert equilibrium_mean_level(0.53, 0.44, 10) < equilibrium_mean_level(0.88, 0.11, 10) < 6.0
    with pytest.raises(ValueError, match="stationary"):
        equilibrium_mean_level(0.0, 0.0, 10)
    with pytest.raises(ValueError, match="p_up"):
        equilibrium_mean_level(0.8, 0.4, 10)


def test_curriculum_rates_count_each_tiles_moves():
    """experiments/curriculum_rates.py: per (type, level), the share of first episodes that went
    up and down; per type their mean over levels and its stationary mean level."""
    from conftest import load_script

    from swaqjax.eval.tiles import env_layout

    script = load_script("curriculum_rates")
    cols = {t: i for i, t in enumerate(TERRAIN_TYPES)}
    layout = env_layout(cols, [1, 3], 4, None)  # 5 types x 2 levels x 4 episodes, in that order
    moves = np.zeros(len(layout.rows), np.int32)
    moves[layout.envs_of("rough", 1)] = [1, 1, 1, -1]
    moves[layout.envs_of("rough", 3)] = [1, 0, 0, -1]
    moves[layout.envs_of("stairs_up", 3)] = [-1, -1, 0, 0]
    out = script.rates(moves, layout, [1, 3], 10)
    assert out["rough"]["levels"]["1"] == {"p_up": 0.75, "p_down": 0.25, "episodes": 4}
    assert (out["rough"]["p_up"], out["rough"]["p_down"]) == (0.5, 0.25)
    assert out["rough"]["mean_level"] == pytest.approx(equilibrium_mean_level(0.5, 0.25, 10))
    assert out["stairs_up"]["p_up"] == 0.0 and out["stairs_up"]["mean_level"] == pytest.approx(0.0, abs=1e-9)
    assert math.isnan(out["slope_down"]["mean_level"])  # nothing moved: no stationary mean to give


def test_curriculum_rates_split_by_first_command():
    """experiments/curriculum_rates.py: each first command's class by its direction in the heading
    frame (45-degree sectors, zero = standing), and each type's moves pooled over levels by class."""
    from conftest import load_script

    from swaqjax.eval.tiles import env_layout

    script = load_script("curriculum_rates")
    command = np.array([[0.5, 0.0, 0.3], [0.5, 0.49, 0.0], [0.1, 0.8, 0.0], [-0.6, 0.1, 0.0],
                        [0.0, 0.0, 1.0], [-0.31, -0.3, 0.0], [0.3, -0.31, 0.0], [0.0, -1.0, 0.0]])
    assert script.command_classes(command).tolist() == [
        "forward", "forward", "sideways", "backward", "standing", "backward", "sideways", "sideways"]
    cols = {t: i for i, t in enumerate(TERRAIN_TYPES)}
    layout = env_layout(cols, [1, 3], 2, None)  # 5 types x 2 levels x 2 episodes
    moves = np.zeros(len(layout.rows), np.int32)
    classes = np.full(len(layout.rows), "forward", dtype="<U8")
    up1, up3 = layout.envs_of("stairs_up", 1), layout.envs_of("stairs_up", 3)
    moves[up1], classes[up1] = [1, -1], ["forward", "backward"]
    moves[up3], classes[up3] = [1, 0], ["forward", "forward"]
    out = script.rates_by_command(moves, classes, layout, [1, 3])["stairs_up"]
    assert out == {"forward": {"p_up": 2 / 3, "p_down": 0.0, "episodes": 3},
                   "backward": {"p_up": 0.0, "p_down": 1.0, "episodes": 1}}
