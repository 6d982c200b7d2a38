"""Curriculum terrain: host-side generation, device-side height queries, curriculum, MJCF."""

from swaqjax.terrain.curriculum import (
    equilibrium_mean_level, initial_cols, initial_levels, spawn_point, update_levels,
)
from swaqjax.terrain.generate import TerrainGrid, column_counts, column_types, crop, generate, height_at
from swaqjax.terrain.mjcf import add_hfield, hfield_layout
from swaqjax.terrain.scan import TerrainArrays, height_scan, scan_points, terrain_height, to_device

__all__ = [
    "TerrainArrays",
    "TerrainGrid",
    "add_hfield",
    "column_counts",
    "column_types",
    "crop",
    "equilibrium_mean_level",
    "generate",
    "height_at",
    "height_scan",
    "hfield_layout",
    "initial_cols",
    "initial_levels",
    "scan_points",
    "spawn_point",
    "terrain_height",
    "to_device",
    "update_levels",
]
