"""swaqjax.sim2sim and swaqjax/deploy: the MjData observation builder against the env's, the
by-name binding of other MJCFs, scenes against MuJoCo's own geometry, the robustness table.

The policy is the tiny exported SWAQ policy of tests/conftest.py (`tiny_policy`); runs are 0.4-1 s.
"""

from __future__ import annotations

import dataclasses
import json
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import pytest

from swaqjax import config as C
from swaqjax.deploy import mujoco_robot as R
from swaqjax.deploy import robustness
from swaqjax.deploy.contract import ContractError, build_contract, read_contract, term_slices
from swaqjax.deploy.mujoco_obs import ObservationBuilder
from swaqjax.deploy.scenes import RAMP, ROUGH_CELL, START, make_scene
from swaqjax.robots import get_robot
from swaqjax.sim2sim import Sim2SimConfig, Trace, main, simulate

SHORT = Sim2SimConfig(seconds=1.0)


def _env_states(env, n: int, rng: np.random.Generator):
    """n random states of the MJX env: tilted base, random velocities, joints, command, last
    action and gait phase (the env's own reset state, then perturbed)."""
    state = jax.jit(env.reset_on)(jax.random.key(0), 0, 0)
    for _ in range(n):
        q = np.asarray(state.data.qpos).copy()
        v = rng.normal(size=env.em.mj_model.nv)
        quat = rng.normal(size=4)
        q[3:7] = quat / np.linalg.norm(quat)
        q[env.em.qpos_adr] += rng.uniform(-0.3, 0.3, env.robot.num_joints)
        info = state.info.replace(
            command=jnp.asarray(rng.uniform(-1, 1, 3), jnp.float32),
            last_action=jnp.asarray(rng.normal(size=env.robot.num_joints), jnp.float32),
            gait_phase=jnp.float32(rng.uniform()))
        yield q, v, info


@pytest.mark.parametrize("robot", ["go1", "g1"])
def test_observation_builder_matches_env(robot):
    """The contract-driven MjData builder (deploy/mujoco_obs.py) and the MJX env's observation
    code give the same vector on the same states: layout, joint order, frames and scales agree.
    The Go1 also checks the oracle's height scan (against the env's terrain)."""
    from swaqjax.env import LocomotionEnv
    from swaqjax.terrain import height_at

    inputs = ("policy", "height_scan") if robot == "go1" else ("policy",)
    cfg = C.apply_overrides(C.preset(robot, name="smoke"), ["env.noise.level=0"])
    spec = get_robot(robot)
    env = LocomotionEnv(spec, cfg.env)
    contract = build_contract(cfg, spec, "lstm", inputs, {}, [], {})
    model, b = R.load(spec.mjcf_path, contract, make_scene("flat"))
    data = mujoco.MjData(model)
    builder = ObservationBuilder(model, contract, b.qpos_adr, b.dof_adr, b.base_body)
    grid = env.grid
    ground = lambda xy: height_at(grid.heights, grid.origin_xy, grid.resolution, xy)  # noqa: E731
    observe = jax.jit(lambda q, v, info: env._observe(q, v, info)[0])
    m0 = env.em.mj_model
    for q, v, info in _env_states(env, 4, np.random.default_rng(1)):
        obs = observe(jnp.asarray(q, jnp.float32), jnp.asarray(v, jnp.float32), info)
        want = np.concatenate([np.asarray(obs[k]) for k in inputs])
        # the same state in the sim2sim model, mapped joint by joint BY NAME
        data.qpos[b.free_qpos:b.free_qpos + 7], data.qvel[b.free_dof:b.free_dof + 6] = q[:7], v[:6]
        for k, name in enumerate(contract["action"]["joint_names"]):
            j = m0.joint(name).id
            data.qpos[b.qpos_adr[k]], data.qvel[b.dof_adr[k]] = q[m0.jnt_qposadr[j]], v[m0.jnt_dofadr[j]]
        mujoco.mj_forward(model, data)
        got = builder(data, np.asarray(info.command), np.asarray(info.last_action), float(info.gait_phase), ground)
        assert got.shape == want.shape == (contract["observation"]["size"],)
        for term, sl in term_slices(contract).items():
            np.testing.assert_allclose(got[sl], want[sl], atol=2e-5, rtol=1e-5, err_msg=term)
        assert np.abs(got[term_slices(contract)["base_ang_vel"]]).max() > 0.05  # a real rotation was compared


def test_sim2sim_cli_report(tiny_policy, tmp_path, capsys):
    path = tmp_path / "report.json"
    assert main(["--policy", str(tiny_policy), "--scene", "stairs", "--seconds", "1", "--episodes", "2",
                 "--command", "0.4", "0", "0.2", "--json", str(path)]) == 0
    out = capsys.readouterr().out
    assert "summary:" in out and "episode 1:" in out
    report = json.loads(path.read_text())
    assert report["schema"] == "swaqjax.sim2sim/1" and report["command"] == [0.4, 0.0, 0.2]
    assert report["scene"]["kind"] == "stairs" and report["scene"]["riser"] == pytest.approx(0.1)
    b = report["binding"]
    assert b["mode"] == "torque" and b["substeps"] == 4 and b["timestep"] == 0.005
    assert set(b["actuators_found"].values()) == {"motor"} and b["passive_joints"] == []
    assert len(report["episodes"]) == 2 and report["summary"]["episodes"] == 2
    for e in report["episodes"]:
        assert 0 < e["time_s"] <= 1.0 + 1e-9 and e["fell"] == (e["fall_time_s"] is not None)
        assert e["distance"] >= 0 and e["vx_error"] >= 0
    assert report["summary"]["falls"] == sum(e["fell"] for e in report["episodes"])


def test_turned_is_the_heading_change_of_the_base(tiny_policy):
    """An episode's `turned` is the base's yaw change over the episode (unwrapped: equal to the
    wrapped end-minus-start difference mod 2 pi), and its mean yaw rate times its duration is
    close to it (the base stays near upright for 2 s)."""
    trace = Trace()
    report = simulate(tiny_policy, cfg=Sim2SimConfig(scene="flat", seconds=2.0, command=(0.3, 0.0, 0.5)), trace=trace)
    e = report["episodes"][0]

    def yaw(q):  # the free joint's quaternion (w, x, y, z) at qpos[3:7]
        w, x, y, z = q[3:7]
        return np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))

    q = trace.arrays()["qpos"]  # the spawn, then after each control step (a fall's step included)
    change = yaw(q[len(trace.actions)]) - yaw(q[0])
    assert np.isclose(np.angle(np.exp(1j * (e["turned"] - change))), 0.0, atol=1e-6)
    assert e["yaw_rate_mean"] * e["time_s"] == pytest.approx(e["turned"], abs=0.05 + 0.1 * abs(e["turned"]))
    assert report["summary"]["turned"] == pytest.approx(e["turned"])


def test_actions_beyond_the_clip_are_counted_per_joint_and_warned_of(tiny_policy):
    """The share of control steps whose action lies beyond policy.json's clip, per joint in action
    order (what the Go1's hind calves and the G1's ankles showed after their std ran off); a joint
    above half of the steps is named in the report's warning, one at exactly half is not."""
    from swaqjax.sim2sim import Simulation, format_report, saturated_joints

    sim = Simulation(tiny_policy, None, Sim2SimConfig(scene="flat", seconds=0.4))
    clip, step, calls = sim.binding.action_clip, sim.policy.step, {"n": 0}

    def pushed(obs):  # joint 2 always past the clip, joint 5 on every other step, the rest as they are
        a = np.array(step(obs))
        a[2] = 3 * clip
        a[5] = -3 * clip if calls["n"] % 2 == 0 else 0.0
        calls["n"] += 1
        return a

    sim.policy.step = pushed
    report = sim.run()
    (e,) = report["episodes"]
    share = np.asarray(e["action_clipped_share"])
    assert share.shape == (len(sim.binding.joint_names),) and e["time_s"] == pytest.approx(0.4)
    assert share[2] == 1.0 and share[5] == pytest.approx(0.5)
    assert np.all(np.delete(share, [2, 5]) == 0.0), share  # the tiny policy's own actions stay inside
    names = sim.binding.joint_names
    assert saturated_joints(report) == {names[2]: 1.0}
    warning = format_report(report).splitlines()[-1]
    assert warning.startswith("warning:") and names[2] in warning and names[5] not in warning


def test_no_jax_in_the_loop():
    code = ("import sys, swaqjax.sim2sim, swaqjax.deploy.robustness, swaqjax.deploy.bundle; "
            "print(sorted({m.split('.')[0] for m in sys.modules} & {'jax', 'jaxlib', 'flax', 'optax', 'orbax'}))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                         cwd=Path(__file__).parents[1])
    assert out.stdout.strip() == "[]"


def _reordered_servo_mjcf(path: Path, contract: dict) -> Path:
    """Our Go1 MJCF with the legs (bodies, so qpos / qvel addresses) and the actuators in reverse
    order, and position servos instead of motors."""
    src = get_robot("go1").mjcf_path
    tree = ET.parse(src)
    trunk = tree.getroot().find("./worldbody/body")
    legs = trunk.findall("body")
    for leg in legs:
        trunk.remove(leg)
    trunk.extend(reversed(legs))
    act = tree.getroot().find("actuator")
    motors = list(act)
    for a in motors:
        act.remove(a)
    act.extend(reversed(motors))
    tree.getroot().remove(tree.getroot().find("keyframe"))  # its qpos is in the old order
    tmp = path.with_suffix(".tmp.xml")
    tree.write(tmp)
    spec = mujoco.MjSpec.from_file(str(tmp))
    robustness.position_servos(spec, contract)
    path.write_text(spec.to_xml())
    return path


def test_any_mjcf_by_joint_names(tiny_policy, tmp_path):
    """Another joint / actuator order and position servos: sim2sim maps by name and replaces the
    servos by its PD, so the run is the nominal one; with --actuation servo MuJoCo's servos drive."""
    contract = read_contract(tiny_policy)
    other = _reordered_servo_mjcf(tmp_path / "go1_reordered_servos.xml", contract)
    m_other = mujoco.MjModel.from_xml_path(str(other))
    m_ours = mujoco.MjModel.from_xml_path(str(get_robot("go1").mjcf_path))
    assert m_other.joint("FR_hip_joint").qposadr != m_ours.joint("FR_hip_joint").qposadr  # really reordered

    runs = {}
    for name, mjcf, actuation in (("ours", None, "auto"), ("other", other, "auto"), ("servo", other, "servo")):
        trace = Trace()
        report = simulate(tiny_policy, mjcf, Sim2SimConfig(seconds=1.0, actuation=actuation), trace)
        runs[name] = (report, trace.arrays())
    ours, other_run, servo = runs["ours"], runs["other"], runs["servo"]
    assert other_run[0]["binding"]["actuators_found"]["RL_calf_joint"] == "position servo"
    assert other_run[0]["binding"]["mode"] == "torque" and servo[0]["binding"]["mode"] == "servo"
    np.testing.assert_array_equal(other_run[1]["obs"][0], ours[1]["obs"][0])  # the same observation at spawn
    np.testing.assert_allclose(other_run[1]["obs"], ours[1]["obs"], atol=1e-4)  # and along the run
    np.testing.assert_allclose(servo[1]["obs"], ours[1]["obs"], atol=1e-3)
    assert other_run[0]["summary"]["distance"] == pytest.approx(ours[0]["summary"]["distance"], abs=1e-4)


def test_bad_models(tiny_policy, tmp_path, capsys):
    src = get_robot("go1").mjcf_path.read_text()
    renamed = tmp_path / "renamed.xml"
    renamed.write_text(src.replace('"FR_hip_joint"', '"fr_hip"'))
    with pytest.raises(ContractError, match=r"lacks joint\(s\) \['FR_hip_joint'\]"):
        simulate(tiny_policy, renamed, SHORT)
    with pytest.raises(ContractError, match="does not divide"):
        simulate(tiny_policy, None, Sim2SimConfig(seconds=1.0, timestep=0.003))
    with pytest.raises(ContractError, match="needs position servos"):
        simulate(tiny_policy, None, Sim2SimConfig(seconds=1.0, actuation="servo"))
    no_feet = tmp_path / "no_feet.xml"  # the feet fall test reads the foot sites
    no_feet.write_text(src.replace('name="FR_foot_site"', 'name="fr_site"'))
    with pytest.raises(ContractError, match=r"no site\(s\) \['FR_foot_site'\].*--fall-height-over base"):
        simulate(tiny_policy, no_feet, SHORT)
    assert simulate(tiny_policy, no_feet, dataclasses.replace(SHORT, fall_height_over="base"))["summary"]["episodes"]
    assert main(["--policy", str(tiny_policy), "--model", str(tmp_path / "none.xml")]) == 2
    assert capsys.readouterr().err.startswith("error: --model")
    assert main(["--policy", str(tmp_path)]) == 2
    assert "lacks policy.onnx" in capsys.readouterr().err


@pytest.mark.parametrize("kind", ["stairs", "slope", "rough"])
def test_scene_ground_is_mujocos(kind):
    """Scene.ground (used for falls and the oracle's scan) agrees with a ray cast onto the geoms."""
    scene = make_scene(kind, 0.6, seed=3)
    spec = mujoco.MjSpec()
    scene.add_to(spec)
    model = spec.compile()
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    rng = np.random.default_rng(0)
    if kind == "rough":  # tile centres, points within the 4 cm of a seam the chamfers reach, the ground around
        xy = np.stack([START + ROUGH_CELL * (rng.integers(0, 50, 300) + 0.5),
                       -2 + ROUGH_CELL * (rng.integers(0, 20, 300) + 0.5)], -1)
        along = ROUGH_CELL * rng.integers(1, 20, (2, 200)) + rng.uniform(-0.04, 0.04, (2, 200))  # by a seam
        across = ROUGH_CELL * (rng.integers(0, 20, (2, 200)) + rng.uniform(0.0, 1.0, (2, 200)))  # anywhere
        seams = np.concatenate([np.stack([START + along[0], -2 + across[0]], -1),
                                np.stack([START + across[1], -2 + along[1]], -1)])
        xy = np.concatenate([xy, seams, np.stack([rng.uniform(-2, START - 0.05, 50), rng.uniform(-3.5, 3.5, 50)], -1),
                             np.stack([rng.uniform(START, 11.0, 50), rng.uniform(2.05, 3.5, 50)], -1)])
    else:
        xy = np.stack([rng.uniform(-2, 9, 400), rng.uniform(-3.5, 3.5, 400)], -1)
        edges = START + scene.tread * np.arange(13) if kind == "stairs" else np.array([START, START + RAMP])
        xy = xy[np.min(np.abs(xy[:, :1] - edges[None]), axis=1) > 0.06]  # off the risers / kinks
    geomid = np.zeros(1, np.int32)
    hits = [10.0 - mujoco.mj_ray(model, data, np.array([x, y, 10.0]), np.array([0, 0, -1.0]), None, 1, -1, geomid)
            for x, y in xy]
    np.testing.assert_allclose(hits, scene.ground(xy), atol=1e-4)
    assert np.ptp(hits) > 0.02  # not flat


def _pushes_on_a_sunk_foot(scene, centre) -> np.ndarray:
    """Unit vectors of the contact forces on a 2 cm foot sphere whose centre is at `centre` [3]."""
    spec = mujoco.MjSpec()
    scene.add_to(spec)
    foot = spec.worldbody.add_body(name="foot", pos=list(centre))
    foot.add_freejoint()
    foot.add_geom(name="foot", type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[0.02, 0, 0], contype=1, conaffinity=0)
    model = spec.compile()
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    sphere = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "foot")
    return np.array([c.frame[:3] * (-1.0 if c.geom[0] == sphere else 1.0) for c in data.contact[:data.ncon]])


@pytest.mark.parametrize("kind", ["stairs", "slope", "rough"])
def test_a_foot_sunk_into_the_ground_is_pushed_out_not_in(kind):
    """Native MuJoCo pushes a sphere out through the nearest face of whatever it penetrates, so an
    inner face near the surface traps a foot that sinks into the soft contact (it did: on one box
    per tread a Go1 foot landing by a tread's back edge sank through it; on heightfields the feet
    stuck on flat ground). A foot centre 8 mm under a tread 4 mm before the next riser, in a tile
    or on the slope's kinks is pushed up, and never forward into a riser or a wall."""
    scene = make_scene(kind, 0.6, seed=3)
    if kind == "stairs":
        x = START + scene.tread - 0.004  # the back edge of the first tread
        points = [(x, 0.0, scene.riser - 0.008), (START + 3 * scene.tread - 0.004, 0.3, 3 * scene.riser - 0.008)]
    elif kind == "slope":
        points = [(x, 0.0, float(scene.ground(np.array([x, 0.0]))) - 0.008) for x in (START + 0.01, START + RAMP + 0.01, 3.0)]
    else:
        points = [(START + ROUGH_CELL * (j + 0.5), -2 + ROUGH_CELL * (i + 0.5), 0.0) for i, j in [(3, 4), (10, 20)]]
        points = [(x, y, float(scene.ground(np.array([x, y]))) - 0.008) for x, y, _ in points]
    for centre in points:
        push = _pushes_on_a_sunk_foot(scene, centre)
        assert len(push) and push[:, 2].max() > 0.9, (centre, push)  # out through the surface
        assert push[:, 0].max() < 0.1, (centre, push)  # nothing pushes it forward (into the next riser)


def test_a_foot_in_the_seam_of_two_rough_tiles_is_lifted():
    """Where two rough tiles meet, a foot that sinks past its radius (a Go1 foot landing on the
    seam of two tiles 5 mm apart in height sank 2-4 cm and stayed there for 2 s, then the robot
    fell: twenty-fifth session) is pushed up by both tiles, not sideways by each against the other
    (what two boxes' vertical side faces did). Seams along x and y and a corner of four tiles, the
    centre 2.5 cm under the lower top."""
    scene = make_scene("rough", 0.6, seed=3)
    x, y = START + 5 * ROUGH_CELL, -2 + 8 * ROUGH_CELL
    for cx, cy in [(x, y + ROUGH_CELL / 2), (x + ROUGH_CELL / 2, y), (x, y), (x + 0.004, y + 0.5 * ROUGH_CELL)]:
        around = np.array([(cx + dx, cy + dy) for dx in (-0.01, 0.01) for dy in (-0.01, 0.01)])
        centre = (cx, cy, float(scene.ground(around).min()) - 0.025)
        push = _pushes_on_a_sunk_foot(scene, centre)
        assert len(push) >= 2, (centre, push)  # in two tiles (or four) at once
        assert push[:, 2].min() > 0.4, (centre, push)  # every one of them lifts it


def test_robustness_table(tiny_policy, tmp_path):
    cfg = Sim2SimConfig(seconds=0.4)
    table = robustness.run(tiny_policy, None, ["flat"], cfg, tmp_path)
    rows = {r["perturbation"]: r for r in table["rows"]}
    assert list(rows) == [p.name for p in robustness.PERTURBATIONS]
    assert json.loads((tmp_path / robustness.JSON_FILE).read_text())["rows"] == json.loads(json.dumps(table["rows"]))
    md = (tmp_path / robustness.MD_FILE).read_text()
    assert md.count("| flat |") == len(rows)
    # the servo MJCF driven by sim2sim's own PD is the nominal run, number for number
    same = ("falls", "distance", "forward", "vx_error")
    assert [rows["position_servos_pd"][k] for k in same] == [rows["nominal"][k] for k in same]
    assert rows["position_servos"]["actuation"] == "servo" and rows["timestep_2ms"]["timestep"] == 0.002

    # the perturbed copies are what they say
    nominal = mujoco.MjModel.from_xml_path(str(tmp_path / "models" / "nominal.xml"))
    model = lambda name: mujoco.MjModel.from_xml_path(str(tmp_path / "models" / f"{name}.xml"))  # noqa: E731
    contract = read_contract(tiny_policy)
    dofs = [nominal.joint(n).dofadr[0] for n in contract["action"]["joint_names"]]
    np.testing.assert_allclose(model("mass_+20%").body_mass, 1.2 * nominal.body_mass, rtol=1e-5)
    np.testing.assert_allclose(model("mass_-20%").body_inertia, 0.8 * nominal.body_inertia, rtol=1e-5)
    np.testing.assert_allclose(model("armature_x2").dof_armature[dofs], 2 * nominal.dof_armature[dofs])
    np.testing.assert_allclose(model("damping_x2").dof_damping[dofs], contract["pd"]["kd"])  # ours had none
    assert model("friction_0.5").geom("FR_foot").friction[0] == 0.5
    assert model("timestep_2ms").opt.timestep == 0.002
    stiff = model("stiff_contacts")
    assert stiff.geom("FR_foot").solref[0] == 0.01 and stiff.geom("FR_foot").priority > 0
    legs = model("leg_collisions")
    assert legs.ngeom == nominal.ngeom + len(get_robot("go1").leg_capsules)
    calf = legs.geom("FR_calf_leg")
    assert calf.contype[0] == 1 and calf.conaffinity[0] == 0 and legs.body(calf.bodyid[0]).name == "FR_calf"
    servo = model("position_servos")
    a = servo.actuator("FR_thigh_joint").id
    assert servo.actuator_biasprm[a, 1] == -contract["pd"]["kp"][1] and servo.actuator_biasprm[a, 2] == -0.5


def _foot_contact_on_a_plane(model: mujoco.MjModel) -> mujoco.MjContact:
    """The FR foot's contact with the ground plane of `model` after lowering the robot in its home
    pose until that foot is 1 cm into z = 0."""
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    foot = model.geom("FR_foot").id
    mujoco.mj_kinematics(model, data)
    data.qpos[2] -= data.geom_xpos[foot][2] - model.geom_size[foot][0] + 0.01  # the foot 1 cm into z = 0
    mujoco.mj_forward(model, data)
    (contact,) = [data.contact[i] for i in range(data.ncon) if foot in (data.contact[i].geom1, data.contact[i].geom2)]
    return contact


def test_stiff_contacts_reach_the_foot_contacts_not_only_the_geoms(tiny_policy, tmp_path):
    """The stiff_contacts copy makes a foot's contact with the ground take its 10 ms time constant
    (its priority beats the ground's solref mix); the nominal copy keeps MuJoCo's 20 ms."""
    contract = read_contract(tiny_policy)
    perturbations = {p.name: p for p in robustness.PERTURBATIONS}
    models = {}
    for name in ("nominal", "stiff_contacts"):
        path = robustness.write_perturbed(get_robot("go1").mjcf_path, perturbations[name], contract, tmp_path / f"{name}.xml")
        spec = mujoco.MjSpec.from_file(str(path))
        spec.worldbody.add_geom(type=mujoco.mjtGeom.mjGEOM_PLANE, size=[5, 5, 0.1], contype=0, conaffinity=1)
        models[name] = spec.compile()
    assert _foot_contact_on_a_plane(models["nominal"]).solref[0] == pytest.approx(0.02)
    assert _foot_contact_on_a_plane(models["stiff_contacts"]).solref[0] == pytest.approx(0.01)


def test_hold_heading_commands_the_yaw_rate_that_steers_back_to_the_spawn_heading(tiny_policy):
    """--hold-heading: at every control step the policy's command input carries
    clip(k * wrap(spawn heading - yaw), yaw-rate range) for the base's yaw before that step (k from
    the policy's config.json, as training's heading commands), and v_x, v_y as given."""
    import json

    from swaqjax.sim2sim import heading_yaw_rate

    trace = Trace()
    report = simulate(tiny_policy, None, Sim2SimConfig(seconds=1.0, command=(0.5, 0.0, 0.9), hold_heading=True), trace)
    assert report["hold_heading"] is True
    arr, contract = trace.arrays(), read_contract(tiny_policy)
    scale = np.asarray(contract["observation"]["terms"][[t["name"] for t in contract["observation"]["terms"]].index("command")]["scale"])
    command = arr["obs"][:, term_slices(contract)["command"]] / scale  # [T, 3]
    q = arr["qpos"][:-1, 3:7]  # the base before each control step (free joint first)
    yaw = np.arctan2(2 * (q[:, 0] * q[:, 3] + q[:, 1] * q[:, 2]), 1 - 2 * (q[:, 2] ** 2 + q[:, 3] ** 2))
    k = json.loads((tiny_policy / "config.json").read_text())["env"]["commands"]["heading_stiffness"]
    lo, hi = contract["commands"]["ranges"]["ang_vel_yaw"]
    expected = [heading_yaw_rate(yaw[0], y, k, lo, hi) for y in yaw]
    np.testing.assert_allclose(command[:, 2], expected, atol=1e-5)
    np.testing.assert_allclose(command[:, :2], [[0.5, 0.0]] * len(command), atol=1e-6)
    assert np.abs(np.diff(yaw)).max() > 1e-4 and np.abs(command[1:, 2]).max() > 1e-4  # it did steer, not 0.9


def test_video_of_episode_0(tiny_policy, tmp_path, monkeypatch):
    """--video renders the qpos of episode 0 at 50 fps through swaqjax.render (frames faked here:
    real rendering is slow on a CPU and needs OpenGL; tests/test_render.py renders two)."""
    from swaqjax import render

    seen = {}

    def fake_frames(model, qpos, base_body, distance, size=render.VIDEO_SIZE, log=None):
        seen.update(n=len(qpos), base=base_body, nq=qpos.shape[1], model=model)
        return [np.zeros((4, 6, 3), np.uint8)] * len(qpos)

    monkeypatch.setattr(render, "render_frames", fake_frames)
    report = simulate(tiny_policy, None, Sim2SimConfig(seconds=0.5, episodes=2), video=tmp_path / "go1.mp4")
    assert seen["n"] == 26 and report["video"]["frames"] == 26 and report["video"]["fps"] == 50.0  # spawn + 25 steps
    assert seen["nq"] == 19 and seen["model"].body(seen["base"]).name == "trunk"
    assert "path" in report["video"] and "error" not in report["video"]
    sheet = tmp_path / "go1_frames.png"  # the contact sheet alone: frames at 0, 0.2 and 0.4 s
    report = simulate(tiny_policy, None, Sim2SimConfig(seconds=0.5), frames=sheet, frames_every_s=0.2)
    assert report["video"]["sheet"] == str(sheet) and "path" not in report["video"]
    from PIL import Image

    assert Image.open(sheet).size == (3 * round(6 * render.SHEET_SCALE), round(4 * render.SHEET_SCALE))


def test_the_fall_test_measures_over_the_ground_under_the_feet_as_training_does(tiny_policy):
    """`fall_ground`: the lowest ground under the feet ("feet", what a run trains with since the
    twenty-fourth session) or the ground under the base ("base"); the policy.json says which, one
    from before the key means "base", and --fall-height-over overrides it."""
    from swaqjax.deploy.scenes import make_scene
    from swaqjax.sim2sim import Simulation, fall_ground

    stairs = make_scene("stairs", 0.667, 0)
    base_xy, feet_xy = np.array([1.5 + 1e-3, 0.0]), np.array([[1.40, 0.1], [1.41, -0.1]])
    assert fall_ground("base", stairs.ground, base_xy, feet_xy) == pytest.approx(stairs.riser)
    assert fall_ground("feet", stairs.ground, base_xy, feet_xy) == 0.0
    upper = np.array([[1.40, 0.1], [1.6, -0.1]])  # one foot up: the lower one counts
    assert fall_ground("feet", stairs.ground, base_xy, upper) == 0.0

    contract = json.loads((tiny_policy / "policy.json").read_text())
    assert contract["robot_model"]["termination"]["base_height_over"] == "feet"
    assert Simulation(tiny_policy, None, Sim2SimConfig(scene="stairs")).fall_height_over == "feet"
    assert Simulation(tiny_policy, None, Sim2SimConfig(scene="stairs", fall_height_over="base")).fall_height_over == "base"
    with pytest.raises(ValueError, match="--fall-height-over"):
        Sim2SimConfig(fall_height_over="pelvis").check()
