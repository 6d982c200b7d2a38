"""The paper's 19 reward terms and 5 extra ones (weight 0 unless set), one pure function each.

Each term reads a `RewardContext` and returns a non-negative scalar (or a bounded kernel for
the tracking terms); the sign lives in the weight, as in the paper's table. The step reward is

    r = total(sum_k w_k * term_k * dt)  +  w_terminated * terminated * dt

i.e. every weight is multiplied by the control dt (legged_gym's convention), so the relative
sizes of the table hold and the return is independent of the control rate. `total` is one of
  - the plain sum (the paper as written: `only_positive_total=false`, `negative_sigma=0`);
  - the sum clipped at 0 (`only_positive_total`, legged_gym's `only_positive_rewards`; the Go1's);
  - r_pos * exp(r_neg / negative_sigma), r_pos (>= 0) and r_neg (<= 0) the sums over the
    positive- and negative-weight terms (`negative_sigma > 0`: walk-these-ways'
    `only_positive_rewards_ji22_style`, after Ji et al. 2022; sigma_rew_neg = 0.02 there):
    always >= 0, so standing beats falling, yet every penalty still moves the reward (the G1's,
    at sigma 0.5: `RobotSpec.reward_overrides`).
The termination penalty is added after, unchanged.

Gait terms follow Margolis & Agrawal 2023: a foot should carry no vertical force in swing and
have no planar velocity in stance, weighted by the smoothed desired-contact schedule, and, as
there, **averaged over the feet** (walk-these-ways divides the per-foot sum by 4); the swing
clearance term (`feet_height`) is averaged the same way. Summed over four feet, the paper's
weights made the Go1's gait penalties outweigh both tracking terms at the start of training
(measured: -10.5 vs +3.8 per second), so the clipped step reward was 0 whatever the policy did.
Biped terms on a quadruped: `feet_distance` uses the (left, right) foot pairs of the
`RobotSpec` (front pair, hind pair on the Go1); `feet_flat_orientation` is zero-weighted for
point feet in the robot's preset.

The extra terms (`EXTRA_REWARD_TERMS`) are unitree_rl_gym's G1 terms that the paper's table lacks,
in its forms: `alive` (1 per step), `feet_contact_phase` (its `contact`: the number of feet whose
contact matches the gait's stance), `base_height` ((h - target)^2, h over the terrain),
`hip_pos` (squared hip roll / yaw deviation) and `joint_vel` (its `dof_vel`). They let a control
run use a known-good reward (experiments/rewards/); the paper's runs leave them at 0.
"""

from __future__ import annotations

from typing import Callable

import jax
import jax.numpy as jnp
from flax import struct

from swaqjax.settings import ALL_REWARD_TERMS, RewardConfig


@struct.dataclass
class RewardContext:
    """What the reward terms read, measured after the physics step (base frame unless noted)."""

    command: jax.Array  # [3] v_x, v_y (m/s), yaw rate (rad/s)
    lin_vel: jax.Array  # [3] m/s
    ang_vel: jax.Array  # [3] rad/s
    gravity: jax.Array  # [3] projected gravity
    joint_pos: jax.Array  # [nj] rad
    joint_vel: jax.Array  # [nj] rad/s
    last_joint_vel: jax.Array  # [nj] rad/s (previous control step)
    joint_limits: jax.Array  # [nj, 2] soft limits, rad
    torques: jax.Array  # [nj] N m (last substep)
    action: jax.Array  # [nj]
    last_action: jax.Array  # [nj]
    foot_force: jax.Array  # [nf, 3] world-frame contact force on each foot, N
    foot_vel: jax.Array  # [nf, 3] world-frame foot velocity, m/s
    foot_height: jax.Array  # [nf] sole height over the terrain under it, m
    foot_gravity: jax.Array  # [nf, 3] gravity in each foot's frame
    feet_y: jax.Array  # [2 npairs] base-frame lateral (y) position of each paired foot, relative to the base, m
    feet_y_target: jax.Array  # [2 npairs] desired lateral positions: +-stance_width / 2 (left +, right -), m
    desired_contact: jax.Array  # [nf] in [0, 1]
    terminated: jax.Array  # [] bool
    base_height: jax.Array  # [] base over the terrain under it, m
    splay: jax.Array  # [ns] the `RobotSpec.splay_joints` (hip roll / yaw) off the default pose, rad
    dt: float = struct.field(pytree_node=False, default=0.02)
    max_foot_force: float = struct.field(pytree_node=False, default=100.0)
    base_height_target: float = struct.field(pytree_node=False, default=0.3)  # [m]

    @property
    def contact(self) -> jax.Array:
        """[nf] bool: the foot carries more than 1 N vertically."""
        return self.foot_force[:, 2] > 1.0


def tracking_lin_vel(c: RewardContext, p: RewardConfig) -> jax.Array:
    err = jnp.sum(jnp.square(c.command[:2] - c.lin_vel[:2]))
    return jnp.exp(-err / p.tracking_sigma)


def tracking_ang_vel(c: RewardContext, p: RewardConfig) -> jax.Array:
    return jnp.exp(-jnp.square(c.command[2] - c.ang_vel[2]) / p.tracking_sigma)


def feet_swing_force(c: RewardContext, p: RewardConfig) -> jax.Array:
    kernel = 1 - jnp.exp(-jnp.square(c.foot_force[:, 2]) / p.gait_force_sigma)
    return jnp.mean((1 - c.desired_contact) * kernel)


def feet_stance_velocity(c: RewardContext, p: RewardConfig) -> jax.Array:
    kernel = 1 - jnp.exp(-jnp.sum(jnp.square(c.foot_vel[:, :2]), -1) / p.gait_velocity_sigma)
    return jnp.mean(c.desired_contact * kernel)


def terminated(c: RewardContext, p: RewardConfig) -> jax.Array:
    return c.terminated.astype(jnp.float32)


def ang_vel_xy(c: RewardContext, p: RewardConfig) -> jax.Array:
    return jnp.sum(jnp.square(c.ang_vel[:2]))


def lin_vel_z(c: RewardContext, p: RewardConfig) -> jax.Array:
    return jnp.square(c.lin_vel[2])


def flat_orientation(c: RewardContext, p: RewardConfig) -> jax.Array:
    return jnp.sum(jnp.square(c.gravity[:2]))


def torques(c: RewardContext, p: RewardConfig) -> jax.Array:
    return jnp.sum(jnp.square(c.torques))


def joint_acc(c: RewardContext, p: RewardConfig) -> jax.Array:
    return jnp.sum(jnp.square((c.joint_vel - c.last_joint_vel) / c.dt))


def joint_power(c: RewardContext, p: RewardConfig) -> jax.Array:
    return jnp.sum(jnp.abs(c.torques * c.joint_vel))


def joint_pos_limits(c: RewardContext, p: RewardConfig) -> jax.Array:
    below = jnp.maximum(c.joint_limits[:, 0] - c.joint_pos, 0.0)
    above = jnp.maximum(c.joint_pos - c.joint_limits[:, 1], 0.0)
    return jnp.sum(below + above)


def action_rate(c: RewardContext, p: RewardConfig) -> jax.Array:
    return jnp.sum(jnp.square(c.action - c.last_action))


def feet_stumble(c: RewardContext, p: RewardConfig) -> jax.Array:
    horizontal = jnp.linalg.norm(c.foot_force[:, :2], axis=-1)
    return jnp.any(horizontal > p.stumble_ratio * jnp.abs(c.foot_force[:, 2])).astype(jnp.float32)


def feet_slide(c: RewardContext, p: RewardConfig) -> jax.Array:
    return jnp.sum(c.contact * jnp.sum(jnp.square(c.foot_vel[:, :2]), -1))


def feet_distance(c: RewardContext, p: RewardConfig) -> jax.Array:
    """1 - exp(-sum_i (y_i - y_i*)^2 / sigma^2): the Isaac Lab family's `feet_distance_y_exp`
    kernel in penalty form, so the paper's negative weight penalises a stance off its width."""
    err = jnp.sum(jnp.square(c.feet_y - c.feet_y_target))
    return 1 - jnp.exp(-err / p.feet_distance_sigma**2)


def feet_force(c: RewardContext, p: RewardConfig) -> jax.Array:
    return jnp.sum(jnp.maximum(c.foot_force[:, 2] - c.max_foot_force, 0.0))


def feet_flat_orientation(c: RewardContext, p: RewardConfig) -> jax.Array:
    return jnp.sum(jnp.square(c.foot_gravity[:, :2]))


def feet_height(c: RewardContext, p: RewardConfig) -> jax.Array:
    short = jnp.minimum(c.foot_height - p.feet_height_target, 0.0)
    return jnp.mean((1 - c.desired_contact) * jnp.square(short))


# ---------------------------------------------------------------- extra terms (not in the paper)
def alive(c: RewardContext, p: RewardConfig) -> jax.Array:
    return jnp.ones(())


def feet_contact_phase(c: RewardContext, p: RewardConfig) -> jax.Array:
    """Number of feet in contact where the gait wants stance, or off the ground where it wants swing."""
    return jnp.sum(c.contact == (c.desired_contact > 0.5)).astype(jnp.float32)


def base_height(c: RewardContext, p: RewardConfig) -> jax.Array:
    return jnp.square(c.base_height - c.base_height_target)


def hip_pos(c: RewardContext, p: RewardConfig) -> jax.Array:
    return jnp.sum(jnp.square(c.splay))


def joint_vel(c: RewardContext, p: RewardConfig) -> jax.Array:
    return jnp.sum(jnp.square(c.joint_vel))


TERMS: dict[str, Callable[[RewardContext, RewardConfig], jax.Array]] = {
    name: globals()[name] for name in ALL_REWARD_TERMS
}


def compute_terms(c: RewardContext, p: RewardConfig) -> dict[str, jax.Array]:
    """Unweighted value of every term (the table's order, then the extra terms)."""
    return {name: fn(c, p) for name, fn in TERMS.items()}


def total_reward(terms: dict[str, jax.Array], p: RewardConfig, dt: float) -> tuple[jax.Array, dict[str, jax.Array]]:
    """(step reward, weighted per-term contributions) from the unweighted terms."""
    weights = p.weights()
    weighted = {k: weights[k] * v * dt for k, v in terms.items()}
    if p.negative_sigma > 0:
        pos = sum(v for k, v in weighted.items() if k != "terminated" and weights[k] > 0)
        neg = sum(v for k, v in weighted.items() if k != "terminated" and weights[k] < 0)
        rest = pos * jnp.exp(neg / p.negative_sigma)
    else:
        rest = sum(v for k, v in weighted.items() if k != "terminated")
        if p.only_positive_total:
            rest = jnp.maximum(rest, 0.0)
    return rest + weighted["terminated"], weighted
