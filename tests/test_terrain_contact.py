"""env/terrain_contact.py: one contact per sphere on a heightfield, at the nearest point of MJX's
triangulated surface, checked against MJX's own prism collider on a small bumpy heightfield
with a step and a slope (no robot: one free sphere, ~10 s on a 2-core CPU)."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import pytest

from swaqjax._mjx import mjx
from mujoco.mjx._src import collision_driver, mesh

from swaqjax.env import terrain_contact as TC

RADIUS = 0.01  # the G1's foot spheres


def test_the_closest_point_on_a_triangle_is_the_nearest_of_its_points():
    rng = np.random.default_rng(0)
    u, v = np.meshgrid(np.linspace(0, 1, 201), np.linspace(0, 1, 201))
    inside = u + v <= 1
    closest = jax.jit(TC.closest_point_on_triangle)
    for _ in range(100):  # every Voronoi region: points anywhere around random triangles
        a, b, c = rng.normal(size=(3, 3))
        p = 2 * rng.normal(size=3)
        q = np.asarray(closest(*map(jnp.asarray, (p, a, b, c))))
        grid = a + u[inside][:, None] * (b - a) + v[inside][:, None] * (c - a)
        best = np.linalg.norm(grid - p, axis=1).min()
        bary = np.linalg.lstsq(np.stack([b - a, c - a], 1), q - a, rcond=None)[0]
        assert bary.min() >= -1e-5 and bary.sum() <= 1 + 1e-5  # q is on the triangle
        assert best - 1e-4 <= np.linalg.norm(q - p) <= best + 1e-6  # and no point of it is nearer


def _scene(shape: str = "sphere", leg: bool = False) -> mujoco.MjModel:
    """One free `shape` (and, with `leg`, a frictionless capsule: condim 1) over a bumpy 8 x 8
    heightfield with a step and a slope."""
    n = 8
    leg_body = ('<body pos="0.1 0 0.1"><freejoint/><geom type="capsule" size="0.01 0.02" condim="1" priority="1" '
                'contype="2" conaffinity="2"/></body>' if leg else "")  # on the ground only
    xml = f"""<mujoco><asset><hfield name="h" nrow="{n}" ncol="{n}" size="0.2 0.2 0.1 0.05"/></asset>
      <worldbody><geom type="hfield" hfield="h" conaffinity="3"/>
      <body pos="0 0 0.1"><freejoint/><geom type="{shape}" size="{RADIUS} 0.02"/></body>{leg_body}
      </worldbody></mujoco>"""
    m = mujoco.MjModel.from_xml_string(xml)
    rng = np.random.default_rng(1)
    heights = np.zeros((n, n))
    heights[:, 4:] = 0.6  # a 6 cm step
    heights[:2] += np.linspace(0.0, 0.5, n)  # a slope
    m.hfield_data[:] = (heights + 0.02 * rng.random((n, n))).ravel()
    return m


@pytest.fixture(scope="module")
def contacts():
    """Spheres at 1500 random places within -5..+12 mm of the surface: (centres [P, 3], the
    surface's height under each [P], MJX's (dist [P, 4], normal [P, 4, 3]), ours (the same))."""
    m = _scene()
    mx = mjx.put_model(m)
    rng = np.random.default_rng(2)
    xy = rng.uniform(-0.18, 0.18, (1500, 2))
    surface = np.asarray(jax.vmap(lambda p: TC.surface_height(mesh.hfield(mx, 0), p))(jnp.asarray(xy)))
    centres = np.concatenate([xy, (surface + rng.uniform(-0.005, 0.012, len(xy)))[:, None]], 1)

    def collide(fn):
        def one(pos):
            d = mjx.make_data(m)
            d = mjx.kinematics(mx, d.replace(qpos=d.qpos.at[:3].set(pos)))
            c = fn(mx, d)._impl.contact
            return c.dist, c.frame[:, 0]
        return jax.device_get(jax.jit(jax.vmap(one))(jnp.asarray(centres)))

    return centres, surface, collide(collision_driver.collision), collide(TC.collision)


def test_one_contact_where_mjx_makes_up_to_four_at_the_depth_of_its_deepest(contacts):
    centres, surface, (mjx_dist, mjx_normal), (dist, normal) = contacts
    assert dist.shape == mjx_dist.shape == (len(centres), 4)  # MJX's layout: 4 slots a pair
    assert np.all(dist[:, 1:] == 1.0)  # ours uses the first
    deepest = mjx_dist.argmin(1)
    touching = (mjx_dist.min(1) < 0) | (dist[:, 0] < 0)
    assert np.bincount((mjx_dist[touching] < 0).sum(1)).tolist()[2:] != [0, 0, 0]  # MJX: 2-4 at some
    above = touching & (centres[:, 2] > surface)
    # the centre above the surface: MJX's deepest prism contact is the nearest surface point
    np.testing.assert_allclose(dist[above, 0], mjx_dist[above].min(1), atol=1e-4)
    same = np.einsum("pi,pi->p", normal[above, 0], mjx_normal[above, deepest[above]])
    assert np.mean(same > 0.999) > 0.99 and same.min() > 0.8  # the normals too, but at a few edges
    # below it (a deep landing), ours is the depth under the surface, where MJX measures to the
    # nearest prism face, often an inner side face: never shallower than MJX's
    below = touching & (centres[:, 2] <= surface)
    assert below.sum() > 100
    assert np.all(dist[below, 0] <= mjx_dist[below].min(1) + 1e-5)
    assert np.all(normal[below, 0, 2] > 0)  # out of the ground


def test_the_cap_is_one_slot_a_sphere_and_a_scene_it_cannot_serve_is_refused():
    assert TC.contact_cap(_scene("sphere")) == 1
    assert TC.potential_contacts(_scene("sphere"), "nearest") == {3: 1}
    assert TC.potential_contacts(_scene("sphere"), "prisms") == {3: 4}
    with pytest.raises(ValueError, match="no sphere on the heightfield"):
        TC.contact_cap(_scene("capsule"))
    with pytest.raises(ValueError, match="condim-1 contacts .* need 4"):  # a cap of 1 would drop the leg's
        TC.contact_cap(_scene("sphere", leg=True))
