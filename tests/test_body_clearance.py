"""experiments/body_clearance.py: which geoms stand for the body, and that a body inside the ground
is seen there (a Go1 model with a box placed through its trunk; no policy run)."""

from __future__ import annotations

import mujoco
import numpy as np
from conftest import load_script

from swaqjax.robots import get_robot

body_clearance = load_script("body_clearance")


def _go1(extra_box_z: float | None = None):
    spec = mujoco.MjSpec.from_file(str(get_robot("go1").mjcf_path))
    spec.worldbody.add_geom(name="ground", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[5, 5, 0.1])
    if extra_box_z is not None:  # a box whose top is at extra_box_z, under the trunk
        spec.worldbody.add_geom(name="step", type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.5, 0.5, 0.25],
                                pos=[0, 0, extra_box_z - 0.25])
    model = spec.compile()
    data = mujoco.MjData(model)
    data.qpos[2] = 0.4
    mujoco.mj_forward(model, data)
    feet = {mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, n) for g in get_robot("go1").feet_geoms for n in g}
    return model, data, feet


def test_the_body_is_every_visual_geom_but_the_feet_and_their_pictures():
    model, _, feet = _go1()
    bodies = body_clearance.body_geoms(model, feet)
    assert set(bodies) == {"trunk"} | {f"{leg}_{part}" for leg in ("FR", "FL", "RR", "RL") for part in ("hip", "thigh", "calf")}
    names = {mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g) for gs in bodies.values() for g in gs}
    assert "FR_calf_visual0" in names and "FR_calf_visual1" not in names  # the calf's box, not the foot's sphere
    assert not names & {"FR_foot", "FL_foot", "RR_foot", "RL_foot"}
    assert body_clearance.ground_geoms(model) == [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "ground")]


def test_the_feet_are_a_row_of_their_own():
    model, _, feet = _go1()
    groups = body_clearance.clearance_groups(model, feet)
    assert groups[body_clearance.FEET_ROW] == sorted(feet) and len(feet) == 4
    assert {k: v for k, v in groups.items() if k != body_clearance.FEET_ROW} == body_clearance.body_geoms(model, feet)


def test_a_trunk_inside_a_box_has_a_negative_distance_and_a_clear_one_does_not():
    for top, inside in [(0.42, True), (0.2, False)]:  # the trunk's box spans 0.4 +- 0.057 m
        model, data, feet = _go1(top)
        trunk = body_clearance.body_geoms(model, feet)["trunk"]
        step = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "step")
        dist = min(mujoco.mj_geomDistance(model, data, g, step, body_clearance.DEFAULT_MAX_DISTANCE, None) for g in trunk)
        assert (dist < 0) == inside, (top, dist)
        if inside:
            np.testing.assert_allclose(dist, -(top - (0.4 - 0.057)), atol=2e-3)
