"""Ground for plain-MuJoCo runs: flat, stairs, slope, rough, added to a robot's `mujoco.MjSpec`.

The robot starts at the origin facing +x on flat ground; the obstacle begins `START` m ahead:

    flat    a plane
    stairs  `STEPS` box steps up (vertical risers, `riser` m high, `tread` m deep), then a landing
    slope   a ramp of grade `grade` (rise / run) over `RAMP` m on the plane, then flat on top (one
            convex mesh)
    rough   `ROUGH_LENGTH` m of 0.2 m square tiles at heights U(-a/2, a/2) (`amplitude` a m
            peak to peak), between a box run-up and a box beyond, all at height 0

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
tiles: harder, not easier. They are the one place inner faces remain, where two tiles meet: a
foot whose centre sinks below a tile's top within a few millimetres of its edge is pushed
sideways; one box per tile cannot reach under a neighbour as the stairs do.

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
        col = np.floor((xy[..., 0] - START) / ROUGH_CELL).astype(int)
        row = np.floor((xy[..., 1] + ROUGH_HALF_WIDTH) / ROUGH_CELL).astype(int)
        rows, cols = self.tiles.shape
        inside = (col >= 0) & (col < cols) & (row >= 0) & (row < rows)
        return np.where(inside, self.tiles[np.clip(row, 0, rows - 1), np.clip(col, 0, cols - 1)], 0.0)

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
            _add_tiles(world, self.tiles, common)


def _box(world: mujoco.MjsBody, name: str, x: tuple[float, float], y: tuple[float, float], top: float,
         common: dict, depth: float = BOX_DEPTH) -> None:
    """An axis-aligned box over [x0, x1] x [y0, y1] from `top` down to `depth` below it."""
    world.add_geom(name=name, type=mujoco.mjtGeom.mjGEOM_BOX,
                   size=[(x[1] - x[0]) / 2, (y[1] - y[0]) / 2, depth / 2],
                   pos=[(x[0] + x[1]) / 2, (y[0] + y[1]) / 2, top - depth / 2], **common)


def _add_tiles(world: mujoco.MjsBody, tiles: np.ndarray, common: dict) -> None:
    """The rough scene: a run-up box, the tiles from x = START, a box beyond them and at their sides."""
    rows, cols = tiles.shape
    end, w = START + cols * ROUGH_CELL, ROUGH_HALF_WIDTH
    _box(world, "runup", (-5.0, START), (-HALF_WIDTH, HALF_WIDTH), 0.0, common)
    _box(world, "beyond", (end, LENGTH), (-HALF_WIDTH, HALF_WIDTH), 0.0, common)
    _box(world, "left", (START, end), (w, HALF_WIDTH), 0.0, common)
    _box(world, "right", (START, end), (-HALF_WIDTH, -w), 0.0, common)
    for i in range(rows):
        for j in range(cols):
            x0, y0 = START + j * ROUGH_CELL, -w + i * ROUGH_CELL
            _box(world, f"tile_{i}_{j}", (x0, x0 + ROUGH_CELL), (y0, y0 + ROUGH_CELL), float(tiles[i, j]), common)


def _add_ramp(spec: mujoco.MjSpec, grade: float, common: dict) -> None:
    """The slope and the top after it as one convex solid (a mesh): the ramp rises from (START, 0)
    to (START + RAMP, grade RAMP), the top stays there to LENGTH, BOX_DEPTH deep below the plane.
    One solid, because the top kink is convex: a ramp box and a top box meet there in a face under
    the surface that a sunk foot is pushed forward through."""
    top = grade * RAMP
    profile = [(START, 0.0), (START + RAMP, top), (LENGTH, top), (LENGTH, -BOX_DEPTH), (START, -BOX_DEPTH)]
    vertices = [(x, y, z) for x, z in profile for y in (-HALF_WIDTH, HALF_WIDTH)]
    spec.add_mesh(name="ramp", uservert=np.asarray(vertices, np.float64).ravel().tolist())
    spec.worldbody.add_geom(name="ramp", type=mujoco.mjtGeom.mjGEOM_MESH, meshname="ramp", **common)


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
