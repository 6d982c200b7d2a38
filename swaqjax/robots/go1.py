"""Unitree Go1 (12 actuated joints, point feet), from example-robot-data's `go1.urdf`.

Legged_gym's Go1 setup: default pose, PD gains, action scale and the 17 x 11 height scan.
Feet and per-leg joints are ordered FR, FL, RR, RL.

How the paper's biped-flavoured reward terms read on a quadruped:

* `feet_distance` uses `feet_left_right = ((FL, FR), (RL, RR))`: the base-frame lateral
  position of each foot of the front and of the rear pair against +-`stance_width` / 2
  (0.314 m, the default pose's);
* `feet_swing_force` / `feet_stance_velocity` follow the trot schedule (`gait_offsets`:
  FR & RL in phase, FL & RR half a period later);
* `feet_force` penalises a vertical foot force above `max_foot_force` (100 N per foot; the
  robot weighs ~128 N);
* `feet_flat_orientation` is meaningless for point feet: its weight is 0 (`reward_overrides`).

The total takes walk-these-ways' exp form at sigma 0.5, as the G1's (`RewardConfig`'s default).
Under legged_gym's clip at 0 the Go1 learned while `feet_distance` cost nothing at its default
stance (2026-12-15); with the two-sided kernel it is the largest penalty once the actions are
noisy, 99-100 % of the step rewards are clipped and the action std runs from 1 to 30 in 1040
iterations (docs/RESULTS.md, twentieth session).

MJX's solver runs 2 Newton iterations with 4 line-search steps on the Go1 (`physics_overrides`;
the G1 too since 2026-12-24): 1.37x the training throughput of 4 / 8 on one H100 and one H200, and at
equal iterations the two trained to the same curves (mean level 5.20 against 5.19 at 800-859,
v_x error 0.236 against 0.243, falls 0.42 against 0.41; docs/RESULTS.md, 2026-12-24); the
2 / 4-trained policy walks in native MuJoCo at its default 100 iterations.

Foot geoms are the URDF's foot spheres (radius 0.02 m); the foot sites sit at the sphere
centres, so a foot in contact has its site 0.02 m above the ground.
"""

from __future__ import annotations

import numpy as np

from swaqjax.robots.spec import RobotSpec

_LEGS = ("FR", "FL", "RR", "RL")


def _grid(lo: float, hi: float, n: int) -> tuple[float, ...]:
    return tuple(round(float(v), 6) for v in np.linspace(lo, hi, n))


GO1 = RobotSpec(
    name="go1",
    mjcf="go1/go1.xml",
    joint_names=tuple(f"{leg}_{part}_joint" for leg in _LEGS for part in ("hip", "thigh", "calf")),
    # legged_gym Go1: hips -0.1 (right) / +0.1 (left), thighs 0.8 front / 1.0 rear, calves -1.5
    default_pose=(-0.1, 0.8, -1.5, 0.1, 0.8, -1.5, -0.1, 1.0, -1.5, 0.1, 1.0, -1.5),
    kp=(20.0,) * 12,
    kd=(0.5,) * 12,
    effort_limit=(23.7, 23.7, 35.55) * 4,  # URDF <limit effort>: hip, thigh, calf
    action_scale=0.25,
    base_body="trunk",
    imu_site="imu",
    feet_sites=tuple(f"{leg}_foot_site" for leg in _LEGS),
    feet_geoms=tuple((f"{leg}_foot",) for leg in _LEGS),
    feet_left_right=((1, 0), (3, 2)),  # (FL, FR), (RL, RR)
    # lowest foot point of the default pose touches z = 0 at a trunk height of 0.32177 m
    # (build.standing_height), plus 1 cm clearance
    init_base_height=0.3318,
    termination_height=0.12,
    gait_period=0.5,
    gait_offsets=(0.0, 0.5, 0.5, 0.0),  # FR, FL, RR, RL: trot, diagonal pairs in phase
    stance_fraction=0.5,
    stance_width=0.314,  # the default pose's (front 0.315, rear 0.313 m); test_robots checks it
    max_foot_force=100.0,
    scan_x=_grid(-0.8, 0.8, 17),
    scan_y=_grid(-0.5, 0.5, 11),
    reward_overrides=(("feet_flat_orientation", 0.0),),
    physics_overrides=(("solver_iterations", 2), ("ls_iterations", 4)),
    splay_joints=tuple(f"{leg}_hip_joint" for leg in _LEGS),  # abduction
    # thigh and calf along their boxes (hip to knee, knee to foot: 0.213 m each), the calf's ending
    # 1.1 cm above the foot sphere
    leg_capsules=tuple((f"{leg}_{part}", (0.0, 0.0, z0, 0.0, 0.0, z1), r) for leg in _LEGS
                       for part, z0, z1, r in (("thigh", -0.03, -0.19, 0.02), ("calf", -0.02, -0.17, 0.012))),
)
