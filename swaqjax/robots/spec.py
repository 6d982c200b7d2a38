"""`RobotSpec`: everything the env needs to know about one robot, in one frozen dataclass.

Names are resolved to MuJoCo ids once, when the env is built (`swaqjax.env.model`); nothing
outside `swaqjax/robots/` names a particular robot.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

ASSETS_DIR = Path(__file__).resolve().parents[2] / "assets"
INIT_CLEARANCE = 0.01  # [m] gap between the lowest foot point and the ground in the home pose


@dataclasses.dataclass(frozen=True)
class RobotSpec:
    """A legged robot as the locomotion env sees it.

    All per-joint tuples follow `joint_names` (the action order). Units: rad, m, N m, s.
    """

    name: str
    mjcf: str  # path of the generated MJCF relative to `assets/`, e.g. "go1/go1.xml"
    joint_names: tuple[str, ...]  # actuated hinge joints, action order
    default_pose: tuple[float, ...]  # q0 [rad]: joint targets of the standing pose
    kp: tuple[float, ...]  # PD stiffness [N m / rad]
    kd: tuple[float, ...]  # PD damping [N m s / rad]
    effort_limit: tuple[float, ...]  # torque clip [N m], from the URDF
    action_scale: float  # joint target = q0 + action_scale * action
    base_body: str  # floating-base body
    imu_site: str  # site on the base for angular velocity / gravity
    feet_sites: tuple[str, ...]  # one site per foot at the sole (height, velocity, orientation)
    feet_geoms: tuple[tuple[str, ...], ...]  # per foot: the collision geoms that touch the terrain
    feet_left_right: tuple[tuple[int, int], ...]  # (left, right) foot-index pairs for the feet-distance term
    init_base_height: float  # base height [m] above flat ground in the default pose, feet touching
    termination_height: float  # base height [m] above the terrain under it below which the robot has fallen
    gait_period: float  # [s]
    gait_offsets: tuple[float, ...]  # phase offset per foot in [0, 1)
    stance_fraction: float  # fraction of the gait cycle a foot is in stance
    stance_width: float  # [m] desired lateral (base-frame y) distance of each (left, right) foot pair: the feet-distance term's target
    max_foot_force: float  # [N] vertical foot force above which the force-too-large term penalises
    scan_x: tuple[float, ...]  # height-scan grid, x coordinates [m] in the yaw frame (forward)
    scan_y: tuple[float, ...]  # height-scan grid, y coordinates [m] in the yaw frame (left)
    # this robot's RewardConfig fields that differ from the defaults (weights, the form of the total)
    reward_overrides: tuple[tuple[str, float | bool], ...] = ()
    # this robot's CommandConfig fields that differ from the defaults (the command ranges)
    command_overrides: tuple[tuple[str, tuple[float, float]], ...] = ()
    # this robot's PhysicsConfig fields that differ from the defaults (the solver's iterations, the
    # G1's sphere feet)
    physics_overrides: tuple[tuple[str, bool | int | float | str], ...] = ()
    splay_joints: tuple[str, ...] = ()  # the hip roll / yaw (abduction) joints: the `hip_pos` term's
    # collision capsules of the legs, (body, fromto [x0, y0, z0, x1, y1, z1] m in the body frame,
    # radius m), added only under `env.physics.leg_collisions` (docs/DESIGN.md, "The env")
    leg_capsules: tuple[tuple[str, tuple[float, ...], float], ...] = ()

    @property
    def num_joints(self) -> int:
        return len(self.joint_names)

    @property
    def num_feet(self) -> int:
        return len(self.feet_sites)

    @property
    def standing_height(self) -> float:
        """[m] base height over flat ground in the default pose with the feet touching."""
        return self.init_base_height - INIT_CLEARANCE

    @property
    def num_scan(self) -> int:
        return len(self.scan_x) * len(self.scan_y)

    @property
    def mjcf_path(self) -> Path:
        return ASSETS_DIR / self.mjcf
