"""Put a `TerrainGrid` into a MuJoCo model as one hfield asset and one hfield geom.

MuJoCo's hfield: `size = (rx, ry, elevation, base)`, data row-major [nrow, ncol] normalised to
[0, 1] (the compiler rescales userdata to [0, 1] by its min and max anyway); the surface point of
sample (i, j) is `geom_pos + (-rx + 2 rx j / (ncol-1), -ry + 2 ry i / (nrow-1), data * elevation)`,
i.e. row along y and column along x, exactly our `TerrainGrid` convention (tested with mj_ray).
"""

from __future__ import annotations

import mujoco
import numpy as np

from swaqjax.terrain.generate import TerrainGrid

BASE_DEPTH = 0.5  # [m] thickness of the hfield's solid base below its lowest sample
MIN_ELEVATION = 1e-3  # [m] elevation size used when the grid is flat (MuJoCo needs > 0)


def hfield_layout(grid: TerrainGrid) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(size [4], geom pos [3], normalised data float32 [nrow * ncol]) for MuJoCo, in m."""
    h = grid.heights.astype(np.float64)
    nrow, ncol = h.shape
    lo, hi = float(h.min()), float(h.max())
    elevation = max(hi - lo, MIN_ELEVATION)
    rx, ry = (ncol - 1) * grid.resolution / 2, (nrow - 1) * grid.resolution / 2
    size = np.array([rx, ry, elevation, BASE_DEPTH])
    pos = np.array([grid.origin_xy[0] + rx, grid.origin_xy[1] + ry, lo])
    data = ((h - lo) / elevation).astype(np.float32).ravel()
    return size, pos, data


def add_hfield(spec: mujoco.MjSpec, grid: TerrainGrid, name: str = "terrain") -> None:
    """Add hfield asset `name` and a static world geom `name` (contype 0, conaffinity 1, condim 3)."""
    nrow, ncol = grid.heights.shape
    size, pos, data = hfield_layout(grid)
    spec.add_hfield(name=name, size=size.tolist(), nrow=nrow, ncol=ncol, userdata=data)
    spec.worldbody.add_geom(
        name=name, type=mujoco.mjtGeom.mjGEOM_HFIELD, hfieldname=name, pos=pos.tolist(),
        contype=0, conaffinity=1, condim=3,
    )
