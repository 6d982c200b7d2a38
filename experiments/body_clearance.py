"""Where a policy's legs and trunk pass through the ground, in native MuJoCo (sim2sim's loop):

    python experiments/body_clearance.py --policy policies/go1_swaq [--scene stairs]
        [--difficulty 0.4] [--seconds 10] [--episodes 3] [--model MJCF] [--json out.json]

Training and sim2sim let only the feet collide (docs/DESIGN.md, "The env"): a thigh, a calf or
the trunk passes through a riser or a tread as if it were not there. This measures how much the
policy uses that. At every control step it takes the signed distance (`mujoco.mj_geomDistance`)
from each of the robot's visual geoms other than the feet (the URDF's boxes and cylinders of
the trunk, hips, thighs and calves; group 2; not the feet's own pictures) to each ground geom of the scene, and reports per
body the share of control steps at which one of its geoms is inside the ground (distance < 0)
and the deepest penetration [m], and the share of steps with one deeper than `--deeper-than`
(2.5 cm: past the ~2 cm a foot, and so a calf's tip, sinks into the soft contact). A policy that climbs by dragging its calves through the risers
shows it here; on a real robot, or with those geoms colliding, it would stub them.

One more row, `feet (collision geoms)`, is the feet's own collision geoms: how deep a foot sinks
into the ground. MuJoCo's soft contact lets a foot that lands at speed sink about its speed times
the contact's time constant (20 ms by default) before it stops; `--model` runs another MJCF of the
robot, e.g. the robustness table's `models/stiff_contacts.xml` (10 ms).
"""

from __future__ import annotations

import argparse
import json
from collections import defaultdict

import numpy as np

DEFAULT_MAX_DISTANCE = 0.05  # [m] mj_geomDistance's search radius: beyond it a pair counts as clear
# [m] the feet sink about their radius into the soft contact, and a calf's geom reaches down to the foot
# centre, so a calf tip is inside the ground by up to ~2 cm on flat ground; deeper is the leg itself
DEFAULT_DEEPER_THAN = 0.025


def _is_foot_visual(model, g: int, foot_geoms: set[int]) -> bool:
    """A visual geom drawn where a foot geom is (same body, place and size: the foot's own picture)."""
    return any(int(model.geom_bodyid[f]) == int(model.geom_bodyid[g])
               and np.allclose(model.geom_pos[f], model.geom_pos[g]) and np.allclose(model.geom_size[f], model.geom_size[g])
               for f in foot_geoms)


def body_geoms(model, foot_geoms: set[int]) -> dict[str, list[int]]:
    """{body name: its visual geom ids} for every robot body with a visual geom (group 2), the
    feet and their pictures left out; the ground (world body) is left out too."""
    import mujoco

    out: dict[str, list[int]] = defaultdict(list)
    for g in range(model.ngeom):
        body = int(model.geom_bodyid[g])
        if body == 0 or g in foot_geoms or int(model.geom_group[g]) != 2 or _is_foot_visual(model, g, foot_geoms):
            continue
        out[mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, body)].append(g)
    return dict(out)


FEET_ROW = "feet (collision geoms)"


def clearance_groups(model, foot_geoms: set[int]) -> dict[str, list[int]]:
    """The rows of the report: `body_geoms`, and the feet's collision geoms as one more row."""
    return {**body_geoms(model, foot_geoms), FEET_ROW: sorted(foot_geoms)}


def ground_geoms(model) -> list[int]:
    """The scene's geoms: those of the world body."""
    return [g for g in range(model.ngeom) if int(model.geom_bodyid[g]) == 0]


def measure(policy: str, scene: str, difficulty: float, seconds: float, episodes: int,
            deeper_than: float = DEFAULT_DEEPER_THAN, model: str | None = None) -> dict:
    import mujoco

    from swaqjax.robots import get_robot
    from swaqjax.sim2sim import Sim2SimConfig, Simulation

    sim = Simulation(policy, model, Sim2SimConfig(scene=scene, difficulty=difficulty, seconds=seconds,
                                                 episodes=episodes))
    m, d = sim.model, sim.data
    robot = get_robot(sim.contract["robot"])
    feet = {mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, n) for group in robot.feet_geoms for n in group}
    bodies, ground = clearance_groups(m, feet), ground_geoms(m)
    inside = {b: 0 for b in bodies}
    through = {b: 0 for b in bodies}
    deepest = {b: 0.0 for b in bodies}
    steps = 0

    def on_step():
        nonlocal steps
        steps += 1
        for body, geoms in bodies.items():
            dist = min(mujoco.mj_geomDistance(m, d, g, w, DEFAULT_MAX_DISTANCE, None) for g in geoms for w in ground)
            if dist < 0:
                inside[body] += 1
                through[body] += dist < -deeper_than
                deepest[body] = max(deepest[body], -dist)

    episodes_out = [sim.episode(i, on_step=on_step) for i in range(episodes)]
    return {
        "policy": policy, "model": str(sim.mjcf),
        "scene": sim.scene.params(), "seconds": seconds, "episodes": episodes,
        "control_steps": steps, "falls": sum(bool(e["fell"]) for e in episodes_out),
        "forward": float(np.mean([e["forward"] for e in episodes_out if e["forward"] is not None])),
        "deeper_than_m": deeper_than,
        "bodies": {b: {"inside_share": inside[b] / max(steps, 1), "through_share": through[b] / max(steps, 1),
                       "deepest_m": deepest[b]} for b in bodies},
    }


def format_report(r: dict) -> str:
    lines = [f"{r['policy']} on {r['scene']}: {r['episodes']} x {r['seconds']} s, {r['control_steps']} control "
             f"steps, {r['falls']} falls, forward {r['forward']:.2f} m",
             f"{'body':<16} {'inside the ground':>18} {'deeper than ' + format(100 * r['deeper_than_m'], 'g') + ' cm':>18} "
             f"{'deepest [cm]':>13}"]
    for body, v in sorted(r["bodies"].items(), key=lambda kv: -kv[1]["inside_share"]):
        lines.append(f"{body:<16} {100 * v['inside_share']:>17.1f}% {100 * v['through_share']:>17.1f}% "
                     f"{100 * v['deepest_m']:>13.1f}")
    return "\n".join(lines)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--policy", required=True, help="policy folder, e.g. policies/go1_swaq")
    p.add_argument("--scene", default="stairs", choices=("flat", "stairs", "slope", "rough"))
    p.add_argument("--difficulty", type=float, default=0.4, help="the scene at curriculum level d x 9 (default 0.4)")
    p.add_argument("--seconds", type=float, default=10.0)
    p.add_argument("--episodes", type=int, default=3)
    p.add_argument("--deeper-than", type=float, default=DEFAULT_DEEPER_THAN,
                   help="[m] a second share: steps with a geom deeper than this inside (default 0.025: past the foot's sink)")
    p.add_argument("--model", help="another MJCF of the robot (default: the policy's own)")
    p.add_argument("--json", help="write the report here")
    args = p.parse_args(argv)
    report = measure(args.policy, args.scene, args.difficulty, args.seconds, args.episodes, args.deeper_than, args.model)
    print(format_report(report))
    if args.json:
        with open(args.json, "w") as f:
            json.dump(report, f, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
