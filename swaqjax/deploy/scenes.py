"""Ground for plain-MuJoCo runs: flat, stairs, slope, rough, added to a robot's `mujoco.MjSpec`.

The robot starts at the origin facing +x on flat ground; the obstacle begins `START` m ahead:

    flat    a plane
    stairs  `STEPS` box steps up (vertical risers, `riser` m high, `tread` m deep), then a landing
    slope   a ramp of grade `grade` (rise / run) over `RAMP` m on the plane, then flat on top (one
            convex mesh)
    rough   `ROUGH_LENGTH` m of 0.2 m square tiles at heights U(-a/2, a/2) (`amplitude` a m
            peak to peak), between a run-up and a stretch beyond, all at height 0; every tile
            and its surroundings a convex frustum whose sides slope out `ROUGH_SIDE_RUN` m per
            metre down

No scene is a heightfield. Native MuJoCo collides a heightfield as a union of triangular prisms,
one convex collision each; once a foot sphere sinks about its radius into the soft contact (the
Go1's 2 cm feet do at every footfall, on a plane too) the nearest face of a prism it straddles is
an inner wall, the contact pushes sideways and the foot stays sunk (MuJoCo issue #2883). MJX
replaces every normal that does not point out of the surface by the prism's top-face normal, so
training never meets this. On heightfields of 0.05 m and 0.2 m cells native MuJoCo trapped the
Go1's feet within seconds on flat ground (docs/RESULTS.md, 2026-12-24). Boxes collide
analytically (the ramp, a convex mesh, by GJK), and they are laid out so that no inner face lies
where a foot lands: every box reaches at least `BOX_DEPTH` below its top, each stair box reaches
from its riser to the end of the scene under the steps above it (with one box per tread, a foot
landing within a centimetre of a tread's back edge sank through it, pushed sideways by the box's
back face), and the ramp and the top after it are one solid. The rough tiles are the training
noise without its bilinear interpolation, i.e. steps of up to `amplitude` between neighbouring
tiles: harder, not easier. Where two tiles meet there must be inner faces; as vertical box faces
they trapped feet: a foot landing on the seam of two tiles sank past its radius, the two boxes'
nearest faces were their side faces, and they pushed it sideways against each other with nothing
pushing it up (a Go1 foot held 2-4 cm deep for 2 s, then the fall; docs/RESULTS.md, twenty-fifth
session). So each tile is a frustum whose sides slope out as they go down: an inner face's
normal points up as much as sideways (sin 27 deg = 0.45 of it at `ROUGH_SIDE_RUN` 0.5), the pushes
of two tiles on a foot in their seam add up to a lift, and a step between two tiles is a riser
with a 27-degree chamfer at its foot (a run of half its height, <= 4 cm at the top level).

`difficulty` d in [0, 1] sets the obstacle as the training curriculum does at level d x 9 (the
paper's terrain: riser 0.25 d m, tread 0.315 m, grade 0.35 d, rough amplitude 0.08 d m; see
`swaqjax.settings.TerrainConfig`). The scene geoms collide as the training terrain does
(contype 0, conaffinity 1, friction `FRICTION`: MuJoCo takes the larger friction of two geoms,
so the robot's feet decide). `Scene.ground(xy)` is the height of the ground under world xy.
"""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np

from swaqjax.settings import TerrainConfig

SCENES = ("flat", "stairs", "slope", "rough")
FRICTION = 0.01  # as the training terrain's (swaqjax.env.model.TERRAIN_FRICTION)
START = 1.5  # [m] flat ground ahead of the spawn point before the obstacle
STEPS = 12
RAMP = 4.0  # [m]
LENGTH = 30.0  # [m] of ground along +x
HALF_WIDTH = 4.0  # [m]
BOX_DEPTH = 0.5  # [m] how far every box and the ramp reach below their surface (below the plane for the stairs)
ROUGH_CELL = 0.2  # [m] coarse noise grid (the training terrain's)
ROUGH_QUANTUM = 0.005  # [m]
ROUGH_LENGTH = 10.0  # [m] of tiles along +x
ROUGH_HALF_WIDTH = 2.0  # [m] of tiles either side of the path
ROUGH_SIDE_RUN = 0.5  # [m / m] how far a rough tile's sides reach out per metre down (27 deg from vertical)
ROUGH_DEPTH = 0.15  # [m] how far a rough tile reaches below its top
DEFAULT_DIFFICULTY = 0.4
RGBA = (0.62, 0.66, 0.72, 1.0)


@dataclasses.dataclass(frozen=True)
class Scene:
    """A ground: `kind`, its parameters [m] and, for the rough scene, its tile heights."""

    kind: str
    difficulty: float
    riser: float = 0.0
    tread: float = 0.0
    grade: float = 0.0
    amplitude: float = 0.0
    tiles: np.ndarray | None = None  # [rows (y), cols (x)] heights [m] of the rough tiles

    def params(self) -> dict:
        out = {"kind": self.kind, "difficulty": self.difficulty}
        if self.kind == "stairs":
            out.update(riser=self.riser, tread=self.tread, steps=STEPS, start=START)
        elif self.kind == "slope":
            out.update(grade=self.grade, ramp=RAMP, start=START)
        elif self.kind == "rough":
            out.update(amplitude=self.amplitude, start=START)
        return out

    def ground(self, xy: np.ndarray) -> np.ndarray:
        """Ground height [m] under world xy [..., 2]."""
        xy = np.asarray(xy, np.float64)
        if self.kind == "flat":
            return np.zeros(xy.shape[:-1])
        if self.kind == "stairs":
            k = np.clip(np.floor((xy[..., 0] - START) / self.tread) + 1, 0, STEPS)
            return self.riser * k
        if self.kind == "slope":
            return self.grade * np.clip(xy[..., 0] - START, 0.0, RAMP)
        return _rough_ground(self.tiles, xy)

    def add_to(self, spec: mujoco.MjSpec) -> None:
        """Add this ground (and a light) to a robot's MjSpec before it is compiled."""
        world = spec.worldbody
        world.add_light(name="scene_sun", pos=[0, 0, 20], dir=[0, 0, -1], type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL,
                        diffuse=[0.7, 0.7, 0.7])
        common = dict(contype=0, conaffinity=1, condim=3, friction=[FRICTION, 0.005, 0.0001], rgba=list(RGBA))
        if self.kind in ("flat", "stairs", "slope"):
            world.add_geom(name="terrain", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[LENGTH, LENGTH, 0.1], **common)
        if self.kind == "stairs":  # step i reaches from its riser to the end, under the steps above it
            for i in range(STEPS):
                _box(world, f"stairs_{i}", (START + i * self.tread, LENGTH), (-HALF_WIDTH, HALF_WIDTH),
                     self.riser * (i + 1), common, depth=self.riser * (i + 1) + BOX_DEPTH)
        if self.kind == "slope" and self.grade > 0:
            _add_ramp(spec, self.grade, common)
        if self.kind == "rough":
            _add_tiles(spec, self.tiles, common)


def _box(world: mujoco.MjsBody, name: str, x: tuple[float, float], y: tuple[float, float], top: float,
         common: dict, depth: float = BOX_DEPTH) -> None:
    """An axis-aligned box over [x0, x1] x [y0, y1] from `top` down to `depth` below it."""
    world.add_geom(name=name, type=mujoco.mjtGeom.mjGEOM_BOX,
                   size=[(x[1] - x[0]) / 2, (y[1] - y[0]) / 2, depth / 2],
                   pos=[(x[0] + x[1]) / 2, (y[0] + y[1]) / 2, top - depth / 2], **common)


def _surroundings(cols: int) -> list[tuple[str, float, float, float, float, float]]:
    """The rough scene's ground around `cols` columns of tiles as (name, x0, x1, y0, y1, top) [m]:
    a run-up, the ground beyond the tiles and at their sides, all at 0."""
    end, w = START + cols * ROUGH_CELL, ROUGH_HALF_WIDTH
    return [("runup", -5.0, START, -HALF_WIDTH, HALF_WIDTH, 0.0), ("beyond", end, LENGTH, -HALF_WIDTH, HALF_WIDTH, 0.0),
            ("left", START, end, w, HALF_WIDTH, 0.0), ("right", START, end, -HALF_WIDTH, -w, 0.0)]


def _tile_rect(row, col) -> tuple:
    """(x0, x1, y0, y1) [m] of the rough tile at `row` (y), `col` (x): ints or int arrays."""
    x0, y0 = START + col * ROUGH_CELL, -ROUGH_HALF_WIDTH + row * ROUGH_CELL
    return x0, x0 + ROUGH_CELL, y0, y0 + ROUGH_CELL


def _rough_rects(tiles: np.ndarray) -> list[tuple[str, float, float, float, float, float]]:
    """The rough scene's solids as (name, x0, x1, y0, y1, top) [m]: the surroundings and the
    tiles from x = START ([rows (y), cols (x)] heights `tiles`)."""
    rows, cols = tiles.shape
    return _surroundings(cols) + [(f"tile_{i}_{j}", *_tile_rect(i, j), float(tiles[i, j]))
                                  for i in range(rows) for j in range(cols)]


def _frustum_height(xy: np.ndarray, x0: float, x1: float, y0: float, y1: float, top: float) -> np.ndarray:
    """[...] the height of a rough frustum's surface over xy [..., 2]: its top over [x0, x1] x
    [y0, y1], lower by 1 / ROUGH_SIDE_RUN per metre beyond it (its sides are planes, so the
    farther of the x and y distances counts)."""
    x, y = xy[..., 0], xy[..., 1]
    beyond = np.maximum.reduce([np.zeros_like(x), x - x1, x0 - x, y - y1, y0 - y])
    return top - beyond / ROUGH_SIDE_RUN


def _rough_ground(tiles: np.ndarray, xy: np.ndarray) -> np.ndarray:
    """[...] the rough scene's ground height under xy [..., 2]: the highest of the frusta there
    (the surroundings and the 3 x 3 tiles around xy: a side reaches at most amplitude x
    ROUGH_SIDE_RUN <= 4 cm beyond its tile)."""
    rows, cols = tiles.shape
    h = np.max([_frustum_height(xy, *r[1:]) for r in _surroundings(cols)], axis=0)
    col = np.floor((xy[..., 0] - START) / ROUGH_CELL).astype(int)
    row = np.floor((xy[..., 1] + ROUGH_HALF_WIDTH) / ROUGH_CELL).astype(int)
    for dr in (-1, 0, 1):
        for dc in (-1, 0, 1):
            r, c = row + dr, col + dc
            ok = (r >= 0) & (r < rows) & (c >= 0) & (c < cols)
            rc, cc = np.clip(r, 0, rows - 1), np.clip(c, 0, cols - 1)
            tile = _frustum_height(xy, *_tile_rect(rc, cc), tiles[rc, cc])
            h = np.where(ok, np.maximum(h, tile), h)
    return h


def _add_tiles(spec: mujoco.MjSpec, tiles: np.ndarray, common: dict) -> None:
    """The rough scene (`_rough_rects`), each solid a convex mesh: its top rectangle, and a bottom
    ROUGH_DEPTH lower and wider by ROUGH_SIDE_RUN x ROUGH_DEPTH on every side."""
    s = ROUGH_SIDE_RUN * ROUGH_DEPTH
    for name, x0, x1, y0, y1, top in _rough_rects(tiles):
        bottom = top - ROUGH_DEPTH
        vertices = [(x, y, top) for x in (x0, x1) for y in (y0, y1)]
        vertices += [(x, y, bottom) for x in (x0 - s, x1 + s) for y in (y0 - s, y1 + s)]
        _add_convex(spec, name, vertices, common)


def _add_convex(spec: mujoco.MjSpec, name: str, vertices: list[tuple[float, float, float]], common: dict) -> None:
    """A world geom `name`: the convex hull of `vertices` [m] as a mesh."""
    spec.add_mesh(name=name, uservert=np.asarray(vertices, np.float64).ravel().tolist())
    spec.worldbody.add_geom(name=name, type=mujoco.mjtGeom.mjGEOM_MESH, meshname=name, **common)


def _add_ramp(spec: mujoco.MjSpec, grade: float, common: dict) -> None:
    """The slope and the top after it as one convex solid (a mesh): the ramp rises from (START, 0)
    to (START + RAMP, grade RAMP), the top stays there to LENGTH, BOX_DEPTH deep below the plane.
    One solid, because the top kink is convex: a ramp box and a top box meet there in a face under
    the surface that a sunk foot is pushed forward through."""
    top = grade * RAMP
    profile = [(START, 0.0), (START + RAMP, top), (LENGTH, top), (LENGTH, -BOX_DEPTH), (START, -BOX_DEPTH)]
    _add_convex(spec, "ramp", [(x, y, z) for x, z in profile for y in (-HALF_WIDTH, HALF_WIDTH)], common)


def _rough_tiles(amplitude: float, seed: int) -> np.ndarray:
    """U(-a/2, a/2) per ROUGH_CELL tile, quantised to ROUGH_QUANTUM; [rows (y), cols (x)] in m."""
    rows = int(round(2 * ROUGH_HALF_WIDTH / ROUGH_CELL))
    cols = int(round(ROUGH_LENGTH / ROUGH_CELL))
    rng = np.random.default_rng(seed)
    return np.round(rng.uniform(-amplitude / 2, amplitude / 2, (rows, cols)) / ROUGH_QUANTUM) * ROUGH_QUANTUM


def make_scene(kind: str, difficulty: float = DEFAULT_DIFFICULTY, seed: int = 0) -> Scene:
    """The `kind` ground at `difficulty` in [0, 1] (the training curriculum's scale)."""
    if kind not in SCENES:
        raise ValueError(f"--scene {kind!r}: choose one of {', '.join(SCENES)}")
    if not 0.0 <= float(difficulty) <= 1.0:
        raise ValueError(f"--difficulty {difficulty}: must be in [0, 1] (0 flat, 1 the top curriculum level)")
    t, d = TerrainConfig(), float(difficulty)
    lerp = lambda r: r[0] + (r[1] - r[0]) * d  # noqa: E731
    if kind == "stairs":
        return Scene(kind, d, riser=lerp(t.step_height_range), tread=sum(t.tread_range) / 2)
    if kind == "slope":
        return Scene(kind, d, grade=t.slope_max * d)
    if kind == "rough":
        amp = lerp(t.rough_amplitude_range)
        return Scene(kind, d, amplitude=amp, tiles=_rough_tiles(amp, seed))
    return Scene(kind, d)
