"""`env.physics.sphere_feet` (`swaqjax.robots.collision.sphere_feet`): each foot capsule becomes
two spheres of its radius at its segment's ends, colliding as it did, and the env's feet are
then those spheres: a standing G1 is carried by them as by its capsules, and the feet's readout
sums every sphere of a foot."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import pytest

from swaqjax.config import apply_overrides, preset
from swaqjax.env.locomotion import LocomotionEnv
from swaqjax.robots import get_robot, load_spec
from swaqjax.robots.collision import SPHERE_SUFFIX, sphere_feet


def _geom(m: mujoco.MjModel, name: str) -> int:
    i = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, name)
    assert i >= 0, name
    return i


def test_each_foot_capsule_becomes_two_spheres_of_its_radius_at_its_segment_ends():
    robot = get_robot("g1")
    before = load_spec(robot).compile()
    spec = load_spec(robot)
    split = sphere_feet(spec, robot)
    after = spec.compile()
    names = [g for foot in robot.feet_geoms for g in foot]
    assert after.ngeom == before.ngeom + len(names)
    assert split.feet_geoms == tuple(tuple(n for g in foot for n in (g, g + SPHERE_SUFFIX)) for foot in robot.feet_geoms)
    for name in names:
        c = _geom(before, name)
        assert before.geom_type[c] == mujoco.mjtGeom.mjGEOM_CAPSULE
        rot = np.zeros(9)
        mujoco.mju_quat2Mat(rot, before.geom_quat[c])
        half = before.geom_size[c, 1] * rot.reshape(3, 3)[:, 2]
        for end, sphere in ((-half, name), (half, name + SPHERE_SUFFIX)):
            s = _geom(after, sphere)
            assert after.geom_type[s] == mujoco.mjtGeom.mjGEOM_SPHERE
            assert after.geom_bodyid[s] == before.geom_bodyid[c]
            assert after.geom_size[s, 0] == pytest.approx(before.geom_size[c, 0])
            np.testing.assert_allclose(after.geom_pos[s], before.geom_pos[c] + end, atol=1e-6)
            # they collide with the terrain as the capsule did
            for field in ("geom_contype", "geom_conaffinity", "geom_condim", "geom_priority"):
                assert getattr(after, field)[s] == getattr(before, field)[c], field
            np.testing.assert_allclose(after.geom_friction[s], before.geom_friction[c])
            np.testing.assert_allclose(after.geom_solref[s], before.geom_solref[c])
    # the soles' extent is the capsules' (heel to toe, the two rows of the foot)
    xs = sorted(after.geom_pos[_geom(after, n), 0] for n in ("left_foot_0", "left_foot_0" + SPHERE_SUFFIX))
    assert xs == pytest.approx([-0.045, 0.115], abs=1e-6)


def test_sphere_feet_refuses_a_robot_whose_feet_are_not_capsules():
    robot = get_robot("go1")
    with pytest.raises(ValueError, match="not a capsule"):
        sphere_feet(load_spec(robot), robot)


def _standing(sphere: bool, steps: int = 40) -> tuple[int, np.ndarray, np.ndarray, float]:
    """A G1 spawned on flat ground (level 0, no randomisation) holding its default pose under zero
    actions for `steps` control steps (it stands ~1 s, then topples): its number of foot geoms,
    [steps] the base height (m) and the feet's summed vertical contact force (N), and m g (N)."""
    cfg = apply_overrides(preset("g1", name="smoke"), [
        "env.num_envs=1", "env.physics.impl=jax", "env.randomization.enabled=false",
        f"env.physics.sphere_feet={str(sphere).lower()}"])
    env = LocomotionEnv(get_robot("g1"), cfg.env)
    flat = int(np.flatnonzero(env.grid.col_types == 0)[0])
    state = jax.jit(env.reset_on)(jax.random.key(0), 0, flat)

    @jax.jit
    def stand(state):
        def one(s, _):
            s = env.step(s, jnp.zeros(env.action_size))
            return s, (s.data.qpos[2], env._foot_forces(s.data)[:, 2].sum())
        return jax.lax.scan(one, state, None, length=steps)[1]

    z, fz = stand(state)
    return len(env.em.foot_geoms), np.asarray(z), np.asarray(fz), env.em.total_mass * 9.81


def test_sphere_feet_carry_a_standing_g1_as_its_capsules_do():
    """Over 0.4-0.8 s of standing, the feet's readout carries the G1's weight within 5 % under
    both foot shapes (every sphere's sensor summed into its foot), and the base stands at the
    same height within 5 mm (the spheres keep the soles' plane)."""
    n_caps, z_caps, fz_caps, mg = _standing(False)
    n_spheres, z_spheres, fz_spheres, _ = _standing(True)
    assert (n_caps, n_spheres) == (4, 8)
    still = slice(20, 40)
    for fz in (fz_caps, fz_spheres):
        assert fz[still].mean() == pytest.approx(mg, rel=0.05), (fz[still].mean(), mg)
    np.testing.assert_allclose(z_spheres[still], z_caps[still], atol=0.005)
    assert z_caps[still].min() > 0.7  # standing, not fallen


def _flagged(folder, tmp_path, name: str):
    """A copy of policy folder `folder` whose policy.json says it trained on sphere feet."""
    from swaqjax.deploy.contract import POLICY_JSON, dumps

    out = tmp_path / name
    shutil.copytree(folder, out)
    contract = json.loads((out / POLICY_JSON).read_text())
    contract["robot_model"]["sphere_feet"] = True
    (out / POLICY_JSON).write_text(dumps(contract) + "\n")
    return out


def test_sim2sim_stands_a_policy_trained_on_sphere_feet_on_sphere_feet(tmp_path):
    """policy.json's robot_model.sphere_feet: sim2sim splits the MJCF's foot capsules as training
    did (the shipped G1 as if it had trained so; the policy is the same network either way)."""
    from swaqjax.sim2sim import Sim2SimConfig, Simulation, format_report

    shipped = Path(__file__).resolve().parents[1] / "policies" / "g1_swaq"
    cfg = Sim2SimConfig(scene="flat", seconds=0.5, command=(0.5, 0.0, 0.0))
    capsules = Simulation(shipped, None, cfg).model
    flagged = Simulation(_flagged(shipped, tmp_path, "g1_sf"), None, cfg)
    spheres = flagged.model
    assert spheres.ngeom == capsules.ngeom + 4
    for name in ("left_foot_0", "left_foot_0" + SPHERE_SUFFIX, "right_foot_1" + SPHERE_SUFFIX):
        assert spheres.geom_type[_geom(spheres, name)] == mujoco.mjtGeom.mjGEOM_SPHERE
    assert capsules.geom_type[_geom(capsules, "left_foot_0")] == mujoco.mjtGeom.mjGEOM_CAPSULE
    report = flagged.run()  # 0.5 s on them; the report says what the robot stood on
    assert report["sphere_feet"] and "split into sphere feet" in format_report(report)


def test_sim2sim_refuses_sphere_feet_on_a_model_without_foot_capsules(tiny_policy, tmp_path):
    from swaqjax.deploy.contract import ContractError
    from swaqjax.sim2sim import Sim2SimConfig, Simulation

    with pytest.raises(ContractError, match="sphere feet.*not a capsule"):
        Simulation(_flagged(tiny_policy, tmp_path, "go1_sf"), None, Sim2SimConfig(scene="flat", seconds=0.5))
