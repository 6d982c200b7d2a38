"""swaqjax.env.backend: which MJX implementation runs, the scene's contact/constraint bound, and
MJX-Warp's overflow flags turned into an error that names the size to set. No compiles."""

from __future__ import annotations

from types import SimpleNamespace

import jax.numpy as jnp
import mujoco
import numpy as np
import pytest

from swaqjax.config import EnvConfig, TrainConfig, apply_overrides, preset, validate
from swaqjax.env import backend as B
from swaqjax.env.capacity import suggest
from swaqjax.env.model import compile_scene
from swaqjax.robots import get_robot
from swaqjax.terrain import generate


@pytest.fixture
def no_warp(monkeypatch):
    monkeypatch.setattr(B, "warp_status", lambda: (False, "warp-lang is not installed or fails to import; hint"))


def test_auto_is_jax_on_a_cpu_and_warp_on_a_cuda_gpu_with_warp(monkeypatch):
    assert B.resolve_impl("jax") == "jax"
    assert not B.cuda_available()  # the tests run with JAX_PLATFORMS=cpu
    assert B.resolve_impl("auto") == "jax"
    monkeypatch.setattr(B, "warp_status", lambda: (True, None))
    monkeypatch.setattr(B, "cuda_available", lambda: True)
    assert B.resolve_impl("auto") == "warp"
    monkeypatch.setattr(B, "warp_status", lambda: (False, "no warp"))
    assert B.resolve_impl("auto") == "jax"


def test_warp_without_warp_says_what_to_do(no_warp):
    with pytest.raises(ValueError, match=r"impl = 'warp'.*warp-lang.*impl=jax"):
        B.resolve_impl("warp")
    cfg = apply_overrides(preset("go1", name="smoke"), ["env.physics.impl=warp"])
    with pytest.raises(ValueError, match="warp-lang"):
        validate(cfg)
    with pytest.raises(ValueError, match="one of auto, jax, warp"):
        B.resolve_impl("cuda")


def test_validate_accepts_the_three_impls_and_refuses_others(no_warp):
    cfg = preset("go1", name="smoke")
    assert cfg.env.physics.impl == "jax"  # Warp is opt-in until its heightfield contacts are right
    for impl in ("auto", "jax"):
        validate(apply_overrides(cfg, [f"env.physics.impl={impl}"]))
    with pytest.raises(ValueError, match=r"env\.physics\.impl"):
        validate(apply_overrides(cfg, ["env.physics.impl=cpp"]))
    with pytest.raises(ValueError, match=r"env\.physics\.nconmax"):
        validate(apply_overrides(cfg, ["env.physics.nconmax=-1"]))


def test_with_resolved_impl_on_train_and_env_configs():
    cfg = apply_overrides(preset("go1", name="smoke"), ["env.physics.impl=auto"])
    assert B.with_resolved_impl(cfg).env.physics.impl == "jax"
    assert isinstance(B.with_resolved_impl(cfg), TrainConfig)
    env = B.with_resolved_impl(cfg.env)
    assert isinstance(env, EnvConfig) and env.physics.impl == "jax"
    assert cfg.env.physics.impl == "auto"  # the input is left alone


@pytest.mark.parametrize("robot, cone, rows_per_contact, sphere_feet, feet", [
    ("go1", "pyramidal", 4, False, 4), ("g1", "elliptic", 3, False, 4), ("g1", "pyramidal", 4, True, 8)])
def test_capacity_bound_is_four_contacts_per_foot_geom(robot, cone, rows_per_contact, sphere_feet, feet):
    """Only feet collide, only with the heightfield, at most 4 contacts per pair; a condim-3
    contact takes 4 pyramidal or 3 elliptic rows, and each limited joint one more row. The G1 on
    its sole capsules has `feet` = 4 foot geoms, on sphere feet (its default) 8."""
    cfg = apply_overrides(preset(robot, name="smoke"), [f"env.physics.cone={cone}",
                                                       f"env.physics.sphere_feet={sphere_feet}"]).env
    m = compile_scene(get_robot(robot), generate(cfg.terrain), cfg.physics)
    cap = B.capacity_bound(m)
    assert cap.nconmax == 4 * feet
    assert cap.njmax == rows_per_contact * 4 * feet + int(m.jnt_limited.sum())
    # and the contact sensors the foot forces come from, one per foot geom
    sensors = m.sensor_type == mujoco.mjtSensor.mjSENS_CONTACT
    assert sensors.sum() == feet and (m.sensor_dim[sensors] == 4 * 9).all()


def test_max_contacts_caps_the_slots_and_rows_and_is_refused_where_it_cannot_work(no_warp):
    """MJX-JAX keeps the `max_contacts` deepest of a condim group's contacts: the G1 on sphere feet
    has 32 slots (141 rows); capped at 16, 16 slots and 16 x 4 pyramidal rows plus the limits."""
    cfg = preset("g1", name="smoke")
    full = compile_scene(get_robot("g1"), generate(cfg.env.terrain), cfg.env.physics)
    capped_cfg = apply_overrides(cfg, ["env.physics.max_contacts=16"])
    capped = compile_scene(get_robot("g1"), generate(cfg.env.terrain), capped_cfg.env.physics)
    limits = int(full.jnt_limited.sum())
    assert B.capacity_bound(full) == B.Capacity(32, 4 * 32 + limits)
    assert B.capacity_bound(capped) == B.Capacity(16, 4 * 16 + limits)
    assert B.capped_slots(full, 0).shape == (0, 32)
    np.testing.assert_array_equal(B.capped_slots(capped, 16), np.ones((1, 16), bool))
    assert B.capped_slots(capped, 40).shape == (0, 16)  # a cap above the slots caps nothing
    with pytest.raises(ValueError, match=r"env\.physics\.max_contacts = -1 .* >= 0"):
        validate(apply_overrides(cfg, ["env.physics.max_contacts=-1"]))
    with pytest.raises(ValueError, match=r"max_contacts .*nconmax"):
        validate(apply_overrides(cfg, ["env.physics.max_contacts=16", "env.physics.impl=warp"]))


def _contacts(dist):
    c = SimpleNamespace(dist=jnp.asarray(dist, jnp.float32), includemargin=jnp.zeros(len(dist)))
    return SimpleNamespace(_impl=SimpleNamespace(contact=c))


def test_contact_usage_counts_active_contacts_and_flags_a_filled_cap():
    """Active: distance below the margin (a row the solver uses). A cap is filled when every kept
    slot of a capped group is active: only then can a contact have been dropped."""
    groups = np.array([[True, True, True, False, False]])  # slots 0-2: a group capped at 3
    n, full = B.contact_usage(_contacts([-0.01, -0.02, 0.03, -0.01, 0.5]), groups, 3)
    assert int(n) == 3 and not bool(full)
    n, full = B.contact_usage(_contacts([-0.01, -0.02, -0.001, 0.2, 0.5]), groups, 3)
    assert int(n) == 3 and bool(full)
    n, full = B.contact_usage(_contacts([-0.01, -0.02, -0.001]), np.zeros((0, 3), bool), 0)
    assert int(n) == 3 and not bool(full)  # no cap: never filled
    warp = SimpleNamespace(_impl=SimpleNamespace(contact__worldid=jnp.zeros(4, jnp.int32)))
    n, full = B.contact_usage(warp, groups, 3)
    assert int(n) == 0 and not bool(full)  # MJX-Warp: its overflow flags say it instead


def test_overflow_flags_raise_with_the_size_to_set():
    cap, bound = B.Capacity(4, 20), B.Capacity(16, 76)
    B.raise_on_overflow(np.zeros(3, np.int32), cap, bound, "x")  # nothing overflowed
    solver_only = (1 << 9) | (1 << 10)  # mujoco_warp OverflowType.ITERATIONS | LS_ITERATIONS
    B.raise_on_overflow(np.full(3, solver_only), cap, bound, "x")  # solver iteration limits are no overflow
    flags = np.array([0, B.OVERFLOW_BITS["NARROWPHASE"], 0])
    with pytest.raises(B.CapacityOverflow, match=r"iterations 10-19.*1 of 3 envs.*NARROWPHASE.*nconmax=16"):
        B.raise_on_overflow(flags, cap, bound, "iterations 10-19")
    flags = np.array([B.OVERFLOW_BITS["NEFC"] | (1 << 9), 0, 0])
    with pytest.raises(B.CapacityOverflow, match=r"NEFC.*njmax=76") as e:
        B.raise_on_overflow(flags, cap, bound, "x")
    assert "nconmax" not in str(e.value)
    # at the bound already (a scene with more colliding pairs than this module knows): double it
    with pytest.raises(B.CapacityOverflow, match=r"nconmax=32"):
        B.raise_on_overflow(np.array([B.OVERFLOW_BITS["BROADPHASE"]]), B.Capacity(16, 76), bound, "x")


def test_suggested_capacity_has_headroom_and_never_exceeds_the_bound():
    assert suggest({"max_contacts": 8, "max_rows": 40}, 16, 76) == {"nconmax": 12, "njmax": 52}
    assert suggest({"max_contacts": 15, "max_rows": 70}, 16, 76) == {"nconmax": 16, "njmax": 76}
    assert suggest({"max_contacts": 8}, 16, 76) == {"nconmax": 12, "njmax": 76}  # JAX: rows not measured


def test_a_warp_run_loads_without_warp_and_evaluates_on_jax(tmp_path, no_warp):
    from swaqjax.checkpoint import write_config
    from swaqjax.config import to_dict
    from swaqjax.eval import load_run, with_eval_overrides

    write_config(tmp_path, to_dict(apply_overrides(preset("go1", name="smoke"), ["env.physics.impl=warp"])))
    cfg = load_run(tmp_path)  # a missing warp is no broken config ...
    assert cfg.env.physics.impl == "warp"
    with pytest.raises(B.BackendUnavailable, match="warp-lang"):  # ... but running it needs warp or an override
        validate(cfg)
    assert with_eval_overrides(cfg, ["env.physics.impl=jax"]).env.physics.impl == "jax"
