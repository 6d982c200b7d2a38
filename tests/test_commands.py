"""Velocity commands and the gait clock (`swaqjax/env/commands.py`) against hand values.

The desired-contact schedule is checked with the normal CDF written out (math.erf), at the points
where its value is known by hand: deep in stance (1), deep in swing (0), on a step edge (1/2) and
one smoothing width either side of it (Phi(1), 1 - Phi(1)).
"""

from __future__ import annotations

import dataclasses
import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from conftest import load_script
from swaqjax.config import CommandConfig, preset
from swaqjax.env import commands as cmd

PHI_1 = 0.5 * (1 + math.erf(1 / math.sqrt(2)))  # standard normal CDF at 1 = 0.8413
KAPPA = 0.07
TROT = jnp.array([0.0, 0.5, 0.5, 0.0])  # the Go1's offsets: FR, FL, RR, RL


def _contact(phase, offsets=TROT, stance=0.5, kappa=KAPPA) -> np.ndarray:
    return np.asarray(cmd.desired_contact(jnp.float32(phase), jnp.asarray(offsets, jnp.float32), stance, kappa))


# ====================================================================================== schedule
@pytest.mark.parametrize("phase, expected", [
    (0.25, [1, 0, 0, 1]),   # FR, RL in the middle of their stance; FL, RR (offset 1/2) in swing
    (0.75, [0, 1, 1, 0]),
    (0.35, [1, 0, 0, 1]),   # 2 kappa from lift-off: contact > Phi(2)
    (0.65, [0, 1, 1, 0]),
])
def test_stance_then_swing_per_offset(phase, expected):
    """A foot is in stance while its phase (phase + offset) mod 1 lies in [0, stance): trot pairs."""
    np.testing.assert_allclose(_contact(phase), expected, atol=0.03)
    np.testing.assert_array_equal(_contact(phase) > 0.5, np.asarray(expected, bool))


def test_stance_fraction_sets_the_share_of_the_cycle_in_stance():
    """Over a fine phase grid, the share of the cycle with desired contact > 1/2 is the stance fraction."""
    phases = np.linspace(0.0, 1.0, 1000, endpoint=False)
    fn = jax.jit(jax.vmap(lambda p, s: cmd.desired_contact(p, jnp.zeros(1), s, KAPPA)[0], in_axes=(0, None)))
    for stance in (0.4, 0.5, 0.6):
        c = np.asarray(fn(jnp.asarray(phases, jnp.float32), stance))
        assert np.mean(c > 0.5) == pytest.approx(stance, abs=2e-3), stance
        assert np.all((c >= 0) & (c <= 1 + 1e-6))
    c = np.asarray(fn(jnp.asarray(phases, jnp.float32), 0.5))  # 3 kappa from either edge: within 1 - Phi(3)
    assert c[(phases > 3 * KAPPA) & (phases < 0.5 - 3 * KAPPA)].min() > 0.997
    assert c[(phases > 0.5 + 3 * KAPPA) & (phases < 1 - 3 * KAPPA)].max() < 0.003


def test_step_edges_are_smoothed_with_a_normal_cdf_of_width_kappa():
    """At an edge the desired contact is 1/2; one kappa inside the stance Phi(1), one kappa outside
    1 - Phi(1); the same at the touch-down edge across the wrap (phase 0 = 1)."""
    offsets, stance = jnp.zeros(1), 0.5
    at = lambda p: float(_contact(p, offsets, stance)[0])  # noqa: E731
    assert at(stance) == pytest.approx(0.5, abs=1e-4)  # lift-off
    assert at(stance - KAPPA) == pytest.approx(PHI_1, abs=1e-4)
    assert at(stance + KAPPA) == pytest.approx(1 - PHI_1, abs=1e-4)
    assert at(0.0) == pytest.approx(0.5, abs=1e-4)  # touch-down
    assert at(KAPPA) == pytest.approx(PHI_1, abs=1e-4)
    assert at(1.0 - KAPPA) == pytest.approx(1 - PHI_1, abs=1e-4)
    assert _contact(0.5 - 0.02, offsets, stance, kappa=0.01)[0] == pytest.approx(0.5 * (1 + math.erf(2 / 2**0.5)),
                                                                                abs=1e-4)


def test_an_offset_shifts_the_schedule():
    """desired_contact(phase, offset) = desired_contact(phase + offset, 0) for every offset."""
    offsets = jnp.array([0.0, 0.25, 0.5, 0.75, 0.9])
    for phase in (0.0, 0.13, 0.49, 0.8):
        shifted = [float(_contact((phase + o) % 1.0, jnp.zeros(1))[0]) for o in np.asarray(offsets)]
        np.testing.assert_allclose(_contact(phase, offsets), shifted, atol=1e-5)


# ====================================================================================== clock
def test_advance_phase_adds_one_control_step_and_wraps():
    dt, period = 0.02, 0.5  # 1/25 of a cycle per step
    assert float(cmd.advance_phase(jnp.float32(0.3), dt, period)) == pytest.approx(0.34, abs=1e-6)
    assert float(cmd.advance_phase(jnp.float32(0.99), dt, period)) == pytest.approx(0.03, abs=1e-6)
    assert float(cmd.advance_phase(jnp.float32(0.96), dt, period)) == pytest.approx(0.0, abs=1e-6)
    phase, seen = jnp.float32(0.1), []
    for _ in range(25):  # one period
        phase = cmd.advance_phase(phase, dt, period)
        seen.append(float(phase))
    assert all(0.0 <= p < 1.0 for p in seen)
    assert float(phase) == pytest.approx(0.1, abs=1e-5)
    assert float(cmd.advance_phase(jnp.float32(0.3), 0.02, 0.8)) == pytest.approx(0.325, abs=1e-6)  # the G1's period


def test_phase_features_are_sin_cos_of_the_cycle():
    np.testing.assert_allclose(np.asarray(cmd.phase_features(jnp.float32(0.0))), [0.0, 1.0], atol=1e-6)
    np.testing.assert_allclose(np.asarray(cmd.phase_features(jnp.float32(0.25))), [1.0, 0.0], atol=1e-6)
    np.testing.assert_allclose(np.asarray(cmd.phase_features(jnp.float32(0.625))),
                               [math.sin(1.25 * math.pi), math.cos(1.25 * math.pi)], atol=1e-6)


# ====================================================================================== commands
def _samples(cfg: CommandConfig, n: int = 4000) -> np.ndarray:
    keys = jax.random.split(jax.random.PRNGKey(0), n)
    return np.asarray(jax.jit(jax.vmap(lambda k: cmd.sample_command(k, cfg)))(keys))


def test_commands_lie_in_their_own_ranges():
    """Each component is uniform in its own range (asymmetric ranges catch a swapped component or bound)."""
    cfg = CommandConfig(lin_vel_x=(0.4, 1.5), lin_vel_y=(-0.6, -0.3), ang_vel_yaw=(-2.0, 0.5), zero_below=0.2)
    c = _samples(cfg)
    for i, (lo, hi) in enumerate((cfg.lin_vel_x, cfg.lin_vel_y, cfg.ang_vel_yaw)):
        assert c[:, i].min() >= lo and c[:, i].max() <= hi, i
        assert c[:, i].min() < lo + 0.02 * (hi - lo) and c[:, i].max() > hi - 0.02 * (hi - lo), i  # fills it
        assert c[:, i].mean() == pytest.approx((lo + hi) / 2, abs=0.03 * (hi - lo)), i
    assert not np.any(np.all(c[:, :2] == 0, axis=1))  # |v_xy| >= 0.5 everywhere: nothing is zeroed


def test_small_planar_commands_are_zeroed_but_not_the_yaw_rate():
    """Planar commands with |v_xy| < zero_below become (0, 0); larger ones are kept; the yaw rate is
    never zeroed. The share zeroed is the area of the disc over the area of the range square."""
    cfg = CommandConfig(lin_vel_x=(-0.5, 0.5), lin_vel_y=(-0.5, 0.5), ang_vel_yaw=(-1.0, 1.0), zero_below=0.3)
    c = _samples(cfg)
    speed = np.linalg.norm(c[:, :2], axis=1)
    zeroed = speed == 0
    assert np.all(speed[~zeroed] >= cfg.zero_below)
    assert zeroed.mean() == pytest.approx(math.pi * 0.3**2 / 1.0, abs=0.03)
    yaw = c[zeroed, 2]
    assert np.all(yaw != 0) and yaw.min() < -0.8 and yaw.max() > 0.8


def test_the_g1_walks_forward_the_go1_every_way_and_a_saved_run_keeps_its_ranges():
    """The G1's preset commands are Isaac Lab's rough-terrain G1's (v_x in [0, 1], no v_y), the
    Go1's legged_gym's (+-1 in x and y); a G1 config saved with other ranges reads them back."""
    from swaqjax import settings as S

    g1, go1 = _samples(preset("g1").env.commands), _samples(preset("go1").env.commands)
    assert g1[:, 0].min() >= 0 and g1[:, 0].max() > 0.95 and np.all(g1[:, 1] == 0)
    assert go1[:, 0].min() < -0.95 and go1[:, 1].min() < -0.95 and go1[:, 1].max() > 0.95
    data = S.to_dict(preset("g1"))
    data["env"]["commands"].update(lin_vel_x=[-1.0, 1.0], lin_vel_y=[-1.0, 1.0])
    old = S.from_dict(S.TrainConfig, data).env.commands
    assert (old.lin_vel_x, old.lin_vel_y) == ((-1.0, 1.0), (-1.0, 1.0))


def test_resample_steps():
    assert cmd.resample_steps(CommandConfig(resample_s=10.0), 0.02) == 500
    assert cmd.resample_steps(CommandConfig(resample_s=0.059), 0.02) == 3  # rounded, not floored
    assert cmd.resample_steps(CommandConfig(resample_s=0.001), 0.02) == 1


# ====================================================================================== heading
@pytest.mark.parametrize("heading, yaw, expected", [
    (0.4, 0.0, 0.2),                          # 0.5 / s per rad of error
    (3.0, -3.0, 0.5 * (6.0 - 2 * math.pi)),  # the error wraps across +-pi: turn the short way (-0.14)
    (-3.0, 3.0, 0.5 * (2 * math.pi - 6.0)),
    (2.5, 0.0, 1.0),                          # clipped to ang_vel_yaw
    (-2.5, 0.0, -1.0),
])
def test_steer_turns_the_yaw_rate_toward_the_heading_the_short_way(heading, yaw, expected):
    cfg = CommandConfig(heading=True, heading_stiffness=0.5, ang_vel_yaw=(-1.0, 1.0))
    out = np.asarray(cmd.steer(jnp.array([0.7, -0.2, 0.9]), jnp.float32(heading), jnp.float32(yaw), cfg))
    np.testing.assert_allclose(out, [0.7, -0.2, expected], atol=1e-6)  # the planar command stays


def test_steer_leaves_a_drawn_yaw_rate_without_headings_and_zero_range_means_straight():
    c = jnp.array([0.7, -0.2, 0.9])
    np.testing.assert_array_equal(np.asarray(cmd.steer(c, jnp.float32(2.0), jnp.float32(0.0),
                                                       CommandConfig(heading=False))), np.asarray(c))
    straight = CommandConfig(heading=True, ang_vel_yaw=(0.0, 0.0))  # eval's fixed command: no turning at all
    assert float(cmd.steer(c, jnp.float32(2.0), jnp.float32(0.0), straight)[2]) == 0.0
    h = np.asarray(jax.vmap(cmd.sample_heading)(jax.random.split(jax.random.PRNGKey(0), 4000)))
    assert h.min() >= -math.pi and h.max() <= math.pi and abs(h.mean()) < 0.1 and h.std() == pytest.approx(
        2 * math.pi / math.sqrt(12), rel=0.05)


def test_a_perfect_tracker_is_promoted_far_more_often_under_headings():
    """experiments/curriculum_ceiling.py: under random yaw rates a robot that walks its commands
    exactly walks circles and is demoted in ~44 % of its episodes (mean level 4.2 at best); under
    headings it walks straight and goes up in ~88 % (5.9, of the 6.0 that promotion at every
    episode gives), under legged_gym's commands (+-1 m/s in x and y: the Go1's)."""
    ceiling = load_script("curriculum_ceiling")
    env = preset("go1").env
    out = {h: ceiling.episode_outcomes(jax.random.PRNGKey(0), dataclasses.replace(
        env, commands=dataclasses.replace(env.commands, heading=h)), 2000, 1.0) for h in (False, True)}
    assert 0.45 < out[False]["p_up"] < 0.62 and 0.36 < out[False]["p_down"] < 0.52, out
    assert out[True]["p_up"] > 0.83 and out[True]["p_down"] < 0.16, out


def test_yaw_tracking_recovers_a_planted_turn_and_its_oscillation():
    """experiments/yaw_tracking.py: yaw rates that follow 0.8 x the command plus a 1 rad/s-amplitude
    oscillation with the gait period give slope 0.8, an oscillation std of 1/sqrt(2), a kernel on
    the period mean near 1 and on the instantaneous rate far below it; a dead env is left out."""
    script = load_script("yaw_tracking")
    rng = np.random.default_rng(0)
    n, steps, period = 50, 400, 40
    c = rng.uniform(-1, 1, n)
    t = np.arange(steps)[:, None]
    wz = 0.8 * c[None] + np.sin(2 * np.pi * t / period + rng.uniform(0, 6, n)[None])
    alive = np.ones(n, bool)
    alive[3] = False
    wz[:, 3] = 50.0
    out = script.summarize(c, wz, alive, skip=0, period=period, sigma=0.25)
    assert out["envs"] == 49 and out["slope"] == pytest.approx(0.8, abs=0.02) and out["correlation"] > 0.99
    assert out["oscillation_std"] == pytest.approx(1 / math.sqrt(2), abs=0.02)
    assert out["kernel_period_mean"] > 0.9 and out["kernel"] < 0.5
    names = ("left_ankle_roll_joint", "left_knee_joint", "waist_yaw_joint")
    np.testing.assert_array_equal(script.noise_mask(names, ["ankle", "waist"]), [0.0, 1.0, 0.0])
    with pytest.raises(ValueError, match="no joint"):
        script.noise_mask(names, ["elbow"])


def test_vx_tracking_recovers_a_planted_undershoot_per_command_bin():
    """experiments/vx_tracking.py: forward speeds of 0.9 x the command - 0.1 m/s (plus noise about
    the mean) give that slope and intercept, each bin's walked speed and its ratio to the
    command, the standing envs' speed apart, and leave a dead env and the first second out."""
    script = load_script("vx_tracking")
    rng = np.random.default_rng(0)
    n, steps, skip = 200, 300, 50
    c = np.where(rng.uniform(size=n) < 0.2, 0.0, rng.uniform(0.2, 1.0, n))
    c[:2] = (0.4, 1.0)  # bin edges: 0.4 opens the second bin, 1.0 closes the last
    c[2] = -0.5  # backward: counted, not fitted
    target = np.where(c > 0, 0.9 * c - 0.1, 0.02)
    vx = target[None] + 0.05 * np.sin(np.arange(steps)[:, None] * 0.3 + rng.uniform(0, 6, n)[None])
    vx[:skip] = 5.0  # the first second (the start) is left out
    alive = np.ones(n, bool)
    alive[5], vx[:, 5] = False, -3.0
    out = script.summarize(c, vx, alive, skip=skip)
    walking = (c > 0) & alive
    assert out["envs"] == 199 and out["walking_envs"] == int(walking.sum()) and out["backward_envs"] == 1
    assert out["slope"] == pytest.approx(0.9, abs=0.01) and out["intercept"] == pytest.approx(-0.1, abs=0.01)
    assert out["correlation"] > 0.99
    assert [(b["from"], b["to"]) for b in out["bins"]] == [(0.2, 0.4), (0.4, 0.6), (0.6, 0.8), (0.8, 1.0)]
    assert sum(b["envs"] for b in out["bins"]) == out["walking_envs"]
    for b in out["bins"]:
        inside = walking & (c >= b["from"]) & ((c < b["to"]) | (b["to"] == 1.0))
        assert b["command"] == pytest.approx(c[inside].mean())
        assert b["speed"] == pytest.approx(0.9 * b["command"] - 0.1, abs=0.01)
        assert b["ratio"] == pytest.approx(b["speed"] / b["command"])
    assert out["standing"]["envs"] == int(((c == 0) & alive).sum()) and out["standing"]["speed"] == pytest.approx(0.02, abs=0.01)
    sideways = (c == 0) & (np.arange(n) % 2 == 0)  # told v_x 0 but a v_y: not standing
    assert script.summarize(c, vx, alive, skip=skip, standing=(c == 0) & ~sideways)["standing"]["envs"] == \
        int(((c == 0) & ~sideways & alive).sum())
    terms = {"reward/tracking_lin_vel": np.broadcast_to(0.02 * c[None], (steps, n)).copy(),
             "reward/torques": np.full((steps, n), -0.001)}
    terms["reward/torques"][:skip] = -9.0  # the first second: left out
    rates = script.term_rates(c, terms, alive, skip, dt=0.02)
    assert [(b["from"], b["to"]) for b in rates] == [(b["from"], b["to"]) for b in out["bins"]]
    for b, r in zip(out["bins"], rates):
        assert r["rates"]["tracking_lin_vel"] == pytest.approx(b["command"])  # 0.02 c per 20 ms step: c per s
        assert r["rates"]["torques"] == pytest.approx(-0.05)
    out["actions"], out["term_rates"] = "mean", rates
    text = script.format_summary(out)
    assert "mean forward speed = 0.900 x command -0.100 m/s" in text
    first = f"reward terms at 0.2-0.4 m/s [/s]: tracking_lin_vel {rates[0]['rates']['tracking_lin_vel']:+.3f}, torques -0.050"
    assert first in text  # largest term first
