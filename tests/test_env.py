"""LocomotionEnv: shapes, NaN-freedom, termination / truncation / auto-reset, the reconstruction
target, reward terms (each one's exact value on a hand-built state, the clip on and off) and what
`step` hands them (gait clock, base-frame feet y, desired contact), compile-once, bad input, domain
randomisation and pushes, the curriculum, and standing physics.

Cost: compiling `step` on CPU takes ~30-45 s, so the Go1 env is built ONCE per module, and
`reset_on` and `step` (vmapped over N = 8 envs) are jitted once and shared by every test. Every
state handed to `step` keeps the shapes and dtypes of a reset state (the `_set_*` helpers cast
to the old dtype), so nothing recompiles: `test_step_compiles_once` counts the traces of the
shared step over the whole module. Scenarios that need another config (pushes every step, no
noise) are built by editing the state (timers, domain, qpos) rather than by a second env.
Rollouts loop over the compiled step in Python (~5 ms a step) rather than compiling a scan of it
(another ~40 s). The G1 is checked with `jax.eval_shape` only (tracing, no compile).
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import pytest

from swaqjax.config import (
    ALL_REWARD_TERMS, REWARD_TERMS, TERRAIN_TYPES, RewardConfig, TrainConfig, apply_overrides, from_dict, preset, to_dict,
    validate,
)
from swaqjax.env import commands as cmd
from swaqjax.env import randomize as dr
from swaqjax.env.backend import warp_status
from swaqjax.env.locomotion import METRIC_KEYS, LocomotionEnv
from swaqjax.env.rewards import TERMS, RewardContext, compute_terms, total_reward
from swaqjax.robots import get_robot
from swaqjax.terrain import height_at, scan_points
from swaqjax.types import EnvState

N = 8  # envs of every batched call (one compiled shape)
HALF = N // 2
UPSIDE_DOWN = (0.0, 1.0, 0.0, 0.0)  # quaternion (w, x, y, z): 180 deg about x
STEP_TRACES: list[int] = []  # one entry per trace of the module's jitted step
CLIP = True  # the module's env takes legged_gym's clip (negative_sigma 0), set here rather than taken from the default


# ====================================================================================== fixtures
class Sim:
    """The Go1 smoke env and its two compiled batched functions, shared by the module."""

    def __init__(self):
        cfg = preset("go1", name="smoke").env
        self.cfg = dataclasses.replace(cfg, rewards=dataclasses.replace(cfg.rewards, only_positive_total=CLIP,
                                                                         negative_sigma=0.0))
        self.robot = get_robot("go1")
        self.env = LocomotionEnv(self.robot, self.cfg)
        self.nj = self.robot.num_joints
        self._reset_on = jax.jit(jax.vmap(self.env.reset_on))

        def counted_step(state, action):
            STEP_TRACES.append(1)  # runs only while tracing
            return jax.vmap(self.env.step)(state, action)

        self.step = jax.jit(counted_step)
        nominal = dr.nominal_domain(self.env.em, self.cfg.randomization)  # [N, ...] copies of it
        self.nominal_domain = jax.tree.map(lambda x: jnp.broadcast_to(x, (N, *x.shape)), nominal)

    @property
    def top_level(self) -> int:
        return self.env.grid.num_levels - 1

    def reset_on(self, seed: int, levels, cols) -> EnvState:
        keys = jax.random.split(jax.random.PRNGKey(seed), N)
        return self._reset_on(keys, _batch(levels, jnp.int32), _batch(cols, jnp.int32))

    def standing(self, seed: int, levels=0, cols=None, command=(0.0, 0.0, 0.0)) -> EnvState:
        """A reset state with the nominal physics, no push due and a fixed command."""
        cols = np.arange(N) % self.env.grid.num_cols if cols is None else cols
        s = self.reset_on(seed, levels, cols)
        s = s.replace(info=s.info.replace(domain=self.nominal_domain))
        return _set_info(s, push_steps_left=10**6, command=command)

    def zeros(self) -> jax.Array:
        return jnp.zeros((N, self.nj), jnp.float32)

    def rollout(self, state: EnvState, steps: int, actions=None):
        """Yield the state after each of `steps` control steps (zero actions unless given)."""
        for t in range(steps):
            state = self.step(state, self.zeros() if actions is None else actions[t])
            yield state


@pytest.fixture(scope="module")
def sim() -> Sim:
    return Sim()


# ====================================================================================== helpers
def _batch(v, dtype) -> jax.Array:
    return jnp.broadcast_to(jnp.asarray(v, dtype), (N,))


def _set_info(state: EnvState, **fields) -> EnvState:
    """`state` with info fields replaced: values broadcast to the batch and cast to the old dtype,
    so the jitted step sees the same avals (no recompile)."""
    info = state.info
    new = {k: jnp.broadcast_to(jnp.asarray(v), getattr(info, k).shape).astype(getattr(info, k).dtype)
           for k, v in fields.items()}
    return state.replace(info=info.replace(**new))


def _set_qpos(state: EnvState, index, value, envs=slice(None)) -> EnvState:
    qpos = state.data.qpos.at[envs, index].set(jnp.asarray(value, state.data.qpos.dtype))
    return state.replace(data=state.data.replace(qpos=qpos))


def _twins(state: EnvState) -> EnvState:
    """Envs HALF.. become exact copies of envs 0..HALF-1 (same physics, same PRNG keys)."""
    return jax.tree.map(lambda x: jnp.concatenate([x[:HALF], x[:HALF]]), state)


def _np(x) -> np.ndarray:
    return np.asarray(x)


def _cols_covering_all_types(col_types: np.ndarray, n: int) -> np.ndarray:
    """n column indices, round-robin over the terrain types, so every type appears."""
    per_type = [list(np.flatnonzero(col_types == k)) for k in range(len(TERRAIN_TYPES))]
    cols = []
    while len(cols) < n:
        for c in per_type:
            if c and len(cols) < n:
                cols.append(c.pop(0))
    return np.array(cols)


def _features_np(sim: Sim, state: EnvState) -> np.ndarray:
    """[N, 3 + O + P] reconstruction features [v_b, clean obs, height scan] recomputed on the host
    (NumPy, MuJoCo's quaternion maths) from the state's qpos / qvel / info: independent of the
    env's observation code."""
    env, nc, robot = sim.env, sim.cfg.noise, sim.robot
    qpos, qvel, info = _np(state.data.qpos).astype(np.float64), _np(state.data.qvel).astype(np.float64), state.info
    points = scan_points(robot.scan_x, robot.scan_y).astype(np.float64)
    grid = env.grid
    out = []
    for i in range(N):
        mat = np.zeros(9)
        mujoco.mju_quat2Mat(mat, qpos[i, 3:7] / np.linalg.norm(qpos[i, 3:7]))
        rot = mat.reshape(3, 3)
        yaw = np.arctan2(rot[1, 0], rot[0, 0])
        c, s = np.cos(yaw), np.sin(yaw)
        world = qpos[i, :2] + points @ np.array([[c, s], [-s, c]])
        scan = np.clip(height_at(grid.heights, grid.origin_xy, grid.resolution, world) - qpos[i, 2],
                       -nc.height_scan_clip, nc.height_scan_clip)
        phase = 2 * np.pi * float(info.gait_phase[i])
        clean = np.concatenate([
            qvel[i, 3:6] * nc.scale_ang_vel,
            rot.T @ np.array([0.0, 0.0, -1.0]),
            _np(info.command[i]) * np.asarray(nc.scale_command),
            qpos[i, env.em.qpos_adr] - np.asarray(robot.default_pose),
            qvel[i, env.em.dof_adr] * nc.scale_joint_vel,
            _np(info.last_action[i]),
            [np.sin(phase), np.cos(phase)],
        ])
        out.append(np.concatenate([rot.T @ qvel[i, :3], clean, scan]))
    return np.stack(out)


def _gravity_z(state: EnvState) -> np.ndarray:
    """[N] z of the projected gravity (clean, from the critic obs): -1 upright, +1 upside down."""
    return _np(state.obs["critic"][:, 5])


def _assert_fresh_spawn(sim: Sim, state: EnvState, levels, cols, envs=slice(None)):
    """`state[envs]` is a new episode standing upright at the centre of tile (levels, cols)."""
    env, info = sim.env, state.info
    np.testing.assert_array_equal(_np(info.step)[envs], 0)
    np.testing.assert_array_equal(_np(info.level)[envs], levels)
    np.testing.assert_array_equal(_np(info.col)[envs], cols)
    np.testing.assert_array_equal(_np(info.last_action)[envs], 0.0)
    np.testing.assert_array_equal(_np(info.episode_return)[envs], 0.0)
    qpos = _np(state.data.qpos)[envs]
    centres = _np(env.terrain.tile_centers)[np.asarray(levels), np.asarray(cols)]
    jitter = sim.cfg.terrain.spawn_jitter
    assert np.all(np.abs(qpos[:, :2] - centres[:, :2]) <= jitter + 1e-5), (qpos[:, :2], centres)
    np.testing.assert_allclose(_np(info.origin)[envs][:, :2], qpos[:, :2], atol=1e-6)
    ground = height_at(env.grid.heights, env.grid.origin_xy, env.grid.resolution, qpos[:, :2])
    np.testing.assert_allclose(qpos[:, 2], ground + sim.robot.init_base_height, atol=1e-4)
    np.testing.assert_allclose(qpos[:, 4:6], 0.0, atol=1e-6)  # a yaw-only orientation: upright
    np.testing.assert_allclose(_gravity_z(state)[envs], -1.0, atol=1e-5)


# ====================================================================================== 1. shapes
GO1_SIZES = {"policy": 47, "critic": 47 + 3 + 187, "height_scan": 187, "target": 3 + 47 + 187, "nj": 12}
G1_SIZES = {"policy": 50, "critic": 50 + 3 + 54, "height_scan": 54, "target": 3 + 50 + 54, "nj": 13}


def _assert_state_shapes(state, sizes):
    """Every array of a batched EnvState has its documented shape and dtype."""
    assert set(state.obs) == {"policy", "critic", "height_scan"}
    for k in ("policy", "critic", "height_scan"):
        assert state.obs[k].shape == (N, sizes[k]), (k, state.obs[k].shape)
        assert state.obs[k].dtype == jnp.float32, (k, state.obs[k].dtype)
    assert state.target.shape == (N, sizes["target"]) and state.target.dtype == jnp.float32
    assert state.reward.shape == (N,) and state.reward.dtype == jnp.float32
    for flag in (state.terminated, state.truncated):
        assert flag.shape == (N,) and flag.dtype == jnp.bool_
    assert set(state.metrics) == set(METRIC_KEYS)
    for k, v in state.metrics.items():
        assert v.shape == (N,) and v.dtype == jnp.float32, (k, v.shape, v.dtype)
    info = state.info
    for k in ("step", "level", "col", "command_steps_left", "push_steps_left", "force_steps_left"):
        assert getattr(info, k).shape == (N,) and getattr(info, k).dtype == jnp.int32, k
    assert info.command.shape == (N, 3) and info.last_action.shape == (N, sizes["nj"])


def test_metric_keys_cover_every_reward_term():
    """METRIC_KEYS logs each of the 19 reward terms (then the 5 extra ones) plus the episode statistics."""
    assert len(REWARD_TERMS) == 19 and ALL_REWARD_TERMS[:19] == REWARD_TERMS and len(ALL_REWARD_TERMS) == 24
    assert [k for k in METRIC_KEYS if k.startswith("reward/")] == [f"reward/{t}" for t in ALL_REWARD_TERMS]
    assert {"episode/return", "episode/length", "episode/terminated", "episode/truncated"} <= set(METRIC_KEYS)


def test_go1_sizes(sim):
    """Go1: policy 47, critic 47 + 3 + 187, scan 187 (17 x 11), target 3 + 47 + 187 = 237."""
    env = sim.env
    assert env.observation_size == {k: GO1_SIZES[k] for k in ("policy", "critic", "height_scan")}
    assert env.target_dims == {"velocity": 3, "observation": 47, "height_scan": 187}
    assert sum(env.target_dims.values()) == GO1_SIZES["target"]
    assert env.action_size == 12


def test_go1_state_shapes_after_reset_and_step(sim):
    """Reset and step states have every observation, flag, metric and info field in shape."""
    s0 = sim.reset_on(0, 0, np.arange(N))
    _assert_state_shapes(s0, GO1_SIZES)
    s1 = sim.step(s0, sim.zeros())
    _assert_state_shapes(s1, GO1_SIZES)


def test_g1_shapes_without_compiling():
    """G1 (13 joints, 9 x 6 scan): policy 50, target 107; reset and step shapes by eval_shape."""
    env = LocomotionEnv(get_robot("g1"), preset("g1", name="smoke").env)
    assert env.observation_size == {k: G1_SIZES[k] for k in ("policy", "critic", "height_scan")}
    assert sum(env.target_dims.values()) == G1_SIZES["target"] == 107
    s0 = jax.eval_shape(jax.vmap(env.reset), jax.random.split(jax.random.PRNGKey(0), N))
    _assert_state_shapes(s0, G1_SIZES)
    s1 = jax.eval_shape(jax.vmap(env.step), s0, jax.ShapeDtypeStruct((N, 13), jnp.float32))
    _assert_state_shapes(s1, G1_SIZES)


# ====================================================================================== 2. no NaN
def test_no_nan_over_100_random_steps_on_every_terrain_type(sim):
    """8 envs on the hardest level of columns covering all 5 terrain types, 100 steps of N(0, 1)
    actions (falls and auto-resets included): obs, reward, target and physics stay finite, no
    termination is caused by a non-finite physics state, and robots stay on their columns."""
    env = sim.env
    cols = _cols_covering_all_types(env.grid.col_types, N)
    assert set(env.grid.col_types[cols]) == set(range(len(TERRAIN_TYPES)))
    state = sim.reset_on(1, sim.top_level, cols)
    actions = jax.random.normal(jax.random.PRNGKey(1), (100, N, sim.nj), jnp.float32)
    dones = 0
    for t, state in enumerate(sim.rollout(state, 100, actions)):
        host = jax.device_get(state)
        leaves = [*host.obs.values(), host.reward, host.target, host.data.qpos, host.data.qvel,
                  *host.metrics.values()]
        assert all(np.isfinite(x).all() for x in leaves), f"non-finite value at step {t}"
        # a NaN physics state terminates with every weighted term zeroed; a real fall has the penalty
        nan_done = host.terminated & (host.metrics["reward/terminated"] == 0)
        assert not nan_done.any(), f"physics went non-finite at step {t}"
        np.testing.assert_array_equal(host.info.col, cols)
        assert np.all((host.info.level >= 0) & (host.info.level <= sim.top_level))
        dones += int((host.terminated | host.truncated).sum())
    assert dones > 0, "random actions on the hardest tiles should make some robots fall (resets exercised)"


# ====================================================================================== 3. termination
def test_tipped_over_robot_terminates_and_respawns_on_its_new_tile(sim):
    """An upside-down robot terminates (not truncates), pays w_terminated * dt, and comes back as a
    fresh episode, upright at the centre of its (demoted) tile with new domain parameters."""
    cfg, env = sim.cfg, sim.env
    levels = np.array([0, 1, 2, 3, 0, 1, 2, 3])
    cols = np.arange(N)
    s = sim.standing(2, levels, cols, command=(1.0, 0.0, 0.0))  # commanded 20 m, walks ~0 m
    out = sim.step(_set_qpos(s, slice(3, 7), UPSIDE_DOWN), sim.zeros())

    assert bool(out.terminated.all()) and not bool(out.truncated.any())
    penalty = cfg.rewards.terminated * env.dt
    assert penalty < 0
    np.testing.assert_allclose(_np(out.metrics["reward/terminated"]), penalty, rtol=1e-6)
    rest = sum(_np(out.metrics[f"reward/{k}"]) for k in REWARD_TERMS if k != "terminated")
    assert cfg.rewards.only_positive_total == CLIP
    np.testing.assert_allclose(_np(out.reward), (np.maximum(rest, 0.0) if CLIP else rest) + penalty, atol=1e-5)
    np.testing.assert_array_equal(_np(out.metrics["episode/terminated"]), 1.0)
    np.testing.assert_array_equal(_np(out.metrics["episode/truncated"]), 0.0)
    np.testing.assert_array_equal(_np(out.metrics["episode/length"]), 1.0)
    np.testing.assert_allclose(_np(out.metrics["episode/return"]), _np(out.reward), rtol=1e-6)

    demoted = np.maximum(levels - 1, 0)  # walked < half the commanded distance: down one, floor 0
    _assert_fresh_spawn(sim, out, demoted, cols)
    assert not np.any(_np(out.info.domain.kp) == _np(s.info.domain.kp)), "no new domain drawn at reset"


def test_an_episode_begun_part_way_does_not_move_the_curriculum(sim):
    """The first episodes of a run (or after a portable restore) begin part-way through, their
    time-outs spread (`LocoInfo.judged` False): one that ends having walked nothing keeps its
    level, where a whole episode's end is demoted as legged_gym's rule says."""
    levels = np.array([1, 2, 3, 4, 1, 2, 3, 4])
    judged = np.array([True, False] * (N // 2))
    s = sim.standing(2, levels, np.arange(N), command=(1.0, 0.0, 0.0))  # commanded 20 m, walks ~0 m
    s = s.replace(info=s.info.replace(judged=jnp.asarray(judged)))
    out = sim.step(_set_qpos(s, slice(3, 7), UPSIDE_DOWN), sim.zeros())
    assert bool(out.terminated.all())
    np.testing.assert_array_equal(_np(out.info.level), np.where(judged, levels - 1, levels))
    assert _np(out.info.judged).all()  # the next episodes are whole ones


# ====================================================================================== 4. truncation
def test_a_failed_physics_step_terminates_with_the_penalty_alone_and_is_counted(sim):
    """A state launched at thousands of rad/s (what a bogus metres-deep contact of MJX-Warp's
    heightfield collider does, docs/RESULTS.md) is a failed physics step, as a NaN is: terminated,
    the termination penalty as the whole reward with every weighted term 0, a zero reconstruction
    target, `physics/failed` = 1, a fresh spawn. The other envs of the batch are untouched."""
    cfg, env = sim.cfg, sim.env
    levels, cols = np.zeros(N, np.int32), np.arange(N)
    s = sim.standing(2, levels, cols)
    limit = cfg.physics.max_speed
    qvel = s.data.qvel.at[0, 6].set(50 * limit)
    out = sim.step(s.replace(data=s.data.replace(qvel=qvel)), sim.zeros())
    failed = _np(out.metrics["physics/failed"])
    np.testing.assert_array_equal(failed, [1.0] + [0.0] * (N - 1))
    assert bool(out.terminated[0]) and not bool(out.terminated[1:].any())
    np.testing.assert_allclose(_np(out.reward)[0], cfg.rewards.terminated * env.dt, rtol=1e-6)
    for k in REWARD_TERMS:
        assert _np(out.metrics[f"reward/{k}"])[0] == 0.0, k
    np.testing.assert_array_equal(_np(out.target)[0], 0.0)
    assert np.abs(_np(out.target)[1:]).max() > 0
    _assert_fresh_spawn(sim, out, [0], [0], envs=slice(0, 1))
    assert np.abs(_np(out.data.qvel)).max() < limit


def test_time_limit_truncates_and_resets(sim):
    """At the last step of the episode a standing robot is truncated (not terminated) and
    restarted; with a zero command and ~0 m walked its level is kept. Others just count on."""
    levels, cols = 1, np.arange(N)
    last = sim.env._episode_steps - 1
    s = sim.standing(4, levels, cols)
    s = _set_info(s, step=np.where(np.arange(N) < HALF, last, 0))
    out = sim.step(s, sim.zeros())

    timed_out = np.arange(N) < HALF
    np.testing.assert_array_equal(_np(out.truncated), timed_out)
    assert not bool(out.terminated.any())
    np.testing.assert_array_equal(_np(out.metrics["episode/length"]), np.where(timed_out, last + 1, 0))
    np.testing.assert_array_equal(_np(out.info.step), np.where(timed_out, 0, 1))
    _assert_fresh_spawn(sim, out, levels, cols[:HALF], envs=slice(0, HALF))


# ====================================================================================== 5. target
def test_target_is_the_next_states_clean_features(sim):
    """For envs that did not reset, target = [v_b, clean policy obs, height scan] of the returned
    state (recomputed on the host from its qpos / qvel / info); the critic obs holds the same clean
    features, while the policy obs is noisy (within the configured noise widths)."""
    s = sim.standing(5, 0, np.arange(N), command=(0.6, -0.3, 0.4))
    actions = 0.5 * jax.random.normal(jax.random.PRNGKey(5), (5, N, sim.nj), jnp.float32)
    for out in sim.rollout(s, 5, actions):  # moving joints, non-zero last action
        pass
    assert not bool(out.done.any())
    target = _np(out.target)
    np.testing.assert_allclose(target, _features_np(sim, out), rtol=1e-4, atol=1e-4)

    o, p, h0, nc = 47, 187, sim.robot.init_base_height, sim.cfg.noise
    critic = _np(out.obs["critic"])
    np.testing.assert_allclose(critic[:, :o], target[:, 3:3 + o], atol=1e-6)
    np.testing.assert_allclose(critic[:, o:o + 3], target[:, :3] * nc.scale_lin_vel, atol=1e-5)
    np.testing.assert_allclose(critic[:, o + 3:], (target[:, 3 + o:] + h0) * nc.scale_height, atol=1e-5)
    np.testing.assert_allclose(_np(out.obs["height_scan"]), critic[:, o + 3:], atol=1e-6)
    assert target.shape[1] == 3 + o + p

    noise = _np(out.obs["policy"]) - target[:, 3:3 + o]
    width = _np(sim.env._noise)
    assert np.all(np.abs(noise) <= width + 1e-5)
    assert np.abs(noise).max() > 0.1 * width.max(), "noise level 1 but the policy obs is clean"


def test_target_of_a_reset_env_is_its_pre_reset_transition(sim):
    """Twins (identical states) differ only in the step counter; the one at the time limit resets.
    Its target equals its twin's (the transition, not the new episode), while its new obs does not;
    a fall's target shows the robot upside down while the respawned obs is upright."""
    s = _twins(sim.standing(6, 2, np.arange(N), command=(0.5, 0.0, 0.0)))
    s = _set_info(s, step=np.where(np.arange(N) < HALF, sim.env._episode_steps - 1, 10))
    out = sim.step(s, sim.zeros())
    np.testing.assert_array_equal(_np(out.truncated), np.arange(N) < HALF)
    target = _np(out.target)
    np.testing.assert_allclose(target[:HALF], target[HALF:], atol=1e-5)
    critic = _np(out.obs["critic"])
    assert np.abs(critic[:HALF, :47] - target[:HALF, 3:50]).max() > 1e-2, "target of a reset env is the new obs"
    np.testing.assert_allclose(critic[HALF:, :47], target[HALF:, 3:50], atol=1e-6)

    fell = sim.step(_set_qpos(s, slice(3, 7), UPSIDE_DOWN, envs=slice(0, HALF)), sim.zeros())
    assert bool(fell.terminated[:HALF].all()) and not bool(fell.done[HALF:].any())
    gravity_z = _np(fell.target)[:, 3 + 5]  # clean obs [3:6] is the projected gravity
    assert np.all(gravity_z[:HALF] > 0.9), gravity_z  # target: still upside down
    assert np.all(_gravity_z(fell)[:HALF] < -0.99)  # obs: respawned upright


# ====================================================================================== 6. rewards
NJ, NF = 12, 4
P = RewardConfig()  # term values do not depend on the clip; totals use CLIPPED / UNCLIPPED explicitly
CLIPPED, UNCLIPPED = (dataclasses.replace(P, only_positive_total=v, negative_sigma=0.0) for v in (True, False))
EXP_NEG = dataclasses.replace(P, only_positive_total=False, negative_sigma=0.02)  # walk-these-ways' ji22 form
STANCE, SWING = 0, 2  # desired contact (1, 1, 0, 0): feet 0, 1 in stance, 2, 3 in swing


def _ctx(**kw) -> RewardContext:
    """A Go1-sized context of a robot tracking its command perfectly, feet resting, mid-range joints."""
    base = dict(
        command=jnp.array([0.5, -0.2, 0.3]), lin_vel=jnp.array([0.5, -0.2, 0.0]),
        ang_vel=jnp.array([0.0, 0.0, 0.3]), gravity=jnp.array([0.0, 0.0, -1.0]),
        joint_pos=jnp.zeros(NJ), joint_vel=jnp.zeros(NJ), last_joint_vel=jnp.zeros(NJ),
        joint_limits=jnp.tile(jnp.array([-1.0, 1.0]), (NJ, 1)), torques=jnp.zeros(NJ),
        action=jnp.zeros(NJ), last_action=jnp.zeros(NJ), foot_force=jnp.zeros((NF, 3)),
        foot_vel=jnp.zeros((NF, 3)), foot_height=jnp.full(NF, 0.2),
        foot_gravity=jnp.tile(jnp.array([0.0, 0.0, -1.0]), (NF, 1)),
        feet_y=jnp.array([0.15, -0.15, 0.15, -0.15]), feet_y_target=jnp.array([0.15, -0.15, 0.15, -0.15]),
        desired_contact=jnp.array([1.0, 1.0, 0.0, 0.0]),
        terminated=jnp.array(False), base_height=jnp.asarray(0.3), splay=jnp.zeros(4),
    )
    base.update({k: jnp.asarray(v, jnp.float32) if k != "terminated" else jnp.asarray(v) for k, v in kw.items()})
    return RewardContext(**base)


def _term(name, **kw) -> float:
    return float(TERMS[name](_ctx(**kw), P))


def _feet(pairs, shape=(NF, 3)):
    """[NF, 3] zeros with each (foot row, value) of `pairs` set."""
    a = np.zeros(shape, np.float32)
    for row, value in pairs:
        a[row] = value
    return a


def test_tracking_terms_peak_at_the_command():
    """exp(-err^2 / sigma): 1 exactly on the command, strictly decreasing with the error, symmetric;
    the linear term ignores v_z, the angular one ignores roll / pitch rates."""
    assert _term("tracking_lin_vel") == pytest.approx(1.0)
    lin = [_term("tracking_lin_vel", lin_vel=[0.5 + e, -0.2, 0.0]) for e in (0.0, 0.1, 0.3, 0.6, 1.0)]
    assert all(a > b for a, b in zip(lin, lin[1:])) and lin[-1] > 0
    assert _term("tracking_lin_vel", lin_vel=[0.2, -0.2, 0.0]) == pytest.approx(lin[2])
    assert _term("tracking_lin_vel", lin_vel=[0.5, -0.2, 0.7]) == pytest.approx(1.0)
    assert _term("tracking_lin_vel", lin_vel=[0.5, 0.1, 0.0]) == pytest.approx(lin[2])
    assert _term("tracking_ang_vel") == pytest.approx(1.0)
    ang = [_term("tracking_ang_vel", ang_vel=[0.0, 0.0, 0.3 + e]) for e in (0.0, 0.1, 0.3, 0.6, 1.0)]
    assert all(a > b for a, b in zip(ang, ang[1:])) and ang[-1] > 0
    assert _term("tracking_ang_vel", ang_vel=[0.0, 0.0, 0.0]) == pytest.approx(ang[2])
    assert _term("tracking_ang_vel", ang_vel=[0.8, -0.5, 0.3]) == pytest.approx(1.0)


def test_gait_terms_penalise_force_in_swing_and_motion_in_stance():
    """feet_swing_force: 0 without force, grows with a swing foot's vertical force, ignores stance
    feet. feet_stance_velocity: 0 for still stance feet, grows with their planar speed, ignores
    swing feet and vertical motion."""
    assert _term("feet_swing_force") == 0.0
    swing = [_term("feet_swing_force", foot_force=_feet([(SWING, [0, 0, f])])) for f in (5.0, 10.0, 30.0)]
    assert 0 < swing[0] < swing[1] < swing[2] <= 1
    assert _term("feet_swing_force", foot_force=_feet([(STANCE, [0, 0, 60.0])])) == 0.0
    assert _term("feet_stance_velocity") == 0.0
    stance = [_term("feet_stance_velocity", foot_vel=_feet([(STANCE, [v, 0, 0])])) for v in (0.2, 0.5, 1.0)]
    assert 0 < stance[0] < stance[1] < stance[2] <= 1
    assert _term("feet_stance_velocity", foot_vel=_feet([(SWING, [1.0, 1.0, 0])])) == 0.0
    assert _term("feet_stance_velocity", foot_vel=_feet([(STANCE, [0, 0, 1.0])])) == 0.0


def test_foot_terms():
    """feet_height: a swing foot below 0.1 m costs (0.1 - h)^2 (averaged over the feet), above it
    or in stance nothing.
    feet_stumble: 1 when a foot's horizontal force dominates. feet_distance: 0 at the stance width,
    1 - exp(-sum err^2 / sigma^2) off it, either way. feet_force: 0 under the limit, the excess above it. feet_slide: only
    for feet in contact."""
    low = np.full(NF, 0.2, np.float32)
    low[SWING] = 0.04
    assert _term("feet_height", foot_height=low) == pytest.approx((P.feet_height_target - 0.04) ** 2 / NF)
    assert _term("feet_height", foot_height=np.full(NF, 0.15)) == 0.0
    stance_low = np.full(NF, 0.2, np.float32)
    stance_low[STANCE] = 0.0
    assert _term("feet_height", foot_height=stance_low) == 0.0

    assert _term("feet_stumble", foot_force=_feet([(1, [30.0, 5.0, 1.0])])) == 1.0
    assert _term("feet_stumble", foot_force=_feet([(1, [3.0, 0.0, 30.0])])) == 0.0

    assert _term("feet_distance") == 0.0
    narrow = _term("feet_distance", feet_y=[0.10, -0.15, 0.15, -0.12])  # left in by 5 cm, right in by 3 cm
    assert narrow == pytest.approx(1 - np.exp(-(0.05**2 + 0.03**2) / P.feet_distance_sigma**2), rel=1e-5)
    wide = _term("feet_distance", feet_y=[0.20, -0.15, 0.15, -0.18])  # the same errors outwards
    assert wide == pytest.approx(narrow, rel=1e-5)
    crossed = _term("feet_distance", feet_y=[-0.05, 0.05, 0.15, -0.15])
    assert narrow < crossed < 1

    assert _term("feet_force", foot_force=_feet([(0, [0, 0, 90.0]), (1, [0, 0, 99.0])])) == 0.0
    assert _term("feet_force", foot_force=_feet([(0, [0, 0, 150.0])])) == pytest.approx(50.0)

    moving = _feet([(0, [0.5, 0.0, 0.0]), (2, [0.5, 0.0, 0.0])])
    assert _term("feet_slide", foot_vel=moving) == 0.0  # no foot in contact
    assert _term("feet_slide", foot_vel=moving, foot_force=_feet([(0, [0, 0, 40.0])])) == pytest.approx(0.25)


def test_joint_and_body_terms():
    """joint_pos_limits: 0 inside the soft range, the overshoot outside; orientation, vertical
    speed, action rate, joint acceleration are 0 at rest and grow with their error."""
    assert _term("joint_pos_limits", joint_pos=np.full(NJ, 0.9)) == 0.0
    q = np.zeros(NJ, np.float32)
    q[0], q[1] = 1.1, -1.3
    assert _term("joint_pos_limits", joint_pos=q) == pytest.approx(0.4, abs=1e-6)
    for name, kw in [("flat_orientation", dict(gravity=[0.3, 0.0, -0.95])),
                     ("lin_vel_z", dict(lin_vel=[0.5, -0.2, 0.4])),
                     ("ang_vel_xy", dict(ang_vel=[0.5, 0.2, 0.3])), ("action_rate", dict(action=np.ones(NJ))),
                     ("joint_acc", dict(joint_vel=np.ones(NJ))), ("torques", dict(torques=np.ones(NJ)))]:
        assert _term(name) == 0.0, name
        assert _term(name, **kw) > 0.0, name
    assert _term("joint_acc", joint_vel=np.ones(NJ)) == pytest.approx(NJ / 0.02 ** 2, rel=1e-5)


def test_penalty_terms_are_non_negative_and_weights_carry_the_sign():
    """On random contexts every term is >= 0 and the tracking kernels lie in (0, 1]; the reward
    table has positive weights exactly for the two tracking terms (signs live in the weights)."""
    rng = np.random.default_rng(0)
    for _ in range(20):
        c = _ctx(command=rng.uniform(-1, 1, 3), lin_vel=rng.normal(size=3), ang_vel=rng.normal(size=3),
                 gravity=rng.normal(size=3), joint_pos=rng.normal(size=NJ), joint_vel=rng.normal(size=NJ) * 5,
                 last_joint_vel=rng.normal(size=NJ) * 5, torques=rng.normal(size=NJ) * 10,
                 action=rng.normal(size=NJ), last_action=rng.normal(size=NJ),
                 foot_force=rng.normal(size=(NF, 3)) * 80, foot_vel=rng.normal(size=(NF, 3)),
                 foot_height=rng.uniform(-0.05, 0.3, NF), foot_gravity=rng.normal(size=(NF, 3)),
                 feet_y=rng.uniform(-0.4, 0.4, 4), desired_contact=rng.uniform(0, 1, NF),
                 terminated=bool(rng.integers(2)))
        terms = {k: float(v) for k, v in compute_terms(c, P).items()}
        assert all(v >= 0.0 for v in terms.values()), terms
        assert 0 < terms["tracking_lin_vel"] <= 1 and 0 < terms["tracking_ang_vel"] <= 1
    weights = preset("go1").env.rewards.weights()
    assert {k for k, w in weights.items() if w > 0} == {"tracking_lin_vel", "tracking_ang_vel"}
    assert all(w <= 0 for k, w in weights.items() if not k.startswith("tracking"))


def test_compute_terms_and_total_reward():
    """compute_terms returns the 19 terms in table order; total_reward scales every weight by dt;
    with the clip the sum of the non-termination terms is clipped at 0 and the termination penalty
    added outside it; without it everything is summed."""
    terms = compute_terms(_ctx(), P)
    assert tuple(terms) == ALL_REWARD_TERMS
    dt, w = 0.02, P.weights()
    for cfg in (CLIPPED, UNCLIPPED):
        reward, weighted = total_reward(terms, cfg, dt)
        for k in REWARD_TERMS:
            np.testing.assert_allclose(float(weighted[k]), w[k] * float(terms[k]) * dt, rtol=1e-6)
        np.testing.assert_allclose(float(reward), (w["tracking_lin_vel"] + w["tracking_ang_vel"]) * dt, rtol=1e-5)

    bad = {k: jnp.asarray(0.0) for k in REWARD_TERMS} | {"torques": jnp.asarray(1e6), "terminated": jnp.asarray(1.0)}
    reward, _ = total_reward(bad, CLIPPED, dt)
    assert float(reward) == pytest.approx(P.terminated * dt)  # the torque cost is clipped at 0, the fall is not
    reward, _ = total_reward(bad, UNCLIPPED, dt)
    assert float(reward) == pytest.approx((P.torques * 1e6 + P.terminated) * dt)
    reward, _ = total_reward({k: jnp.asarray(0.0) for k in REWARD_TERMS} | {"torques": jnp.asarray(1e6)}, CLIPPED, dt)
    assert float(reward) == 0.0


# A hand-built Go1-sized state where every term is non-zero and nothing is symmetric: values off 0
# and 1 (an L1 written for an L2 changes them), four feet (a sum for a mean is 4x), kernel widths
# off 1 (a width multiplied for divided changes them), a desired contact that is neither the
# schedule nor its inverse. Foot rows are FR, FL, RR, RL.
HAND = dict(
    command=[0.6, -0.3, 0.5], lin_vel=[0.4, -0.1, 0.15], ang_vel=[0.3, -0.2, 0.1], gravity=[0.1, -0.2, -0.97],
    joint_pos=np.linspace(-1.3, 1.2, NJ), joint_vel=np.linspace(-2.0, 3.0, NJ),
    last_joint_vel=0.5 * np.linspace(-2.0, 3.0, NJ) + 0.1,
    joint_limits=np.stack([np.linspace(-1.1, -0.9, NJ), np.linspace(0.9, 1.1, NJ)], -1),
    torques=np.linspace(-5.0, 7.0, NJ), action=np.linspace(-0.8, 1.1, NJ), last_action=0.7 * np.linspace(1.1, -0.8, NJ),
    foot_force=[[3.0, 1.0, 40.0], [0.5, -0.2, 0.4], [20.0, 2.0, 3.0], [1.0, 1.0, 130.0]],  # FL off the ground
    foot_vel=[[0.3, -0.2, 0.1], [0.5, 0.4, -0.3], [-0.2, 0.1, 0.0], [0.05, 0.6, 0.2]],
    foot_height=[0.02, 0.15, 0.04, 0.07],
    foot_gravity=[[0.1, 0.05, -0.99], [-0.2, 0.1, -0.97], [0.0, 0.3, -0.95], [0.05, -0.05, -1.0]],
    feet_y=[0.12, -0.2, 0.18, -0.1], feet_y_target=[0.157, -0.157, 0.157, -0.157],
    desired_contact=[0.9, 0.2, 0.6, 0.05], terminated=True,
    base_height=0.27, splay=[0.1, -0.2, 0.05, 0.3],
)


def _reference_terms(h: dict, p: RewardConfig, dt: float, max_foot_force: float,
                     height_target: float) -> dict[str, float]:
    """Every term's documented formula, written out in NumPy (float64), for the dict `h` of arrays."""
    a = {k: np.asarray(v, np.float64) for k, v in h.items()}
    f, v, c = a["foot_force"], a["foot_vel"], a["desired_contact"]
    speed2 = v[:, 0] ** 2 + v[:, 1] ** 2
    lo, hi = a["joint_limits"][:, 0], a["joint_limits"][:, 1]
    q = a["joint_pos"]
    return {
        "tracking_lin_vel": np.exp(-((a["command"][0] - a["lin_vel"][0]) ** 2
                                     + (a["command"][1] - a["lin_vel"][1]) ** 2) / p.tracking_sigma),
        "tracking_ang_vel": np.exp(-(a["command"][2] - a["ang_vel"][2]) ** 2 / p.tracking_sigma),
        "feet_swing_force": np.mean((1 - c) * (1 - np.exp(-f[:, 2] ** 2 / p.gait_force_sigma))),
        "feet_stance_velocity": np.mean(c * (1 - np.exp(-speed2 / p.gait_velocity_sigma))),
        "terminated": float(bool(h["terminated"])),
        "ang_vel_xy": a["ang_vel"][0] ** 2 + a["ang_vel"][1] ** 2,
        "lin_vel_z": a["lin_vel"][2] ** 2,
        "flat_orientation": a["gravity"][0] ** 2 + a["gravity"][1] ** 2,
        "torques": np.sum(a["torques"] ** 2),
        "joint_acc": np.sum(((a["joint_vel"] - a["last_joint_vel"]) / dt) ** 2),
        "joint_power": np.sum(np.abs(a["torques"] * a["joint_vel"])),
        "joint_pos_limits": np.sum(np.where(q < lo, lo - q, 0.0) + np.where(q > hi, q - hi, 0.0)),
        "action_rate": np.sum((a["action"] - a["last_action"]) ** 2),
        "feet_stumble": float(np.any(np.hypot(f[:, 0], f[:, 1]) > p.stumble_ratio * np.abs(f[:, 2]))),
        "feet_slide": np.sum(np.where(f[:, 2] > 1.0, speed2, 0.0)),
        "feet_distance": 1 - np.exp(-np.sum((a["feet_y"] - a["feet_y_target"]) ** 2) / p.feet_distance_sigma**2),
        "feet_force": np.sum(np.maximum(f[:, 2] - max_foot_force, 0.0)),
        "feet_flat_orientation": np.sum(a["foot_gravity"][:, 0] ** 2 + a["foot_gravity"][:, 1] ** 2),
        "feet_height": np.mean((1 - c) * np.minimum(a["foot_height"] - p.feet_height_target, 0.0) ** 2),
        # the extra terms (unitree_rl_gym's forms)
        "alive": 1.0,
        "feet_contact_phase": float(np.sum((f[:, 2] > 1.0) == (c > 0.5))),
        "base_height": (a["base_height"] - height_target) ** 2,
        "hip_pos": np.sum(a["splay"] ** 2),
        "joint_vel": np.sum(a["joint_vel"] ** 2),
    }


@pytest.mark.parametrize("case", ["penalties_win", "tracking_wins"])
def test_every_term_and_the_total_have_their_exact_values(case):
    """On the hand-built state every term equals its formula (computed independently above), every
    weighted term is weight * term * dt, and the step reward is max(sum of the others, 0) + the
    termination term with the clip, the plain sum without it. `penalties_win` has a negative sum
    (the clip matters), `tracking_wins` (no stumble, a 2 cm feet-distance error, no fall) a positive one."""
    h = dict(HAND)
    if case == "tracking_wins":
        h.update(foot_force=[[3.0, 1.0, 40.0], [0.5, -0.2, 0.4], [2.0, 2.0, 30.0], [1.0, 1.0, 140.0]],
                 feet_y=[0.177, -0.157, 0.157, -0.157], terminated=False)
    dt, max_force, height = 0.013, 120.0, 0.31  # not the context's defaults: all must be read from it
    ctx = _ctx(**h).replace(dt=dt, max_foot_force=max_force, base_height_target=height)
    ref = _reference_terms(h, P, dt, max_force, height)
    terms = compute_terms(ctx, P)
    for k in ALL_REWARD_TERMS:
        assert float(terms[k]) == pytest.approx(ref[k], rel=1e-4, abs=1e-9), (k, float(terms[k]), ref[k])  # float32
    off = {"terminated", "feet_stumble"} if case == "tracking_wins" else set()
    assert all((ref[k] == 0) == (k in off) for k in REWARD_TERMS), ref  # every other term is in play

    weighted = {k: getattr(P, k) * ref[k] * dt for k in REWARD_TERMS}
    rest = sum(v for k, v in weighted.items() if k != "terminated")
    assert (rest < 0) if case == "penalties_win" else (rest > 0), rest
    pos = sum(v for k, v in weighted.items() if getattr(P, k) > 0)
    neg = sum(v for k, v in weighted.items() if getattr(P, k) < 0 and k != "terminated")
    assert pos > 0 > neg and math.isclose(pos + neg, rest)
    for cfg, expected in ((CLIPPED, max(rest, 0.0) + weighted["terminated"]),
                          (UNCLIPPED, rest + weighted["terminated"]),
                          (EXP_NEG, pos * math.exp(neg / 0.02) + weighted["terminated"])):
        reward, out = total_reward(terms, cfg, dt)
        for k in REWARD_TERMS:
            assert float(out[k]) == pytest.approx(weighted[k], rel=1e-4, abs=1e-9), k
        assert float(reward) == pytest.approx(expected, rel=1e-4, abs=1e-7), (cfg.only_positive_total, cfg.negative_sigma, case)


def test_the_extra_terms_enter_the_total_when_weighted():
    """With the extra terms weighted (unitree_rl_gym's G1 values), each contributes weight * term * dt
    and the clipped sum counts them: the alive bonus alone keeps a still robot's step reward positive."""
    r = apply_overrides(preset("g1"), [f"@{UNITREE_G1}"]).env.rewards
    h = dict(HAND, terminated=False)
    dt, height = 0.02, 0.31
    terms = compute_terms(_ctx(**h).replace(base_height_target=height), r)
    ref = _reference_terms(h, r, dt, 100.0, height)
    reward, out = total_reward(terms, r, dt)
    for k in ("alive", "feet_contact_phase", "base_height", "hip_pos", "joint_vel"):
        assert float(out[k]) == pytest.approx(getattr(r, k) * ref[k] * dt, rel=1e-4), k
    rest = sum(getattr(r, k) * ref[k] * dt for k in ALL_REWARD_TERMS if k != "terminated")
    assert float(reward) == pytest.approx(max(rest, 0.0), rel=1e-4, abs=1e-7)
    still = compute_terms(_ctx(command=jnp.zeros(3), lin_vel=jnp.zeros(3), ang_vel=jnp.zeros(3)), r)
    assert float(total_reward(still, r, dt)[0]) > r.alive * dt  # alive + tracking a zero command


# ====================================================================================== 6b. reward glue
def test_hip_splay_reads_the_named_joints_off_the_default_pose(sim):
    """`hip_pos` squares the splay joints (the Go1's four abduction joints) off the default pose:
    moving only those changes the splay by the same amounts, moving any other joint changes nothing."""
    robot = sim.robot
    idx = [robot.joint_names.index(j) for j in robot.splay_joints]
    assert len(idx) == 4 and all("hip" in robot.joint_names[i] for i in idx)
    q0 = np.asarray(robot.default_pose, np.float32)
    np.testing.assert_allclose(_np(sim.env.splay(jnp.asarray(q0))), 0.0, atol=1e-7)
    delta = np.array([0.1, -0.2, 0.05, 0.3], np.float32)
    q = q0.copy()
    q[idx] += delta
    np.testing.assert_allclose(_np(sim.env.splay(jnp.asarray(q))), delta, atol=1e-6)
    others = q0 + 0.4
    others[idx] = q0[idx]
    np.testing.assert_allclose(_np(sim.env.splay(jnp.asarray(others))), 0.0, atol=1e-7)
# What `step` hands the reward terms, checked on the shared compiled step.
def test_gait_clock_advances_one_control_step_and_wraps(sim):
    """Each step moves the clock by ctrl_dt / gait_period (wrapping at 1); the next observation's
    phase features are sin / cos of the advanced clock."""
    phases = np.array([0.0, 0.1, 0.3, 0.5, 0.77, 0.95, 0.97, 0.99], np.float32)
    out = sim.step(_set_info(sim.standing(12), gait_phase=phases), sim.zeros())
    assert not bool(out.done.any())
    expected = np.mod(phases + sim.env.dt / sim.robot.gait_period, 1.0)
    assert expected[-1] < 0.1  # one env wrapped
    np.testing.assert_allclose(_np(out.info.gait_phase), expected, atol=1e-6)
    o = sim.env.observation_size["policy"]
    angle = 2 * np.pi * expected
    np.testing.assert_allclose(_np(out.obs["critic"])[:, o - 2:o], np.stack([np.sin(angle), np.cos(angle)], -1),
                               atol=1e-5)


def test_the_yaw_rate_command_steers_to_the_heading_and_a_resample_draws_a_new_one(sim):
    """Under env.commands.heading, every step (and every spawn) sets the yaw-rate command to
    clip(0.5 * wrap(heading - yaw), +-1) of the robot's new yaw; the heading lasts until the
    command timer draws another one with the planar command."""
    s = sim.reset_on(30, 0, np.arange(N) % sim.env.grid.num_cols)
    assert sim.cfg.commands.heading

    def expected(state):
        yaw = np.asarray(jax.vmap(lambda q: jnp.arctan2(2 * (q[0] * q[3] + q[1] * q[2]),
                                                        1 - 2 * (q[2] ** 2 + q[3] ** 2)))(state.data.qpos[:, 3:7]))
        err = np.angle(np.exp(1j * (_np(state.info.heading) - yaw)))
        return np.clip(0.5 * err, -1.0, 1.0)

    np.testing.assert_allclose(_np(s.info.command[:, 2]), expected(s), atol=1e-5)  # at the spawn
    timer = np.where(np.arange(N) < HALF, 1, 100)  # the first half resamples at this step
    s = _set_info(s, command_steps_left=timer, push_steps_left=10**6)
    out = sim.step(s, sim.zeros())
    assert not bool(out.done.any())
    np.testing.assert_allclose(_np(out.info.command[:, 2]), expected(out), atol=1e-5)
    same = _np(out.info.heading) == _np(s.info.heading)
    assert not same[:HALF].any() and same[HALF:].all()
    np.testing.assert_array_equal(_np(out.info.command[HALF:, :2]), _np(s.info.command[HALF:, :2]))



def test_a_held_heading_is_the_spawn_yaw_and_survives_a_resample(sim):
    """env.commands.heading_hold (what `eval --hold-heading` runs): a fresh episode's heading is its
    spawn yaw, so its first yaw-rate command is 0, and the command timer redraws the planar command
    but not the heading, the yaw rate steering back to it; without the hold a resample draws a new
    heading. Called eagerly on one env (no compile)."""
    from types import SimpleNamespace

    held = LocomotionEnv(sim.robot, dataclasses.replace(
        sim.cfg, commands=dataclasses.replace(sim.cfg.commands, heading_hold=True)), grid=sim.env.grid)
    key, level, col, origin = jax.random.PRNGKey(3), jnp.int32(0), jnp.int32(1), jnp.zeros(3)
    info = held._new_info(key, level, col, origin, jnp.float32(0.7))
    assert float(info.heading) == pytest.approx(0.7) and float(info.command[2]) == pytest.approx(0.0)

    nf = len(sim.robot.feet_sites)
    readout = SimpleNamespace(base=SimpleNamespace(yaw=jnp.float32(0.2)), foot_force=jnp.zeros((nf, 3)),
                              joint_vel=jnp.zeros(sim.nj))
    due = info.replace(command_steps_left=jnp.int32(1))  # the timer resamples at this step
    args = (jax.random.PRNGKey(4), jax.random.PRNGKey(5), due, readout, jnp.zeros(sim.nj), jnp.float32(0.0))
    out = held._advance(*args)
    assert int(out.command_steps_left) > 1  # resampled
    assert float(out.heading) == pytest.approx(0.7)
    assert float(out.command[2]) == pytest.approx(0.5 * (0.7 - 0.2), abs=1e-6)  # heading_stiffness 0.5
    assert float(sim.env._advance(*args).heading) != pytest.approx(0.7)  # unheld: a new heading
    with pytest.raises(ValueError, match="env.commands.heading_hold"):
        validate(dataclasses.replace(preset("go1", name="smoke"), env=dataclasses.replace(
            sim.cfg, commands=dataclasses.replace(sim.cfg.commands, heading=False, heading_hold=True))))

def _base_frame_y(qpos: np.ndarray, points: np.ndarray) -> np.ndarray:
    """[N, K] base-frame y of world points [N, K, 3] relative to the base, with MuJoCo's quaternion maths."""
    out = []
    for q, p in zip(qpos.astype(np.float64), points.astype(np.float64)):
        mat = np.zeros(9)
        mujoco.mju_quat2Mat(mat, q[3:7] / np.linalg.norm(q[3:7]))
        out.append(((p - q[:3]) @ mat.reshape(3, 3))[:, 1])
    return np.stack(out)


def test_feet_distance_reads_the_base_frame_with_the_left_foot_at_plus_y(sim):
    """Standing robots with random headings, one step: each paired foot's lateral position in the base
    frame (recomputed here from the foot sites and the base quaternion) has the left foot of every
    pair at +y and the right one at -y, and the feet-distance reward is
    w dt (1 - exp(-sum_i (y_i - y_i*)^2 / sigma^2)) with targets +stance_width / 2 (left), -stance_width / 2."""
    env, robot, p = sim.env, sim.robot, sim.cfg.rewards
    out = sim.step(sim.standing(13), sim.zeros())
    assert not bool(out.done.any())
    qpos = _np(out.data.qpos)
    yaw = np.arctan2(2 * (qpos[:, 3] * qpos[:, 6] + qpos[:, 4] * qpos[:, 5]), 1 - 2 * (qpos[:, 5]**2 + qpos[:, 6]**2))
    assert np.ptp(yaw) > 2.0  # headings differ: a world-frame y would not match
    pairs = np.asarray(robot.feet_left_right)  # [(left, right), ...]
    y = _base_frame_y(qpos, _np(out.data.site_xpos)[:, env.em.feet_sites])  # [N, nf]
    assert np.all(y[:, pairs[:, 0]] > 0.1) and np.all(y[:, pairs[:, 1]] < -0.1), y
    paired = y[:, pairs.reshape(-1)]  # left, right, left, right
    target = np.tile([robot.stance_width / 2, -robot.stance_width / 2], len(pairs))
    term = 1 - np.exp(-np.sum((paired - target) ** 2, axis=1) / p.feet_distance_sigma**2)
    np.testing.assert_allclose(_np(out.metrics["reward/feet_distance"]), p.feet_distance * term * env.dt,
                               rtol=1e-3, atol=1e-7)


def test_stance_velocity_penalty_follows_the_gait_clock(sim):
    """Twins held 0.3 m in the air (no contact) with the FR thigh swinging at 10 rad/s and the other
    legs still. At clock 0.25 the FR foot (offset 0) is in stance and its planar speed is penalised;
    at 0.75 it is in swing and the penalty all but vanishes. Both equal
    w dt mean_i c_i (1 - exp(-|v_i,xy|^2 / sigma)), c = desired_contact(clock before the step)."""
    env, robot, p = sim.env, sim.robot, sim.cfg.rewards
    s = _twins(sim.standing(14))
    s = _set_qpos(s, 2, s.data.qpos[:, 2] + 0.3)
    fr_thigh = env.em.dof_adr[robot.joint_names.index("FR_thigh_joint")]
    qvel = s.data.qvel.at[:, :6].set(0.0).at[:, fr_thigh].set(10.0)  # the base at rest (spawns get a kick)
    s = s.replace(data=s.data.replace(qvel=qvel))
    phase = np.where(np.arange(N) < HALF, 0.25, 0.75).astype(np.float32)
    out = sim.step(_set_info(s, gait_phase=phase), sim.zeros())
    assert not bool(out.done.any())
    for k in ("feet_swing_force", "feet_slide"):  # no foot touches the ground
        np.testing.assert_array_equal(_np(out.metrics[f"reward/{k}"]), 0.0)
    _, vel, _ = jax.vmap(env._feet)(out.data)
    speed2 = _np(vel[..., 0]) ** 2 + _np(vel[..., 1]) ** 2  # [N, nf]
    assert speed2[:, 0].min() > 0.05 and speed2[:, 0].min() > 10 * speed2[:, 1:].max(), speed2
    c = np.stack([_np(cmd.desired_contact(jnp.float32(ph), jnp.asarray(robot.gait_offsets), robot.stance_fraction,
                                          p.gait_kappa)) for ph in phase])
    np.testing.assert_allclose(c[:HALF, 0], 1.0, atol=1e-3)  # FR in stance at 0.25 ...
    np.testing.assert_allclose(c[HALF:, 0], 0.0, atol=1e-3)  # ... in swing at 0.75
    expected = p.feet_stance_velocity * env.dt * np.mean(c * (1 - np.exp(-speed2 / p.gait_velocity_sigma)), axis=1)
    got = _np(out.metrics["reward/feet_stance_velocity"])
    np.testing.assert_allclose(got, expected, rtol=1e-3, atol=1e-8)
    assert np.all(np.abs(got[:HALF]) > 5 * np.abs(got[HALF:])), got  # the FR foot dominates only in stance


# ====================================================================================== 7. compile once
def test_step_compiles_once(sim):
    """The shared jitted step is traced once in the whole module: fresh, stepped and auto-reset
    states all have the same avals (shape, dtype, weak type), so training never recompiles."""
    s0 = sim.reset_on(7, 0, np.arange(N))
    s1 = sim.step(s0, sim.zeros())
    s2 = sim.step(_set_qpos(s1, slice(3, 7), UPSIDE_DOWN), sim.zeros())  # every env resets
    assert bool(s2.terminated.all())
    s3 = sim.step(s2, sim.zeros())
    avals = [jax.tree.map(jax.typeof, s) for s in (s0, s1, s2, s3)]
    for a in avals[1:]:
        assert jax.tree.leaves(a) == jax.tree.leaves(avals[0])
    assert len(STEP_TRACES) == 1, f"step traced {len(STEP_TRACES)} times"
    if hasattr(sim.step, "_cache_size"):
        assert sim.step._cache_size() == 1


# ====================================================================================== 8. bad input
def test_unknown_robot_names_the_known_ones():
    with pytest.raises(ValueError, match="nope.*go1") as e:
        get_robot("nope")
    assert "g1" in str(e.value)


@pytest.mark.parametrize("override, field", [
    ("env.num_envs=0", "env.num_envs"),
    ("env.terrain.tread_range=(0,0.3)", "env.terrain.tread_range"),
    ("env.terrain.num_levels=0", "env.terrain.num_levels"),
    ("env.terrain.proportions=(0.5,0.5,0.5,0,0)", "env.terrain.proportions"),
    ("ppo.num_minibatches=3", "ppo.num_minibatches"),
])
def test_validate_names_the_bad_field(override, field):
    cfg = preset("go1", name="smoke")
    validate(cfg)
    with pytest.raises(ValueError, match=field.replace(".", r"\.")):
        validate(apply_overrides(cfg, [override]))


def test_unknown_override_lists_known_fields():
    with pytest.raises(ValueError, match="nope") as e:
        apply_overrides(preset("go1", name="smoke"), ["env.nope=1"])
    assert all(f in str(e.value) for f in ("num_envs", "terrain", "rewards"))


REWARD_PROFILES = Path(__file__).resolve().parents[1] / "experiments" / "rewards"
UNITREE_G1 = REWARD_PROFILES / "unitree_rl_gym_g1.set"


def test_override_files_apply_in_place_and_the_unitree_profile_is_a_clipped_positive_reward(tmp_path):
    """`@FILE` applies the file's lines where it stands (a later item wins); the unitree_rl_gym G1 file
    validates, rewards only tracking, staying alive and the gait's contact pattern, and has no
    termination penalty (legged_gym's scale 0) under the clip; a missing file is named."""
    g1 = preset("g1")
    cfg = apply_overrides(g1, [f"@{UNITREE_G1}", "ppo.entropy_coef=0.005"])
    validate(cfg)
    r = cfg.env.rewards
    assert {k for k, w in r.weights().items() if w > 0} == {"tracking_lin_vel", "tracking_ang_vel", "alive",
                                                            "feet_contact_phase"}
    assert (r.tracking_lin_vel, r.alive, r.terminated, r.only_positive_total) == (1.0, 0.15, 0.0, True)
    assert cfg.ppo.entropy_coef == 0.005 and cfg.network.init_log_std == pytest.approx(math.log(0.8), abs=1e-4)
    (tmp_path / "a.set").write_text("# a comment\n\nenv.num_envs=8  # trailing comment\nppo.entropy_coef=0.1\n")
    both = apply_overrides(g1, ["env.num_envs=4", f"@{tmp_path / 'a.set'}", "ppo.entropy_coef=0.2"])
    assert (both.env.num_envs, both.ppo.entropy_coef) == (8, 0.2)
    with pytest.raises(ValueError, match="override file .*missing.set.* cannot be read"):
        apply_overrides(g1, [f"@{tmp_path / 'missing.set'}"])
    (tmp_path / "bad.set").write_text("env.rewards.nope=1\n")
    with pytest.raises(ValueError, match="unknown config field 'env.rewards.nope'"):
        apply_overrides(g1, [f"@{tmp_path / 'bad.set'}"])


def test_alive_only_profile_rewards_survival_alone():
    """experiments/rewards/alive_only.set (a diagnostic): every weight but `alive` is 0 on both robots,
    no clip, no termination penalty, so the step reward of a standing robot is exactly +1 x dt."""
    for robot in ("go1", "g1"):
        cfg = apply_overrides(preset(robot), [f"@{REWARD_PROFILES / 'alive_only.set'}"])
        validate(cfg)
        r = cfg.env.rewards
        assert {k: w for k, w in r.weights().items() if w != 0} == {"alive": 1.0}
        assert not r.only_positive_total and r.negative_sigma == 0


def test_each_robot_takes_the_exp_form_of_the_total_by_default():
    """Both robots' step reward is r_pos * exp(r_neg / 0.5) by default: under legged_gym's clip
    97-100 % of the G1's and 99-100 % of the Go1's steps paid 0 on a GPU and their action std ran
    away, and the plain sum taught the G1 to fall (docs/DESIGN.md, "reward scaling"). Checked on the
    reward each preset computes for the same terms, penalties outweighing tracking: a positive
    share of the tracking reward, where the clip (asked for explicitly) pays 0."""
    terms = {k: jnp.float32(0.0) for k in ALL_REWARD_TERMS} | {
        "tracking_lin_vel": jnp.float32(0.5), "feet_distance": jnp.float32(0.1), "joint_acc": jnp.float32(2e6)}
    dt = 0.02
    for robot in ("g1", "go1"):
        cfg = validate(preset(robot))
        r = cfg.env.rewards
        assert (r.only_positive_total, r.negative_sigma) == (False, 0.5), robot
        pos = r.tracking_lin_vel * 0.5 * dt
        neg = (r.feet_distance * 0.1 + r.joint_acc * 2e6) * dt
        assert pos + neg < 0 < pos
        assert float(total_reward(terms, r, dt)[0]) == pytest.approx(pos * math.exp(neg / 0.5), rel=1e-5), robot
        clip = validate(apply_overrides(cfg, ["env.rewards.only_positive_total=true", "env.rewards.negative_sigma=0"]))
        assert float(total_reward(terms, clip.env.rewards, dt)[0]) == 0.0, robot


def test_a_config_saved_before_the_exp_form_reads_its_own_form():
    """A config.json written before `negative_sigma` existed (the clip was every run's form then)
    reads the clip, not today's default, so that an old run resumes under what it trained with."""
    data = to_dict(preset("go1"))
    del data["env"]["rewards"]["negative_sigma"]
    data["env"]["rewards"]["only_positive_total"] = True
    old = validate(from_dict(TrainConfig, data)).env.rewards
    assert (old.only_positive_total, old.negative_sigma) == (True, 0.0)
    del data["env"]["rewards"]["only_positive_total"]
    assert from_dict(TrainConfig, data).env.rewards.only_positive_total is True


@pytest.mark.skipif(warp_status()[0], reason="warp-lang is installed: tests/test_warp.py runs the env on MJX-Warp")
def test_env_refuses_the_warp_impl_without_warp():
    cfg = apply_overrides(preset("go1", name="smoke"), ["env.physics.impl=warp"]).env
    with pytest.raises(ValueError, match="impl.*warp-lang"):
        LocomotionEnv(get_robot("go1"), cfg)


# ====================================================================================== 9. randomisation
def test_sample_domain_differs_between_keys_within_ranges(sim):
    """Two keys give different foot friction, masses, gains; every factor lies in its range; the
    inertia shares its body's mass factor; what is not randomised keeps its nominal value."""
    em, r = sim.env.em, sim.cfg.randomization
    nom = dr.nominal_domain(em, r)
    d1, d2 = (dr.sample_domain(jax.random.PRNGKey(k), em, r) for k in (1, 2))
    feet, dof = em.foot_geoms, em.dof_adr
    heavy = _np(nom.body_mass) > 0
    for d in (d1, d2):
        mu = _np(d.geom_friction)[feet, 0]
        assert np.all(mu == mu[0]) and min(r.friction[0], r.dynamic_friction[0]) <= mu[0] <= r.friction[1]
        others = np.setdiff1d(np.arange(em.mj_model.ngeom), feet)
        np.testing.assert_array_equal(_np(d.geom_friction)[others], _np(nom.geom_friction)[others])
        mass = _np(d.body_mass)[heavy] / _np(nom.body_mass)[heavy]
        assert np.all((mass >= r.mass_factor[0]) & (mass <= r.mass_factor[1]))
        inertia = _np(d.body_inertia)[heavy] / _np(nom.body_inertia)[heavy]
        np.testing.assert_allclose(inertia, mass[:, None] * np.ones(3), rtol=1e-5)
        for name, (lo, hi) in [("kp", r.kp_factor), ("kd", r.kd_factor), ("joint_friction", r.joint_friction_factor)]:
            f = _np(getattr(d, name)) / _np(getattr(nom, name))
            assert np.all((f >= lo * (1 - 1e-5)) & (f <= hi * (1 + 1e-5))), name
        arm = _np(d.dof_armature)[dof] / _np(nom.dof_armature)[dof]
        assert np.all((arm >= r.armature_factor[0] * (1 - 1e-5)) & (arm <= r.armature_factor[1] * (1 + 1e-5)))
        np.testing.assert_array_equal(_np(d.dof_armature)[:6], _np(nom.dof_armature)[:6])  # free joint
    for name in ("body_mass", "kp", "kd", "joint_friction"):
        assert not np.allclose(_np(getattr(d1, name)), _np(getattr(d2, name))), name
    assert _np(d1.geom_friction)[feet[0], 0] != _np(d2.geom_friction)[feet[0], 0]


def test_disabled_randomisation_gives_the_nominal_model(sim):
    """enabled=False: sample_domain is the model's own masses / inertias, the robot's PD gains,
    the default joint friction, and pushes are zero."""
    em, r = sim.env.em, dataclasses.replace(sim.cfg.randomization, enabled=False)
    d = dr.sample_domain(jax.random.PRNGKey(3), em, r)
    jax.tree.map(np.testing.assert_array_equal, d, dr.nominal_domain(em, r))
    np.testing.assert_allclose(_np(d.body_mass), em.mj_model.body_mass, rtol=1e-6)
    np.testing.assert_allclose(_np(d.body_inertia), em.mj_model.body_inertia, rtol=1e-6)
    np.testing.assert_array_equal(_np(d.kp), np.asarray(sim.robot.kp, np.float32))
    np.testing.assert_array_equal(_np(d.kd), np.asarray(sim.robot.kd, np.float32))
    np.testing.assert_allclose(_np(d.joint_friction), r.default_joint_friction)
    kick, wrench = dr.sample_push(jax.random.PRNGKey(3), r)
    assert not np.any(_np(kick)) and not np.any(_np(wrench))


def test_resets_draw_a_domain_per_env(sim):
    """Every env of a reset batch gets its own physical parameters."""
    kp = _np(sim.reset_on(8, 0, np.arange(N)).info.domain.kp)
    assert len({tuple(row) for row in kp}) == N


def test_push_kicks_the_base_and_holds_a_wrench(sim):
    """Twins: one with its push timer run out, one without. The pushed one's base velocity differs
    after the step, its timer is redrawn in push_interval_s / dt and a wrench is held for
    push_force_duration_s; the other's timer counts down by one and no wrench is held."""
    env, r = sim.env, sim.cfg.randomization
    s = _twins(sim.standing(9, 0, np.arange(N)))
    s = _set_info(s, push_steps_left=np.where(np.arange(N) < HALF, 0, 1000))
    out = sim.step(s, sim.zeros())
    pushed = slice(0, HALF)
    dv = _np(out.data.qvel)[:HALF, :2] - _np(out.data.qvel)[HALF:, :2]
    assert np.all(np.linalg.norm(dv, axis=-1) > 0.05), dv
    timer = _np(out.info.push_steps_left)
    lo, hi = (round(t / env.dt) for t in r.push_interval_s)
    assert np.all((timer[pushed] >= lo) & (timer[pushed] <= hi)), timer
    np.testing.assert_array_equal(timer[HALF:], 999)
    hold = env._force_steps
    assert hold == round(r.push_force_duration_s / env.dt)
    np.testing.assert_array_equal(_np(out.info.force_steps_left), np.where(np.arange(N) < HALF, hold - 1, 0))
    wrench = _np(out.info.push_wrench)
    assert np.all(np.abs(wrench[pushed]).max(-1) > 0) and np.all(np.abs(wrench[pushed]) <= r.push_force)
    np.testing.assert_array_equal(wrench[HALF:], 0.0)

    left = [_np(st.info.force_steps_left)[:HALF] for st in sim.rollout(out, hold)]
    expected = [np.full(HALF, max(hold - 2 - t, 0)) for t in range(hold)]
    np.testing.assert_array_equal(np.stack(left), np.stack(expected))


# ====================================================================================== 10. curriculum
def test_walking_far_promotes_and_respawns_on_the_harder_tile(sim):
    """A robot truncated more than tile/2 from its spawn point goes up one level and respawns at
    the centre of the harder tile of its column (past the top level: a random level)."""
    levels = np.array([0, 1, 2, 0, 1, 2, 0, 3])
    cols = np.arange(N)
    s = sim.standing(10, levels, cols)
    far = sim.cfg.terrain.tile_size / 2 + 0.3
    origin = s.data.qpos[:, :3] - jnp.array([far, 0.0, 0.0])
    s = _set_info(s, origin=origin, step=sim.env._episode_steps - 1)
    out = sim.step(s, sim.zeros())
    assert bool(out.truncated.all())
    _assert_fresh_spawn(sim, out, levels[:-1] + 1, cols[:-1], envs=slice(0, N - 1))
    assert 0 <= int(out.info.level[-1]) <= sim.top_level


# ====================================================================================== 11. physics
def _flat_level0(sim: Sim) -> bool:
    g = sim.env.grid
    x0 = g.origin_xy[0]
    j = int(round((g.tile_size - x0) / g.resolution))  # columns of level 0 (x < tile_size)
    return bool(np.all(g.heights[:, :j] == 0.0))


def test_go1_stands_for_2s_with_zero_actions_on_flat_ground(sim):
    """Nominal Go1, no pushes, zero actions on the (flat) level-0 tiles: 2 s without a fall, base
    within 18 deg of upright and above 0.2 m, feet still, the four feet carrying the weight."""
    assert _flat_level0(sim)
    state = sim.standing(11, 0, np.arange(N))
    gz, height = [], []
    for state in sim.rollout(state, 100):
        assert not bool(state.done.any())
        gz.append(_gravity_z(state))
        height.append(_np(state.data.qpos[:, 2]))
    assert np.max(gz) < -0.95, np.max(gz, 0)
    assert np.min(height[25:]) > 0.2, np.min(height, 0)
    force = _np(jax.vmap(sim.env._foot_forces)(state.data))
    weight = sim.env.em.total_mass * 9.81
    np.testing.assert_allclose(force[..., 2].sum(-1), weight, rtol=0.1)
    assert np.all(force[..., 2] > 5.0), force[..., 2]
    _, foot_vel, _ = jax.vmap(sim.env._feet)(state.data)
    assert np.abs(_np(foot_vel)).max() < 0.1


# ====================================================================================== the fall test's height
def test_a_pelvis_over_the_riser_it_climbs_is_not_a_fall_but_one_lying_on_the_stairs_is():
    """The G1 of 2820 in native MuJoCo at a 16.7 cm riser (twenty-fourth session): pelvis at 0.611 m,
    one foot on the lower tread (0), the other lifted above the upper one (0.167). Over the ground
    under the base that is 0.444 m, below the G1's 0.45: "fallen" while it climbs. Over the lowest
    ground under the feet it is 0.611 m. A G1 lying on the upper tread (pelvis 0.25 m, a foot on
    the lower one) is low either way."""
    from types import SimpleNamespace

    h = get_robot("g1").termination_height

    def height(over: str, base_z: float, base_ground: float, feet_z, feet_ground) -> float:
        feet_z, feet_ground = jnp.asarray(feet_z), jnp.asarray(feet_ground)
        readout = SimpleNamespace(base=SimpleNamespace(pos=jnp.array([1.5, 0.0, base_z])),
                                  base_height=jnp.asarray(base_z - base_ground),
                                  foot_pos=jnp.stack([jnp.zeros(2), jnp.zeros(2), feet_z], axis=1),
                                  foot_height=feet_z - feet_ground)
        env = SimpleNamespace(cfg=SimpleNamespace(fall_height_over=over))
        return float(LocomotionEnv.fall_height(env, readout))

    climbing = dict(base_z=0.611, base_ground=0.167, feet_z=[0.0, 0.272], feet_ground=[0.0, 0.167])
    assert height("base", **climbing) == pytest.approx(0.444) and height("base", **climbing) < h
    assert height("feet", **climbing) == pytest.approx(0.611) and height("feet", **climbing) > h
    lying = dict(base_z=0.25, base_ground=0.167, feet_z=[0.02, 0.3], feet_ground=[0.0, 0.167])
    assert height("base", **lying) < h and height("feet", **lying) < h
    # stairs down: the feet below the base's tread, so the feet's test is the less strict one there
    down = dict(base_z=0.40, base_ground=0.0, feet_z=[-0.167, -0.1], feet_ground=[-0.167, -0.167])
    assert height("feet", **down) > height("base", **down)
