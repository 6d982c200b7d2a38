"""What an evaluation rolls out: the eval env config (the training env with a fixed forward
command), the levels, and the env layout -- one env per (terrain type, level, episode) on the
first column of each type, plus one video env when the video tile is not among them.
The defaults of `evaluate` and the CLI live here too.
"""

from __future__ import annotations

import dataclasses
from typing import Any, NamedTuple

import numpy as np

from swaqjax import config as C

TERRAIN_TYPES = C.TERRAIN_TYPES
DEFAULT_EPISODES = 16
DEFAULT_COMMAND = 0.5  # [m/s]
DEFAULT_MAX_SECONDS = 20.0
DEFAULT_NUM_LEVELS = 4  # default --levels: this many levels spread over the grid (0, 3, 6, 9 of 10)


def eval_env_config(env_cfg: C.EnvConfig, command: float, max_seconds: float,
                    randomization: bool = True, hold_heading: bool = False) -> C.EnvConfig:
    """The training env config with a fixed forward command (v_x = command, v_y = yaw rate = 0,
    no heading steering). `hold_heading`: the yaw rate instead steers back to the spawn heading
    each step (`commands.heading_hold`), at the training's stiffness and within its yaw-rate range.

    `zero_below` is set to 0 so a small command is not zeroed; the time limit is stretched to
    `max_seconds` if that is longer, so the first episode is not truncated early. Noise and
    domain randomisation are kept; `randomization=False` disables randomisation and pushes.
    """
    v = float(command)
    yaw = env_cfg.commands.ang_vel_yaw if hold_heading else (0.0, 0.0)
    commands = dataclasses.replace(env_cfg.commands, lin_vel_x=(v, v), lin_vel_y=(0.0, 0.0), ang_vel_yaw=yaw,
                                   zero_below=0.0, heading=bool(hold_heading), heading_hold=bool(hold_heading))
    physics = dataclasses.replace(env_cfg.physics,
                                  episode_length_s=max(env_cfg.physics.episode_length_s, float(max_seconds)))
    rand = env_cfg.randomization if randomization else dataclasses.replace(env_cfg.randomization, enabled=False)
    return dataclasses.replace(env_cfg, commands=commands, physics=physics, randomization=rand)


def resolve_levels(levels: Any, num_levels: int) -> list[int]:
    """`None` (default: DEFAULT_NUM_LEVELS spread from 0 to the top), "all", "0,3,6" or ints."""
    if levels is None:
        k = min(DEFAULT_NUM_LEVELS, num_levels)
        return sorted({int(round(x)) for x in np.linspace(0, num_levels - 1, k)})
    if isinstance(levels, str):
        text = levels.strip().lower()
        if text == "all":
            return list(range(num_levels))
        try:
            levels = [int(p) for p in text.split(",") if p.strip()]
        except ValueError:
            raise ValueError(f"--levels {levels!r}: give comma-separated integers (e.g. 0,3,6,9) or 'all'") from None
    out = sorted({int(x) for x in levels})
    if not out:
        raise ValueError("no levels to evaluate: give at least one (e.g. --levels 0) or 'all'")
    bad = [x for x in out if not 0 <= x < num_levels]
    if bad:
        raise ValueError(f"level(s) {bad} do not exist: this run's terrain has levels 0..{num_levels - 1} "
                         f"(env.terrain.num_levels = {num_levels}); pass --levels within that range or 'all'")
    return out


def parse_types(types: Any) -> list[str] | None:
    """`--types`: None (every type of the grid), "stairs_up,stairs_down" or names -> the names in
    TERRAIN_TYPES order (None stays None). ValueError: none given, or an unknown name."""
    if types is None:
        return None
    names = [p.strip() for p in types.split(",")] if isinstance(types, str) else [str(t).strip() for t in types]
    names = [n for n in names if n]
    if not names:
        raise ValueError(f"no terrain types to evaluate: give some of {', '.join(TERRAIN_TYPES)}, or leave "
                         "--types out for all of them")
    unknown = [n for n in names if n not in TERRAIN_TYPES]
    if unknown:
        raise ValueError(f"--types {','.join(unknown)}: unknown terrain type(s); the types are "
                         f"{', '.join(TERRAIN_TYPES)}")
    return [t for t in TERRAIN_TYPES if t in names]


def resolve_types(types: list[str] | None, cols: dict[str, int | None]) -> list[str]:
    """The types to evaluate: `types` (`parse_types`; None: every type the grid has a column of,
    `cols` from `type_columns`). ValueError: a type this run's grid has no column of."""
    present = [t for t in TERRAIN_TYPES if cols[t] is not None]
    if types is None:
        return present
    missing = [t for t in types if cols[t] is None]
    if missing:
        raise ValueError(f"--types {','.join(missing)}: this run's grid has no column of that type (it has "
                         f"{', '.join(present)})")
    return list(types)


def type_columns(col_types: np.ndarray) -> dict[str, int | None]:
    """Terrain type -> its first column in the grid (None: the grid has no column of that type)."""
    out: dict[str, int | None] = {}
    for i, name in enumerate(TERRAIN_TYPES):
        cols = np.flatnonzero(np.asarray(col_types) == i)
        out[name] = int(cols[0]) if cols.size else None
    return out


def parse_video_tile(text: str | None, level_list: list[int], num_levels: int) -> tuple[str, int]:
    """`--video-tile` "TYPE:LEVEL" -> (type, level); None: stairs_up at the middle evaluated level."""
    if text is None:
        return "stairs_up", level_list[len(level_list) // 2]
    name, sep, lvl = text.partition(":")
    if not sep or name not in TERRAIN_TYPES:
        raise ValueError(f"--video-tile {text!r}: give TYPE:LEVEL with TYPE one of {', '.join(TERRAIN_TYPES)}")
    try:
        level = int(lvl)
    except ValueError:
        raise ValueError(f"--video-tile {text!r}: LEVEL must be an integer") from None
    if not 0 <= level < num_levels:
        raise ValueError(f"--video-tile {text!r}: level {level} not in 0..{num_levels - 1}")
    return name, level


class EnvLayout(NamedTuple):
    """The envs of one evaluation, in rollout order."""

    rows: list[tuple[int, int, int, int]]  # (type index, column, level, episode) per env
    n_stat: int  # the first n_stat envs are counted; a video env after them is not
    video_index: int  # the env whose qpos is recorded for the video (0 without a video)
    present: list[str]  # the terrain types evaluated (all the grid has a column of, or --types)

    def arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(type index, column, level, episode), each [N] int32."""
        return tuple(np.array(x, np.int32) for x in zip(*self.rows))

    def tiles(self, num_levels: int) -> np.ndarray:
        """[N] the (type, level) tile index of each env, -1 for the uncounted video env."""
        type_idx, _, lvl, _ = self.arrays()
        return np.where(np.arange(len(self.rows)) < self.n_stat, type_idx * num_levels + lvl, -1)

    def envs_of(self, terrain: str, level: int) -> np.ndarray:
        """Indices of the counted envs of tile (terrain, level)."""
        t = TERRAIN_TYPES.index(terrain)
        return np.array([i for i in range(self.n_stat) if self.rows[i][0] == t and self.rows[i][2] == level])


def env_layout(cols: dict[str, int | None], level_list: list[int], episodes_per_tile: int,
               video_tile: tuple[str, int] | None, types: list[str] | None = None) -> EnvLayout:
    """One env per (type, level, episode) of `types` (`parse_types`; None: every type present
    in `cols`, `type_columns`), on the first column of each type; the video env is the tile's
    episode 0, or one extra env after the counted ones when `video_tile` is not evaluated.
    ValueError: no such column."""
    present = resolve_types(types, cols)
    rows = [(TERRAIN_TYPES.index(t), cols[t], lvl, e)
            for t in present for lvl in level_list for e in range(int(episodes_per_tile))]
    n_stat, video_index = len(rows), 0
    if video_tile is not None:
        vt, vl = video_tile
        if cols[vt] is None:
            raise ValueError(f"--video-tile {vt}:{vl}: this run's grid has no {vt} column")
        match = [i for i, r in enumerate(rows) if r[0] == TERRAIN_TYPES.index(vt) and r[2] == vl and r[3] == 0]
        if match:
            video_index = match[0]
        else:  # a tile outside the evaluated ones: one extra env, left out of the statistics
            rows.append((TERRAIN_TYPES.index(vt), cols[vt], vl, 0))
            video_index = len(rows) - 1
    return EnvLayout(rows, n_stat, video_index, present)


def max_envs(level_list: list[int], episodes_per_tile: int) -> int:
    """The most envs an evaluation can have: every type x level x episode and a video env."""
    return len(TERRAIN_TYPES) * len(level_list) * int(episodes_per_tile) + 1
