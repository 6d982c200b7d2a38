"""A robot MJCF in plain MuJoCo, bound to a policy contract by joint names; PD at the physics rate.

Any MJCF of the robot works if it names the contract's joints (`action.joint_names`) and its
base body: joints, their qpos / qvel addresses and actuators are found BY NAME, never by index,
so a file with another joint or actuator order is driven correctly. Each contract joint needs
one actuator on it:

    motor           (gain only, no bias): ctrl = torque / (gear * gain)
    position servo  (affine bias -kp q - kv qdot): with actuation "auto" (the default) it is
                    turned into a motor and driven by sim2sim's own PD law (the contract's kp,
                    kd, torque limits); with actuation "servo" MuJoCo's servo itself is the PD
                    (ctrl = q*, its own kp / kv / force range)

    model, binding, scene = load(mjcf, contract, make_scene("stairs"))
    data = mujoco.MjData(model); spawn(model, data, binding, scene, contract)
    for each control step:  q_star = targets(binding, action)
        for each of binding.substeps physics steps:  control(binding, data, q_star); mujoco.mj_step(model, data)

The PD law is the contract's (`pd.law`), the one the env applies: tau = clip(kp (q* - q) -
kd qdot, +-torque_limit), recomputed every physics step. The physics time step is the MJCF's
own (or `timestep`); it must divide the control step. A policy trained on sphere feet
(`robot_model.sphere_feet`: each foot capsule two spheres at its ends) gets its MJCF's foot
capsules split the same way (`robots.collision.sphere_feet`), so it stands on what it trained on.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import mujoco
import numpy as np

from swaqjax.deploy.contract import ContractError
from swaqjax.deploy.scenes import Scene

ACTUATIONS = ("auto", "servo")


@dataclasses.dataclass(frozen=True)
class Binding:
    """Ids of a contract's joints in one compiled model, in action order, and how to drive them."""

    joint_names: tuple[str, ...]
    qpos_adr: np.ndarray  # [nj]
    dof_adr: np.ndarray  # [nj]
    ctrl_adr: np.ndarray  # [nj] index into data.ctrl of each joint's actuator
    torque_per_ctrl: np.ndarray  # [nj] gear * gain of the (motor) actuator
    found: tuple[str, ...]  # per joint: "motor" | "position servo", as in the MJCF
    mode: str  # "torque": sim2sim's PD through motors; "servo": the MJCF's position servos
    base_body: int
    free_qpos: int  # qpos index of the base's free joint (7 values)
    free_dof: int  # qvel index (6 values)
    kp: np.ndarray
    kd: np.ndarray
    torque_limit: np.ndarray
    default_pose: np.ndarray
    action_scale: float
    action_clip: float
    substeps: int
    timestep: float
    other_actuators: tuple[str, ...]  # actuators on joints the policy does not drive (left at ctrl 0)
    passive_joints: tuple[str, ...]  # hinge / slide joints the policy does not drive

    def describe(self) -> dict:
        return {"mode": self.mode, "actuators_found": dict(zip(self.joint_names, self.found)),
                "timestep": self.timestep, "substeps": self.substeps, "action_clip": float(self.action_clip),
                "other_actuators": list(self.other_actuators), "passive_joints": list(self.passive_joints)}


def _name(model: mujoco.MjModel, kind: mujoco.mjtObj, i: int) -> str:
    return mujoco.mj_id2name(model, kind, i) or f"#{i}"


def _actuator_kind(model: mujoco.MjModel, a: int) -> str:
    """"motor", "position servo" or "other" for actuator `a`."""
    if model.actuator_dyntype[a] != mujoco.mjtDyn.mjDYN_NONE or model.actuator_gaintype[a] != mujoco.mjtGain.mjGAIN_FIXED:
        return "other"
    bias, gain = model.actuator_biastype[a], model.actuator_gainprm[a, 0]
    if bias == mujoco.mjtBias.mjBIAS_NONE and gain != 0:
        return "motor"
    bp = model.actuator_biasprm[a]
    if bias == mujoco.mjtBias.mjBIAS_AFFINE and bp[0] == 0 and gain > 0 and math.isclose(bp[1], -gain) and bp[2] <= 0:
        return "position servo"
    return "other"


def _to_motor(model: mujoco.MjModel, a: int) -> None:
    """Turn position servo `a` into a unit-gain torque motor (ctrl = torque), unlimited ctrl."""
    model.actuator_gainprm[a, :] = 0.0
    model.actuator_gainprm[a, 0] = 1.0
    model.actuator_biastype[a] = mujoco.mjtBias.mjBIAS_NONE
    model.actuator_biasprm[a, :] = 0.0
    model.actuator_gear[a, :] = 0.0
    model.actuator_gear[a, 0] = 1.0
    model.actuator_ctrllimited[a] = 0


def bind(model: mujoco.MjModel, contract: dict, actuation: str = "auto") -> Binding:
    """Find the contract's joints, their actuators and the base in `model` (by name).

    With actuation "auto", position servos on the policy's joints are turned into motors in
    `model` (sim2sim's PD drives them); "servo" requires position servos and keeps them.
    Raises ContractError naming what is missing or unusable.
    """
    if actuation not in ACTUATIONS:
        raise ValueError(f"--actuation {actuation!r}: choose one of {', '.join(ACTUATIONS)}")
    act, pd, rm = contract["action"], contract["pd"], contract["robot_model"]
    names = tuple(act["joint_names"])
    jids = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, n) for n in names]
    missing = [n for n, j in zip(names, jids) if j < 0]
    if missing:
        have = [_name(model, mujoco.mjtObj.mjOBJ_JOINT, j) for j in range(model.njnt)]
        raise ContractError(f"the model lacks joint(s) {missing} of the policy (its joints: {have}); sim2sim maps "
                            "joints by name: use an MJCF of the same robot with the same joint names")
    base = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, rm["base_body"])
    if base < 0:
        raise ContractError(f"the model has no body {rm['base_body']!r} (the policy's base, robot_model.base_body)")
    free = [j for j in range(model.njnt) if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE and
            model.jnt_bodyid[j] == base]
    if not free:
        raise ContractError(f"the base body {rm['base_body']!r} has no free joint: a floating base is needed")
    on_joint: dict[int, list[int]] = {}
    for a in range(model.nu):
        if model.actuator_trntype[a] == mujoco.mjtTrn.mjTRN_JOINT:
            on_joint.setdefault(int(model.actuator_trnid[a, 0]), []).append(a)
    acts, found = [], []
    for n, j in zip(names, jids):
        cands = on_joint.get(j, [])
        if len(cands) != 1:
            raise ContractError(f"joint {n!r} has {len(cands)} actuators in the model; sim2sim needs exactly one "
                                "(a motor or a position servo) per policy joint")
        kind = _actuator_kind(model, cands[0])
        if kind == "other":
            raise ContractError(f"the actuator {_name(model, mujoco.mjtObj.mjOBJ_ACTUATOR, cands[0])!r} of joint {n!r} "
                                "is neither a motor (gain, no bias) nor a position servo; replace it by a <motor>")
        acts.append(cands[0])
        found.append(kind)
    if actuation == "servo":
        if any(k != "position servo" for k in found):
            raise ContractError(f"--actuation servo needs position servos on every policy joint; the model has "
                                f"{dict(zip(names, found))}")
        if any(model.actuator_gear[a, 0] != 1.0 for a in acts):
            raise ContractError("--actuation servo needs servos of gear 1 (ctrl = joint angle)")
        mode = "servo"
    else:
        for a, k in zip(acts, found):
            if k == "position servo":
                _to_motor(model, a)
        mode = "torque"
    ratio = contract["timing"]["control_dt"] / model.opt.timestep
    if not math.isclose(ratio, round(ratio), rel_tol=1e-6) or round(ratio) < 1:
        raise ContractError(f"the model's time step {model.opt.timestep:g} s does not divide the policy's control "
                            f"step {contract['timing']['control_dt']:g} s: pass --timestep (e.g. "
                            f"{contract['timing']['physics_dt']:g})")
    mine = set(acts)
    other = tuple(_name(model, mujoco.mjtObj.mjOBJ_ACTUATOR, a) for a in range(model.nu) if a not in mine)
    passive = tuple(_name(model, mujoco.mjtObj.mjOBJ_JOINT, j) for j in range(model.njnt)
                    if model.jnt_type[j] in (mujoco.mjtJoint.mjJNT_HINGE, mujoco.mjtJoint.mjJNT_SLIDE) and j not in jids)
    f32 = lambda x: np.asarray(x, np.float64)  # noqa: E731
    return Binding(
        joint_names=names,
        qpos_adr=np.array([model.jnt_qposadr[j] for j in jids]),
        dof_adr=np.array([model.jnt_dofadr[j] for j in jids]),
        ctrl_adr=np.array([_ctrl_index(model, a) for a in acts]),
        torque_per_ctrl=np.array([model.actuator_gear[a, 0] * model.actuator_gainprm[a, 0] for a in acts]),
        found=tuple(found), mode=mode, base_body=int(base),
        free_qpos=int(model.jnt_qposadr[free[0]]), free_dof=int(model.jnt_dofadr[free[0]]),
        kp=f32(pd["kp"]), kd=f32(pd["kd"]), torque_limit=f32(pd["torque_limit"]), default_pose=f32(act["default_pose"]),
        action_scale=float(act["scale"]), action_clip=float(act["clip"]), substeps=int(round(ratio)),
        timestep=float(model.opt.timestep), other_actuators=other, passive_joints=passive,
    )


def _ctrl_index(model: mujoco.MjModel, a: int) -> int:
    adr = getattr(model, "actuator_ctrladr", None)  # MuJoCo 4: an actuator's first control
    return int(adr[a]) if adr is not None else int(a)


def targets(b: Binding, action: np.ndarray) -> np.ndarray:
    """q* [nj] = default_pose + scale * clip(action, +-clip) [rad]."""
    return b.default_pose + b.action_scale * np.clip(np.asarray(action, np.float64), -b.action_clip, b.action_clip)


def pd_torque(b: Binding, data: mujoco.MjData, q_star: np.ndarray) -> np.ndarray:
    """tau [nj] = clip(kp (q* - q) - kd qdot, +-torque_limit) [N m]."""
    q, qd = data.qpos[b.qpos_adr], data.qvel[b.dof_adr]
    return np.clip(b.kp * (q_star - q) - b.kd * qd, -b.torque_limit, b.torque_limit)


def control(b: Binding, data: mujoco.MjData, q_star: np.ndarray) -> None:
    """Set data.ctrl for one physics step: the PD torque (torque mode) or the target (servo mode)."""
    if b.mode == "servo":
        data.ctrl[b.ctrl_adr] = q_star
    else:
        data.ctrl[b.ctrl_adr] = pd_torque(b, data, q_star) / b.torque_per_ctrl


def load_spec(mjcf: Path | str) -> mujoco.MjSpec:
    path = Path(mjcf)
    if not path.is_file():
        raise FileNotFoundError(f"--model {path}: no such MJCF file")
    try:
        return mujoco.MjSpec.from_file(str(path))
    except Exception as e:  # mujoco raises ValueError with the parser's message
        raise ContractError(f"--model {path}: MuJoCo cannot read it ({e})") from None


def split_feet(spec: mujoco.MjSpec, contract: dict, mjcf: Path | str) -> None:
    """Each foot capsule of the contract's robot in `spec` becomes two spheres at its ends, as in
    training under `env.physics.sphere_feet`; ContractError where `mjcf` lacks a capsule there."""
    from swaqjax.robots import get_robot
    from swaqjax.robots.collision import sphere_feet

    try:
        sphere_feet(spec, get_robot(contract["robot"]))
    except ValueError as e:
        raise ContractError(f"--model {mjcf}: the policy trained on sphere feet (robot_model.sphere_feet), which "
                            f"sim2sim makes from the MJCF's foot capsules, but {e}. Pass the robot's MJCF with "
                            "its capsule feet") from None


def load(mjcf: Path | str, contract: dict, scene: Scene, actuation: str = "auto",
         timestep: float | None = None) -> tuple[mujoco.MjModel, Binding]:
    """Compile `mjcf` with `scene` added (and `timestep` if given) and bind it to `contract`."""
    spec = load_spec(mjcf)
    if contract["robot_model"].get("sphere_feet"):
        split_feet(spec, contract, mjcf)
    scene.add_to(spec)
    if timestep is not None:
        if not timestep > 0:
            raise ValueError(f"--timestep {timestep}: must be > 0 s")
        spec.option.timestep = float(timestep)
    try:
        model = spec.compile()
    except Exception as e:
        raise ContractError(f"--model {mjcf}: MuJoCo cannot compile it with the {scene.kind} scene ({e})") from None
    return model, bind(model, contract, actuation)


def spawn(model: mujoco.MjModel, data: mujoco.MjData, b: Binding, scene: Scene, contract: dict,
          joint_noise: float = 0.0, rng: np.random.Generator | None = None, yaw: float = 0.0) -> np.ndarray:
    """Reset `data` to the robot standing at the origin (heading `yaw`), base `init_base_height`
    above the ground, joints at the default pose (+ U(+-joint_noise) rad); returns the spawn xyz."""
    mujoco.mj_resetData(model, data)
    ground = float(scene.ground(np.zeros(2)))
    pos = np.array([0.0, 0.0, ground + contract["robot_model"]["init_base_height"]])
    data.qpos[b.free_qpos:b.free_qpos + 3] = pos
    data.qpos[b.free_qpos + 3:b.free_qpos + 7] = [math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)]
    noise = 0.0 if not joint_noise else (rng or np.random.default_rng()).uniform(-joint_noise, joint_noise,
                                                                                  len(b.joint_names))
    data.qpos[b.qpos_adr] = b.default_pose + noise
    data.qvel[:] = 0.0
    mujoco.mj_forward(model, data)
    return pos
