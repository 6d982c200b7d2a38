"""Perturbed copies of a robot MJCF and the sim2sim table over them (`sim2sim --robustness`).

Each perturbation edits the MJCF (a `mujoco.MjSpec`, written out as a copy under
`<out>/models/<name>.xml`, so any row can be rerun with `sim2sim --model`) and runs the policy
on every scene asked for, `episodes` episodes each:

    nominal              the MJCF as it is
    mass_-20%, mass_+20% mass and inertia of every body x 0.8 / x 1.2
    damping_x2           the joints' passive damping doubled; a joint without any (our MJCFs: the
                         PD's kd is the only damping) gets kd, which doubles the damping it sees
    armature_x2          the joints' armature x 2
    friction_0.5 / 1.2   sliding friction of every robot geom that can collide (the feet)
    timestep_2ms         a 2 ms physics step (10 PD steps per 20 ms control step instead of 4)
    stiff_contacts       the feet's contacts with a 10 ms time constant instead of MuJoCo's default
                         20 ms (training's): a landing foot stops within about half the depth.
                         At 20 ms a swing foot that lands at 1-2 m/s sinks 4-10 cm into a tread
                         before it stops (docs/RESULTS.md, twenty-third session); a real foot
                         stops within millimetres. 10 ms is the stiffest a 5 ms step resolves
                         (MuJoCo raises a time constant below 2 steps to 2 steps)
    leg_collisions       the thighs and shins / calves collide with the ground too (capsules of
                         `RobotSpec.leg_capsules`, with friction), where training and the MJCF
                         let only the feet touch it: does the policy still climb when a shin
                         meets a riser, as on a real robot
    position_servos      motors replaced by MuJoCo position servos (kp, kv = the contract's kp, kd,
                         force range +-torque_limit), driven directly: MuJoCo's PD, not sim2sim's
    position_servos_pd   the same servo MJCF, which sim2sim turns back into motors with its own
                         PD (actuation "auto"): the by-name binding's check, equal to nominal

Outputs in `out`: robustness.json (schema swaqjax.robustness/1: settings + one row per
perturbation x scene with distance, forward, falls, episodes, v_x error) and robustness.md
(the same as a Markdown table).
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import Any, Callable, Sequence

import mujoco

from swaqjax.deploy.bundle import check_folder
from swaqjax.deploy.contract import ContractError, dumps, read_contract
from swaqjax.deploy.mujoco_robot import load_spec

SCHEMA = "swaqjax.robustness/1"
JSON_FILE = "robustness.json"
MD_FILE = "robustness.md"


@dataclasses.dataclass(frozen=True)
class Perturbation:
    name: str
    description: str
    edit: Callable[[mujoco.MjSpec, dict], None]
    actuation: str = "auto"


def _policy_joints(spec: mujoco.MjSpec, contract: dict) -> list:
    joints = []
    for n in contract["action"]["joint_names"]:
        j = spec.joint(n)
        if j is None:
            raise ContractError(f"the MJCF lacks joint {n!r} of the policy")
        joints.append(j)
    return joints


def scale_mass(factor: float) -> Callable[[mujoco.MjSpec, dict], None]:
    def edit(spec: mujoco.MjSpec, contract: dict) -> None:
        for body in spec.bodies:
            if body.name == "world":
                continue
            body.mass = body.mass * factor
            body.inertia = body.inertia * factor
            if not (body.fullinertia != body.fullinertia).any():  # fullinertia is NaN when unused
                body.fullinertia = body.fullinertia * factor
    return edit


def double_damping(spec: mujoco.MjSpec, contract: dict) -> None:
    for j, kd in zip(_policy_joints(spec, contract), contract["pd"]["kd"]):
        d = list(j.damping)
        d[0] = 2.0 * d[0] if d[0] > 0 else float(kd)
        j.damping = d


def double_armature(spec: mujoco.MjSpec, contract: dict) -> None:
    for j in _policy_joints(spec, contract):
        j.armature = 2.0 * j.armature


def foot_friction(mu: float) -> Callable[[mujoco.MjSpec, dict], None]:
    def edit(spec: mujoco.MjSpec, contract: dict) -> None:
        colliding = [g for g in spec.geoms if g.contype or g.conaffinity]
        if not colliding:
            raise ContractError("the MJCF has no geom that can collide (contype / conaffinity all 0)")
        for g in colliding:
            g.friction = [mu, g.friction[1], g.friction[2]]
    return edit


def timestep(dt: float) -> Callable[[mujoco.MjSpec, dict], None]:
    def edit(spec: mujoco.MjSpec, contract: dict) -> None:
        spec.option.timestep = dt
    return edit


def contact_timeconst(timeconst: float) -> Callable[[mujoco.MjSpec, dict], None]:
    """Every robot geom that can collide gets its contacts at `timeconst` [s]
    (`robots.collision.set_contact_timeconst`: the geom's solref, priority over the ground's)."""
    def edit(spec: mujoco.MjSpec, contract: dict) -> None:
        from swaqjax.robots.collision import set_contact_timeconst

        colliding = [g for g in spec.geoms if g.contype or g.conaffinity]
        if not colliding:
            raise ContractError("the MJCF has no geom that can collide (contype / conaffinity all 0)")
        set_contact_timeconst(colliding, timeconst)
    return edit


def leg_collisions(spec: mujoco.MjSpec, contract: dict) -> None:
    """The robot's leg capsules (`RobotSpec.leg_capsules` of the contract's robot, in its bodies'
    frames) as geoms that collide with the ground, with MuJoCo's default contact and friction."""
    from swaqjax.robots import get_robot
    from swaqjax.robots.collision import add_leg_capsules

    try:
        add_leg_capsules(spec, get_robot(contract["robot"]))
    except ValueError as e:
        raise ContractError(str(e)) from None


def position_servos(spec: mujoco.MjSpec, contract: dict) -> None:
    """Every actuator of a policy joint becomes a position servo with the contract's PD gains."""
    pd = contract["pd"]
    by_joint = {a.target: a for a in spec.actuators}
    for n, kp, kd, lim in zip(contract["action"]["joint_names"], pd["kp"], pd["kd"], pd["torque_limit"]):
        a = by_joint.get(n)
        if a is None:
            raise ContractError(f"the MJCF has no actuator on joint {n!r}")
        a.set_to_position(kp=float(kp), kv=float(kd))
        a.gear = [1.0, 0, 0, 0, 0, 0]
        a.ctrllimited = mujoco.mjtLimited.mjLIMITED_FALSE
        a.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
        a.forcerange = [-float(lim), float(lim)]


def _nothing(spec: mujoco.MjSpec, contract: dict) -> None:
    return None


PERTURBATIONS: tuple[Perturbation, ...] = (
    Perturbation("nominal", "the MJCF as it is", _nothing),
    Perturbation("mass_-20%", "every body's mass and inertia x 0.8", scale_mass(0.8)),
    Perturbation("mass_+20%", "every body's mass and inertia x 1.2", scale_mass(1.2)),
    Perturbation("damping_x2", "joint damping x 2 (kd added where the MJCF has none)", double_damping),
    Perturbation("armature_x2", "joint armature x 2", double_armature),
    Perturbation("friction_0.5", "foot sliding friction 0.5 (training: 0.5-1.2, nominal 1)", foot_friction(0.5)),
    Perturbation("friction_1.2", "foot sliding friction 1.2", foot_friction(1.2)),
    Perturbation("timestep_2ms", "2 ms physics step (10 PD steps per control step)", timestep(0.002)),
    Perturbation("stiff_contacts", "foot contacts with a 10 ms time constant (training: MuJoCo's 20 ms)",
                 contact_timeconst(0.01)),
    Perturbation("leg_collisions", "thighs and shins collide with the ground (training: the feet only)",
                 leg_collisions),
    Perturbation("position_servos", "MuJoCo position servos (kp, kv = kd) instead of motors and sim2sim's PD",
                 position_servos, actuation="servo"),
    Perturbation("position_servos_pd", "the servo MJCF driven by sim2sim's own PD (must equal nominal)",
                 position_servos, actuation="auto"),
)


def get_perturbations(names: Sequence[str] | None) -> tuple[Perturbation, ...]:
    if not names:
        return PERTURBATIONS
    known = {p.name: p for p in PERTURBATIONS}
    bad = [n for n in names if n not in known]
    if bad:
        raise ValueError(f"unknown perturbation(s) {bad}; known: {', '.join(known)}")
    return tuple(known[n] for n in names)


def write_perturbed(mjcf: Path | str, p: Perturbation, contract: dict, path: Path) -> Path:
    """The MJCF `mjcf` with perturbation `p` applied, written to `path` (an XML copy)."""
    spec = load_spec(mjcf)
    p.edit(spec, contract)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(spec.to_xml())
    return path


def run(policy_dir: Path | str, mjcf: Path | str | None, scenes: Sequence[str], cfg: Any, out: Path | str,
        perturbations: Sequence[str] | None = None, log: Callable[[str], Any] = lambda s: None) -> dict:
    """Every perturbation x scene with sim2sim settings `cfg` (a Sim2SimConfig; its scene and
    actuation are set per row); writes robustness.json / .md and models/*.xml into `out`."""
    from swaqjax.sim2sim import Simulation, default_mjcf

    out = Path(out)
    chosen = get_perturbations(perturbations)
    if not scenes:
        raise ValueError("--scenes: give at least one scene")
    folder = check_folder(policy_dir)
    contract = read_contract(folder)
    base = Path(mjcf) if mjcf is not None else default_mjcf(contract)
    rows = []
    for p in chosen:
        model = write_perturbed(base, p, contract, out / "models" / f"{p.name}.xml")
        for scene in scenes:
            sim = Simulation(policy_dir, model, dataclasses.replace(cfg, scene=scene, actuation=p.actuation))
            report = sim.run()
            s = report["summary"]
            rows.append({"perturbation": p.name, "scene": scene, "description": p.description, "model": str(model),
                         "actuation": sim.binding.mode, "timestep": sim.binding.timestep,
                         **{k: s[k] for k in ("episodes", "falls", "fall_rate", "distance", "forward", "vx_error",
                                              "vx_mean")}})
            log(f"{p.name:<20} {scene:<7} falls {s['falls']}/{s['episodes']}, forward {s['forward']:.2f} m, "
                f"v_x error {s['vx_error']:.3f} m/s")
    table = {
        "schema": SCHEMA,
        "policy": str(folder),
        "robot": contract["robot"],
        "method": contract["method"],
        "source": {k: contract["source"].get(k) for k in ("run", "checkpoint")},
        "model": str(base),
        "settings": {"scenes": list(scenes), "difficulty": cfg.difficulty, "command": list(cfg.command),
                     "seconds": cfg.seconds, "episodes": cfg.episodes, "joint_noise": cfg.joint_noise,
                     "seed": cfg.seed},
        "rows": rows,
    }
    out.mkdir(parents=True, exist_ok=True)
    (out / JSON_FILE).write_text(dumps(json.loads(json.dumps(table))) + "\n")
    (out / MD_FILE).write_text(markdown(table) + "\n")
    return table


def markdown(table: dict) -> str:
    """The table as Markdown: one row per perturbation x scene."""
    s = table["settings"]
    head = (f"{table['robot']} / {table['method']} ({table['policy']}, checkpoint {table['source'].get('checkpoint')}) "
            f"in plain MuJoCo: command {s['command']}, {s['seconds']:g} s x {s['episodes']} episode(s) per row, "
            f"difficulty {s['difficulty']:g}")
    lines = [head, "", "| perturbation | scene | actuation | falls | forward [m] | distance [m] | v_x error [m/s] |",
             "|---|---|---|---|---|---|---|"]
    fmt = lambda x, f: "n/a" if x is None else format(x, f)  # noqa: E731
    for r in table["rows"]:
        lines.append(f"| {r['perturbation']} | {r['scene']} | {r['actuation']} | {r['falls']}/{r['episodes']} | "
                     f"{fmt(r['forward'], '.2f')} | {fmt(r['distance'], '.2f')} | {fmt(r['vx_error'], '.3f')} |")
    return "\n".join(lines)
