"""Robot specs and the committed MJCF: compile, consistency, physics sanity, regeneration."""

from __future__ import annotations

import subprocess
import sys
import xml.etree.ElementTree as ET
from importlib.metadata import PackageNotFoundError, distribution

import mujoco
import numpy as np
import pytest

from swaqjax.robots import ROBOTS, get_robot, load_model, load_spec
from swaqjax.robots.build import INIT_CLEARANCE, standing_height

NAMES = sorted(ROBOTS)

try:
    distribution("example-robot-data")
    HAVE_ERD = True
except PackageNotFoundError:
    HAVE_ERD = False
needs_erd = pytest.mark.skipif(
    not HAVE_ERD, reason="example-robot-data not installed (pip install example-robot-data==6.0.0)"
)


def _with_floor(spec) -> mujoco.MjModel:
    mjspec = load_spec(spec)
    mjspec.worldbody.add_geom(
        name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0, 0, 0.05], contype=0, conaffinity=1
    )
    return mjspec.compile()


def _adr(model, spec):
    qadr = np.array([model.jnt_qposadr[model.joint(j).id] for j in spec.joint_names])
    vadr = np.array([model.jnt_dofadr[model.joint(j).id] for j in spec.joint_names])
    return qadr, vadr


@pytest.mark.parametrize("name", NAMES)
def test_compiles_and_puts_on_mjx(name):
    from mujoco import mjx

    model = _with_floor(get_robot(name))
    mx = mjx.put_model(model)
    assert mx.nq == model.nq and mx.nu == model.nu


@pytest.mark.parametrize("name", NAMES)
def test_spec_consistency(name):
    spec = get_robot(name)
    model = load_model(spec)
    nj = spec.num_joints
    assert nj == {"go1": 12, "g1": 13}[name]
    assert 3 + 3 + 3 + 3 * nj + 2 == {"go1": 47, "g1": 50}[name]  # policy observation size
    for field in ("default_pose", "kp", "kd", "effort_limit"):
        assert len(getattr(spec, field)) == nj, field
    assert len(spec.gait_offsets) == spec.num_feet == len(spec.feet_geoms)
    assert all(0.0 <= o < 1.0 for o in spec.gait_offsets)
    assert all(0 <= i < spec.num_feet for pair in spec.feet_left_right for i in pair)
    assert spec.num_scan == {"go1": 17 * 11, "g1": 9 * 6}[name]
    assert list(spec.scan_x) == sorted(spec.scan_x) and list(spec.scan_y) == sorted(spec.scan_y)
    assert min(spec.effort_limit) > 0 and min(spec.kp) > 0 and min(spec.kd) > 0

    # joints: hinge, limited, armature, no passive damping/friction; the only other joint is the free base
    assert model.njnt == nj + 1 and model.jnt_type[0] == mujoco.mjtJoint.mjJNT_FREE
    assert model.body(model.jnt_bodyid[0]).name == spec.base_body
    for j, q0 in zip(spec.joint_names, spec.default_pose):
        jnt = model.joint(j)
        assert jnt.type[0] == mujoco.mjtJoint.mjJNT_HINGE, j
        assert jnt.range[0] < q0 < jnt.range[1], j
        dof = model.jnt_dofadr[jnt.id]
        assert model.dof_armature[dof] > 0 and model.dof_damping[dof] == 0 and model.dof_frictionloss[dof] == 0

    # actuators: one motor per joint in joint_names order, gear 1, ctrlrange = +-effort limit
    assert model.nu == nj
    for i, (j, effort) in enumerate(zip(spec.joint_names, spec.effort_limit)):
        assert model.joint(model.actuator_trnid[i, 0]).name == j
        assert model.actuator_gear[i, 0] == 1.0
        assert model.actuator_gainprm[i, 0] == 1.0 and not model.actuator_biasprm[i].any()
        assert model.actuator_ctrllimited[i]
        np.testing.assert_allclose(model.actuator_ctrlrange[i], [-effort, effort])

    # sites, feet, contact bits: only foot geoms collide (contype 1, conaffinity 0, condim 3)
    model.site(spec.imu_site)
    assert model.site_bodyid[model.site(spec.imu_site).id] == model.body(spec.base_body).id
    foot_ids = set()
    for site, geoms in zip(spec.feet_sites, spec.feet_geoms):
        body = model.site_bodyid[model.site(site).id]
        for g in geoms:
            gid = model.geom(g).id
            assert model.geom_bodyid[gid] == body, (site, g)
            assert model.geom_contype[gid] == 1 and model.geom_conaffinity[gid] == 0 and model.geom_condim[gid] == 3
            assert model.geom_type[gid] in (mujoco.mjtGeom.mjGEOM_SPHERE.value, mujoco.mjtGeom.mjGEOM_CAPSULE.value)
            foot_ids.add(gid)
    for gid in set(range(model.ngeom)) - foot_ids:
        assert model.geom_contype[gid] == 0 and model.geom_conaffinity[gid] == 0, model.geom(gid).name
        assert model.geom_group[gid] == 2
    assert model.nmesh == 0 and model.ntex == 0
    assert model.opt.timestep == 0.005

    # the home keyframe is the default pose at init_base_height
    qadr, _ = _adr(model, spec)
    key = model.key("home")
    np.testing.assert_allclose(key.qpos[qadr], spec.default_pose)
    assert key.qpos[2] == pytest.approx(spec.init_base_height)


def test_splay_joints_are_the_hip_roll_yaw_or_abduction_joints():
    """The `hip_pos` term's joints: the G1's hip roll and yaw, the Go1's four abduction joints."""
    g1, go1 = get_robot("g1"), get_robot("go1")
    assert sorted(g1.splay_joints) == sorted(f"{s}_hip_{j}_joint" for s in ("left", "right") for j in ("roll", "yaw"))
    assert go1.splay_joints == ("FR_hip_joint", "FL_hip_joint", "RR_hip_joint", "RL_hip_joint")
    for spec in (g1, go1):
        assert set(spec.splay_joints) <= set(spec.joint_names)


def test_get_robot():
    assert get_robot("go1") is ROBOTS["go1"] and get_robot("g1").name == "g1"
    with pytest.raises(ValueError, match="unknown robot 'nope'; known robots: g1, go1"):
        get_robot("nope")


@pytest.mark.parametrize(("name", "mass"), [("go1", (12.5, 13.5)), ("g1", (30.0, 35.0))])
def test_mass_and_standing_geometry(name, mass):
    spec = get_robot(name)
    model = load_model(spec)
    assert mass[0] < model.body_subtreemass[0] < mass[1]
    # init height = lowest foot point of the default pose on z = 0, plus the clearance
    assert spec.init_base_height == pytest.approx(standing_height(model, spec) + INIT_CLEARANCE, abs=1e-4)
    assert spec.standing_height == pytest.approx(standing_height(model, spec), abs=1e-4)  # base_height's target
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    mujoco.mj_forward(model, data)
    # every foot near the ground (the Go1's rear feet are ~9 mm higher in legged_gym's pose)
    lows = [min(_lowest_z(model, data, model.geom(g).id) for g in geoms) for geoms in spec.feet_geoms]
    assert min(lows) == pytest.approx(INIT_CLEARANCE, abs=1e-4) and max(lows) < INIT_CLEARANCE + 0.012
    # foot sites: the Go1's at the foot-sphere centres, the G1's on the sole
    site_z = np.array([data.site(s).xpos[2] for s in spec.feet_sites])
    offset = {"go1": 0.02, "g1": 0.0}[name]
    np.testing.assert_allclose(site_z - np.array(lows), offset, atol=2e-3)
    # the whole-body centre of mass projects inside the feet's bounding box, below the base
    pts = []  # sphere centres and capsule end points
    for g in (g for geoms in spec.feet_geoms for g in geoms):
        gid = model.geom(g).id
        axis = data.geom_xmat[gid].reshape(3, 3)[:, 2] * (model.geom_size[gid][1] if model.geom_type[gid] == 3 else 0.0)
        pts += [data.geom_xpos[gid][:2] + axis[:2], data.geom_xpos[gid][:2] - axis[:2]]
    pts = np.array(pts)
    com = data.subtree_com[model.body(spec.base_body).id]
    assert np.all(com[:2] > pts.min(0)) and np.all(com[:2] < pts.max(0))
    assert com[2] < data.xpos[model.body(spec.base_body).id][2] + 0.2
    # stance_width (the feet-distance target) is the default pose's lateral distance of each foot pair
    site_y = np.array([data.site(s).xpos[1] for s in spec.feet_sites])
    for left, right in spec.feet_left_right:
        assert site_y[left] - site_y[right] == pytest.approx(spec.stance_width, abs=2e-3)


def _lowest_z(model, data, gid):
    from swaqjax.robots.build import geom_lowest_z

    return geom_lowest_z(model, data, gid)


# (robot, kp multiplier, seconds): the G1 under its nominal gains is an inverted pendulum (its
# ankle stiffness 2 x 40 N m/rad is below m g L ~ 230 N m/rad) and falls forward after ~0.9 s;
# with 10x the gains the posture is rigid enough that it stands on its feet indefinitely.
@pytest.mark.parametrize(("name", "kp_scale", "seconds"), [("go1", 1.0, 2.0), ("g1", 1.0, 0.5), ("g1", 10.0, 2.0)])
def test_default_pose_stands_under_pd(name, kp_scale, seconds):
    spec = get_robot(name)
    model = _with_floor(spec)
    data = mujoco.MjData(model)
    qadr, vadr = _adr(model, spec)
    data.qpos[2] = spec.init_base_height
    data.qpos[3] = 1.0
    data.qpos[qadr] = spec.default_pose
    q0, kd, lim = np.array(spec.default_pose), np.array(spec.kd), np.array(spec.effort_limit)
    kp = kp_scale * np.array(spec.kp)
    base = model.body(spec.base_body).id
    heights, tilts = [], []
    for _ in range(round(seconds / model.opt.timestep)):
        data.ctrl[:] = np.clip(kp * (q0 - data.qpos[qadr]) - kd * data.qvel[vadr], -lim, lim)
        mujoco.mj_step(model, data)
        heights.append(data.xpos[base][2])
        tilts.append(data.xmat[base][8])  # projected gravity z = -R[2, 2]
    h0 = spec.init_base_height
    assert 0.7 * h0 < min(heights) and max(heights) < h0 + 0.02, (min(heights), max(heights))
    assert -max(tilts) < -0.9
    assert np.abs(data.qpos[:2]).max() < 0.1  # no walking away, no sliding
    # the feet carry the weight
    assert data.ncon >= spec.num_feet
    force = np.zeros(6)
    fz = 0.0
    for i in range(data.ncon):
        mujoco.mj_contactForce(model, data, i, force)
        fz += force[0]
    assert fz == pytest.approx(model.body_subtreemass[0] * 9.81, rel=0.1)


def test_training_does_not_need_example_robot_data():
    code = "import sys, swaqjax.robots; assert 'swaqjax.robots.build' not in sys.modules; assert 'example_robot_data' not in sys.modules"
    subprocess.run([sys.executable, "-c", code], check=True)


@needs_erd
def test_regeneration_is_byte_identical(tmp_path):
    from swaqjax.robots import build

    for name in NAMES:
        spec = get_robot(name)
        fresh = build.write(name, tmp_path)
        assert fresh.read_bytes() == spec.mjcf_path.read_bytes(), f"{spec.mjcf_path} is stale: run make assets"
        assert "mesh" not in fresh.read_text() and "file=" not in fresh.read_text()
    assert build.check(NAMES, tmp_path) == []
    (tmp_path / "go1" / "go1.xml").write_text("<mujoco/>")
    assert build.check(NAMES, tmp_path) == ["go1"]
    assert build.main(["--check", "--out", str(tmp_path)]) == 1


@needs_erd
@pytest.mark.parametrize("name", NAMES)
def test_matches_mujoco_urdf_import(name):
    """Welding and fusing reproduce MuJoCo's plain URDF import (nothing fused, the welded joints
    held at their weld angles): body frames, masses, centres of mass, foot sites."""
    from swaqjax.robots import build
    from swaqjax.robots.recipes import RECIPES

    cfg = RECIPES[name]
    spec = get_robot(name)
    root = ET.fromstring((build.urdf_dir() / cfg.urdf).read_text())
    for tag in ("transmission", "gazebo", "material"):
        for el in root.findall(tag):
            root.remove(el)
    for link in root.findall("link"):
        for tag in ("visual", "collision"):
            for el in link.findall(tag):
                link.remove(el)
    ref_spec = mujoco.MjSpec.from_string(ET.tostring(root, encoding="unicode"))
    ref_spec.compiler.fusestatic = False
    ref_spec.compiler.boundmass = ref_spec.compiler.boundinertia = 1e-9
    ref_spec.compiler.balanceinertia = True  # the URDFs' massless dummy links
    ref = ref_spec.compile()
    ref_data = mujoco.MjData(ref)
    weld = dict(cfg.weld_angles)
    pose = dict(zip(spec.joint_names, spec.default_pose))
    for j in range(ref.njnt):
        ref_data.qpos[ref.jnt_qposadr[j]] = pose.get(ref.joint(j).name, weld.get(ref.joint(j).name, 0.0))
    mujoco.mj_forward(ref, ref_data)

    model = load_model(spec)
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    data.qpos[:3] = ref_data.xpos[ref.body(cfg.root).id]
    mujoco.mj_forward(model, data)

    assert model.body_subtreemass[0] == pytest.approx(ref.body_subtreemass[0], rel=1e-5)
    for b in range(1, model.nbody):
        r = ref.body(model.body(b).name).id
        np.testing.assert_allclose(data.xpos[b], ref_data.xpos[r], atol=1e-6)
        np.testing.assert_allclose(data.xmat[b], ref_data.xmat[r], atol=1e-6)
        assert model.body_subtreemass[b] == pytest.approx(ref.body_subtreemass[r], rel=1e-5)
        np.testing.assert_allclose(data.subtree_com[b], ref_data.subtree_com[r], atol=1e-5)
    for foot in cfg.feet:  # foot sites sit where the build recipe put them on the URDF foot link
        r = ref.body(foot.link).id
        want = ref_data.xpos[r] + ref_data.xmat[r].reshape(3, 3) @ np.array(foot.site_pos)
        np.testing.assert_allclose(data.site(f"{foot.name}_site").xpos, want, atol=1e-6)


def _go1_urdf() -> str:
    from swaqjax.robots import build
    from swaqjax.robots.recipes import RECIPES

    return (build.urdf_dir() / RECIPES["go1"].urdf).read_text()


@needs_erd
@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (('<joint name="FR_hip_joint" type="revolute"', '<joint name="FR_hip_joint" type="fixed"'),
         "go1: actuated joint 'FR_hip_joint' is not a revolute joint of the URDF"),
        (('<mass value="1e-6"/>', '<mass value="1.0"/>'), "go1: cannot drop link 'base' above the root 'trunk'"),
    ],
)
def test_build_rejects_a_urdf_it_cannot_convert(edit, message):
    from swaqjax.robots import build

    text = _go1_urdf()
    assert edit[0] in text
    with pytest.raises(ValueError, match=message):
        build.build_spec("go1", text.replace(edit[0], edit[1], 1))
