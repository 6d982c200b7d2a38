"""Generate the committed MJX-friendly MJCF in `assets/` from the `example-robot-data` URDFs.

    python -m swaqjax.robots.build --all          # regenerate assets/go1/go1.xml and assets/g1/g1.xml
    python -m swaqjax.robots.build --robot go1    # one robot
    python -m swaqjax.robots.build --check        # exit 1 if a committed file differs from a fresh build

The URDFs come from the installed `example-robot-data` distribution (`pip install
example-robot-data==6.0.0`, or `pip install -e .[assets]`); it is imported only here, lazily, so
training reads the committed MJCF and never needs it.

What the build does (deterministically, no mesh files referenced), with MuJoCo's own URDF
import and `MjSpec` edits (`swaqjax.robots.urdf`), following each robot's recipe
(`swaqjax.robots.recipes`):

* MuJoCo imports the URDF; every mesh is dropped, the URDF's primitive collision shapes become
  visual geoms (group 2, contype 0, conaffinity 0), plus capsules along the links and boxes
  for trunk/pelvis/torso; per foot the collision primitives (`contype=1 conaffinity=0
  condim=3`, group 3), the only geoms that can collide (the env's terrain is `contype=0
  conaffinity=1`, so feet touch only terrain); sites (group 5): `imu` on the base and one
  `<foot>_site` per foot;
* joints that are not actuated are welded: URDF `fixed` joints, and for the G1 every joint but
  the 12 leg joints and `waist_yaw_joint` (welded at a fixed arm/waist pose,
  `Recipe.weld_angles`): the joint is deleted and `MjSpec.fuse_static` merges the static body
  into its parent (exact combined mass properties). The remaining bodies are the base (free
  joint `floating_base`) and the actuated links;
* the actuated hinges keep the URDF ranges (radian), get an armature per joint, zero damping
  and frictionloss (the env models PD and joint friction itself), and one `motor` actuator
  each, in `RobotSpec.joint_names` order (gear 1, ctrlrange = +-URDF effort);
* a `home` keyframe at the default pose with the feet 1 cm above z = 0.

Units: m, kg, kg m^2, rad, N m, s.
"""

from __future__ import annotations

import argparse
import filecmp
import sys
import tempfile
from pathlib import Path
from typing import Sequence

import mujoco
import numpy as np

from swaqjax.robots import urdf
from swaqjax.robots.recipes import RECIPES, Recipe
from swaqjax.robots.spec import ASSETS_DIR, INIT_CLEARANCE, RobotSpec

_ERD_HINT = "pip install example-robot-data==6.0.0 (or pip install -e .[assets])"

TIMESTEP = 0.005  # [s] physics step written into the MJCF


def urdf_dir() -> Path:
    """example-robot-data's `robots/` folder (ModuleNotFoundError saying how to install it)."""
    try:
        from importlib.metadata import PackageNotFoundError, distribution

        dist = distribution("example-robot-data")
    except PackageNotFoundError as e:  # pragma: no cover - depends on the environment
        raise ModuleNotFoundError(f"example-robot-data is needed to build the robot assets: {_ERD_HINT}") from e
    path = Path(str(dist.locate_file("cmeel.prefix/share/example-robot-data/robots")))
    if not path.is_dir():  # pragma: no cover
        raise FileNotFoundError(f"example-robot-data robots folder not found at {path}: {_ERD_HINT}")
    return path


def _robot_spec(name: str) -> RobotSpec:
    from swaqjax.robots import get_robot

    return get_robot(name)


def _add_motors(spec: mujoco.MjSpec, joints: Sequence[str], efforts: Sequence[float]) -> None:
    """One motor per joint, in this order: gear 1, ctrlrange = +-effort [N m]."""
    for name, effort in zip(joints, efforts):
        act = spec.add_actuator(
            name=name,
            target=name,
            trntype=mujoco.mjtTrn.mjTRN_JOINT,
            gear=[1, 0, 0, 0, 0, 0],
            ctrlrange=[-effort, effort],
            ctrllimited=mujoco.mjtLimited.mjLIMITED_TRUE,
        )
        act.set_to_motor()


def _set_compiler(spec: mujoco.MjSpec) -> None:
    """What the MJCF says about itself: radians, explicit inertials, the physics step; none of
    the URDF importer's settings (fuse static bodies, discard visuals) are carried over."""
    spec.compiler.degree = False
    spec.compiler.inertiafromgeom = mujoco.mjtInertiaFromGeom.mjINERTIAFROMGEOM_FALSE
    spec.compiler.fusestatic = False
    spec.compiler.discardvisual = False
    spec.option.timestep = TIMESTEP


def _add_home_key(spec: mujoco.MjSpec, rspec: RobotSpec) -> None:
    """Keyframe `home`: the default pose, the lowest foot point INIT_CLEARANCE above z = 0."""
    model = spec.compile()
    qpos = np.zeros(model.nq)
    qpos[2] = round(standing_height(model, rspec) + INIT_CLEARANCE, 4)
    qpos[3] = 1.0
    for name, q in zip(rspec.joint_names, rspec.default_pose):
        qpos[model.jnt_qposadr[model.joint(name).id]] = q
    spec.add_key(name="home", qpos=qpos)


def build_spec(robot: str, urdf_text: str | None = None) -> mujoco.MjSpec:
    """The MjSpec of `robot` ("go1" | "g1") built from its example-robot-data URDF."""
    recipe: Recipe = RECIPES[robot]
    rspec = _robot_spec(robot)
    if urdf_text is None:
        urdf_text = (urdf_dir() / recipe.urdf).read_text()
    spec = urdf.import_urdf(urdf_text)
    spec.modelname = robot
    efforts = urdf.prepare_actuated(spec, recipe, rspec.joint_names)
    urdf.reroot(spec, recipe.root)
    urdf.add_geometry(spec, recipe)
    urdf.weld(spec, rspec.joint_names, dict(recipe.weld_angles))
    _set_compiler(spec)  # before fusing: mass properties from the URDF <inertial>s only, never from geoms
    urdf.fuse(spec, recipe.root)
    _add_motors(spec, rspec.joint_names, efforts)
    _add_home_key(spec, rspec)
    return spec


def standing_height(model: mujoco.MjModel, rspec: RobotSpec) -> float:
    """Base height [m] at which the default pose's lowest foot collision point touches z = 0."""
    data = mujoco.MjData(model)
    data.qpos[:] = 0.0
    data.qpos[3] = 1.0
    for name, q in zip(rspec.joint_names, rspec.default_pose):
        data.qpos[model.jnt_qposadr[model.joint(name).id]] = q
    mujoco.mj_kinematics(model, data)
    return -min(geom_lowest_z(model, data, model.geom(g).id) for foot in rspec.feet_geoms for g in foot)


def geom_lowest_z(model: mujoco.MjModel, data: mujoco.MjData, gid: int) -> float:
    """World z [m] of the lowest point of sphere, capsule or box geom `gid` (after kinematics)."""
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


def build_xml(robot: str) -> str:
    """The MJCF text of `robot`, as committed in `assets/`."""
    return build_spec(robot).to_xml()


def write(robot: str, assets_dir: Path = ASSETS_DIR) -> Path:
    """Build `robot` into `assets_dir / <robot>/<robot>.xml`; returns the path."""
    out = Path(assets_dir) / RECIPES[robot].out
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(build_xml(robot))
    return out


def check(robots: Sequence[str], assets_dir: Path = ASSETS_DIR) -> list[str]:
    """Robots whose committed MJCF differs from a fresh build."""
    bad = []
    with tempfile.TemporaryDirectory() as tmp:
        for robot in robots:
            fresh = write(robot, Path(tmp))
            committed = Path(assets_dir) / RECIPES[robot].out
            if not committed.exists() or not filecmp.cmp(fresh, committed, shallow=False):
                bad.append(robot)
    return bad


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    which = parser.add_mutually_exclusive_group()
    which.add_argument("--all", action="store_true", help="build every robot (the default)")
    which.add_argument("--robot", choices=sorted(RECIPES), help="build one robot")
    parser.add_argument("--check", action="store_true", help="do not write; exit 1 if assets/ is stale")
    parser.add_argument("--out", type=Path, default=ASSETS_DIR, help="assets folder (default: the repo's)")
    args = parser.parse_args(argv)
    robots = [args.robot] if args.robot else sorted(RECIPES)
    if args.check:
        bad = check(robots, args.out)
        for robot in bad:
            print(f"{args.out / RECIPES[robot].out} is stale: run python -m swaqjax.robots.build --all", file=sys.stderr)
        if not bad:
            print("assets up to date: " + ", ".join(robots))
        return 1 if bad else 0
    for robot in robots:
        print(f"wrote {write(robot, args.out)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
