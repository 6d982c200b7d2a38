"""experiments/warp_contacts.py's `--sphere-feet` model change (no warp-lang needed: it edits the
MjSpec the env compiles)."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from swaqjax.robots import get_robot, load_spec

from conftest import load_script


def _geom(m: mujoco.MjModel, name: str) -> int:
    i = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, name)
    assert i >= 0, name
    return i


def test_each_foot_capsule_becomes_two_spheres_of_its_radius_at_its_segment_ends():
    robot = get_robot("g1")
    before = load_spec(robot).compile()
    after = load_script("warp_contacts").sphere_feet(load_spec(robot), robot).compile()
    names = [g for foot in robot.feet_geoms for g in foot]
    assert after.ngeom == before.ngeom + len(names)
    for name in names:
        c = _geom(before, name)
        assert before.geom_type[c] == mujoco.mjtGeom.mjGEOM_CAPSULE
        rot = np.zeros(9)
        mujoco.mju_quat2Mat(rot, before.geom_quat[c])
        half = before.geom_size[c, 1] * rot.reshape(3, 3)[:, 2]
        for end, sphere in ((-half, name), (half, name + "_b")):
            s = _geom(after, sphere)
            assert after.geom_type[s] == mujoco.mjtGeom.mjGEOM_SPHERE
            assert after.geom_bodyid[s] == before.geom_bodyid[c]
            assert after.geom_size[s, 0] == pytest.approx(before.geom_size[c, 0])
            np.testing.assert_allclose(after.geom_pos[s], before.geom_pos[c] + end, atol=1e-6)
            # they collide with the terrain as the capsule did
            assert (after.geom_contype[s], after.geom_conaffinity[s]) == (before.geom_contype[c], before.geom_conaffinity[c])
    # the soles' extent is the capsules' (heel to toe, the two rows of the foot)
    xs = sorted(after.geom_pos[_geom(after, n), 0] for n in ("left_foot_0", "left_foot_0_b"))
    assert xs == pytest.approx([-0.045, 0.115], abs=1e-6)


def test_sphere_feet_refuses_a_robot_whose_feet_are_not_capsules():
    robot = get_robot("go1")
    with pytest.raises(ValueError, match="not a capsule"):
        load_script("warp_contacts").sphere_feet(load_spec(robot), robot)
