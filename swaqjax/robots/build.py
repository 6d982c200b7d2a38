"""Generate the committed MJX-friendly MJCF in `assets/` from the `example-robot-data` URDFs.

    python -m swaqjax.robots.build --all          # regenerate assets/go1/go1.xml and assets/g1/g1.xml
    python -m swaqjax.robots.build --robot go1    # one robot
    python -m swaqjax.robots.build --check        # exit 1 if a committed file differs from a fresh build

The URDFs come from the installed `example-robot-data` distribution (`pip install
example-robot-data==6.0.0`, or `pip install -e .[assets]`); it is imported only here, lazily, so
training reads the committed MJCF and never needs it.

What the conversion does (deterministically, no mesh files referenced):

* parses the URDF with `xml.etree`; every visual/collision mesh is dropped;
* joints that are not actuated are welded: URDF `fixed` joints, and for the G1 every joint but
  the 12 leg joints and `waist_yaw_joint` (welded at a fixed arm/waist pose,
  `_BuildConfig.weld_angles`). A welded child link is merged into its parent: masses add, the
  centre of mass and the full inertia tensor are combined exactly (parallel-axis theorem), and
  the link's children are re-attached with the composed transform. Zero-mass dummy links
  (cameras, IMU frames, contour links, the Go1's massless `base` root) thereby disappear; the
  remaining bodies are the base and the actuated links;
* builds a `mujoco.MjSpec` directly from that tree: a free joint `floating_base` on the base,
  hinge joints with the URDF ranges (radian), armature per joint, zero damping and
  frictionloss (the env models PD and joint friction itself), one `motor`-type actuator per
  actuated joint in `RobotSpec.joint_names` order (gear 1, ctrlrange = +-URDF effort);
* geoms: primitive visuals (group 2, contype 0, conaffinity 0) from the URDF's primitive
  collision shapes plus capsules along the links and boxes for trunk/pelvis/torso; per foot the
  collision primitives (`contype=1 conaffinity=0 condim=3`, group 3), the only geoms that can
  collide (the env's terrain is `contype=0 conaffinity=1`, so feet touch only terrain);
* sites (group 5): `imu` on the base, one `<foot>_site` per foot, plus a `home` keyframe at the
  default pose with the feet 1 cm above z = 0.

Units: m, kg, kg m^2, rad, N m, s.
"""

from __future__ import annotations

import argparse
import dataclasses
import filecmp
import math
import sys
import tempfile
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Sequence

import mujoco
import numpy as np

from swaqjax.robots.spec import ASSETS_DIR

_ERD_HINT = "pip install example-robot-data==6.0.0 (or pip install -e .[assets])"

TIMESTEP = 0.005  # [s] physics step written into the MJCF
INIT_CLEARANCE = 0.01  # [m] gap between the lowest foot point and the ground in the home pose

_VISUAL_GROUP = 2
_COLLISION_GROUP = 3
_SITE_GROUP = 5


# --------------------------------------------------------------------------------------
# Per-robot build recipe
# --------------------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class _Prim:
    """A primitive geom in a link frame. size follows MuJoCo (capsule: radius, half length)."""

    kind: str  # "box" | "sphere" | "capsule" | "cylinder"
    size: tuple[float, ...]
    pos: tuple[float, float, float] = (0.0, 0.0, 0.0)
    zaxis: tuple[float, float, float] = (0.0, 0.0, 1.0)  # direction of the geom's z axis (capsule axis)
    rgba: tuple[float, float, float, float] | None = None


@dataclasses.dataclass(frozen=True)
class _Foot:
    """Foot collision primitives on a (URDF) link, named `<name>` or `<name>_<i>`."""

    name: str
    link: str
    prims: tuple[_Prim, ...]
    site_pos: tuple[float, float, float]  # foot site, link frame


@dataclasses.dataclass(frozen=True)
class _BuildConfig:
    robot: str  # RobotSpec name
    urdf: str  # path below example-robot-data's robots/ folder
    out: str  # path below assets/
    root: str  # base link (links above it are dropped; they must be massless)
    imu: tuple[str, tuple[float, float, float]]  # (link, position in the link frame)
    armature: tuple[tuple[str, float], ...]  # (joint-name substring, armature [kg m^2]), first match wins
    weld_angles: tuple[tuple[str, float], ...] = ()  # revolute joints welded at a non-zero angle [rad]
    feet: tuple[_Foot, ...] = ()
    capsule_radius: float = 0.02  # [m] visual capsules along links (0: none)
    capsule_skip_links: tuple[str, ...] = ()  # links that get no capsule to their children
    capsule_extra_children: tuple[str, ...] = ()  # fixed joints that also get a capsule (feet, hands)
    extra_visuals: tuple[tuple[str, _Prim], ...] = ()  # (link, prim)
    min_urdf_prim: float = 0.01  # [m] URDF primitive collision shapes smaller than this are not drawn
    rgba: tuple[float, float, float, float] = (0.6, 0.6, 0.6, 1.0)
    foot_rgba: tuple[float, float, float, float] = (0.1, 0.1, 0.1, 1.0)


_DOWN = (0.0, 0.0, -1.0)


def _go1_config() -> _BuildConfig:
    feet = tuple(
        _Foot(
            name=f"{leg}_foot",
            link=f"{leg}_foot",
            prims=(_Prim("sphere", (0.02,)),),  # the URDF's own foot sphere, radius 0.02 m
            site_pos=(0.0, 0.0, 0.0),  # sphere centre
        )
        for leg in ("FR", "FL", "RR", "RL")
    )
    return _BuildConfig(
        robot="go1",
        urdf="go1_description/urdf/go1.urdf",
        out="go1/go1.xml",
        root="trunk",
        imu=("imu_link", (0.0, 0.0, 0.0)),
        # legged_gym / MuJoCo Playground Go1 use a small uniform reflected rotor inertia.
        armature=(("", 0.005),),
        feet=feet,
        capsule_radius=0.0,  # the URDF primitives (trunk box, hip/rotor cylinders, link boxes) suffice
        rgba=(0.25, 0.25, 0.28, 1.0),
    )


def _g1_config() -> _BuildConfig:
    feet = []
    for side in ("left", "right"):
        # Two sole capsules per foot, heel (x=-0.045) to toe (x=0.115), y = +-0.0275, radius 0.01,
        # bottom at z=-0.035 in the ankle_roll frame: the URDF's four 5 mm contact spheres
        # (x in {-0.05, 0.12}, y = +-0.025..0.03, z = -0.03) give the same sole plane.
        caps = tuple(
            _Prim("capsule", (0.01, 0.08), pos=(0.035, y, -0.025), zaxis=(1.0, 0.0, 0.0)) for y in (0.0275, -0.0275)
        )
        feet.append(_Foot(name=f"{side}_foot", link=f"{side}_ankle_roll_link", prims=caps, site_pos=(0.035, 0.0, -0.035)))
    extra = [
        ("pelvis", _Prim("box", (0.05, 0.085, 0.055), pos=(0.0, 0.0, -0.055))),
        ("torso_link", _Prim("box", (0.06, 0.09, 0.17), pos=(0.0, 0.0, 0.13))),
        ("torso_link", _Prim("capsule", (0.03, 0.05), pos=(0.005, 0.0, 0.33))),  # neck
        ("torso_link", _Prim("sphere", (0.07,), pos=(0.01, 0.0, 0.42))),  # head
    ]
    for side in ("left", "right"):
        extra.append(
            (f"{side}_ankle_roll_link", _Prim("box", (0.085, 0.035, 0.008), pos=(0.035, 0.0, -0.027), rgba=(0.1, 0.1, 0.1, 1)))
        )
    return _BuildConfig(
        robot="g1",
        urdf="g1_description/urdf/g1_29dof_rev_1_0.urdf",
        out="g1/g1.xml",
        root="pelvis",
        imu=("imu_in_pelvis", (0.0, 0.0, 0.0)),
        # reflected rotor inertias of the G1 motors (MuJoCo Playground / unitree_mujoco)
        armature=(
            ("hip_pitch", 0.01017752),
            ("hip_roll", 0.02510193),
            ("hip_yaw", 0.01017752),
            ("knee", 0.02510193),
            ("ankle", 0.00721945),
            ("waist_yaw", 0.01017752),
        ),
        # welded pose of the non-actuated joints (all others, waist roll/pitch included, at 0):
        # arms hanging slightly abducted, elbows bent ~40 deg from straight (elbow = 0 is a 90 deg bend)
        weld_angles=(
            ("left_shoulder_roll_joint", 0.15),
            ("right_shoulder_roll_joint", -0.15),
            ("left_elbow_joint", 0.9),
            ("right_elbow_joint", 0.9),
        ),
        feet=tuple(feet),
        capsule_radius=0.03,
        capsule_skip_links=("pelvis", "torso_link", "waist_yaw_link", "waist_roll_link"),
        capsule_extra_children=("left_hand_palm_joint", "right_hand_palm_joint"),
        extra_visuals=tuple(extra),
        rgba=(0.7, 0.7, 0.72, 1.0),
    )


def _configs() -> dict[str, _BuildConfig]:
    return {"go1": _go1_config(), "g1": _g1_config()}


# --------------------------------------------------------------------------------------
# URDF tree
# --------------------------------------------------------------------------------------


def _rpy_matrix(rpy: Sequence[float]) -> np.ndarray:
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return rz @ ry @ rx


def _axis_angle(axis: Sequence[float], angle: float) -> np.ndarray:
    a = np.asarray(axis, float)
    a = a / np.linalg.norm(a)
    k = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + math.sin(angle) * k + (1 - math.cos(angle)) * (k @ k)


def _floats(text: str | None, n: int, default: float = 0.0) -> np.ndarray:
    if text is None:
        return np.full(n, default)
    vals = [float(v) for v in text.split()]
    if len(vals) != n:
        raise ValueError(f"expected {n} numbers, got {text!r}")
    return np.array(vals)


def _origin(el: ET.Element | None) -> tuple[np.ndarray, np.ndarray]:
    """(R 3x3, p 3) of a URDF <origin> (identity when absent)."""
    o = None if el is None else el.find("origin")
    if o is None:
        return np.eye(3), np.zeros(3)
    return _rpy_matrix(_floats(o.get("rpy"), 3)), _floats(o.get("xyz"), 3)


def _z_to_rot(z: Sequence[float]) -> np.ndarray:
    """A rotation whose third column is the unit vector z (deterministic choice of x, y)."""
    quat = np.zeros(4)
    mujoco.mju_quatZ2Vec(quat, np.asarray(z, float))
    mat = np.zeros(9)
    mujoco.mju_quat2Mat(mat, quat)
    return mat.reshape(3, 3)


@dataclasses.dataclass
class _Geom:
    """A geom in the frame of the body it currently belongs to."""

    name: str
    kind: str
    size: tuple[float, ...]
    pos: np.ndarray
    rot: np.ndarray  # 3x3, geom frame in body frame
    rgba: tuple[float, float, float, float]
    collision: bool = False


@dataclasses.dataclass
class _Link:
    name: str
    mass: float
    com: np.ndarray  # [m] in the link frame
    inertia: np.ndarray  # [kg m^2] 3x3 about the com, link axes
    geoms: list[_Geom] = dataclasses.field(default_factory=list)
    sites: list[tuple[str, np.ndarray]] = dataclasses.field(default_factory=list)  # (name, pos in link frame)


@dataclasses.dataclass
class _Joint:
    name: str
    kind: str  # "revolute" | "fixed"
    parent: str
    child: str
    rot: np.ndarray  # child frame in parent frame (the joint frame, at q = 0)
    pos: np.ndarray
    axis: np.ndarray  # in the child frame
    lower: float = 0.0
    upper: float = 0.0
    effort: float = 0.0


def _parse_urdf(text: str) -> tuple[dict[str, _Link], list[_Joint]]:
    root = ET.fromstring(text)
    links: dict[str, _Link] = {}
    for el in root.findall("link"):
        inertial = el.find("inertial")
        if inertial is None:
            links[el.get("name")] = _Link(el.get("name"), 0.0, np.zeros(3), np.zeros((3, 3)))
            continue
        rot, pos = _origin(inertial)
        mass = float(inertial.find("mass").get("value"))
        i = {k: float(v) for k, v in inertial.find("inertia").attrib.items()}
        tensor = np.array(
            [[i["ixx"], i["ixy"], i["ixz"]], [i["ixy"], i["iyy"], i["iyz"]], [i["ixz"], i["iyz"], i["izz"]]]
        )
        links[el.get("name")] = _Link(el.get("name"), mass, pos, rot @ tensor @ rot.T)
        # keep the URDF's primitive collision shapes (not meshes) as visual geometry
        for k, col in enumerate(el.findall("collision")):
            geo = col.find("geometry")
            crot, cpos = _origin(col)
            shape = geo[0]
            if shape.tag == "box":
                size = tuple(0.5 * _floats(shape.get("size"), 3))
                kind = "box"
            elif shape.tag == "sphere":
                size = (float(shape.get("radius")),)
                kind = "sphere"
            elif shape.tag == "cylinder":
                size = (float(shape.get("radius")), 0.5 * float(shape.get("length")))
                kind = "cylinder"
            else:  # mesh: dropped
                continue
            links[el.get("name")].geoms.append(_Geom(f"urdf:{el.get('name')}:{k}", kind, size, cpos, crot, ()))
    joints = []
    for el in root.findall("joint"):
        rot, pos = _origin(el)
        kind = el.get("type")
        if kind not in ("revolute", "fixed", "continuous"):
            raise ValueError(f"unsupported URDF joint type {kind!r} ({el.get('name')})")
        axis_el = el.find("axis")
        axis = _floats(None if axis_el is None else axis_el.get("xyz"), 3) if axis_el is not None else np.array([1.0, 0, 0])
        lim = el.find("limit")
        j = _Joint(el.get("name"), kind, el.find("parent").get("link"), el.find("child").get("link"), rot, pos, axis)
        if lim is not None:
            j.lower = float(lim.get("lower", 0.0))
            j.upper = float(lim.get("upper", 0.0))
            j.effort = float(lim.get("effort", 0.0))
        joints.append(j)
    return links, joints


def _merge_into(parent: _Link, child: _Link, rot: np.ndarray, pos: np.ndarray) -> None:
    """Weld `child` (frame (rot, pos) in `parent`) into `parent`: exact combined mass properties."""
    m1, m2 = parent.mass, child.mass
    c2 = pos + rot @ child.com
    i2 = rot @ child.inertia @ rot.T
    mass = m1 + m2
    if mass > 0:
        com = (m1 * parent.com + m2 * c2) / mass
        inertia = np.zeros((3, 3))
        for m, c, i in ((m1, parent.com, parent.inertia), (m2, c2, i2)):
            d = c - com
            inertia += i + m * (d @ d * np.eye(3) - np.outer(d, d))
        parent.mass, parent.com, parent.inertia = mass, com, inertia
    for g in child.geoms:
        parent.geoms.append(dataclasses.replace(g, pos=pos + rot @ g.pos, rot=rot @ g.rot))
    for name, p in child.sites:
        parent.sites.append((name, pos + rot @ p))


# --------------------------------------------------------------------------------------
# Build
# --------------------------------------------------------------------------------------


def _urdf_dir() -> Path:
    try:
        from importlib.metadata import PackageNotFoundError, distribution

        dist = distribution("example-robot-data")
    except PackageNotFoundError as e:  # pragma: no cover - depends on the environment
        raise ModuleNotFoundError(f"example-robot-data is needed to build the robot assets: {_ERD_HINT}") from e
    path = Path(str(dist.locate_file("cmeel.prefix/share/example-robot-data/robots")))
    if not path.is_dir():  # pragma: no cover
        raise FileNotFoundError(f"example-robot-data robots folder not found at {path}: {_ERD_HINT}")
    return path


def _robot_spec(name: str):
    from swaqjax.robots import get_robot

    return get_robot(name)


def _prim_geom(name: str, prim: _Prim, rgba, collision: bool = False) -> _Geom:
    return _Geom(name, prim.kind, prim.size, np.array(prim.pos, float), _z_to_rot(prim.zaxis), prim.rgba or rgba, collision)


def build_spec(robot: str, urdf_text: str | None = None) -> mujoco.MjSpec:
    """The MjSpec of `robot` ("go1" | "g1") built from its example-robot-data URDF."""
    cfg = _configs()[robot]
    rspec = _robot_spec(robot)
    if urdf_text is None:
        urdf_text = (_urdf_dir() / cfg.urdf).read_text()
    links, joints = _parse_urdf(urdf_text)
    by_name = {j.name: j for j in joints}
    actuated = set(rspec.joint_names)
    for name in actuated:
        if name not in by_name or by_name[name].kind not in ("revolute", "continuous"):
            raise ValueError(f"{robot}: actuated joint {name!r} is not a revolute joint of the URDF")

    # URDF primitives get the robot colour; foot geoms, sites and extra visuals are added per link
    for link in links.values():
        link.geoms = [
            dataclasses.replace(g, rgba=cfg.rgba)
            for g in link.geoms
            if max(g.size) >= cfg.min_urdf_prim
        ]
    if cfg.capsule_radius > 0:
        for j in joints:
            if j.parent in cfg.capsule_skip_links:
                continue
            if j.kind == "fixed" and j.name not in cfg.capsule_extra_children:
                continue
            length = float(np.linalg.norm(j.pos))
            if length < 0.02:
                continue
            links[j.parent].geoms.append(
                _Geom(
                    f"cap:{j.name}",
                    "capsule",
                    (cfg.capsule_radius, 0.5 * length),
                    0.5 * j.pos,
                    _z_to_rot(j.pos / length),
                    cfg.rgba,
                )
            )
    for link, prim in cfg.extra_visuals:
        links[link].geoms.append(_prim_geom(f"extra:{link}", prim, cfg.rgba))
    for foot in cfg.feet:
        for k, prim in enumerate(foot.prims):
            gname = foot.name if len(foot.prims) == 1 else f"{foot.name}_{k}"
            links[foot.link].geoms.append(_prim_geom(gname, prim, cfg.foot_rgba, collision=True))
        links[foot.link].sites.append((f"{foot.name}_site", np.array(foot.site_pos, float)))
    links[cfg.imu[0]].sites.append(("imu", np.array(cfg.imu[1], float)))

    # drop the (massless) links above the root
    children: dict[str, list[_Joint]] = {}
    for j in joints:
        children.setdefault(j.parent, []).append(j)
    parent_of = {j.child: j for j in joints}
    above = cfg.root
    while above in parent_of:
        j = parent_of[above]
        above = j.parent
        if links[above].mass > 1e-4 or not np.allclose(j.pos, 0) or not np.allclose(j.rot, np.eye(3)):
            raise ValueError(f"{robot}: cannot drop link {above!r} above the root {cfg.root!r}")

    # weld everything that is not actuated: depth-first from the root, merging welded subtrees
    weld = dict(cfg.weld_angles)
    kept: list[tuple[str, _Joint | None]] = []  # (link, joint to its parent) in tree order

    def visit(link_name: str, joint: _Joint | None) -> None:
        kept.append((link_name, joint))
        stack = list(children.get(link_name, []))
        while stack:
            j = stack.pop(0)
            if j.name in actuated:
                visit(j.child, j)
                continue
            rot = j.rot @ _axis_angle(j.axis, weld.get(j.name, 0.0)) if j.kind != "fixed" else j.rot
            _merge_into(links[link_name], links[j.child], rot, j.pos)
            # re-attach the welded child's joints to this link, composed with the weld transform
            regrafted = [
                dataclasses.replace(c, parent=link_name, rot=rot @ c.rot, pos=j.pos + rot @ c.pos)
                for c in children.get(j.child, [])
            ]
            stack = regrafted + stack

    visit(cfg.root, None)
    unused = set(weld) - {j.name for j in joints}
    if unused:
        raise ValueError(f"{robot}: weld_angles name unknown joints {sorted(unused)}")

    # ---- MjSpec
    spec = mujoco.MjSpec()
    spec.modelname = robot
    spec.compiler.degree = False
    spec.compiler.inertiafromgeom = mujoco.mjtInertiaFromGeom.mjINERTIAFROMGEOM_FALSE
    spec.option.timestep = TIMESTEP
    armature = cfg.armature
    bodies: dict[str, mujoco.MjsBody] = {}
    for link_name, joint in kept:
        link = links[link_name]
        if link.mass <= 0:
            raise ValueError(f"{robot}: body {link_name!r} has no mass")
        if joint is None:
            body = spec.worldbody.add_body(name=link_name)
            body.add_freejoint(name="floating_base")
        else:
            body = bodies[joint.parent].add_body(name=link_name, pos=joint.pos, quat=_mat2quat(joint.rot))
            arm = next((a for key, a in armature if key in joint.name), None)
            if arm is None:
                raise ValueError(f"{robot}: no armature for joint {joint.name!r}")
            body.add_joint(
                name=joint.name,
                type=mujoco.mjtJoint.mjJNT_HINGE,
                axis=joint.axis / np.linalg.norm(joint.axis),
                range=[joint.lower, joint.upper],
                limited=mujoco.mjtLimited.mjLIMITED_TRUE if joint.kind == "revolute" else mujoco.mjtLimited.mjLIMITED_FALSE,
                armature=arm,
                damping=0.0,
                frictionloss=0.0,
            )
        bodies[link_name] = body
        body.explicitinertial = True
        body.mass = link.mass
        body.ipos = link.com
        i = link.inertia
        body.fullinertia = [i[0, 0], i[1, 1], i[2, 2], i[0, 1], i[0, 2], i[1, 2]]
        n_vis = 0
        for g in link.geoms:
            kw = dict(
                type=getattr(mujoco.mjtGeom, f"mjGEOM_{g.kind.upper()}"),
                size=list(g.size) + [0.0] * (3 - len(g.size)),
                pos=g.pos,
                quat=_mat2quat(g.rot),
                rgba=g.rgba,
            )
            if g.collision:
                body.add_geom(name=g.name, contype=1, conaffinity=0, condim=3, group=_COLLISION_GROUP, **kw)
            else:
                body.add_geom(
                    name=f"{link_name}_visual{n_vis}", contype=0, conaffinity=0, group=_VISUAL_GROUP, **kw
                )
                n_vis += 1
        for name, p in link.sites:
            body.add_site(name=name, pos=p, size=[0.01, 0, 0], group=_SITE_GROUP, rgba=[1, 0, 0, 1])

    for name in rspec.joint_names:
        j = by_name[name]
        if j.effort <= 0:
            raise ValueError(f"{robot}: joint {name!r} has no effort limit in the URDF")
        act = spec.add_actuator(
            name=name,
            target=name,
            trntype=mujoco.mjtTrn.mjTRN_JOINT,
            gear=[1, 0, 0, 0, 0, 0],
            ctrlrange=[-j.effort, j.effort],
            ctrllimited=mujoco.mjtLimited.mjLIMITED_TRUE,
        )
        act.set_to_motor()

    # home keyframe: default pose, lowest foot point INIT_CLEARANCE above z = 0
    model = spec.compile()
    height = standing_height(model, rspec) + INIT_CLEARANCE
    qpos = np.zeros(model.nq)
    qpos[2] = round(height, 4)
    qpos[3] = 1.0
    for name, q in zip(rspec.joint_names, rspec.default_pose):
        qpos[model.jnt_qposadr[model.joint(name).id]] = q
    spec.add_key(name="home", qpos=qpos)
    return spec


def standing_height(model: mujoco.MjModel, rspec) -> float:
    """Base height [m] at which the default pose's lowest foot collision point touches z = 0."""
    data = mujoco.MjData(model)
    data.qpos[:] = 0.0
    data.qpos[3] = 1.0
    for name, q in zip(rspec.joint_names, rspec.default_pose):
        data.qpos[model.jnt_qposadr[model.joint(name).id]] = q
    mujoco.mj_kinematics(model, data)
    return -min(_geom_lowest_z(model, data, model.geom(g).id) for foot in rspec.feet_geoms for g in foot)


def _geom_lowest_z(model: mujoco.MjModel, data: mujoco.MjData, gid: int) -> float:
    pos = data.geom_xpos[gid]
    mat = data.geom_xmat[gid].reshape(3, 3)
    size = model.geom_size[gid]
    kind = model.geom_type[gid]
    if kind == mujoco.mjtGeom.mjGEOM_SPHERE:
        return float(pos[2] - size[0])
    if kind == mujoco.mjtGeom.mjGEOM_CAPSULE:
        return float(pos[2] - abs(mat[2, 2]) * size[1] - size[0])
    if kind == mujoco.mjtGeom.mjGEOM_BOX:
        return float(pos[2] - np.abs(mat[2, :]) @ size)
    raise ValueError(f"unsupported foot geom type {kind}")


def _mat2quat(rot: np.ndarray) -> np.ndarray:
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, np.ascontiguousarray(rot, float).reshape(9))
    if quat[0] < 0:
        quat = -quat
    return quat


def build_xml(robot: str) -> str:
    """The MJCF text of `robot`, as committed in `assets/`."""
    return build_spec(robot).to_xml()


def write(robot: str, assets_dir: Path = ASSETS_DIR) -> Path:
    """Build `robot` into `assets_dir / <robot>/<robot>.xml`; returns the path."""
    out = Path(assets_dir) / _configs()[robot].out
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(build_xml(robot))
    return out


def check(robots: Sequence[str], assets_dir: Path = ASSETS_DIR) -> list[str]:
    """Robots whose committed MJCF differs from a fresh build."""
    bad = []
    with tempfile.TemporaryDirectory() as tmp:
        for robot in robots:
            fresh = write(robot, Path(tmp))
            committed = Path(assets_dir) / _configs()[robot].out
            if not committed.exists() or not filecmp.cmp(fresh, committed, shallow=False):
                bad.append(robot)
    return bad


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    which = parser.add_mutually_exclusive_group()
    which.add_argument("--all", action="store_true", help="build every robot (the default)")
    which.add_argument("--robot", choices=sorted(_configs()), help="build one robot")
    parser.add_argument("--check", action="store_true", help="do not write; exit 1 if assets/ is stale")
    parser.add_argument("--out", type=Path, default=ASSETS_DIR, help="assets folder (default: the repo's)")
    args = parser.parse_args(argv)
    robots = [args.robot] if args.robot else sorted(_configs())
    if args.check:
        bad = check(robots, args.out)
        for robot in bad:
            print(f"{args.out / _configs()[robot].out} is stale: run python -m swaqjax.robots.build --all", file=sys.stderr)
        if not bad:
            print("assets up to date: " + ", ".join(robots))
        return 1 if bad else 0
    for robot in robots:
        print(f"wrote {write(robot, args.out)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
