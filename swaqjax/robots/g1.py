"""Unitree G1 humanoid, legs + waist yaw (13 actuated joints), from example-robot-data's
`g1_29dof_rev_1_0.urdf`.

The other 16 joints (waist roll/pitch, arms, wrists) are welded in `build.py` (arms hanging
slightly abducted with the elbows bent), so torso, head and arms are one rigid body with
`waist_yaw_link`. Default pose and PD gains from unitree_rl_gym's G1 config (the waist gains
from its 23/29-dof variants). Per-leg joint order: hip pitch, hip roll, hip yaw, knee,
ankle pitch, ankle roll; left leg, right leg, then `waist_yaw_joint`.

Each foot collides through two capsules along the sole (radius 0.01 m, heel x = -0.055 to toe
x = 0.125 in the ankle-roll frame, y = +-0.0275); the foot site is at the sole centre, on
its bottom face (0.035 m below the ankle-roll joint), so a flat foot in contact has its site
at ground height. The G1 trains on sphere feet (`physics_overrides`: `env.physics.sphere_feet`),
each capsule split into two spheres at its ends (the soles' four corners, where the URDF has its
contact spheres): MJX-JAX's heightfield collider tests a capsule against 50 prisms, a sphere
against 8. On one H200 a G1 training iteration takes 0.361 s instead of 0.496 s (272 k against
198 k transitions/s), and trained side by side from scratch the sphere-feet run fell less and
stood 3.23 terrain levels high at iterations 900-999 against the capsules' 2.36 (docs/RESULTS.md,
thirty-first session). Runs saved before (config.json without the field, or false) keep capsules.

The step reward's total takes walk-these-ways' exp form, r_pos * exp(r_neg / 0.5), as every
robot's (`RewardConfig`'s default): under the paper's weights legged_gym's clip zeroes 97-100 %
of a G1's step rewards and the plain sum teaches it to fall, while the exp form lengthens its
episodes and lowers its v_x error (docs/DESIGN.md, "reward scaling"; docs/RESULTS.md).

Its commands are Isaac Lab's rough-terrain G1's (`command_overrides`): forward v_x U(0, 1) m/s,
no lateral command, the heading steered by the yaw rate. legged_gym's U(+-1) m/s in x and y,
the Go1's, asks a humanoid for sideways walking at up to 1 m/s in half of its episodes, and
the curriculum demotes those more often than the forward ones on every terrain type
(docs/DESIGN.md, "commands").

MJX's solver runs 2 Newton iterations with 4 line-search steps (`physics_overrides`), as the
Go1's: forked from a 4 / 8 run at iteration 670 and trained beside it on one H100, the 2 / 4 run
went 1.40x as many iterations (1.21x alone: 159.8 k transitions/s against 131.6 k); at equal
iterations (670-1139) its level trailed by up to 0.3 and then passed (3.82 against 3.73 at
1100-1139) with a lower v_x error, and it went on to a mean level of 5.1 at 2090
(docs/RESULTS.md, 2026-12-24, twenty-third session).
"""

from __future__ import annotations

import numpy as np

from swaqjax.robots.spec import RobotSpec

_LEG = ("hip_pitch", "hip_roll", "hip_yaw", "knee", "ankle_pitch", "ankle_roll")


def _grid(lo: float, hi: float, n: int) -> tuple[float, ...]:
    return tuple(round(float(v), 6) for v in np.linspace(lo, hi, n))


_LEG_POSE = (-0.1, 0.0, 0.0, 0.3, -0.2, 0.0)
_LEG_KP = (100.0, 100.0, 100.0, 150.0, 40.0, 40.0)
_LEG_KD = (2.0, 2.0, 2.0, 4.0, 2.0, 2.0)
_LEG_EFFORT = (88.0, 139.0, 88.0, 139.0, 35.0, 35.0)  # URDF <limit effort>

G1 = RobotSpec(
    name="g1",
    mjcf="g1/g1.xml",
    joint_names=tuple(f"{side}_{j}_joint" for side in ("left", "right") for j in _LEG) + ("waist_yaw_joint",),
    default_pose=_LEG_POSE * 2 + (0.0,),
    kp=_LEG_KP * 2 + (200.0,),
    kd=_LEG_KD * 2 + (5.0,),
    effort_limit=_LEG_EFFORT * 2 + (88.0,),
    action_scale=0.25,
    base_body="pelvis",
    imu_site="imu",
    feet_sites=("left_foot_site", "right_foot_site"),
    feet_geoms=(("left_foot_0", "left_foot_1"), ("right_foot_0", "right_foot_1")),
    feet_left_right=((0, 1),),
    # lowest sole point of the default pose touches z = 0 at a pelvis height of 0.78420 m
    # (build.standing_height), plus 1 cm clearance
    init_base_height=0.7942,
    termination_height=0.45,
    gait_period=0.8,
    gait_offsets=(0.0, 0.5),  # left, right
    stance_fraction=0.5,
    stance_width=0.237,  # the default pose's (feet at y = +-0.1185 m); test_robots checks it
    max_foot_force=500.0,
    scan_x=_grid(-0.4, 0.4, 9),
    scan_y=_grid(-0.25, 0.25, 6),
    splay_joints=tuple(f"{side}_hip_{j}_joint" for side in ("left", "right") for j in ("roll", "yaw")),
    command_overrides=(("lin_vel_x", (0.0, 1.0)), ("lin_vel_y", (0.0, 0.0))),
    physics_overrides=(("solver_iterations", 2), ("ls_iterations", 4), ("sphere_feet", True)),
    # thigh (hip yaw link to the knee, 0.194 m) and shin (knee to the ankle, 0.3 m) along the links'
    # capsules, the shin's ending 10 cm above the sole
    leg_capsules=tuple(cap for side in ("left", "right") for cap in (
        (f"{side}_hip_yaw_link", (-0.012, 0.0, -0.027, -0.066, 0.0, -0.150), 0.03),
        (f"{side}_knee_link", (0.0, 0.0, -0.04, 0.0, 0.0, -0.22), 0.03))),
)
