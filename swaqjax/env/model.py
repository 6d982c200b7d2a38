"""Build the simulated scene once: robot MJCF + curriculum heightfield -> MjModel -> mjx.Model.

Every name of the `RobotSpec` is resolved to an id here, so the step functions index arrays
only (STYLE: resolve names once, when the env is built).

Foot contact forces are read from MuJoCo contact sensors added to the scene, one per foot
collision geom (`<contact geom1=FOOT_GEOM num=4 data="force normal tangent" reduce="mindist"/>`):
both MJX implementations fill `data.sensordata` from them, whereas their contact and
constraint arrays differ in layout (the JAX impl's are per env and fixed-size, Warp's are shared
by all envs). A slot holds one contact of the geom: its force in the contact frame, as the foot
geom exerts it on the terrain, and that frame's normal and first tangent (pointing away from the
foot); empty slots are zero. Both implementations make at most 4 contacts per heightfield pair,
hence 4 slots.
"""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np
from mujoco import mjx

from swaqjax.settings import PhysicsConfig
from swaqjax.env.backend import MAX_CONTACTS_NUMERIC, Capacity, capacity_bound, capped_slots, put_model
from swaqjax.env.terrain_contact import contact_cap, potential_contacts
from swaqjax.robots import load_spec
from swaqjax.robots.collision import add_leg_capsules, set_contact_timeconst, sphere_feet
from swaqjax.robots.spec import RobotSpec
from swaqjax.terrain import TerrainGrid, add_hfield

TERRAIN_FRICTION = 0.01  # MuJoCo takes the max of both geoms' friction: keep the terrain's out of the way
CONTACT_SLOTS = 4  # contacts per foot-geom sensor: both impls make at most 4 per heightfield pair
SLOT_SIZE = 9  # force (3, contact frame) + normal (3) + tangent (3), world frame
_CONTACT_DATA = (mujoco.mjtConDataField.mjCONDATA_FORCE, mujoco.mjtConDataField.mjCONDATA_NORMAL,
                 mujoco.mjtConDataField.mjCONDATA_TANGENT)
_REDUCE_MINDIST = 1  # MJX's JAX impl orders a geom's contacts correctly only under mindist (or maxforce)


@dataclasses.dataclass(frozen=True)
class EnvModel:
    """The compiled scene and the ids the env needs (host-side numpy, static under jit)."""

    mj_model: mujoco.MjModel
    mjx_model: mjx.Model
    impl: str  # "jax" or "warp" (resolved, never "auto")
    capacity: Capacity  # MJX-Warp contact slots / constraint rows per env
    capacity_bound: Capacity  # the most this scene can produce per env (the JAX impl's static sizes)
    max_contacts: int  # the contacts kept per condim group (max_contact_points; 0: no cap)
    hfield_sphere: str  # env.physics.hfield_sphere: "prisms" (MJX's collider) or "nearest" (env/terrain_contact.py)
    capped_slots: np.ndarray  # [G, ncon] bool: the contact slots of each group the cap cuts (backend.capped_slots)
    qpos_adr: np.ndarray  # [nj] qpos index of each actuated joint
    dof_adr: np.ndarray  # [nj] qvel index of each actuated joint
    base_body: int
    feet_sites: np.ndarray  # [nf]
    foot_geoms: np.ndarray  # [k] every foot collision geom
    geom_to_foot: np.ndarray  # [ngeom] foot index of a geom, -1 for non-feet
    contact_sensor_adr: np.ndarray  # [k] sensordata address of each foot geom's contact sensor
    contact_sensor_foot: np.ndarray  # [k] foot index of each of those sensors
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


def scene_spec(robot: RobotSpec, grid: TerrainGrid, physics: PhysicsConfig) -> tuple[mujoco.MjSpec, RobotSpec]:
    """Robot MJCF + one heightfield geom for the whole terrain grid, not yet compiled, and the
    robot as it collides there: `physics.sphere_feet` renames its feet's geoms (each capsule two
    spheres), every other setting keeps `robot` as it is."""
    spec = load_spec(robot)
    if physics.sphere_feet:
        robot = sphere_feet(spec, robot)
    add_hfield(spec, grid, name="terrain")
    # lights only matter for rendering (eval --video); MJX ignores them
    spec.worldbody.add_light(name="sun", pos=[0, 0, 20], dir=[0, 0, -1], type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL, diffuse=[0.7, 0.7, 0.7])
    for geom in spec.geoms:
        if geom.name == "terrain":
            geom.friction = [TERRAIN_FRICTION, 0.005, 0.0001]
    feet = [g for foot in robot.feet_geoms for g in foot]
    # the feet's contacts at physics.contact_timeconst; their friction is the foot's either way
    # (the terrain's is ~0 and MuJoCo's mix takes the max)
    set_contact_timeconst([spec.geom(g) for g in feet], physics.contact_timeconst)
    if physics.leg_collisions:
        # frictionless (condim 1): a leg that meets a riser is stopped, not held, with one
        # constraint row per contact instead of a pyramid's four; the feet's time constant
        add_leg_capsules(spec, robot, condim=1, timeconst=physics.contact_timeconst)
    add_contact_sensors(spec, feet)
    if physics.max_contacts or physics.hfield_sphere == "nearest":  # "nearest": its value set once compiled
        spec.add_numeric(name=MAX_CONTACTS_NUMERIC, data=[physics.max_contacts or -1])
    return spec, robot


def _contact_cap(m: mujoco.MjModel, physics: PhysicsConfig) -> int:
    """The scene's `max_contact_points` (0: none): `physics.max_contacts`, or under
    `hfield_sphere="nearest"` without one the number of foot spheres on the heightfield (one
    slot each, `terrain_contact.contact_cap`), written into the compiled model's numeric."""
    if physics.hfield_sphere != "nearest":
        return int(physics.max_contacts)
    cap = int(physics.max_contacts) or contact_cap(m)
    m.numeric_data[m.numeric_adr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_NUMERIC, MAX_CONTACTS_NUMERIC)]] = cap
    return cap


def _compile(spec: mujoco.MjSpec, physics: PhysicsConfig) -> mujoco.MjModel:
    m = spec.compile()
    _options(m, physics)
    return m


def compile_scene(robot: RobotSpec, grid: TerrainGrid, physics: PhysicsConfig) -> mujoco.MjModel:
    """Robot MJCF + one heightfield geom for the whole terrain grid, compiled (`scene_spec`)."""
    return _compile(scene_spec(robot, grid, physics)[0], physics)


def contact_sensor_name(geom: str) -> str:
    return f"contact_{geom}"


def add_contact_sensors(spec: mujoco.MjSpec, geoms: list[str]) -> None:
    """One contact sensor per geom of `geoms` (see the module docstring), named `contact_<geom>`."""
    dataspec = sum(1 << int(f) for f in _CONTACT_DATA)
    for g in geoms:  # intprm: (data fields, reduction, slots), as the MJCF's data/reduce/num
        spec.add_sensor(name=contact_sensor_name(g), type=mujoco.mjtSensor.mjSENS_CONTACT,
                        objtype=mujoco.mjtObj.mjOBJ_GEOM, objname=g,
                        intprm=[dataspec, _REDUCE_MINDIST, CONTACT_SLOTS])


def build_env_model(robot: RobotSpec, grid: TerrainGrid, physics: PhysicsConfig) -> EnvModel:
    """Compile the scene, put it on the device and resolve every name of `robot` to ids.

    `physics.impl` must be resolved ("jax" or "warp", see `backend.resolve_impl`)."""
    if physics.impl not in ("jax", "warp"):
        raise ValueError(f"build_env_model: physics.impl = {physics.impl!r}; resolve it first (backend.resolve_impl)")
    from swaqjax.config import check_physics  # here: swaqjax.config imports swaqjax.env

    check_physics(physics)  # again with the impl resolved: "auto" may have become "warp"
    spec, robot = scene_spec(robot, grid, physics)  # robot: its feet's geoms as the scene names them
    m = _compile(spec, physics)
    cap = _contact_cap(m, physics)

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
    sensors = [oid(mujoco.mjtObj.mjOBJ_SENSOR, contact_sensor_name(n)) for foot in robot.feet_geoms for n in foot]
    bound = capacity_bound(m)
    capacity = Capacity(physics.nconmax or bound.nconmax, physics.njmax or bound.njmax)
    return EnvModel(
        mj_model=m,
        mjx_model=put_model(m, physics.impl),
        impl=physics.impl,
        capacity=capacity,
        capacity_bound=bound,
        max_contacts=cap,
        hfield_sphere=physics.hfield_sphere,
        capped_slots=capped_slots(m, cap, potential_contacts(m, physics.hfield_sphere)),
        qpos_adr=np.array([m.jnt_qposadr[j] for j in joints], np.int32),
        dof_adr=np.array([m.jnt_dofadr[j] for j in joints], np.int32),
        base_body=oid(mujoco.mjtObj.mjOBJ_BODY, robot.base_body),
        feet_sites=np.array([oid(mujoco.mjtObj.mjOBJ_SITE, n) for n in robot.feet_sites], np.int32),
        foot_geoms=np.array(foot_geoms, np.int32),
        geom_to_foot=geom_to_foot,
        contact_sensor_adr=np.array([m.sensor_adr[i] for i in sensors], np.int32),
        contact_sensor_foot=np.array([f for f, names in enumerate(robot.feet_geoms) for _ in names], np.int32),
        joint_range=np.array([m.jnt_range[j] for j in joints], np.float32),
        default_pose=np.array(robot.default_pose, np.float32),
        kp=np.array(robot.kp, np.float32),
        kd=np.array(robot.kd, np.float32),
        effort_limit=np.array(robot.effort_limit, np.float32),
        total_mass=float(m.body_mass.sum()),
    )
