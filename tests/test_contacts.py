"""Foot contact forces from the feet's MuJoCo contact sensors equal the JAX implementation's own
contact arrays (the readout the env used before, kept here as the reference).

The reference decodes MJX-JAX's private `contact` / `efc_force` / `efc_address` (pyramidal: the
four pyramid edge forces to a normal and two friction forces; elliptic: the rows as they are),
rotates each active contact's force to the world frame and sums it per foot with the sign of
the side the foot is on. The env's readout (`LocomotionEnv._foot_forces`) reads only
`data.sensordata`, which MJX-Warp fills too (tests/test_warp.py checks it there).

States: 4 envs, 30 control steps of the env's own PD physics (`_physics`: 4 substeps, nominal
domain) from spawns on flat ground (level 0), the top level's stairs up and down, and flat
ground with one foot lifted by its joint targets. Go1 with pyramidal cones (one sphere per foot),
the G1 with elliptic cones on its MJCF's sole capsules (two per foot: every G1 run before the
thirty-first session, the shipped policy among them), and the G1 as it trains now, pyramidal on
sphere feet (four per foot, each sphere's sensor summed into its foot), so both cone types and
every foot shape are covered; one compile each (~40 s, ~80 s and ~40 s on a 2-core CPU).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from swaqjax.config import apply_overrides, preset
from swaqjax.env import randomize as dr
from swaqjax.env.locomotion import LocomotionEnv
from swaqjax.robots import get_robot
from swaqjax.terrain import terrain_height

N, STEPS = 4, 30
# action offsets (x action_scale rad) that swing foot 0 off the ground: Go1 FR thigh and calf
# folded; G1 left hip pitched forward and knee bent
LIFT = {"go1": {1: -4.0, 2: -4.0}, "g1": {0: -3.0, 3: 6.0}}
AIR = 0.03  # [m] sole-site height over the terrain above which a foot is clear of it (radii <= 2 cm)


def reference_foot_forces(env: LocomotionEnv, data) -> jax.Array:
    """[nf, 3] world-frame force on each foot from MJX-JAX's contact and constraint arrays."""
    c, efc = data._impl.contact, data._impl.efc_force
    addr = c.efc_address
    if env.cfg.physics.cone == "pyramidal":
        pyr = efc[addr[:, None] + jnp.arange(4)[None]]  # [ncon, 4] edge forces
        local = jnp.stack([pyr.sum(-1), (pyr[:, 0] - pyr[:, 1]) * c.friction[:, 0],
                           (pyr[:, 2] - pyr[:, 3]) * c.friction[:, 1]], -1)
    else:
        local = efc[addr[:, None] + jnp.arange(3)[None]]
    world = jnp.einsum("ki,kij->kj", local, c.frame)  # force geom 0 exerts on geom 1
    g2f = jnp.asarray(env.em.geom_to_foot)
    foot1, foot0 = g2f[c.geom[:, 1]], g2f[c.geom[:, 0]]
    foot = jnp.where(foot1 >= 0, foot1, foot0)
    sign = jnp.where(foot1 >= 0, 1.0, -1.0)
    active = (c.dist < 0) & (addr >= 0)
    return (jax.nn.one_hot(foot, env.robot.num_feet) * (sign * active)[:, None]).T @ world


def _rollout(robot: str, cone: str, sphere_feet: bool):
    cfg = apply_overrides(preset(robot, name="smoke"), [f"env.num_envs={N}", "env.physics.impl=jax",
                                                      f"env.physics.cone={cone}",
                                                      f"env.physics.sphere_feet={sphere_feet}"]).env
    env = LocomotionEnv(get_robot(robot), cfg)
    assert env.impl == "jax"
    top = env.grid.num_levels - 1
    up, down = (int(np.flatnonzero(env.grid.col_types == t)[0]) for t in (0, 1))
    levels, cols = jnp.array([0, top, top, 0]), jnp.array([up, up, down, up])
    state = jax.jit(jax.vmap(env.reset_on))(jax.random.split(jax.random.key(3), N), levels, cols)
    nominal = dr.nominal_domain(env.em, cfg.randomization)
    info = state.info.replace(domain=jax.tree.map(lambda x: jnp.broadcast_to(x, (N, *x.shape)), nominal))
    action = jnp.zeros((N, env.action_size))
    for j, a in LIFT[robot].items():
        action = action.at[3, j].set(a)

    def one(data, _):
        data, _, _ = jax.vmap(env._physics)(data, action, info)
        sole = jax.vmap(env._feet)(data)[0]
        height = sole[..., 2] - jax.vmap(lambda p: terrain_height(env.terrain, p[:, :2]))(sole)
        return data, (jax.vmap(env._foot_forces)(data), jax.vmap(lambda d: reference_foot_forces(env, d))(data),
                      height)

    _, out = jax.jit(lambda d: jax.lax.scan(one, d, None, length=STEPS))(state.data)
    return env, *(np.asarray(x) for x in out)  # [T, N, nf, 3], [T, N, nf, 3], [T, N, nf]


@pytest.fixture(scope="module", params=[("go1", "pyramidal", False), ("g1", "elliptic", False), ("g1", "pyramidal", True)],
                ids=lambda p: f"{p[0]}-{p[1]}" + ("-sphere_feet" if p[2] else ""))
def rollout(request):
    return _rollout(*request.param)


def test_sensor_readout_equals_the_jax_contact_arrays(rollout):
    env, new, ref, _ = rollout
    assert np.all(np.isfinite(ref))
    scale = np.abs(ref).max()
    assert scale > 50.0  # real contact forces (N), not an all-zero comparison
    np.testing.assert_allclose(new, ref, rtol=0, atol=1e-5 * scale)


def test_the_states_cover_ground_stairs_and_a_foot_in_the_air(rollout):
    env, new, ref, height = rollout
    weight = env.em.total_mass * 9.81
    fz = ref[..., 2]
    # flat ground, settled: the feet carry the weight (the base is nearly at rest after 0.6 s)
    assert (fz[-1, 0] > 1.0).all()
    assert fz[-1, 0].sum() == pytest.approx(weight, rel=0.3)
    # both stair tiles: feet in contact on the stairs at the top level
    assert (fz[:, 1:3] > 1.0).any(axis=(0, 2)).all()
    # a foot clear of the ground has no force; the lifted one is, while another foot is loaded
    air = height > AIR
    assert np.all(new[air] == 0.0)
    assert (air[:, 3, 0] & (fz[:, 3, 1:] > 1.0).any(-1)).any()
    # the readout sees friction too (tangential components), with the ground pushing up
    assert np.abs(ref[..., :2]).max() > 1.0 and fz.min() > -1e-3 * np.abs(fz).max()


def _drop_penetration(timeconsts: tuple[float, ...], steps: int = 80) -> tuple[np.ndarray, np.ndarray]:
    """A Go1 spawned on flat ground (level 0) and let fall for `steps` 5 ms physics steps with its
    motors off, under each of the feet's contact time constants: [len(timeconsts)] the deepest foot contact
    (m, > 0 inside) and [len(timeconsts), ncon] the solref[0] of the contacts MJX made (all of the feet).
    One compile: the MJX model is an argument, the models differ only in their values."""
    from mujoco import mjx

    envs = [LocomotionEnv(get_robot("go1"), apply_overrides(preset("go1", name="smoke"), [
        "env.num_envs=1", "env.physics.impl=jax", f"env.physics.contact_timeconst={tc}"]).env) for tc in timeconsts]
    flat = int(np.flatnonzero(envs[0].grid.col_types == 0)[0])
    data = jax.jit(envs[0].reset_on)(jax.random.key(0), 0, flat).data
    feet = jnp.asarray(envs[0].em.foot_geoms)

    @jax.jit
    def drop(model, data):
        def one(d, _):
            d = mjx.step(model, d)
            c = d._impl.contact
            is_foot = jnp.isin(c.geom[:, 0], feet) | jnp.isin(c.geom[:, 1], feet)
            return d, (jnp.where(is_foot, -c.dist, -jnp.inf).max(), jnp.where(is_foot, c.solref[:, 0], jnp.nan))
        return jax.lax.scan(one, data, None, length=steps)[1]

    deepest, solref = [], []
    for env in envs:
        depth, ref = drop(env.em.mjx_model, data)
        deepest.append(float(depth.max()))
        solref.append(np.asarray(ref)[-1])
    return np.array(deepest), np.array(solref)


def test_the_feet_contact_time_constant_is_what_mjx_uses_and_a_stiffer_one_sinks_less():
    """env.physics.contact_timeconst reaches MJX's foot contacts alone (the foot geoms' priority over
    the terrain's), and a 10 ms contact stops a landing robot shallower than MuJoCo's 20 ms."""
    deepest, solref = _drop_penetration((0.02, 0.01))
    np.testing.assert_allclose(solref[0], 0.02, rtol=1e-6)
    np.testing.assert_allclose(solref[1], 0.01, rtol=1e-6)
    assert deepest[0] > 0.002  # the feet do sink at 20 ms
    assert deepest[1] < 0.6 * deepest[0], deepest


def _collapse(leg_collisions: bool, steps: int = 120) -> tuple[float, int, float]:
    """A Go1 spawned on flat ground (level 0) with its motors off, `steps` 5 ms physics steps:
    the lowest point of its legs' capsules (`RobotSpec.leg_capsules`, m relative to the ground,
    < 0 inside, whether or not they collide), the number of leg collision geoms in the model, and
    the largest vertical force the feet's readout saw [N]."""
    from mujoco import mjx

    from swaqjax.robots.collision import LEG_SUFFIX

    robot = get_robot("go1")
    env = LocomotionEnv(robot, apply_overrides(preset("go1", name="smoke"), [
        "env.num_envs=1", "env.physics.impl=jax", f"env.physics.leg_collisions={str(leg_collisions).lower()}"]).env)
    m = env.em.mj_model
    n_legs = sum((m.geom(g).name or "").endswith(LEG_SUFFIX) for g in range(m.ngeom))
    bodies = jnp.asarray([m.body(b).id for b, _, _ in robot.leg_capsules])
    ends = jnp.asarray([np.reshape(fromto, (2, 3)) for _, fromto, _ in robot.leg_capsules])  # [k, 2, 3]
    radii = jnp.asarray([r for _, _, r in robot.leg_capsules])
    flat = int(np.flatnonzero(env.grid.col_types == 0)[0])
    data = jax.jit(env.reset_on)(jax.random.key(0), 0, flat).data
    ground = float(terrain_height(env.terrain, data.qpos[None, :2])[0])

    @jax.jit
    def collapse(data):
        def one(d, _):
            d = mjx.step(env.em.mjx_model, d)
            world = d.xpos[bodies][:, None] + jnp.einsum("kij,kej->kei", d.xmat[bodies], ends)  # [k, 2, 3]
            return d, ((world[..., 2].min(-1) - radii).min(), env._foot_forces(d)[:, 2].max())
        return jax.lax.scan(one, data, None, length=steps)[1]

    lowest, fz = collapse(data)
    return float(lowest.min()) - ground, n_legs, float(fz.max())


def test_leg_collisions_stop_the_legs_at_the_ground_and_leave_the_foot_forces_the_feet():
    """env.physics.leg_collisions: a Go1 whose motors are off folds its legs onto flat ground. With
    feet-only collisions its calves and thighs sink through it; with the leg capsules colliding
    they stop at its surface (within the soft contact's give). The feet's readout still sees only
    the feet (their sensors), loaded as before."""
    sunk, n_feet_only, fz_feet = _collapse(False)
    held, n_legs, fz_legs = _collapse(True)
    assert n_feet_only == 0 and n_legs == len(get_robot("go1").leg_capsules) == 8
    assert sunk < -0.04, sunk
    assert held > -0.02, held
    assert fz_feet > 20.0 and fz_legs > 20.0
