"""`LocomotionEnv`: blind legged locomotion on a curriculum heightfield, brax `Env` interface.

`reset(rng) -> EnvState` and `step(state, action) -> EnvState` act on ONE env; batch them with
`jax.vmap` (the trainer does). Both are pure and jittable; `step` auto-resets finished envs
with fresh randomness after the curriculum update, so a robot really moves to its new tile.

One control step (20 ms):
  1. pushes: on the push timer, kick the base velocity and start a force/torque;
  2. action -> joint targets q0 + scale * a; 4 substeps of 5 ms, each recomputing the PD torque
     kp (q* - q) - kd qdot - mu tanh(qdot / 0.05), clipped to the URDF effort limits;
  3. foot contact forces (the feet's MuJoCo contact sensors, the same on MJX's JAX and Warp
     implementations), feet, rewards (every term), termination (tilt, base too low, a failed
     physics step) and truncation (20 s time limit, edge of the terrain), kept apart;
  4. command resample, gait clock; the reconstruction target y_{t+1} of this transition
     (before any reset);
  5. auto-reset of done envs (curriculum level update, new spawn, new domain parameters).
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
from brax.envs.base import Env
from mujoco import mjx

from swaqjax.settings import ALL_REWARD_TERMS, EnvConfig
from swaqjax.env import backend
from swaqjax.env import commands as cmd
from swaqjax.env import observations as ob
from swaqjax.env import randomize as dr
from swaqjax.env.mjx_stages import step_function
from swaqjax.env.model import CONTACT_SLOTS, SLOT_SIZE, EnvModel, build_env_model
from swaqjax.env.rewards import RewardContext, compute_terms, total_reward
from swaqjax.robots.spec import RobotSpec
from swaqjax.terrain import TerrainGrid, generate, scan_points, terrain_height, to_device, update_levels
from swaqjax.types import DomainParams, EnvState, LocoInfo

ACTION_CLIP = 10.0  # actions are clipped to +-10 before scaling (rsl_rl clip_actions)
JOINT_FRICTION_VEL = 0.05  # [rad/s] smoothing of the Coulomb joint-friction torque
SPAWN_JOINT_NOISE = 0.1  # [rad] uniform noise on the initial joint angles
SPAWN_VEL_NOISE = 0.5  # [m/s], [rad/s] uniform noise on the initial base velocity

METRIC_KEYS = tuple(f"reward/{k}" for k in ALL_REWARD_TERMS) + (
    "episode/return",
    "episode/length",
    "episode/done",
    "episode/terminated",
    "episode/truncated",
    "tracking/vx_error",
    "physics/failed",
    "physics/contacts",  # the most contacts active at once in the step's substeps (0 on MJX-Warp)
    "physics/contacts_capped",  # 1: a substep filled every slot env.physics.max_contacts kept
)


class Readout(NamedTuple):
    """One env's stepped physics as the rewards, the termination and the metrics read it (world
    frame unless said; heights over the terrain under the point)."""

    base: ob.BaseState
    joint_pos: jax.Array  # [nj] rad, action order
    joint_vel: jax.Array  # [nj] rad/s
    foot_pos: jax.Array  # [nf, 3] m, sole sites
    foot_vel: jax.Array  # [nf, 3] m/s
    foot_rot: jax.Array  # [nf, 3, 3] sole-site rotations
    foot_force: jax.Array  # [nf, 3] N, contact force on each foot
    foot_height: jax.Array  # [nf] m
    base_height: jax.Array  # [] m
    valid: jax.Array  # [] bool: qpos and qvel finite, every |qvel| <= env.physics.max_speed


def _yaw_quat(yaw: jax.Array) -> jax.Array:
    return jnp.array([jnp.cos(yaw / 2), 0.0, 0.0, jnp.sin(yaw / 2)])


class LocomotionEnv(Env):
    """Blind locomotion of `robot` on the terrain grid of `cfg.terrain` (or a given grid)."""

    def __init__(self, robot: RobotSpec, cfg: EnvConfig, grid: TerrainGrid | None = None, worlds: int | None = None):
        """`worlds`: how many envs step together in one batch and so share MJX-Warp's contact array
        (default `cfg.num_envs`; S seeds vmapped in one program: S x num_envs). No effect on the JAX impl."""
        cfg = backend.with_resolved_impl(cfg)  # "auto" -> "jax" | "warp"; ValueError if warp is missing
        self.robot = robot
        self.cfg = cfg
        self.worlds = cfg.num_envs if worlds is None else int(worlds)
        self.grid = grid if grid is not None else generate(cfg.terrain)
        self.terrain = to_device(self.grid)
        self.em: EnvModel = build_env_model(robot, self.grid, cfg.physics)
        self._step = step_function(self.em.hfield_sphere)  # mjx.step, or with env/terrain_contact.py's collider
        m = self.em.mj_model
        self._points = jnp.asarray(scan_points(robot.scan_x, robot.scan_y), jnp.float32)
        self._noise = ob.noise_scale(robot.num_joints, cfg.noise)
        self._offsets = jnp.asarray(robot.gait_offsets, jnp.float32)
        half = robot.stance_width / 2
        self._feet_y_target = jnp.asarray([half, -half] * len(robot.feet_left_right), jnp.float32)
        lo, hi = self.em.joint_range[:, 0], self.em.joint_range[:, 1]
        mid, half = (lo + hi) / 2, (hi - lo) / 2 * cfg.rewards.soft_joint_limit
        self._soft_limits = jnp.asarray(np.stack([mid - half, mid + half], -1))
        self._splay = np.asarray([robot.joint_names.index(j) for j in robot.splay_joints], np.int32)
        self._splay_default = jnp.asarray(np.asarray(robot.default_pose, np.float32)[self._splay])
        self._base_height_target = cfg.rewards.base_height_target or robot.standing_height
        self._feet_bodies = np.asarray(m.site_bodyid[self.em.feet_sites])
        self._root_body = int(m.body_rootid[self.em.base_body])
        self._qpos0 = jnp.asarray(m.qpos0, jnp.float32)
        nrow, ncol = self.grid.heights.shape
        x0, y0 = self.grid.origin_xy
        margin = cfg.edge_margin
        self._bounds = (x0 + margin, x0 + (ncol - 1) * self.grid.resolution - margin,
                        y0 + margin, y0 + (nrow - 1) * self.grid.resolution - margin)
        self._episode_steps = cfg.physics.episode_steps
        self._resample_steps = cmd.resample_steps(cfg.commands, cfg.physics.ctrl_dt)
        self._force_steps = max(int(round(cfg.randomization.push_force_duration_s / cfg.physics.ctrl_dt)), 1)

    # ------------------------------------------------------------------ brax Env interface
    @property
    def observation_size(self) -> dict[str, int]:
        o = 9 + 3 * self.robot.num_joints + 2
        p = self.robot.num_scan
        return {"policy": o, "critic": o + 3 + p, "height_scan": p}

    @property
    def action_size(self) -> int:
        return self.robot.num_joints

    @property
    def backend(self) -> str:
        return "mjx"

    @property
    def target_dims(self) -> dict[str, int]:
        return ob.target_dims(self.observation_size["policy"], self.robot.num_scan)

    @property
    def dt(self) -> float:
        return self.cfg.physics.ctrl_dt

    @property
    def impl(self) -> str:
        """The MJX implementation this env steps with: "jax" or "warp"."""
        return self.em.impl

    def make_data(self) -> mjx.Data:
        """One env's fresh mjx.Data (MJX-Warp: contact slots for `worlds` envs in all, so batch
        this env over at most that many; more overflow, which `check_overflow` reports)."""
        return backend.make_data(self.em.mj_model, self.em.mjx_model, self.impl, self.worlds, self.em.capacity)

    def check_overflow(self, data: mjx.Data, where: str) -> None:
        """CapacityOverflow if MJX-Warp dropped contacts or rows in the batched `data` (no-op for JAX)."""
        backend.check_overflow(data, self.em.capacity, self.em.capacity_bound, where)

    # ------------------------------------------------------------------ reset
    def _spawn(self, key: jax.Array, level: jax.Array, col: jax.Array) -> tuple[jax.Array, jax.Array, jax.Array]:
        """(qpos, qvel, origin) of a robot standing at the centre of tile (level, col)."""
        k1, k2, k3, k4 = jax.random.split(key, 4)
        jitter = self.cfg.terrain.spawn_jitter
        xy = self.terrain.tile_centers[level, col, :2] + jax.random.uniform(k1, (2,), minval=-jitter, maxval=jitter)
        ground = terrain_height(self.terrain, xy)
        origin = jnp.concatenate([xy, ground[None]])
        yaw = jax.random.uniform(k2, (), minval=-jnp.pi, maxval=jnp.pi)
        qpos = self._qpos0.at[:3].set(origin + jnp.array([0.0, 0.0, self.robot.init_base_height]))
        qpos = qpos.at[3:7].set(_yaw_quat(yaw))
        nj = self.robot.num_joints
        joints = jnp.asarray(self.em.default_pose) + jax.random.uniform(
            k3, (nj,), minval=-SPAWN_JOINT_NOISE, maxval=SPAWN_JOINT_NOISE)
        qpos = qpos.at[self.em.qpos_adr].set(joints)
        qvel = jnp.zeros(self.em.mj_model.nv).at[:6].set(
            jax.random.uniform(k4, (6,), minval=-SPAWN_VEL_NOISE, maxval=SPAWN_VEL_NOISE))
        return qpos, qvel, origin

    def _new_info(self, key: jax.Array, level: jax.Array, col: jax.Array, origin: jax.Array,
                  yaw: jax.Array) -> LocoInfo:
        """The task state of a fresh episode whose robot spawned at `origin` facing `yaw` [rad]."""
        k_cmd, k_phase, k_push, k_dom, k_next = jax.random.split(key, 5)
        r = self.cfg.randomization
        heading = yaw if self.cfg.commands.heading_hold else cmd.sample_heading(jax.random.fold_in(k_cmd, 1))
        return LocoInfo(
            rng=k_next,
            step=jnp.zeros((), jnp.int32),
            command=cmd.steer(cmd.sample_command(k_cmd, self.cfg.commands), heading, yaw, self.cfg.commands),
            command_steps_left=jnp.asarray(self._resample_steps, jnp.int32),
            heading=heading,
            gait_phase=jax.random.uniform(k_phase, ()),
            level=level.astype(jnp.int32),
            col=col.astype(jnp.int32),
            origin=origin,
            push_steps_left=dr.push_interval_steps(k_push, r, self.dt),
            force_steps_left=jnp.zeros((), jnp.int32),
            push_wrench=jnp.zeros(6),
            last_action=jnp.zeros(self.robot.num_joints),
            last_joint_vel=jnp.zeros(self.robot.num_joints),
            feet_air_time=jnp.zeros(self.robot.num_feet),
            episode_return=jnp.zeros(()),
            domain=dr.sample_domain(k_dom, self.em, r),
            judged=jnp.ones((), bool),
        )

    def reset(self, rng: jax.Array) -> EnvState:
        """A new episode on a random column at a level in [0, max_init_level]."""
        k_level, k_col, k_tile = jax.random.split(rng, 3)
        t = self.cfg.terrain
        level = jax.random.randint(k_level, (), 0, t.max_init_level + 1)
        col = jax.random.randint(k_col, (), 0, self.grid.num_cols)
        return self.reset_on(k_tile, level, col)

    def reset_on(self, rng: jax.Array, level: jax.Array, col: jax.Array) -> EnvState:
        """A new episode at the centre of tile (level, col) (evaluation uses this directly)."""
        k_spawn, k_info = jax.random.split(rng)
        level, col = jnp.asarray(level, jnp.int32), jnp.asarray(col, jnp.int32)
        qpos, qvel, origin = self._spawn(k_spawn, level, col)
        info = self._new_info(k_info, level, col, origin, ob.yaw_of(qpos[3:7]))
        data = self.make_data().replace(qpos=qpos, qvel=qvel)
        obs, clean, base, scan_rel = self._observe(qpos, qvel, info)
        zero = jnp.zeros(())
        return EnvState(
            data=data,
            obs=obs,
            reward=zero,
            terminated=jnp.zeros((), bool),
            truncated=jnp.zeros((), bool),
            target=ob.reconstruction_target(base, clean, scan_rel),
            metrics={k: zero for k in METRIC_KEYS},
            info=info,
        )

    # ------------------------------------------------------------------ observation
    def _observe(self, qpos: jax.Array, qvel: jax.Array, info: LocoInfo):
        """(obs dict, clean policy obs, base state, relative scan) of a state."""
        base = ob.base_state(qpos, qvel)
        clean = ob.clean_policy_obs(
            base, qpos[self.em.qpos_adr], qvel[self.em.dof_adr], jnp.asarray(self.em.default_pose),
            info.command, info.last_action, info.gait_phase, self.cfg.noise)
        scan_rel = ob.scan(self.terrain, base, self._points, self.cfg.noise.height_scan_clip)
        key = jax.random.fold_in(info.rng, 1)
        obs = {
            "policy": ob.add_noise(key, clean, self._noise),
            "critic": ob.critic_obs(clean, base, scan_rel, self.robot.init_base_height, self.cfg.noise),
            "height_scan": (scan_rel + self.robot.init_base_height) * self.cfg.noise.scale_height,
        }
        return obs, clean, base, scan_rel

    # ------------------------------------------------------------------ physics
    def pre_physics(self, state: EnvState, action: jax.Array) -> tuple[jax.Array, mjx.Data, LocoInfo]:
        """What `step` does before its physics: (the action clipped to +-ACTION_CLIP, the data and
        info after this step's push)."""
        data, info = self._push(state.data, state.info)
        return jnp.clip(action, -ACTION_CLIP, ACTION_CLIP), data, info

    def pd_targets(self, action: jax.Array) -> jax.Array:
        """[nj] rad: the PD law's joint targets q0 + action_scale * action (`action` clipped)."""
        return jnp.asarray(self.em.default_pose) + self.robot.action_scale * action

    def _physics(self, data: mjx.Data, action: jax.Array,
                 info: LocoInfo) -> tuple[mjx.Data, jax.Array, tuple[jax.Array, jax.Array]]:
        """Four PD substeps: (the new data, the last substep's torques [nj], (the most contacts
        active in one substep [] int32, whether a substep filled every slot `env.physics.max_contacts`
        kept [] bool): `backend.contact_usage`)."""
        model, targets = dr.apply_domain(self.em.mjx_model, info.domain), self.pd_targets(action)

        def substep(d, _):
            d, tau = self.pd_substep(model, d, targets, info.domain)
            return d, (tau, backend.contact_usage(d, self.em.capped_slots, self.em.max_contacts))

        data, (taus, (active, capped)) = jax.lax.scan(substep, data, None, length=self.cfg.physics.substeps)
        return data, taus[-1], (jnp.max(active), jnp.any(capped))

    def pd_substep(self, model: mjx.Model, data: mjx.Data, targets: jax.Array,
                   dom: DomainParams) -> tuple[mjx.Data, jax.Array]:
        """One physics substep of one env under the PD law toward `targets` [nj] (`pd_targets`):
        (the stepped data, the torques [nj] N m). `model`: the env's model with the domain `dom`
        applied (`randomize.apply_domain`). The env's `step` runs `physics.substeps` of them;
        diagnostics (experiments/warp_blowup.py) run them one at a time."""
        em = self.em
        q, qd = data.qpos[em.qpos_adr], data.qvel[em.dof_adr]
        tau = dom.kp * (targets - q) - dom.kd * qd - dom.joint_friction * jnp.tanh(qd / JOINT_FRICTION_VEL)
        tau = jnp.clip(tau, -jnp.asarray(em.effort_limit), jnp.asarray(em.effort_limit))
        return self._step(model, data.replace(ctrl=tau)), tau

    def _foot_forces(self, data: mjx.Data) -> jax.Array:
        """[nf, 3] world-frame contact force on each foot [N], from the feet's contact sensors.

        Each slot holds (f, n, t): the force the foot geom exerts on the terrain in the contact
        frame (n, t, n x t), the frame pointing away from the foot; the foot feels the opposite.
        """
        em = self.em
        adr = em.contact_sensor_adr[:, None] + np.arange(CONTACT_SLOTS * SLOT_SIZE)[None]
        s = data.sensordata[adr].reshape(len(em.contact_sensor_adr), CONTACT_SLOTS, SLOT_SIZE)
        f, n, t = s[..., 0:3], s[..., 3:6], s[..., 6:9]
        on_terrain = f[..., 0:1] * n + f[..., 1:2] * t + f[..., 2:3] * jnp.cross(n, t)  # [k, slots, 3]
        return jax.ops.segment_sum(-on_terrain.sum(1), jnp.asarray(em.contact_sensor_foot),
                                   num_segments=self.robot.num_feet)

    def feet_readout(self, data: mjx.Data) -> tuple[jax.Array, jax.Array]:
        """(sole positions [nf, 3] world m, contact forces [nf, 3] world N) of one env's stepped
        `data`: what the last physics substep saw (an auto-reset keeps both, as it replaces only
        qpos, qvel, the warm start and the applied forces). For analyses; the rewards read the same."""
        return data.site_xpos[self.em.feet_sites], self._foot_forces(data)

    def splay(self, joint_pos: jax.Array) -> jax.Array:
        """[ns] the `RobotSpec.splay_joints` (hip roll / yaw, or abduction) off the default pose [rad],
        from one env's joint angles [nj] in action order: what the `hip_pos` term squares."""
        return joint_pos[self._splay] - self._splay_default

    def _feet(self, data: mjx.Data):
        """(positions [nf, 3], velocities [nf, 3], rotations [nf, 3, 3]) of the sole sites."""
        sites = self.em.feet_sites
        pos = data.site_xpos[sites]
        cvel = data.cvel[self._feet_bodies]
        vel = cvel[:, 3:] + jnp.cross(cvel[:, :3], pos - data.subtree_com[self._root_body])
        return pos, vel, data.site_xmat[sites].reshape(-1, 3, 3)

    # ------------------------------------------------------------------ step
    def step(self, state: EnvState, action: jax.Array) -> EnvState:
        """One control step of one env: the five phases of the module docstring."""
        action, data, info = self.pre_physics(state, action)
        data, tau, (contacts, capped) = self._physics(data, action, info)
        s = self._readout(data)
        terminated, truncated = self._episode_end(s, info)
        reward, weighted = self._reward(s, info, action, tau, terminated)

        k_cmd, k_reset, k_curr, k_next = jax.random.split(info.rng, 4)
        stepped = self._advance(k_cmd, k_next, info, s, action, reward)
        qpos = jnp.where(s.valid, data.qpos, self._qpos0)  # no failed state reaches the target (it resets)
        qvel = jnp.where(s.valid, data.qvel, 0.0)
        _, clean_next, base_next, scan_next = self._observe(qpos, qvel, stepped)
        target = jnp.where(s.valid, ob.reconstruction_target(base_next, clean_next, scan_next), 0.0)

        done = terminated | truncated
        data, new_info = self._auto_reset(k_reset, k_curr, data, qpos, qvel, info, stepped, s, done)
        obs, _, _, _ = self._observe(data.qpos, data.qvel, new_info)

        metrics = {f"reward/{k}": v for k, v in weighted.items()}
        metrics.update({
            "episode/return": jnp.where(done, info.episode_return + reward, 0.0),
            "episode/length": jnp.where(done, stepped.step, 0).astype(jnp.float32),
            "episode/done": done.astype(jnp.float32),
            "episode/terminated": terminated.astype(jnp.float32),
            "episode/truncated": truncated.astype(jnp.float32),
            "tracking/vx_error": jnp.abs(info.command[0] - s.base.lin_vel[0]),
            "physics/failed": (~s.valid).astype(jnp.float32),
            "physics/contacts": contacts.astype(jnp.float32),
            "physics/contacts_capped": capped.astype(jnp.float32),
        })
        return EnvState(data=data, obs=obs, reward=reward, terminated=terminated, truncated=truncated,
                        target=target, metrics=metrics, info=new_info)

    def _readout(self, data: mjx.Data) -> Readout:
        """What the rewards, the termination and the metrics read of the stepped `data`."""
        qpos, qvel = data.qpos, data.qvel
        base = ob.base_state(qpos, qvel)
        foot_pos, foot_vel, foot_rot = self._feet(data)
        return Readout(
            base=base, joint_pos=qpos[self.em.qpos_adr], joint_vel=qvel[self.em.dof_adr],
            foot_pos=foot_pos, foot_vel=foot_vel, foot_rot=foot_rot, foot_force=self._foot_forces(data),
            foot_height=foot_pos[:, 2] - terrain_height(self.terrain, foot_pos[:, :2]),
            base_height=base.pos[2] - terrain_height(self.terrain, base.pos[:2]),
            valid=jnp.all(jnp.isfinite(qpos)) & jnp.all(jnp.abs(qvel) <= self.cfg.physics.max_speed),
        )

    def fall_height(self, s: Readout) -> jax.Array:
        """[] m: the base's height that the fall test reads (`env.fall_height_over`): over the lowest
        of the terrain heights under the feet ("feet": where the robot stands, so a pelvis over a
        riser it is climbing is not low), or over the terrain under the base ("base")."""
        if self.cfg.fall_height_over == "base":
            return s.base_height
        ground_under_feet = s.foot_pos[:, 2] - s.foot_height  # [nf] the terrain height under each foot
        return s.base.pos[2] - jnp.min(ground_under_feet)

    def _episode_end(self, s: Readout, info: LocoInfo) -> tuple[jax.Array, jax.Array]:
        """(terminated: a fall (tilt, base too low) or a failed physics step (`Readout.valid`);
        truncated: the time limit or the edge of the terrain, unless terminated) as [] bools."""
        fell = (s.base.gravity[2] > -self.cfg.tilt_termination) | (self.fall_height(s) < self.robot.termination_height)
        terminated = fell | ~s.valid
        x0, x1, y0, y1 = self._bounds
        pos = s.base.pos
        off_field = (pos[0] < x0) | (pos[0] > x1) | (pos[1] < y0) | (pos[1] > y1)
        truncated = ((info.step + 1 >= self._episode_steps) | off_field) & ~terminated
        return terminated, truncated

    def _reward(self, s: Readout, info: LocoInfo, action: jax.Array, tau: jax.Array,
                terminated: jax.Array) -> tuple[jax.Array, dict[str, jax.Array]]:
        """(the step's reward [], each term's weighted contribution {name: []}); a failed physics
        step (NaN, or a speed above env.physics.max_speed: MJX-Warp's capsule-heightfield collider
        emits contacts metres deep now and then, which launch the robot) earns the termination
        penalty alone."""
        rewards = self.cfg.rewards
        ctx = RewardContext(
            command=info.command, lin_vel=s.base.lin_vel, ang_vel=s.base.ang_vel, gravity=s.base.gravity,
            joint_pos=s.joint_pos, joint_vel=s.joint_vel, last_joint_vel=info.last_joint_vel,
            joint_limits=self._soft_limits, torques=tau, action=action, last_action=info.last_action,
            foot_force=s.foot_force, foot_vel=s.foot_vel, foot_height=s.foot_height,
            foot_gravity=jnp.einsum("fji,j->fi", s.foot_rot, jnp.array([0.0, 0.0, -1.0])),
            feet_y=self._feet_y(s.foot_pos, s.base), feet_y_target=self._feet_y_target,
            desired_contact=cmd.desired_contact(info.gait_phase, self._offsets, self.robot.stance_fraction,
                                                rewards.gait_kappa),
            terminated=terminated, base_height=s.base_height, splay=self.splay(s.joint_pos),
            dt=self.dt, max_foot_force=self.robot.max_foot_force,
            base_height_target=self._base_height_target,
        )
        reward, weighted = total_reward(compute_terms(ctx, rewards), rewards, self.dt)
        reward = jnp.where(s.valid, reward, rewards.terminated * self.dt)
        return reward, {k: jnp.where(s.valid, v, 0.0) for k, v in weighted.items()}

    def _advance(self, k_cmd: jax.Array, k_next: jax.Array, info: LocoInfo, s: Readout, action: jax.Array,
                 reward: jax.Array) -> LocoInfo:
        """The task state of the continuing episode: step count, command (resampled on its timer,
        its yaw rate steering to the heading), gait clock, last action and joint velocities, feet
        air time, return."""
        resample = info.command_steps_left <= 1
        contact = s.foot_force[:, 2] > 1.0
        command = jnp.where(resample, cmd.sample_command(k_cmd, self.cfg.commands), info.command)
        heading = info.heading if self.cfg.commands.heading_hold else jnp.where(
            resample, cmd.sample_heading(jax.random.fold_in(k_cmd, 1)), info.heading)
        return info.replace(
            rng=k_next,
            step=info.step + 1,
            command=cmd.steer(command, heading, s.base.yaw, self.cfg.commands),
            command_steps_left=jnp.where(resample, self._resample_steps, info.command_steps_left - 1),
            heading=heading,
            gait_phase=cmd.advance_phase(info.gait_phase, self.dt, self.robot.gait_period),
            last_action=action,
            last_joint_vel=s.joint_vel,
            feet_air_time=jnp.where(contact, 0.0, info.feet_air_time + self.dt),
            episode_return=info.episode_return + reward,
        )

    def _auto_reset(self, k_reset: jax.Array, k_curr: jax.Array, data: mjx.Data, qpos: jax.Array,
                    qvel: jax.Array, info: LocoInfo, stepped: LocoInfo, s: Readout,
                    done: jax.Array) -> tuple[mjx.Data, LocoInfo]:
        """(data, info) of the next step: where `done`, the curriculum update, then a fresh
        episode on the (new) tile; elsewhere the stepped state (`qpos`, `qvel`, `stepped`). An
        episode ended by a failed physics step keeps its level: where a launched robot landed
        says nothing of how it walked; so does one that was not `judged` (it began part-way)."""
        distance = jnp.linalg.norm(s.base.pos[:2] - info.origin[:2])
        command_distance = jnp.linalg.norm(info.command[:2]) * self.cfg.physics.episode_length_s
        level = update_levels(
            k_curr, info.level[None], distance[None], command_distance[None], (done & s.valid & info.judged)[None],
            tile_size=self.cfg.terrain.tile_size, num_levels=self.grid.num_levels)[0]
        k_spawn, k_info = jax.random.split(k_reset)
        r_qpos, r_qvel, r_origin = self._spawn(k_spawn, level, info.col)
        fresh = self._new_info(k_info, level, info.col, r_origin, ob.yaw_of(r_qpos[3:7]))
        data = data.replace(
            qpos=jnp.where(done, r_qpos, qpos),
            qvel=jnp.where(done, r_qvel, qvel),
            qacc_warmstart=jnp.where(done, 0.0, data.qacc_warmstart),
            xfrc_applied=jnp.zeros_like(data.xfrc_applied),
        )
        return data, jax.tree.map(lambda a, b: jnp.where(done, a, b), fresh, stepped)

    def _feet_y(self, foot_pos: jax.Array, base: ob.BaseState) -> jax.Array:
        """[2 npairs] base-frame y [m] of the feet of each (left, right) pair, relative to the base
        (left, right, left, right, ...), as `feet_distance` reads them."""
        pairs = np.asarray(self.robot.feet_left_right, np.int32).reshape(-1)
        return ((foot_pos[pairs] - base.pos) @ base.rot)[:, 1]

    def _push(self, data: mjx.Data, info: LocoInfo) -> tuple[mjx.Data, LocoInfo]:
        """On the push timer: a base velocity kick and a new force/torque held for a while."""
        r = self.cfg.randomization
        k_push, k_interval, k_next = jax.random.split(jax.random.fold_in(info.rng, 2), 3)
        push_now = info.push_steps_left <= 1  # the interval counts this step, as the command timer does
        kick, wrench = dr.sample_push(k_push, r)
        qvel = data.qvel.at[:6].add(jnp.where(push_now, kick, 0.0))
        wrench = jnp.where(push_now, wrench, info.push_wrench)
        force_left = jnp.where(push_now, self._force_steps, info.force_steps_left)
        applied = jnp.where(force_left > 0, wrench, 0.0)
        xfrc = data.xfrc_applied.at[self.em.base_body].set(applied)
        info = info.replace(
            push_steps_left=jnp.where(push_now, dr.push_interval_steps(k_interval, r, self.dt),
                                      info.push_steps_left - 1),
            force_steps_left=jnp.maximum(force_left - 1, 0),
            push_wrench=wrench,
        )
        return data.replace(qvel=qvel, xfrc_applied=xfrc), info
