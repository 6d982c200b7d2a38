"""The controller contract (`policy.json`): everything a controller needs besides the network.

A policy trained by swaqjax acts on a scaled, noise-free observation vector and returns joint
position offsets; the contract says exactly how to build the first and use the second, so a
controller (swaqjax.sim2sim, or one on a robot) needs nothing of the trainer. Schema
"swaqjax.policy/1":

    robot, method, actor ("lstm" | "mlp" | "dwaq" | "transformer"), source {run, checkpoint, ...}
    model:       onnx file, opset, inputs / outputs [{name, shape, dtype}] (first axis: batch)
    carry:       [{input, output, shape, dtype, description}]: what the network remembers between
                 calls; feed zeros at the first step of an episode, then each call's outputs
    observation: size, terms [{name, start, size, scale [size], offset [size], units, description}]
                 with obs[start:start + size] = (raw - offset) * scale, in this order; no noise
                 (training added uniform noise: `training_noise`, never to be added when deployed)
    action:      joint_names (action order), default_pose [rad], scale, clip:
                 q* = default_pose + scale * clip(a, -clip, clip)
    pd:          kp, kd, torque_limit per joint: tau = clip(kp (q* - q) - kd qdot, +-torque_limit),
                 recomputed every physics step (q* held over the control step)
    timing:      control_dt, physics_dt [s], substeps = control_dt / physics_dt
    gait:        period [s], offsets per foot, feet, stance_fraction; the clock
                 phase <- (phase + control_dt / period) mod 1 after each control step, observed
                 as (sin 2 pi phase, cos 2 pi phase); any start phase (training: U(0, 1))
    commands:    order, units, scale, ranges (training), zero_below, training_yaw_rate (how training drew the yaw rate)
    robot_model: mjcf (repository path), base_body, imu_site, feet_sites, feet_geoms,
                 init_base_height, termination {gravity_z_above, base_height_below, base_height_over
                 ("feet": over the lowest ground under the feet; "base": under the base; absent: "base")}

This module is plain Python (no JAX): `build_contract` is called by the export, `read_contract`
by whoever runs the policy.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any, Sequence

from swaqjax.settings import NoiseConfig, TrainConfig
from swaqjax.robots.spec import RobotSpec

SCHEMA = "swaqjax.policy/1"
POLICY_JSON = "policy.json"
COMMAND_ORDER = ("lin_vel_x", "lin_vel_y", "ang_vel_yaw")
ACTION_CLIP = 10.0  # the env clips actions to +-10 before scaling (swaqjax.env.locomotion.ACTION_CLIP)
REQUIRED = ("schema", "robot", "method", "actor", "model", "carry", "observation", "action", "pd", "timing",
            "gait", "commands", "robot_model")


class ContractError(ValueError):
    """A policy.json that cannot be used; the message names the file, the field and what to do."""


def _term(name: str, size: int, scale: Sequence[float] | float, offset: Sequence[float] | float, units: str,
          description: str, **extra: Any) -> dict:
    scale = [float(scale)] * size if isinstance(scale, (int, float)) else [float(x) for x in scale]
    offset = [float(offset)] * size if isinstance(offset, (int, float)) else [float(x) for x in offset]
    if len(scale) != size or len(offset) != size:
        raise ValueError(f"observation term {name!r}: scale/offset must have {size} entries")
    extra = {k: round(v, 9) if isinstance(v, float) else v for k, v in extra.items()}
    return {"name": name, "size": int(size), "scale": scale, "offset": offset, "units": units,
            "description": description, **extra}


def observation_terms(robot: RobotSpec, noise: NoiseConfig, actor_inputs: Sequence[str]) -> list[dict]:
    """The terms of the actor's observation, in order, with start indices.

    "policy" is the proprioceptive observation of swaqjax.env.observations (same order and
    scales, written out here independently); "height_scan" (the `lstm_heightmap` oracle only)
    the terrain heights around the base.
    """
    nj = robot.num_joints
    terms: list[dict] = []
    for key in actor_inputs:
        if key == "policy":
            terms += [
                _term("base_ang_vel", 3, noise.scale_ang_vel, 0.0, "rad/s",
                      "angular velocity of the base body in its own frame (x forward, y left, z up)",
                      training_noise=noise.ang_vel * noise.scale_ang_vel * noise.level),
                _term("projected_gravity", 3, 1.0, 0.0, "1",
                      "unit vector of gravity in the base frame ((0, 0, -1) when level)",
                      training_noise=noise.gravity * noise.level),
                _term("command", 3, noise.scale_command, 0.0, "m/s, m/s, rad/s",
                      "velocity command (lin_vel_x, lin_vel_y, ang_vel_yaw) in the base's heading frame",
                      training_noise=0.0),
                _term("joint_pos", nj, 1.0, robot.default_pose, "rad",
                      "joint angles q - default_pose, in action order (action.joint_names)",
                      training_noise=noise.joint_pos * noise.level),
                _term("joint_vel", nj, noise.scale_joint_vel, 0.0, "rad/s",
                      "joint velocities, in action order",
                      training_noise=noise.joint_vel * noise.scale_joint_vel * noise.level),
                _term("last_action", nj, 1.0, 0.0, "1",
                      "the previous action as applied, clip(a, -action.clip, action.clip) (zeros at the "
                      "episode start)", training_noise=0.0),
                _term("gait_phase", 2, 1.0, 0.0, "1", "(sin 2 pi phase, cos 2 pi phase) of the gait clock (gait)",
                      training_noise=0.0),
            ]
        elif key == "height_scan":
            points = [[float(x), float(y)] for x in robot.scan_x for y in robot.scan_y]
            terms.append(_term(
                "height_scan", len(points), noise.scale_height, -robot.init_base_height, "m",
                "ground height minus base height at `points` (x forward, y left in the yaw frame, x slowest), "
                "clipped to +-clip before the offset (privileged: the lstm_heightmap oracle only)",
                points=points, clip=float(noise.height_scan_clip), training_noise=0.0))
        else:
            raise ValueError(f"observation key {key!r} has no deployable layout (known: policy, height_scan)")
    out, start = [], 0
    for t in terms:
        out.append({"name": t.pop("name"), "start": start, **t})
        start += out[-1]["size"]
    return out


def build_contract(cfg: TrainConfig, robot: RobotSpec, actor: str, actor_inputs: Sequence[str],
                   model: dict, carry: Sequence[dict], source: dict) -> dict:
    """The policy.json dict of a policy of run config `cfg` on `robot`.

    actor: the method's actor kind; actor_inputs: its observation keys; model: the ONNX file's
    {file, opset, inputs, outputs}; carry: [{input, output, shape, dtype, description}];
    source: where the weights came from (run, checkpoint, training summary, ...).
    """
    p, g, c = cfg.env.physics, robot, cfg.env.commands
    terms = observation_terms(robot, cfg.env.noise, actor_inputs)
    size = sum(t["size"] for t in terms)
    return {
        "schema": SCHEMA,
        "robot": cfg.robot,
        "method": cfg.method,
        "actor": actor,
        "source": source,
        "model": model,
        "carry": [dict(x) for x in carry],
        "carry_reset": "at the first control step of an episode feed every carry input as zeros; afterwards feed "
                       "the previous call's carry outputs",
        "observation": {
            "size": size,
            "order": [t["name"] for t in terms],
            "terms": terms,
            "noise": "none: the network takes the noise-free observation; training added uniform noise "
                     "U(-n, n) of the terms' training_noise half-widths n to the scaled values",
        },
        "action": {
            "size": g.num_joints,
            "joint_names": list(g.joint_names),
            "default_pose": [float(x) for x in g.default_pose],
            "scale": float(g.action_scale),
            "clip": ACTION_CLIP,
            "target": "q* = default_pose + scale * clip(action, -clip, clip)  [rad]",
        },
        "pd": {
            "kp": [float(x) for x in g.kp],
            "kd": [float(x) for x in g.kd],
            "torque_limit": [float(x) for x in g.effort_limit],
            "law": "tau = clip(kp * (q* - q) - kd * qdot, -torque_limit, torque_limit)  [N m], every physics step",
        },
        "timing": {"control_dt": float(p.ctrl_dt), "physics_dt": float(p.sim_dt), "substeps": int(p.substeps)},
        "gait": {
            "period": float(g.gait_period),
            "offsets": [float(x) for x in g.gait_offsets],
            "feet": list(g.feet_sites),
            "stance_fraction": float(g.stance_fraction),
            "phase_step": float(p.ctrl_dt) / float(g.gait_period),
            "update": "phase <- (phase + control_dt / period) mod 1 after every control step",
            "features": "gait_phase = (sin(2 pi phase), cos(2 pi phase)); a foot's own phase is "
                        "(phase + offset) mod 1, in stance below stance_fraction (rewards only)",
            "start": "any phase in [0, 1); training draws U(0, 1) at every episode start",
        },
        "commands": {
            "order": list(COMMAND_ORDER),
            "units": ["m/s", "m/s", "rad/s"],
            "scale": [float(x) for x in cfg.env.noise.scale_command],
            "ranges": {"lin_vel_x": list(c.lin_vel_x), "lin_vel_y": list(c.lin_vel_y),
                       "ang_vel_yaw": list(c.ang_vel_yaw)},
            "zero_below": float(c.zero_below),
            "training_yaw_rate": ("steered to a heading drawn U(-pi, pi) at each resample: "
                                  f"clip({c.heading_stiffness:g} * wrap(heading - yaw), ang_vel_yaw); a controller "
                                  "may send any yaw rate in that range" if c.heading else
                                  "drawn uniform in ang_vel_yaw at each resample"),
        },
        "robot_model": {
            "mjcf": f"assets/{g.mjcf}",
            "base_body": g.base_body,
            "imu_site": g.imu_site,
            "feet_sites": list(g.feet_sites),
            "feet_geoms": [list(x) for x in g.feet_geoms],
            # training split each foot capsule of the MJCF into two spheres at its ends
            # (env.physics.sphere_feet); the MJCF named above has the capsules, which sim2sim splits the
            # same way for such a policy (deploy/mujoco_robot.split_feet)
            "sphere_feet": bool(p.sphere_feet),
            "init_base_height": float(g.init_base_height),
            "termination": {"gravity_z_above": -float(cfg.env.tilt_termination),
                            "base_height_below": float(g.termination_height),
                            "base_height_over": cfg.env.fall_height_over},
        },
    }


def term_slices(contract: dict) -> dict[str, slice]:
    """Observation term name -> slice of the observation vector."""
    return {t["name"]: slice(t["start"], t["start"] + t["size"]) for t in contract["observation"]["terms"]}


def validate_contract(contract: Any, where: str = POLICY_JSON) -> dict:
    """`contract` if it is a usable policy.json dict, else ContractError naming the field."""
    if not isinstance(contract, dict):
        raise ContractError(f"{where}: holds a {type(contract).__name__}, not a JSON object")
    if contract.get("schema") != SCHEMA:
        raise ContractError(f"{where}: schema {contract.get('schema')!r}, this swaqjax reads {SCHEMA!r}; "
                            "re-export the policy with python -m swaqjax.export")
    missing = [k for k in REQUIRED if k not in contract]
    if missing:
        raise ContractError(f"{where}: missing field(s) {', '.join(missing)}; re-export the policy")
    obs, act, pd, timing = contract["observation"], contract["action"], contract["pd"], contract["timing"]
    nj = len(act["joint_names"])
    for name, values in (("action.default_pose", act["default_pose"]), ("pd.kp", pd["kp"]), ("pd.kd", pd["kd"]),
                         ("pd.torque_limit", pd["torque_limit"])):
        if len(values) != nj:
            raise ContractError(f"{where}: {name} has {len(values)} entries for {nj} joints (action.joint_names)")
    pos = 0
    for t in obs["terms"]:
        if t["start"] != pos or len(t["scale"]) != t["size"] or len(t["offset"]) != t["size"]:
            raise ContractError(f"{where}: observation term {t['name']!r} is not laid out contiguously "
                                f"(start {t['start']}, expected {pos}) or its scale/offset size is wrong")
        pos += t["size"]
    if pos != obs["size"]:
        raise ContractError(f"{where}: observation terms add up to {pos}, observation.size is {obs['size']}")
    ratio = timing["control_dt"] / timing["physics_dt"]
    if not (timing["physics_dt"] > 0 and math.isclose(ratio, round(ratio), rel_tol=1e-9)):
        raise ContractError(f"{where}: timing.control_dt {timing['control_dt']} is not a whole multiple of "
                            f"timing.physics_dt {timing['physics_dt']}")
    return contract


def dumps(data: Any, indent: int = 0) -> str:
    """JSON text with one key per line and lists of numbers or strings on one line (strict JSON)."""
    pad, inner = " " * indent, " " * (indent + 2)
    if isinstance(data, dict):
        if not data:
            return "{}"
        items = [f"{inner}{json.dumps(str(k))}: {dumps(v, indent + 2)}" for k, v in data.items()]
        return "{\n" + ",\n".join(items) + "\n" + pad + "}"
    if isinstance(data, (list, tuple)) and any(isinstance(v, (dict, list, tuple)) for v in data):
        if all(isinstance(v, (list, tuple)) and not any(isinstance(w, (dict, list)) for w in v) for v in data):
            return "[" + ", ".join(json.dumps(list(v), allow_nan=False) for v in data) + "]"
        return "[\n" + ",\n".join(inner + dumps(v, indent + 2) for v in data) + "\n" + pad + "]"
    return json.dumps(data, allow_nan=False)


def read_contract(path: Path | str) -> dict:
    """The validated policy.json at `path` (a file, or a policy folder holding one)."""
    path = Path(path)
    if path.is_dir():
        path = path / POLICY_JSON
    if not path.is_file():
        raise ContractError(f"no {POLICY_JSON} at {path}: pass a policy folder written by python -m swaqjax.export")
    try:
        data = json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
        raise ContractError(f"{path} is not valid JSON ({e}); re-export the policy") from None
    return validate_contract(data, str(path))
