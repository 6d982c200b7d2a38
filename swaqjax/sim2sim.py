"""Run an exported policy in plain MuJoCo: `python -m swaqjax.sim2sim --policy DIR [options]`.

No JAX in the loop: `mujoco.MjData` steps the physics, onnxruntime runs policy.onnx, and the
observation is built from MjData by swaqjax/deploy/mujoco_obs.py (independent of the MJX env),
as policy.json lays it out. The policy acts at the control rate (policy.json `timing`), the PD
law runs at the physics rate of the model (its own time step, or --timestep).

    python -m swaqjax.sim2sim --policy policies/go1_swaq                          # flat, 0.5 m/s, 10 s
    python -m swaqjax.sim2sim --policy policies/go1_swaq --scene stairs --difficulty 0.4 --seconds 20
    python -m swaqjax.sim2sim --policy policies/go1_swaq --model other_go1.xml --actuation servo
    python -m swaqjax.sim2sim --policy policies/go1_swaq --command 0.3 0 0.5 --video go1.mp4
    python -m swaqjax.sim2sim --policy policies/g1_swaq --scene stairs --difficulty 0.667 --frames g1.png  # 0, 2, ... 10 s
    python -m swaqjax.sim2sim --policy policies/go1_swaq --viewer                  # needs a display
    python -m swaqjax.sim2sim --policy policies/go1_swaq --robustness --out runs/go1_robustness

An episode starts standing at the origin facing +x (default pose, joints + U(+-joint_noise)),
with zero carry, last action and gait phase, and ends after --seconds or at a fall (projected
gravity z above policy.json's threshold, base lower than its height over the ground, or a
non-finite state). Per episode: distance (xy displacement of the base from the spawn point),
forward (along +x), v_x error (mean |v_x - command v_x| over the control steps, base frame),
the mean yaw rate and the heading turned [rad] (a policy that drifts in yaw walks arcs: its
distance falls short of v_x x time), fell / fall time; the summary averages them and counts
falls. `--robustness` runs the same over perturbed copies of the MJCF
(swaqjax/deploy/robustness.py) and writes a table.
"""

from __future__ import annotations

import sys

from swaqjax import render

if __name__ == "__main__":  # before mujoco is imported (it reads MUJOCO_GL then)
    render.choose_gl_backend()

import argparse  # noqa: E402
import dataclasses  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Any, Callable, Sequence  # noqa: E402

import mujoco  # noqa: E402
import numpy as np  # noqa: E402

from swaqjax.deploy import mujoco_robot as R  # noqa: E402
from swaqjax.deploy.bundle import OnnxPolicy, check_folder  # noqa: E402
from swaqjax.deploy.contract import ContractError, dumps  # noqa: E402
from swaqjax.deploy.mujoco_obs import ObservationBuilder, base_rotation, base_velocity  # noqa: E402
from swaqjax.deploy.scenes import DEFAULT_DIFFICULTY, SCENES, Scene, make_scene  # noqa: E402
from swaqjax.robots.spec import ASSETS_DIR  # noqa: E402
from swaqjax.settings import FALL_HEIGHT_OVER  # noqa: E402

SCHEMA = "swaqjax.sim2sim/1"
SATURATED_SHARE = 0.5  # a joint whose deployed action is beyond its clip more often than this is reported
STAT_KEYS = ("distance", "forward", "vx_error", "vx_mean", "vy_error", "yaw_rate_error", "yaw_rate_mean", "turned",
             "time_s")


@dataclasses.dataclass(frozen=True)
class Sim2SimConfig:
    """One sim2sim run: scene, command (v_x, v_y m/s, yaw rate rad/s), episodes and actuation."""

    scene: str = "flat"
    difficulty: float = DEFAULT_DIFFICULTY
    command: tuple[float, float, float] = (0.5, 0.0, 0.0)
    seconds: float = 10.0
    episodes: int = 1
    seed: int = 0
    joint_noise: float = 0.05  # [rad] U(+-) on the spawn joint angles (episode i draws with seed + i)
    actuation: str = "auto"  # "auto": sim2sim's PD (servos replaced); "servo": the MJCF's position servos
    timestep: float | None = None  # physics step [s]; None: the MJCF's own
    # the yaw-rate command steers back to the spawn heading every control step, as training's
    # heading commands do (clip(k * wrap(heading - yaw), yaw-rate range), k from the policy's
    # config.json), instead of the fixed yaw rate of `command`
    hold_heading: bool = False
    # what the fall test measures the base's height over: "feet" (the lowest ground under the feet),
    # "base" (the ground under the base); None: what the policy trained with (policy.json)
    fall_height_over: str | None = None

    def check(self) -> "Sim2SimConfig":
        if self.scene not in SCENES:
            raise ValueError(f"--scene {self.scene!r}: choose one of {', '.join(SCENES)}")
        if not self.seconds > 0:
            raise ValueError(f"--seconds {self.seconds}: must be > 0")
        if self.episodes < 1:
            raise ValueError(f"--episodes {self.episodes}: must be at least 1")
        if len(self.command) != 3:
            raise ValueError("--command takes three numbers: v_x [m/s] v_y [m/s] yaw rate [rad/s]")
        if self.joint_noise < 0:
            raise ValueError(f"--joint-noise {self.joint_noise}: must be >= 0 rad")
        if self.fall_height_over is not None and self.fall_height_over not in FALL_HEIGHT_OVER:
            raise ValueError(f"--fall-height-over {self.fall_height_over!r}: choose {' or '.join(FALL_HEIGHT_OVER)}")
        return self


@dataclasses.dataclass
class Trace:
    """What the policy saw and did, control step by control step, over all episodes."""

    obs: list = dataclasses.field(default_factory=list)  # [D] float32 each
    actions: list = dataclasses.field(default_factory=list)  # [A] each: the network's output
    first: list = dataclasses.field(default_factory=list)  # bool: the step starts an episode
    qpos: list = dataclasses.field(default_factory=list)  # [nq] of the first episode: spawn + after each step

    def arrays(self) -> dict[str, np.ndarray]:
        return {"obs": np.asarray(self.obs, np.float32), "actions": np.asarray(self.actions, np.float32),
                "first": np.asarray(self.first, bool), "qpos": np.asarray(self.qpos)}


def default_mjcf(contract: dict) -> Path:
    """The robot's MJCF in this repository (`robot_model.mjcf`)."""
    rel = Path(contract["robot_model"]["mjcf"])
    return ASSETS_DIR.parent / rel if not rel.is_absolute() else rel


def fall_ground(over: str, ground: Callable[[np.ndarray], np.ndarray], base_xy: np.ndarray,
                feet_xy: np.ndarray | None) -> float:
    """[m] the ground height the fall test measures the base over: the lowest of the ground
    heights under the feet `feet_xy` [nf, 2] (`over` "feet"), or the ground under the base
    `base_xy` [2] ("base")."""
    if over == "feet":
        return float(np.min(ground(np.asarray(feet_xy))))
    return float(ground(np.asarray(base_xy)))


def fell(contract: dict, rot: np.ndarray, gravity: np.ndarray, base_z: float, ground: float) -> bool:
    """The training's termination test: tilt (gravity z in the base frame above the threshold)
    or the base too low over the ground (`fall_ground`)."""
    term = contract["robot_model"]["termination"]
    return bool((rot.T @ gravity)[2] > term["gravity_z_above"] or base_z - ground < term["base_height_below"])


class Simulation:
    """A policy folder + an MJCF + a scene, compiled and bound once; `episode()` runs one."""

    def __init__(self, policy_dir: Path | str, mjcf: Path | str | None, cfg: Sim2SimConfig):
        self.folder = check_folder(policy_dir)
        self.cfg = cfg.check()
        self.policy = OnnxPolicy(self.folder)
        self.contract = self.policy.contract
        self.mjcf = Path(mjcf) if mjcf is not None else default_mjcf(self.contract)
        self.scene: Scene = make_scene(cfg.scene, cfg.difficulty, cfg.seed)
        self.model, self.binding = R.load(self.mjcf, self.contract, self.scene, cfg.actuation, cfg.timestep)
        self.data = mujoco.MjData(self.model)
        b = self.binding
        self.builder = ObservationBuilder(self.model, self.contract, b.qpos_adr, b.dof_adr, b.base_body)
        self.gravity = self.builder.gravity
        self.dt = float(self.contract["timing"]["control_dt"])
        self.phase_step = self.dt / float(self.contract["gait"]["period"])
        self.steps = max(int(round(cfg.seconds / self.dt)), 1)
        self.heading_gain = heading_gain(self.folder, self.contract) if cfg.hold_heading else None
        term = self.contract["robot_model"]["termination"]  # a policy.json from before the key: "base"
        self.fall_height_over = cfg.fall_height_over or term.get("base_height_over", "base")
        self.feet_sites = self._feet_sites() if self.fall_height_over == "feet" else None

    def _feet_sites(self) -> np.ndarray:
        """[nf] the model's ids of the policy's foot sites (the feet fall test reads where they
        stand); ContractError naming those the model lacks."""
        names = self.contract["robot_model"]["feet_sites"]
        ids = np.array([mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_SITE, n) for n in names])
        missing = [n for n, i in zip(names, ids) if i < 0]
        if missing:
            raise ContractError(f"the model has no site(s) {missing} (the policy's feet, robot_model.feet_sites), "
                                "which the feet fall test reads: add them, or pass --fall-height-over base")
        return ids

    def episode(self, index: int, trace: Trace | None = None, on_step: Callable[[], Any] | None = None) -> dict:
        """Run episode `index`; returns its statistics, appends to `trace` (qpos: episode 0 only).
        `on_step()` is called after every control step; returning False ends the episode."""
        cfg, b, m, d = self.cfg, self.binding, self.model, self.data
        rng = np.random.default_rng(cfg.seed + index)
        spawn = R.spawn(m, d, b, self.scene, self.contract, cfg.joint_noise, rng)
        self.policy.reset()
        command = np.asarray(cfg.command, np.float64)
        last, phase = np.zeros(len(b.joint_names)), 0.0
        errs = {"vx": 0.0, "vy": 0.0, "wz": 0.0, "vx_sum": 0.0, "wz_sum": 0.0, "n": 0}
        yaw = _yaw(base_rotation(d, b.base_body))
        heading, gain = yaw, self.heading_gain  # the spawn heading, held under cfg.hold_heading
        turned = 0.0  # [rad] the base's heading change, unwrapped step by step
        record_qpos = trace is not None and index == 0
        if record_qpos:
            trace.qpos.append(d.qpos.copy())
        steps, fall_time = 0, None
        clipped = np.zeros(len(b.joint_names))  # control steps with |action| beyond the clip, per joint
        for k in range(self.steps):
            if gain is not None:
                command[2] = heading_yaw_rate(heading, yaw, *gain)
            obs = self.builder(d, command, last, phase, self.scene.ground)
            action = self.policy.step(obs)
            if trace is not None:
                trace.obs.append(obs)
                trace.actions.append(np.asarray(action, np.float32))
                trace.first.append(k == 0)
            q_star = R.targets(b, action)
            for _ in range(b.substeps):
                R.control(b, d, q_star)
                mujoco.mj_step(m, d)
            mujoco.mj_forward(m, d)
            clipped += np.abs(action) > b.action_clip
            last = np.clip(action, -b.action_clip, b.action_clip)
            phase = (phase + self.phase_step) % 1.0
            steps += 1
            if record_qpos:
                trace.qpos.append(d.qpos.copy())
            if on_step is not None and on_step() is False:  # the viewer was closed
                break
            if not (np.all(np.isfinite(d.qpos)) and np.all(np.isfinite(d.qvel))):
                fall_time = steps * self.dt
                break
            rot = base_rotation(d, b.base_body)
            ang, lin = base_velocity(m, d, b.base_body)
            errs["vx"] += abs(lin[0] - command[0])
            errs["vy"] += abs(lin[1] - command[1])
            errs["wz"] += abs(ang[2] - command[2])
            errs["vx_sum"] += lin[0]
            errs["wz_sum"] += ang[2]
            errs["n"] += 1
            yaw, last_yaw = _yaw(rot), yaw
            turned += _wrap(yaw - last_yaw)
            base = d.xpos[b.base_body]
            feet_xy = d.site_xpos[self.feet_sites, :2] if self.feet_sites is not None else None
            ground = fall_ground(self.fall_height_over, self.scene.ground, base[:2], feet_xy)
            if fell(self.contract, rot, self.gravity, float(base[2]), ground):
                fall_time = steps * self.dt
                break
        base = d.qpos[b.free_qpos:b.free_qpos + 3]
        finite = bool(np.all(np.isfinite(base)))
        counted = max(errs["n"], 1)
        return {
            "fell": fall_time is not None,
            "fall_time_s": fall_time,
            "time_s": steps * self.dt,
            "distance": float(np.linalg.norm(base[:2] - spawn[:2])) if finite else None,
            "forward": float(base[0] - spawn[0]) if finite else None,
            "vx_error": errs["vx"] / counted,
            "vx_mean": errs["vx_sum"] / counted,
            "vy_error": errs["vy"] / counted,
            "yaw_rate_error": errs["wz"] / counted,
            "yaw_rate_mean": errs["wz_sum"] / counted,
            "turned": turned,
            "action_clipped_share": [float(x) for x in clipped / max(steps, 1)],
        }

    def run(self, trace: Trace | None = None) -> dict:
        """All episodes; the sim2sim report (schema swaqjax.sim2sim/1)."""
        t0 = time.perf_counter()
        episodes = [self.episode(i, trace) for i in range(self.cfg.episodes)]
        wall = time.perf_counter() - t0
        sim_time = sum(e["time_s"] for e in episodes)
        return {
            "schema": SCHEMA,
            "policy": str(self.folder),
            "robot": self.contract["robot"],
            "method": self.contract["method"],
            "model": str(self.mjcf),
            "sphere_feet": bool(self.contract["robot_model"].get("sphere_feet")),  # the MJCF's foot capsules split
            "scene": self.scene.params(),
            "command": [float(x) for x in self.cfg.command],
            "hold_heading": bool(self.cfg.hold_heading),
            "fall_height_over": self.fall_height_over,
            "seconds": float(self.cfg.seconds),
            "control_dt": self.dt,
            "joint_noise": self.cfg.joint_noise,
            "seed": self.cfg.seed,
            "binding": self.binding.describe(),
            "episodes": episodes,
            "summary": summarize(episodes),
            "timing": {"wall_s": wall, "simulated_s": sim_time, "realtime_factor": sim_time / max(wall, 1e-9)},
        }


def summarize(episodes: Sequence[dict]) -> dict:
    """Means over episodes (None values left out), falls counted."""
    out: dict[str, Any] = {"episodes": len(episodes), "falls": sum(bool(e["fell"]) for e in episodes)}
    out["fall_rate"] = out["falls"] / max(len(episodes), 1)
    for k in STAT_KEYS:
        vals = [e[k] for e in episodes if e[k] is not None]
        out[k] = float(np.mean(vals)) if vals else None
    shares = [e["action_clipped_share"] for e in episodes if "action_clipped_share" in e]
    out["action_clipped_share"] = np.mean(shares, axis=0).tolist() if shares else None
    return out


def saturated_joints(report: dict, above: float = SATURATED_SHARE) -> dict[str, float]:
    """Joints whose deployed action lies beyond policy.json's clip in more than `above` of the
    control steps (summary over episodes): {joint name: share}. Such a joint is held at one end of
    its range whatever the observation, a sign that training's std ran off there (the mean drifts
    past the clip where every draw is clipped anyway) and the deployed mean is not what training
    rewarded."""
    shares = report["summary"].get("action_clipped_share")
    if not shares:
        return {}
    names = list(report["binding"]["actuators_found"])  # the joints in action order
    return {n: float(x) for n, x in zip(names, shares) if x > above}


def simulate(policy_dir: Path | str, mjcf: Path | str | None = None, cfg: Sim2SimConfig = Sim2SimConfig(),
             trace: Trace | None = None, video: Path | str | None = None,
             log: Callable[[str], Any] = lambda s: None, frames: Path | str | None = None,
             frames_every_s: float = 2.0) -> dict:
    """Run `cfg.episodes` episodes of the policy folder `policy_dir` on `mjcf` (default: the
    robot's MJCF in assets/); returns the report. `video`: render episode 0 to this mp4;
    `frames`: a PNG contact sheet of episode 0, a frame every `frames_every_s` s."""
    sim = Simulation(policy_dir, mjcf, cfg)
    rendered = video is not None or frames is not None
    if rendered and trace is None:
        trace = Trace()
    report = sim.run(trace)
    report["video"] = None
    if rendered:
        qpos = np.asarray(trace.qpos)
        stride = render.frame_stride(sim.dt)
        distance = 1.2 + 4.0 * sim.contract["robot_model"]["init_base_height"]
        report["video"] = render.render_video(sim.model, qpos[::stride], sim.binding.base_body, video,
                                              1.0 / (sim.dt * stride), distance, log=log, sheet=frames,
                                              sheet_every_s=frames_every_s)
    return report


def view(policy_dir: Path | str, mjcf: Path | str | None, cfg: Sim2SimConfig) -> None:
    """The interactive `mujoco.viewer`, in real time, episode after episode until it is closed."""
    if render.headless():
        raise ValueError("--viewer needs a display (DISPLAY / WAYLAND_DISPLAY is unset): use --video out.mp4")
    import mujoco.viewer

    sim = Simulation(policy_dir, mjcf, cfg)
    with mujoco.viewer.launch_passive(sim.model, sim.data) as viewer:
        clock = {"next": time.perf_counter()}

        def pace() -> bool:
            viewer.sync()
            clock["next"] += sim.dt
            time.sleep(max(clock["next"] - time.perf_counter(), 0.0))
            return viewer.is_running()

        index = 0
        while viewer.is_running():
            stats = sim.episode(index, on_step=pace)
            print(format_episode(index, stats))
            index += 1


# ----------------------------------------------------------------------------------- CLI


def heading_yaw_rate(heading: float, yaw: float, stiffness: float, lo: float, hi: float) -> float:
    """[rad/s] the yaw-rate command that steers a base facing `yaw` to `heading` [rad], as the
    training env's heading commands do (env/commands.steer): clip(stiffness * wrap(heading - yaw))."""
    return float(np.clip(stiffness * _wrap(heading - yaw), lo, hi))


def heading_gain(folder: Path, contract: dict) -> tuple[float, float, float]:
    """(stiffness [1/s], lo, hi [rad/s]) of the training's heading commands: the stiffness from the
    policy folder's config.json (CommandConfig's default 0.5 where it has none), the clip from the
    contract's yaw-rate range."""
    import json

    stiffness = 0.5
    path = folder / "config.json"
    if path.is_file():
        stiffness = float(json.loads(path.read_text()).get("env", {}).get("commands", {}).get("heading_stiffness", 0.5))
    lo, hi = contract["commands"]["ranges"]["ang_vel_yaw"]
    return stiffness, float(lo), float(hi)


def _yaw(rot: np.ndarray) -> float:
    """[rad] heading of a base rotation matrix (its x axis in the world's xy plane)."""
    return float(np.arctan2(rot[1, 0], rot[0, 0]))


def _wrap(angle: float) -> float:
    return float((angle + np.pi) % (2 * np.pi) - np.pi)


def _fmt(x: Any, f: str) -> str:
    return "n/a" if x is None else format(x, f)


def format_episode(i: int, e: dict) -> str:
    status = f"fell at {e['fall_time_s']:.2f} s" if e["fell"] else f"walked {e['time_s']:.1f} s"
    return (f"episode {i}: {status}; distance {_fmt(e['distance'], '.2f')} m (forward {_fmt(e['forward'], '.2f')}), "
            f"v_x {e['vx_mean']:.3f} m/s, v_x error {e['vx_error']:.3f} m/s, yaw rate {e['yaw_rate_mean']:+.3f} rad/s "
            f"(turned {e['turned']:+.2f} rad)")


def format_report(report: dict) -> str:
    s, b = report["summary"], report["binding"]
    sc = ", ".join(f"{k} {v:g}" if isinstance(v, float) else f"{k} {v}" for k, v in report["scene"].items())
    lines = [
        f"{report['robot']} / {report['method']} from {report['policy']} in plain MuJoCo ({report['model']}"
        f"{', its foot capsules split into sphere feet as in training' if report.get('sphere_feet') else ''})",
        f"scene: {sc}; command {report['command'][:2] if report.get('hold_heading') else report['command']}"
        f"{', the yaw rate holding the spawn heading' if report.get('hold_heading') else ''}; "
        f"{report['seconds']:g} s per episode; physics "
        f"{b['timestep'] * 1000:g} ms x {b['substeps']} per {report['control_dt'] * 1000:g} ms control step; "
        f"actuation {b['mode']} ({', '.join(sorted(set(b['actuators_found'].values())))} in the MJCF)",
    ]
    lines += [format_episode(i, e) for i, e in enumerate(report["episodes"])]
    lines.append(f"summary: {s['falls']}/{s['episodes']} fell; distance {_fmt(s['distance'], '.2f')} m, forward "
                 f"{_fmt(s['forward'], '.2f')} m, v_x error {_fmt(s['vx_error'], '.3f')} m/s (v_x "
                 f"{_fmt(s['vx_mean'], '.3f')}), turned {_fmt(s['turned'], '+.2f')} rad (yaw rate "
                 f"{_fmt(s['yaw_rate_mean'], '+.3f')} rad/s against "
                 f"{'the heading hold' if report.get('hold_heading') else format(report['command'][2], 'g')}), "
                 f"{report['timing']['realtime_factor']:.1f}x real time")
    stuck = saturated_joints(report)
    if stuck:
        lines.append("warning: the action is beyond its clip (" + f"{report['binding']['action_clip']:g}" + ") in "
                     + ", ".join(f"{n} {x:.0%}" for n, x in sorted(stuck.items(), key=lambda kv: -kv[1]))
                     + " of the control steps: those joints sit at one end of their range. Training's action std "
                     "probably ran off there (read policy/action_std/* of the run; ppo.max_action_std bounds it)")
    return "\n".join(lines)


def parse_args(argv: Sequence[str] | None = None) -> argparse.Namespace:
    p = argparse.ArgumentParser(prog="python -m swaqjax.sim2sim", description=__doc__.split("\n")[0])
    p.add_argument("--policy", required=True, help="policy folder (python -m swaqjax.export --out), e.g. policies/go1_swaq")
    p.add_argument("--model", help="MJCF of the robot (default: the policy's robot in assets/)")
    p.add_argument("--scene", default="flat", choices=SCENES)
    p.add_argument("--difficulty", type=float, default=DEFAULT_DIFFICULTY,
                   help=f"obstacle size in [0, 1] as the training curriculum (default {DEFAULT_DIFFICULTY})")
    p.add_argument("--command", type=float, nargs=3, default=(0.5, 0.0, 0.0), metavar=("VX", "VY", "WZ"),
                   help="velocity command: v_x, v_y [m/s], yaw rate [rad/s] (default 0.5 0 0)")
    p.add_argument("--seconds", type=float, default=10.0, help="episode length [s] (default 10)")
    p.add_argument("--episodes", type=int, help="episodes (default 1; 3 with --robustness)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--joint-noise", type=float, default=Sim2SimConfig.joint_noise,
                   help="U(+-x) rad on the spawn joint angles")
    p.add_argument("--actuation", default="auto", choices=R.ACTUATIONS,
                   help="auto: sim2sim's PD (position servos are replaced); servo: the MJCF's position servos")
    p.add_argument("--timestep", type=float, help="physics time step [s] (default: the MJCF's)")
    p.add_argument("--hold-heading", action="store_true",
                   help="steer the yaw-rate command back to the spawn heading each step, as training's heading "
                        "commands do, instead of the fixed WZ of --command")
    p.add_argument("--fall-height-over", choices=FALL_HEIGHT_OVER,
                   help="the fall test's base height over the lowest ground under the feet, or over the ground "
                        "under the base (default: what the policy trained with, its policy.json)")
    p.add_argument("--video", help="render episode 0 to this mp4 (PNG frames without a video writer)")
    p.add_argument("--frames", help="render episode 0 as one PNG: a frame every --frames-every s, "
                                    f"{render.SHEET_COLUMNS} a row (with or without --video)")
    p.add_argument("--frames-every", type=float, default=2.0, metavar="S",
                   help="seconds between the frames of --frames (default 2)")
    p.add_argument("--viewer", action="store_true", help="interactive mujoco.viewer (needs a display)")
    p.add_argument("--json", help="write the report to this JSON file")
    p.add_argument("--robustness", action="store_true",
                   help="run every perturbation of the MJCF on --scenes and write robustness.{json,md} to --out")
    p.add_argument("--scenes", default="flat,stairs", help="with --robustness: comma-separated scenes")
    p.add_argument("--out", help="with --robustness: output directory (default runs/<policy>_robustness)")
    return p.parse_args(argv)


def main(argv: Sequence[str] | None = None) -> int:
    args = parse_args(argv)
    log = lambda s: print(s, file=sys.stderr)  # noqa: E731
    try:
        cfg = Sim2SimConfig(scene=args.scene, difficulty=args.difficulty, command=tuple(args.command),
                            seconds=args.seconds, episodes=args.episodes or (3 if args.robustness else 1),
                            seed=args.seed, joint_noise=args.joint_noise, actuation=args.actuation,
                            timestep=args.timestep, hold_heading=args.hold_heading,
                            fall_height_over=args.fall_height_over).check()
        if args.robustness:
            from swaqjax.deploy import robustness

            out = Path(args.out) if args.out else Path("runs") / f"{Path(args.policy).name}_robustness"
            table = robustness.run(args.policy, args.model, [s.strip() for s in args.scenes.split(",") if s.strip()],
                                   cfg, out, log=log)
            print(robustness.markdown(table))
            print(f"\nwrote {out / robustness.JSON_FILE} and {out / robustness.MD_FILE}")
            return 0
        if args.viewer:
            view(args.policy, args.model, cfg)
            return 0
        if args.frames_every <= 0:
            raise ValueError(f"--frames-every {args.frames_every}: must be > 0 s")
        report = simulate(args.policy, args.model, cfg, video=args.video, log=log, frames=args.frames,
                          frames_every_s=args.frames_every)
    except (FileNotFoundError, ContractError, ValueError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    print(format_report(report))
    if args.json:
        path = Path(args.json)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(dumps(report) + "\n")
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
