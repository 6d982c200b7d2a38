"""Build the simulated scene once: robot MJCF + curriculum heightfield -> MjModel -> mjx.Model.

Every name of the `RobotSpec` is resolved to an id here, so the step functions index arrays
only (STYLE: resolve names once, when the env is built).
"""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np
from mujoco import mjx

from swaqjax.config import PhysicsConfig
from swaqjax.robots import load_spec
from swaqjax.robots.spec import RobotSpec
from swaqjax.terrain import TerrainGrid, add_hfield

TERRAIN_FRICTION = 0.01  # MuJoCo takes the max of both geoms' friction: keep the terrain's out of the way


@dataclasses.dataclass(frozen=True)
class EnvModel:
    """The compiled scene and the ids the env needs (host-side numpy, static under jit)."""

    mj_model: mujoco.MjModel
    mjx_model: mjx.Model
    qpos_adr: np.ndarray  # [nj] qpos index of each actuated joint
    dof_adr: np.ndarray  # [nj] qvel index of each actuated joint
    base_body: int
    feet_sites: np.ndarray  # [nf]
    foot_geoms: np.ndarray  # [k] every foot collision geom
    geom_to_foot: np.ndarray  # [ngeom] foot index of a geom, -1 for non-feet
    joint_range: np.ndarray  # [nj, 2] rad
    default_pose: np.ndarray  # [nj] rad
    kp: np.ndarray  # [nj]
    kd: np.ndarray  # [nj]
    effort_limit: np.ndarray  # [nj] N m
    total_mass: float  # kg (nominal)

    @property
    def num_joints(self) -> int:
        return len(self.qpos_adr)

    @property
    def num_feet(self) -> int:
        return len(self.feet_sites)


def _options(m: mujoco.MjModel, physics: PhysicsConfig) -> None:
    m.opt.timestep = physics.sim_dt
    m.opt.iterations = physics.solver_iterations
    m.opt.ls_iterations = physics.ls_iterations
    m.opt.cone = mujoco.mjtCone.mjCONE_PYRAMIDAL if physics.cone == "pyramidal" else mujoco.mjtCone.mjCONE_ELLIPTIC
    m.opt.solver = mujoco.mjtSolver.mjSOL_NEWTON
    # no joint damping in the model (the PD law is explicit), so Euler damping is unneeded work
    m.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_EULERDAMP


def compile_scene(robot: RobotSpec, grid: TerrainGrid, physics: PhysicsConfig) -> mujoco.MjModel:
    """Robot MJCF + one heightfield geom for the whole terrain grid, compiled."""
    spec = load_spec(robot)
    add_hfield(spec, grid, name="terrain")
    # lights only matter for rendering (eval --video); MJX ignores them
    spec.worldbody.add_light(name="sun", pos=[0, 0, 20], dir=[0, 0, -1], type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL, diffuse=[0.7, 0.7, 0.7])
    for geom in spec.geoms:
        if geom.name == "terrain":
            geom.friction = [TERRAIN_FRICTION, 0.005, 0.0001]
    m = spec.compile()
    _options(m, physics)
    return m


def build_env_model(robot: RobotSpec, grid: TerrainGrid, physics: PhysicsConfig) -> EnvModel:
    """Compile the scene, put it on the device and resolve every name of `robot` to ids."""
    m = compile_scene(robot, grid, physics)

    def jid(name: str) -> int:
        i = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name)
        if i < 0:
            raise ValueError(f"robot {robot.name}: joint {name!r} not in {robot.mjcf_path}")
        return i

    def oid(kind: mujoco.mjtObj, name: str) -> int:
        i = mujoco.mj_name2id(m, kind, name)
        if i < 0:
            raise ValueError(f"robot {robot.name}: {kind.name} {name!r} not in {robot.mjcf_path}")
        return i

    joints = [jid(n) for n in robot.joint_names]
    geom_to_foot = np.full(m.ngeom, -1, np.int32)
    foot_geoms = []
    for f, names in enumerate(robot.feet_geoms):
        for n in names:
            g = oid(mujoco.mjtObj.mjOBJ_GEOM, n)
            geom_to_foot[g] = f
            foot_geoms.append(g)
    impl = physics.impl
    mjx_model = mjx.put_model(m, impl=impl)
    return EnvModel(
        mj_model=m,
        mjx_model=mjx_model,
        qpos_adr=np.array([m.jnt_qposadr[j] for j in joints], np.int32),
        dof_adr=np.array([m.jnt_dofadr[j] for j in joints], np.int32),
        base_body=oid(mujoco.mjtObj.mjOBJ_BODY, robot.base_body),
        feet_sites=np.array([oid(mujoco.mjtObj.mjOBJ_SITE, n) for n in robot.feet_sites], np.int32),
        foot_geoms=np.array(foot_geoms, np.int32),
        geom_to_foot=geom_to_foot,
        joint_range=np.array([m.jnt_range[j] for j in joints], np.float32),
        default_pose=np.array(robot.default_pose, np.float32),
        kp=np.array(robot.kp, np.float32),
        kd=np.array(robot.kd, np.float32),
        effort_limit=np.array(robot.effort_limit, np.float32),
        total_mass=float(m.body_mass.sum()),
    )
