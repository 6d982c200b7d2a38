"""The settings layer and the import graph: `settings` imports nothing of swaqjax, nothing below
the entry points imports `config`, and a config survives its JSON form."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from swaqjax import config as C
from swaqjax import settings as S
from swaqjax.robots import get_robot


def _swaqjax_modules_after(code: str) -> set[str]:
    out = subprocess.run([sys.executable, "-c", f"import json, sys; {code}; "
                          "print(json.dumps([m for m in sys.modules if m.startswith('swaqjax')]))"],
                         check=True, capture_output=True, text=True).stdout
    return set(json.loads(out))


def test_settings_imports_nothing_of_swaqjax():
    assert _swaqjax_modules_after("import swaqjax.settings") == {"swaqjax", "swaqjax.settings"}


def test_nothing_below_the_entry_points_imports_config():
    # the registries, the env and the no-JAX deployment side sit below swaqjax.config
    code = ("import swaqjax.methods, swaqjax.robots, swaqjax.env, swaqjax.terrain, swaqjax.algo.update, "
            "swaqjax.deploy.contract, swaqjax.deploy.scenes, swaqjax.complexity")
    loaded = _swaqjax_modules_after(code)
    assert "swaqjax.settings" in loaded and "swaqjax.config" not in loaded


def test_config_reexports_the_settings():
    for name in ("TrainConfig", "EnvConfig", "NetworkConfig", "PPOConfig", "TERRAIN_TYPES", "REWARD_TERMS",
                 "to_dict", "from_dict"):
        assert getattr(C, name) is getattr(S, name), name


def test_a_config_survives_its_json_form():
    cfg = C.apply_overrides(C.preset("g1", "dwaq", "smoke"), ["env.randomization.friction=0.6,1.0"])
    back = S.from_dict(S.TrainConfig, json.loads(json.dumps(S.to_dict(cfg))))
    assert back == cfg and back.env.randomization.friction == (0.6, 1.0)


def test_a_saved_config_without_a_later_field_reads_its_old_behaviour():
    """env.commands.heading came after runs were saved: a config.json without it reads False (the
    random yaw rate those runs trained with), not the new default True, so a resume changes nothing."""
    data = S.to_dict(C.preset("g1"))
    assert data["env"]["commands"]["heading"] is True
    del data["env"]["commands"]["heading"]
    old = S.from_dict(S.TrainConfig, data)
    assert old.env.commands.heading is False and old.env.commands.heading_stiffness == 0.5
    assert S.from_dict(S.TrainConfig, S.to_dict(C.preset("g1"))).env.commands.heading is True


def test_a_config_saved_before_the_feet_fall_test_keeps_the_base_one():
    """env.fall_height_over came in the twenty-fourth session: a run saved before it (g1_s24_f670)
    resumes measuring the base over the ground under the base; a new run, and one that says so,
    over the ground under its feet; anything else is refused with the choices."""
    data = S.to_dict(C.preset("g1"))
    assert data["env"]["fall_height_over"] == "feet"
    del data["env"]["fall_height_over"]
    assert S.from_dict(S.TrainConfig, data).env.fall_height_over == "base"
    with pytest.raises(ValueError, match="env.fall_height_over.*feet|base"):
        C.validate(C.apply_overrides(C.preset("g1", name="smoke"), ["env.fall_height_over=pelvis"]))


def test_a_robots_physics_overrides_reach_its_presets_and_old_configs_keep_theirs():
    """Both robots train at solver 2 / 4 through RobotSpec.physics_overrides, not through
    PhysicsConfig's 4 / 8 default (a robot without overrides gets that); a config saved at 4 / 8
    (every run before 2026-12-24) resumes at 4 / 8, and --set still wins over the robot's value."""
    assert (S.PhysicsConfig.solver_iterations, S.PhysicsConfig.ls_iterations) == (4, 8)
    for robot in ("go1", "g1"):
        solver = {k: v for k, v in get_robot(robot).physics_overrides if k.endswith("iterations")}
        assert solver == {"solver_iterations": 2, "ls_iterations": 4}
        physics = C.preset(robot).env.physics
        assert (physics.solver_iterations, physics.ls_iterations) == (2, 4)
        assert C.preset(robot, "mlp", "smoke").env.physics.solver_iterations == 2
        old = S.to_dict(C.apply_overrides(C.preset(robot), ["env.physics.solver_iterations=4", "env.physics.ls_iterations=8"]))
        restored = S.from_dict(S.TrainConfig, json.loads(json.dumps(old))).env.physics
        assert (restored.solver_iterations, restored.ls_iterations) == (4, 8)


def test_the_g1_trains_on_sphere_feet_and_capsule_runs_resume_on_capsules():
    """Since the thirty-first session the G1's preset splits its sole capsules into spheres (its
    physics_overrides); the Go1's feet are spheres already and its preset leaves the field off.
    A G1 config saved before the field existed (every capsule-trained run: the shipped policy,
    the kept protocol run) reads false, and --set still wins over the robot's value."""
    assert C.preset("g1").env.physics.sphere_feet and C.preset("g1", "dwaq", "smoke").env.physics.sphere_feet
    assert not C.preset("go1").env.physics.sphere_feet
    data = S.to_dict(C.preset("g1"))
    del data["env"]["physics"]["sphere_feet"]
    assert S.from_dict(S.TrainConfig, data).env.physics.sphere_feet is False
    assert not C.apply_overrides(C.preset("g1"), ["env.physics.sphere_feet=false"]).env.physics.sphere_feet
