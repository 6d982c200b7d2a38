"""One contact per foot sphere on the terrain heightfield (`env.physics.hfield_sphere = "nearest"`).

MJX-JAX collides a sphere with a heightfield as MuJoCo does: the sphere against each prism
(a cell's triangle extruded down) of the cells under it, then up to 4 contacts among those
within 1 mm of the deepest (`collision_convex.hfield_sphere`). A sphere near a cell's edge or
diagonal gets 2-4 nearly coincident contacts, and every one of them is a solver contact: the
G1 on sphere feet allocates 32 contact slots (141 constraint rows) for its 8 spheres.

"nearest" gives each sphere one contact, at the nearest point of the triangulated surface
(the same triangles, MJX's split of each cell along its (i, j)-(i+1, j+1) diagonal): its
distance is that point's distance to the sphere's centre minus the radius (negative when the
centre is below the surface), its normal from the surface point to the centre (out of the
ground when the centre is below it). On a face of one triangle this is the contact MJX makes;
at an edge it is one contact where MJX makes up to four. The collider keeps MJX's layout (4
slots per pair, the other three inactive at distance 1), and the scene caps the contacts at
one per pair (`max_contact_points`, `contact_cap`), so the constraint rows and the solver carry
8 contacts for the G1 (45 rows) and nothing is dropped. Native MuJoCo (sim2sim) keeps its
prisms: a policy trained on "nearest" is deployed on MuJoCo's contacts.

`collision(m, d)` is `mujoco.mjx._src.collision_driver.collision` with the heightfield-sphere
pairs on this collider (the rest, e.g. leg capsules, on MJX's own); `env.mjx_stages.staged_step` runs
it inside the physics step.
"""

from __future__ import annotations

from typing import Tuple

import jax
import jax.numpy as jnp
import mujoco
import numpy as np

from swaqjax._mjx import mjx  # noqa: F401  (first: MJX without its notices about a missing Warp)
from mujoco.mjx._src import collision_driver, math as mjx_math
from mujoco.mjx._src.collision_convex import collider
from mujoco.mjx._src.collision_types import GeomInfo, HFieldInfo
from mujoco.mjx._src.types import GeomType

HFIELD_SPHERE = (GeomType.HFIELD, GeomType.SPHERE)
MODES = ("prisms", "nearest")  # env.physics.hfield_sphere: MJX's (MuJoCo's) collider, or this module's
_FAR = 1.0  # the distance of an unused slot (MJX's for a contact it drops)


def closest_point_on_triangle(p: jax.Array, a: jax.Array, b: jax.Array, c: jax.Array) -> jax.Array:
    """[3] the point of triangle (a, b, c) nearest to p ([3] each; Ericson, Real-Time Collision
    Detection 5.1.5: the Voronoi region of p among the vertices, edges and face)."""
    ab, ac, ap, bp, cp = b - a, c - a, p - a, p - b, p - c
    d1, d2, d3, d4, d5, d6 = ab @ ap, ac @ ap, ab @ bp, ac @ bp, ab @ cp, ac @ cp
    va, vb, vc = d3 * d6 - d5 * d4, d5 * d2 - d1 * d6, d1 * d4 - d3 * d2

    def ratio(num, den):
        return num / jnp.where(den == 0, 1.0, den)

    total = va + vb + vc
    q = a + ab * ratio(vb, total) + ac * ratio(vc, total)  # inside the face
    regions = (  # from the last to the first of Ericson's tests: the first that holds wins
        (va <= 0) & (d4 - d3 >= 0) & (d5 - d6 >= 0), b + (c - b) * ratio(d4 - d3, (d4 - d3) + (d5 - d6)),
        (vb <= 0) & (d2 >= 0) & (d6 <= 0), a + ac * ratio(d2, d2 - d6),
        (d6 >= 0) & (d5 <= d6), c,
        (vc <= 0) & (d1 >= 0) & (d3 <= 0), a + ab * ratio(d1, d1 - d3),
        (d3 >= 0) & (d4 <= d3), b,
        (d1 <= 0) & (d2 <= 0), a,
    )
    for k in range(0, len(regions), 2):
        q = jnp.where(regions[k], regions[k + 1], q)
    return q


def _cell_triangles(h: HFieldInfo, row: jax.Array, col: jax.Array) -> jax.Array:
    """[2, 3, 3] the two triangles of heightfield cell (row, col) in the hfield frame (MJX's
    split and vertex order: (p00, p11, p01) and (p00, p10, p11), p_xy at column col + x, row row + y)."""
    dx, dy = 2.0 * h.size[0] / (h.ncol - 1), 2.0 * h.size[1] / (h.nrow - 1)

    def vertex(i, j):  # column i, row j
        return jnp.array([dx * i - h.size[0], dy * j - h.size[1], h.data[i, j] * h.size[2]])

    p00, p10, p01, p11 = vertex(col, row), vertex(col + 1, row), vertex(col, row + 1), vertex(col + 1, row + 1)
    return jnp.array([[p00, p11, p01], [p00, p10, p11]])


def surface_height(h: HFieldInfo, xy: jax.Array) -> jax.Array:
    """[] the height of the triangulated surface at `xy` [2] (hfield frame, m); clamped to the
    grid's edge cells outside it."""
    fx = (xy[0] + h.size[0]) / (2.0 * h.size[0]) * (h.ncol - 1)
    fy = (xy[1] + h.size[1]) / (2.0 * h.size[1]) * (h.nrow - 1)
    col = jnp.clip(jnp.floor(fx), 0, h.ncol - 2).astype(int)
    row = jnp.clip(jnp.floor(fy), 0, h.nrow - 2).astype(int)
    u, v = fx - col, fy - row  # the position in the cell, [0, 1] each inside the grid
    z = lambda i, j: h.data[col + i, row + j] * h.size[2]  # noqa: E731
    upper = z(0, 0) + v * (z(0, 1) - z(0, 0)) + u * (z(1, 1) - z(0, 1))  # triangle (p00, p11, p01): v >= u
    lower = z(0, 0) + u * (z(1, 0) - z(0, 0)) + v * (z(1, 1) - z(1, 0))  # triangle (p00, p10, p11): u >= v
    return jnp.where(v >= u, upper, lower)


def nearest_contact(h: HFieldInfo, center: jax.Array, radius: jax.Array,
                    subgrid_size: Tuple[int, int]) -> tuple[jax.Array, jax.Array, jax.Array]:
    """(dist [], pos [3], normal [3]) of one sphere (hfield-frame `center` [3], `radius` m) on the
    nearest point of the cells under it: `subgrid_size` (x, y) cells from the cell under its
    low corner, as MJX's prism collider scans (module docstring)."""
    col0 = jnp.floor((center[0] - radius + h.size[0]) / (2.0 * h.size[0]) * (h.ncol - 1))
    row0 = jnp.floor((center[1] - radius + h.size[1]) / (2.0 * h.size[1]) * (h.nrow - 1))
    cols = jnp.clip(col0 + np.tile(np.arange(subgrid_size[0]), subgrid_size[1]), 0, h.ncol - 2).astype(int)
    rows = jnp.clip(row0 + np.repeat(np.arange(subgrid_size[1]), subgrid_size[0]), 0, h.nrow - 2).astype(int)
    tris = jax.vmap(lambda r, c: _cell_triangles(h, r, c))(rows, cols).reshape(-1, 3, 3)  # [T, 3, 3]
    points = jax.vmap(lambda t: closest_point_on_triangle(center, t[0], t[1], t[2]))(tris)  # [T, 3]
    gaps = jnp.linalg.norm(points - center, axis=-1)
    k = jnp.argmin(gaps)
    point, gap, tri = points[k], gaps[k], tris[k]
    face_up = jnp.cross(tri[1] - tri[0], tri[2] - tri[0])
    face_up = face_up * jnp.sign(face_up[2])  # the triangle's normal out of the ground
    below = center[2] < surface_height(h, center[:2])
    away = jnp.where(below, point - center, center - point)  # from the surface toward where the sphere goes
    normal = mjx_math.normalize(jnp.where(gap > 1e-9, away, face_up))
    dist = jnp.where(below, -gap, gap) - radius
    pos = center - normal * (radius + 0.5 * dist)  # midway between the surface and the sphere's deepest point
    return dist, pos, normal


@collider(ncon=4)
def nearest_hfield_sphere(h: HFieldInfo, s: GeomInfo, subgrid_size: Tuple[int, int]):
    """MJX collider (4 slots per pair, as `collision_convex.hfield_sphere`): `nearest_contact`
    in the first slot, the other three unused (distance `_FAR`)."""
    center = h.mat.T @ (s.pos - h.pos)
    dist, pos, normal = nearest_contact(h, center, s.size[0], subgrid_size)
    pos, normal = h.mat @ pos + h.pos, h.mat @ normal
    dists = jnp.array([dist, _FAR, _FAR, _FAR])
    frame = mjx_math.make_frame(normal)
    return dists, jnp.broadcast_to(pos, (4, 3)), jnp.broadcast_to(frame, (4, 3, 3))


def _names(types) -> str:
    """'sphere-capsule, ...' for a set of geom type pairs."""
    return ", ".join(sorted("-".join(mujoco.mjtGeom(int(t)).name[len("mjGEOM_"):].lower() for t in pair)
                            for pair in types))


def _groups_by_condim(m) -> dict[int, list[tuple[tuple, int]]]:
    """{condim: [(geom types, pairs)]} of the model's collision function groups (MJX's grouping)."""
    out: dict[int, list] = {}
    for key, pairs in collision_driver._geom_groups(m).items():
        out.setdefault(int(key.condim), []).append((tuple(key.types), len(pairs)))
    return out


def potential_contacts(m, hfield_sphere: str) -> dict[int, int]:
    """{condim: the most contacts its pairs can make active at once} (before any cap): each pair
    its collider's slots, a heightfield-sphere pair one under "nearest"."""
    def most(types):
        return 1 if hfield_sphere == "nearest" and types == HFIELD_SPHERE else collision_driver._COLLISION_FUNC[types].ncon

    return {condim: sum(n * most(t) for t, n in groups) for condim, groups in _groups_by_condim(m).items()}


def contact_cap(m: mujoco.MjModel) -> int:
    """The `max_contact_points` that keeps one slot per heightfield-sphere pair: their number.
    ValueError if the model has none, if a condim group mixes them with other pairs, or if
    another condim group can make more contacts than that (MJX applies the cap to every condim
    group: it would drop theirs, e.g. the G1's leg capsules under env.physics.leg_collisions)."""
    potential, sphere_condims = potential_contacts(m, "nearest"), []
    for condim, groups in _groups_by_condim(m).items():
        types = {t for t, _ in groups}
        if HFIELD_SPHERE in types and len(types) > 1:
            raise ValueError(f"env.physics.hfield_sphere=nearest: the condim-{condim} contacts mix the "
                             f"heightfield-sphere pairs with {_names(types - {HFIELD_SPHERE})}; "
                             "use env.physics.hfield_sphere=prisms")
        if HFIELD_SPHERE in types:
            sphere_condims.append(condim)
    if not sphere_condims:
        raise ValueError("env.physics.hfield_sphere=nearest: the scene has no sphere on the heightfield "
                         "(env.physics.sphere_feet=true gives the G1 sphere feet); use prisms")
    sphere_pairs = max(potential[c] for c in sphere_condims)
    for condim, n in potential.items():
        if condim not in sphere_condims and n > sphere_pairs:
            raise ValueError(f"env.physics.hfield_sphere=nearest caps every condim group at one slot per foot "
                             f"sphere ({sphere_pairs}), and the condim-{condim} contacts (e.g. "
                             f"env.physics.leg_collisions) need {n}: use env.physics.hfield_sphere=prisms, "
                             "or turn those contacts off")
    return sphere_pairs


def collision(m, d):
    """`collision_driver.collision` (mujoco-mjx 3.x, JAX impl) with the heightfield-sphere pairs
    on `nearest_hfield_sphere`. No `max_geom_pairs` broad phase (the scene sets none)."""
    if d._impl.ncon == 0:
        return d
    if collision_driver._numeric(m, "max_geom_pairs") > -1:
        raise ValueError("terrain_contact.collision: the scene sets max_geom_pairs, which it does not apply")
    cap = collision_driver._numeric(m, "max_contact_points")
    by_condim: dict[int, list] = {}
    for key, contact in collision_driver._contact_groups(m, d).items():
        func = nearest_hfield_sphere if tuple(key.types) == HFIELD_SPHERE else collision_driver._COLLISION_FUNC[key.types]
        dist, pos, frame = func(m, d, key, contact.geom)
        if func.ncon > 1:
            contact = jax.tree_util.tree_map(lambda x, r=func.ncon: jnp.repeat(x, r, axis=0), contact)
        by_condim.setdefault(key.condim, []).append(contact.replace(dist=dist, pos=pos, frame=frame))
    merged = []
    for condim in sorted(by_condim):
        contact = jax.tree_util.tree_map(lambda *x: jnp.concatenate(x), *by_condim[condim])
        if cap > -1 and contact.geom.shape[0] > cap:
            _, idx = jax.lax.top_k(-contact.dist, k=cap)
            contact = jax.tree_util.tree_map(lambda x, idx=idx: x[idx], contact)
        merged.append(contact)
    contact = jax.tree_util.tree_map(lambda *x: jnp.concatenate(x), *merged)
    return d.tree_replace({"_impl.contact": contact})
