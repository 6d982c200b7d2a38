"""The settings of a run: frozen dataclasses, one per concern, and their JSON form.

Every number of the SWAQ paper's protocol lives here (or in the `RobotSpec` for what is per
robot). Derived sizes (substeps, episode steps, batch sizes) are properties, never stored.
This module imports nothing of swaqjax, so everything may import it: the env, the networks'
registry, the deployment side that runs without JAX. Making and checking a run's config
(presets, dotted overrides, `validate`) is `swaqjax.config`, which sits above the registries.

    cfg = TrainConfig(robot="g1")                           # the defaults are the paper's
    data = to_dict(cfg)                                     # what config.json holds
    assert from_dict(TrainConfig, data) == cfg
"""

from __future__ import annotations

import dataclasses
import typing
from typing import Any

# A field added after runs were saved may carry metadata {ABSENT: value}: the value a saved
# config that lacks the field reads (the behaviour before the field existed), where the default
# would silently change a resumed run.
ABSENT = "absent"

# --------------------------------------------------------------------------------------
# Terrain
# --------------------------------------------------------------------------------------

TERRAIN_TYPES = ("stairs_up", "stairs_down", "rough", "slope_up", "slope_down")


@dataclasses.dataclass(frozen=True)
class TerrainConfig:
    """Curriculum heightfield: rows are difficulty levels, columns terrain types.

    `proportions` follows `TERRAIN_TYPES`: ascending stairs 1/3, descending stairs 1/3, rough,
    uphill slope, downhill slope 1/9 each (the paper). Each tile is square, `tile_size` m a side,
    sampled every `resolution` m; a flat `border` surrounds the grid.
    """

    num_levels: int = 10
    num_cols: int = 9  # terrain-type columns; with the default proportions: 3, 3, 1, 1, 1
    proportions: tuple[float, ...] = (1 / 3, 1 / 3, 1 / 9, 1 / 9, 1 / 9)
    tile_size: float = 8.0  # [m]
    resolution: float = 0.05  # [m] per heightfield sample
    border: float = 4.0  # [m] flat margin around the grid
    platform_size: float = 2.0  # [m] flat square at the tile centre where robots spawn
    tread_range: tuple[float, float] = (0.28, 0.35)  # [m] stair tread depth, U(lo, hi) per tile
    step_height_range: tuple[float, float] = (0.0, 0.25)  # [m] riser height at level 0 and at the top level
    slope_max: float = 0.35  # slope grade (rise / run) at the top level
    rough_amplitude_range: tuple[float, float] = (0.0, 0.08)  # [m] peak-to-peak noise, level 0 .. top
    rough_step: float = 0.005  # [m] height quantisation of rough ground
    max_init_level: int = 4  # robots start on levels 0 .. max_init_level
    seed: int = 0  # the grid is drawn with np.random.default_rng(seed)
    spawn_jitter: float = 0.5  # [m] uniform xy jitter of the spawn point around the tile centre


# --------------------------------------------------------------------------------------
# Environment
# --------------------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class RewardConfig:
    """The paper's reward table (19 terms) and five extra terms, weight 0 unless set (not in the
    paper: they let the reward be a known-good setup's). Each term is multiplied by the control dt.

    Signs are carried by the weights as in the paper: penalties have negative weights and
    non-negative terms. Shape parameters (sigmas, targets) follow Margolis & Agrawal 2023 and
    legged_gym where the paper is silent.
    """

    tracking_lin_vel: float = 5.0
    tracking_ang_vel: float = 5.0
    feet_swing_force: float = -5.0
    feet_stance_velocity: float = -5.0
    terminated: float = -200.0
    ang_vel_xy: float = -0.05
    lin_vel_z: float = -1.0
    flat_orientation: float = -5.0
    torques: float = -1e-5
    joint_acc: float = -1e-6
    joint_power: float = -1e-5
    joint_pos_limits: float = -1.0
    action_rate: float = -0.01
    feet_stumble: float = -2.5
    feet_slide: float = -0.25
    feet_distance: float = -100.0
    feet_force: float = -2e-3
    feet_flat_orientation: float = -2.5
    feet_height: float = -200.0
    # terms outside the paper's table (EXTRA_REWARD_TERMS), off by default: with them the reward can be
    # set to a known-good setup's (unitree_rl_gym's G1: experiments/rewards/unitree_rl_gym_g1.set)
    alive: float = 0.0
    feet_contact_phase: float = 0.0
    base_height: float = 0.0
    hip_pos: float = 0.0
    joint_vel: float = 0.0
    # shape parameters
    tracking_sigma: float = 0.25  # [m^2/s^2] / [rad^2/s^2]
    gait_force_sigma: float = 100.0  # [N^2]
    gait_velocity_sigma: float = 10.0  # [m^2/s^2]
    gait_kappa: float = 0.07  # smoothing of the desired contact schedule
    feet_distance_sigma: float = 0.5  # [m] std of the feet-distance kernel (docs/DESIGN.md: measured choice)
    feet_height_target: float = 0.1  # [m] swing-foot clearance over the terrain
    base_height_target: float = 0.0  # [m] base over the terrain under it; 0: the robot's standing height
    soft_joint_limit: float = 0.9  # fraction of the joint range that is free
    stumble_ratio: float = 5.0  # |F_xy| > ratio * |F_z| is a stumble
    # The form of the total (bar termination), docs/DESIGN.md "reward scaling". By default, for both
    # robots, walk-these-ways' `only_positive_rewards_ji22_style` (Ji et al. 2022): r_pos *
    # exp(r_neg / negative_sigma), r_pos / r_neg the sums of the positive- / negative-weight terms
    # (x dt; walk-these-ways' own sigma_rew_neg is 0.02 at dt = 0.02 s). Under legged_gym's clip at 0
    # (only_positive_total = true, negative_sigma = 0) neither robot learns under the paper's
    # weights: 97-100 % of the G1's and 99-100 % of the Go1's step rewards are 0 and the action std
    # runs away (GPU, docs/RESULTS.md). negative_sigma 0 with the clip off: the paper's plain sum.
    # Runs saved before a field existed read what they trained with (ABSENT).
    only_positive_total: bool = dataclasses.field(default=False, metadata={ABSENT: True})
    negative_sigma: float = dataclasses.field(default=0.5, metadata={ABSENT: 0.0})  # [reward per step]

    def weights(self) -> dict[str, float]:
        """Term name -> weight: the paper's table order, then the extra terms (`ALL_REWARD_TERMS`)."""
        return {name: getattr(self, name) for name in ALL_REWARD_TERMS}


REWARD_TERMS = (
    "tracking_lin_vel",
    "tracking_ang_vel",
    "feet_swing_force",
    "feet_stance_velocity",
    "terminated",
    "ang_vel_xy",
    "lin_vel_z",
    "flat_orientation",
    "torques",
    "joint_acc",
    "joint_power",
    "joint_pos_limits",
    "action_rate",
    "feet_stumble",
    "feet_slide",
    "feet_distance",
    "feet_force",
    "feet_flat_orientation",
    "feet_height",
)
# Terms that are not in the paper's table, weight 0 unless set: unitree_rl_gym's G1 reward has them
# (`alive`, its `contact` as `feet_contact_phase`, `base_height`, `hip_pos`, `dof_vel` as `joint_vel`)
EXTRA_REWARD_TERMS = ("alive", "feet_contact_phase", "base_height", "hip_pos", "joint_vel")
ALL_REWARD_TERMS = REWARD_TERMS + EXTRA_REWARD_TERMS


@dataclasses.dataclass(frozen=True)
class CommandConfig:
    """Velocity commands, resampled every `resample_s`; |command| under `zero_below` is zeroed.
    The ranges are legged_gym's; a robot's preset may narrow them (`RobotSpec.command_overrides`:
    the G1 walks forward only, as Isaac Lab's rough-terrain G1)."""

    lin_vel_x: tuple[float, float] = (-1.0, 1.0)  # [m/s]
    lin_vel_y: tuple[float, float] = (-1.0, 1.0)  # [m/s]
    ang_vel_yaw: tuple[float, float] = (-1.0, 1.0)  # [rad/s]
    resample_s: float = 10.0
    zero_below: float = 0.2  # [m/s]: xy commands smaller than this are set to 0
    # legged_gym's heading_command (and Isaac Lab's): each resample also draws a heading
    # U(-pi, pi), and every step the yaw-rate command steers to it, clip(heading_stiffness *
    # wrap(heading - yaw), ang_vel_yaw), so a robot walks straight once it faces its heading. A
    # random yaw rate instead (False) walks circles: a perfect tracker that never falls then
    # reaches a mean terrain level of 4.2 under the curriculum, against 5.9 with headings
    # (experiments/curriculum_ceiling.py). Configs saved before it existed read False.
    heading: bool = dataclasses.field(default=True, metadata={ABSENT: False})
    heading_stiffness: float = 0.5  # [1/s] yaw rate per rad of heading error
    # with `heading`: the heading is the episode's spawn yaw, never redrawn, so the yaw-rate
    # command holds the robot on the direction it started in (what `eval --hold-heading` and
    # sim2sim's --hold-heading measure: climbing, not the policy's yaw drift). Training: False.
    heading_hold: bool = dataclasses.field(default=False, metadata={ABSENT: False})


@dataclasses.dataclass(frozen=True)
class NoiseConfig:
    """Uniform observation noise U(-s, s) * level, on the scaled observation (legged_gym)."""

    level: float = 1.0
    ang_vel: float = 0.2
    gravity: float = 0.05
    joint_pos: float = 0.01
    joint_vel: float = 1.5
    # observation scales (legged_gym)
    scale_ang_vel: float = 0.25
    scale_lin_vel: float = 2.0
    scale_joint_vel: float = 0.05
    scale_command: tuple[float, float, float] = (2.0, 2.0, 0.25)
    scale_height: float = 5.0  # height-scan scale in the critic observation
    height_scan_clip: float = 1.0  # [m] relative heights are clipped to +-clip


@dataclasses.dataclass(frozen=True)
class RandomizationConfig:
    """The paper's domain-randomisation table. Log-uniform ranges are given as (lo, hi) factors."""

    enabled: bool = True
    friction: tuple[float, float] = (0.7, 1.2)
    dynamic_friction: tuple[float, float] = (0.5, 0.8)  # no MuJoCo equivalent: see env/randomize.py
    restitution: tuple[float, float] = (0.0, 0.005)  # no MuJoCo equivalent: see env/randomize.py
    joint_friction_factor: tuple[float, float] = (0.1, 10.0)  # log-uniform x default
    default_joint_friction: float = 0.05  # [N m] nominal Coulomb joint friction the factor scales
    armature_factor: tuple[float, float] = (0.5, 2.0)  # log-uniform x default
    default_armature: float = 0.01  # [kg m^2] where the model has none
    kp_factor: tuple[float, float] = (0.5, 2.0)  # log-uniform x default
    kd_factor: tuple[float, float] = (0.5, 2.0)  # log-uniform x default
    mass_factor: tuple[float, float] = (0.8, 1.2)  # uniform x default, mass and inertia of every body
    push_interval_s: tuple[float, float] = (1.0, 5.0)
    push_force: float = 20.0  # [N] / [N m]: force and torque on the base U(-f, f) per axis
    push_force_duration_s: float = 0.2  # how long each sampled force/torque is held
    push_lin_vel: float = 1.0  # [m/s] base velocity kick U(-v, v) in x and y
    push_ang_vel: float = 0.5  # [rad/s] base angular velocity kick U(-w, w) per axis


@dataclasses.dataclass(frozen=True)
class PhysicsConfig:
    """MJX settings. 5 ms physics step, 4 substeps per 20 ms control step (50 Hz)."""

    sim_dt: float = 0.005  # [s]
    ctrl_dt: float = 0.02  # [s]
    episode_length_s: float = 20.0
    # "jax" (the default), "warp", or "auto" (Warp on a CUDA GPU with warp-lang, else JAX). Not Warp
    # by default: its heightfield collider emits bogus contacts metres deep on the G1's capsule
    # feet (docs/RESULTS.md, fourteenth session), and it was 1.09x JAX on the one GPU measured
    impl: str = "jax"
    solver_iterations: int = 4
    ls_iterations: int = 8
    cone: str = "pyramidal"
    # [rad/s, m/s] a speed above which an env-step counts as a failed physics step, as a NaN does
    # (terminated, the termination penalty alone, its curriculum level kept, `physics/failed`).
    # MJX-JAX under N(0, 1) / N(0, 3^2) open-loop G1 actions peaks at 73 / 153; MJX-Warp's bogus
    # heightfield contacts launch joints at 370-1350 (docs/RESULTS.md, fourteenth session)
    max_speed: float = 300.0
    # [s] time constant of the feet's contacts (MuJoCo's solref[0]; the feet's geoms take priority
    # over the terrain's, so their contacts use it alone). 0.02 is MuJoCo's default: a foot landing
    # at 1-2 m/s sinks 4-10 cm into a tread before it stops; 0.01, the stiffest a 5 ms step
    # resolves (>= 2 sim_dt), halves that (docs/RESULTS.md, twenty-third session)
    contact_timeconst: float = 0.02
    # the legs collide with the terrain too (RobotSpec.leg_capsules: thighs and shins / calves),
    # not only the feet: a leg cannot pass through a riser. More contact pairs, a slower step; it
    # changes the MJX data's shapes, so a fork cannot switch it
    leg_collisions: bool = False
    # each capsule among the feet's collision geoms becomes two spheres of its radius at its ends
    # (swaqjax.robots.collision.sphere_feet; the G1: its soles' four corners, where its URDF has
    # four 5 mm contact spheres). MJX-JAX's heightfield collider tests a G1 sole capsule (bounding
    # radius 9 cm) against the 50 prisms of a 5 x 5 cell subgrid, a 1 cm sphere against 8: on a CPU
    # the G1's physics step takes 0.2-0.3x the time, on an H200 its training iteration 0.73x
    # (docs/PERFORMANCE.md, thirtieth and thirty-first sessions). The G1's default (its
    # physics_overrides); off here, as the Go1's feet are spheres already, and for every config
    # saved before the field existed (capsules). Twice the contact slots; it changes the MJX
    # data's shapes, so a fork cannot switch it
    sphere_feet: bool = False
    # MJX-JAX keeps at most this many contacts per condim group, the deepest (MuJoCo's
    # `max_contact_points` numeric; 0: every slot it allocates, 4 per foot geom and heightfield:
    # the G1 on sphere feet 32, 141 constraint rows). An inactive slot is padding (a zero row of
    # the solver), so a cap at or above the most contacts active at once changes nothing but the
    # rows the constraint and solver stages carry; a step whose kept slots are all active may have
    # dropped the shallowest (`physics/contacts_capped`, which training warns about and eval
    # reports). It changes the MJX data's shapes, so a fork cannot switch it. MJX-Warp sizes its
    # contacts with `nconmax` instead (docs/PERFORMANCE.md, thirty-fourth session)
    max_contacts: int = 0
    # how a sphere collides with the terrain heightfield on MJX-JAX: "prisms" (MJX's and MuJoCo's:
    # the sphere against each cell's prisms, up to 4 nearly coincident contacts where it is near
    # a cell's edge) or "nearest" (one contact, at the nearest point of the same triangulated
    # surface; env/terrain_contact.py). "nearest" caps the contacts at one per foot sphere
    # (max_contact_points; `max_contacts` 0: their number), the G1 on sphere feet 8 slots and
    # 45 constraint rows. A config saved before the field keeps "prisms"; it changes the MJX
    # data's shapes, so a fork cannot switch it (docs/PERFORMANCE.md, thirty-fourth session)
    hfield_sphere: str = "prisms"
    # MJX-Warp buffers per env (0: the scene's maximum, env/backend.py); the JAX impl ignores them
    nconmax: int = 0  # contact slots
    njmax: int = 0  # constraint rows

    @property
    def substeps(self) -> int:
        return int(round(self.ctrl_dt / self.sim_dt))

    @property
    def episode_steps(self) -> int:
        return int(round(self.episode_length_s / self.ctrl_dt))


FALL_HEIGHT_OVER = ("feet", "base")  # env.fall_height_over: what the fall test measures the base over


@dataclasses.dataclass(frozen=True)
class EnvConfig:
    num_envs: int = 4096
    physics: PhysicsConfig = PhysicsConfig()
    terrain: TerrainConfig = TerrainConfig()
    commands: CommandConfig = CommandConfig()
    noise: NoiseConfig = NoiseConfig()
    randomization: RandomizationConfig = RandomizationConfig()
    rewards: RewardConfig = RewardConfig()
    tilt_termination: float = 0.5  # fall when projected gravity z > -tilt (i.e. tilt > ~60 deg)
    # The base is too low (RobotSpec.termination_height) measured over the ground under the FEET
    # (the lowest of the terrain heights under them: where the robot stands), or, as before the
    # twenty-fourth session, over the ground under the BASE, which calls a G1 that walks up stairs
    # with a low pelvis fallen the moment its pelvis passes over a riser (docs/DESIGN.md, "Termination").
    fall_height_over: str = dataclasses.field(default="feet", metadata={ABSENT: "base"})
    edge_margin: float = 1.0  # [m] reaching this close to the heightfield edge truncates the episode


# --------------------------------------------------------------------------------------
# Learning
# --------------------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class NetworkConfig:
    """SWAQ sizes (the paper): LSTM(256) -> trunk 256 -> head [256, 128]; decoder [128, 256];
    critic LSTM(256) -> [512, 256, 128]. All MLP layers ELU."""

    lstm_size: int = 256
    trunk_size: int = 256
    head_sizes: tuple[int, ...] = (256, 128)
    decoder_sizes: tuple[int, ...] = (128, 256)
    critic_lstm_size: int = 256
    critic_sizes: tuple[int, ...] = (512, 256, 128)
    mlp_sizes: tuple[int, ...] = (256, 256, 128)  # the `mlp` baseline
    init_log_std: float = 0.0  # rsl_rl init_noise_std = 1.0
    # `dwaq` (DreamWaQ's published sizes; the paper's 865,164 params are not reproduced by any
    # sensible size, see docs/DESIGN.md "Methods" and experiments/size_search.py)
    dwaq_history: int = 10  # observations in the estimator's window (the paper's 10 x 50)
    dwaq_encoder_sizes: tuple[int, ...] = (128, 64)
    dwaq_latent_dim: int = 16  # latent context z (besides the 3 velocity dims)
    dwaq_decoder_sizes: tuple[int, ...] = (64, 128)
    dwaq_actor_sizes: tuple[int, ...] = (512, 256, 128)
    dwaq_stop_gradient: bool = True  # the actor reads sg(v_hat, z): PPO does not train the estimator
    # `transformer` (nearest sensible sizes to the paper's 424,378 params / 6.583 M MACs)
    transformer_context: int = 16  # observations in the window (the paper's 16 x 50)
    transformer_dim: int = 128
    transformer_layers: int = 3
    transformer_heads: int = 4
    transformer_mlp: int = 256
    transformer_head_sizes: tuple[int, ...] = (128,)


RECURRENCES = ("scan", "fused", "cudnn")  # ppo.recurrence: how the update replays the LSTMs


@dataclasses.dataclass(frozen=True)
class PPOConfig:
    """rsl_rl's PPO with the paper's batch shape (4096 x 24, 5 epochs x 4 minibatches)."""

    num_steps: int = 24  # T: control steps per env per iteration
    num_epochs: int = 5
    num_minibatches: int = 4
    gamma: float = 0.99
    gae_lambda: float = 0.95
    clip_eps: float = 0.2
    value_coef: float = 1.0
    clip_value: bool = True
    entropy_coef: float = 0.01
    # upper bound on the actor's action std [action units], 0: none (rsl_rl's). After every
    # optimiser step each joint's log_std is projected to <= log(max_action_std), so the entropy
    # bonus cannot push a joint whose noise the torque limits saturate (the G1's ankles, the Go1's
    # hind calves) without end, and the deployed mean stays the behaviour training optimised; the
    # policy gradient still lowers it (docs/DESIGN.md, "choices the paper leaves open"). Runs
    # saved before the field existed trained without a bound (ABSENT).
    max_action_std: float = dataclasses.field(default=1.0, metadata={ABSENT: 0.0})
    learning_rate: float = 1e-3
    schedule: str = "adaptive"  # "adaptive" (rsl_rl KL rule) or "fixed"
    desired_kl: float = 0.01
    lr_min: float = 1e-5
    lr_max: float = 1e-2
    max_grad_norm: float = 1.0
    lambda_rec: float = 1.0  # weight of the reconstruction loss
    vae_beta: float = 1.0  # weight of the latent KL of a variational estimator (dwaq)
    target_norm_eps: float = 0.1  # W = 1 / max(std, eps) from running target statistics (bounds W at 10)
    matmul_precision: str = "default"  # jax.default_matmul_precision in the update
    # how the update replays the actor's and the critic's LSTMs over the T steps (the same values
    # up to float rounding; docs/PERFORMANCE.md measures them): "scan" one lax.scan per network,
    # "fused" both networks in one lax.scan, "cudnn" each through cuDNN (jax.experimental.rnn; a
    # CUDA GPU only). Networks without an LSTM (mlp, dwaq, transformer) are unaffected. The default,
    # fused + hoisted + unrolled over the 24 steps, ran the G1's update in 0.085 s on an H100 against
    # the plain scan's 0.138 s (1.63x; twenty-ninth session; cuDNN 0.503 s).
    recurrence: str = "fused"
    scan_unroll: int = 24  # LSTM steps per loop trip of "scan" / "fused" (>= ppo.num_steps: no loop)
    hoist_input: bool = True  # "scan" / "fused": x @ w_ih for all T steps in one product before the loop
    # "cudnn": sequence slots per env, on average over the batch (a window cut at its episode starts
    # holds N + its resets at t >= 1 segments); a batch with more runs the scan instead (exact)
    cudnn_max_segments: int = 4


@dataclasses.dataclass(frozen=True)
class TrainConfig:
    robot: str = "go1"
    method: str = "swaq"
    seed: int = 0
    iterations: int = 6000
    # iterations per jitted lax.scan between host logging / checkpoints; 0: chosen for the device
    # (loop.resolve_chunk: 1 on a CPU, where one paper-protocol iteration takes minutes, else 10)
    chunk: int = 0
    checkpoint_every: int = 100  # iterations
    keep_checkpoints: int = 3
    env: EnvConfig = EnvConfig()
    network: NetworkConfig = NetworkConfig()
    ppo: PPOConfig = PPOConfig()

    @property
    def batch_size(self) -> int:
        return self.env.num_envs * self.ppo.num_steps


def to_dict(cfg: Any) -> dict:
    """A JSON-ready nested dict of a config dataclass."""
    return dataclasses.asdict(cfg)


def from_dict(cls: type, data: dict) -> Any:
    """Rebuild a config dataclass from `to_dict` output (tuples restored). A field `data` lacks
    takes its default, or its `ABSENT` metadata where it has one (an older config.json)."""
    hints = typing.get_type_hints(cls)
    kwargs = {}
    for f in dataclasses.fields(cls):
        if f.name not in data:
            if ABSENT in f.metadata:
                kwargs[f.name] = f.metadata[ABSENT]
            continue
        typ, val = hints[f.name], data[f.name]
        if dataclasses.is_dataclass(typ):
            val = from_dict(typ, val)
        elif typing.get_origin(typ) is tuple:
            val = tuple(val)
        kwargs[f.name] = val
    return cls(**kwargs)
