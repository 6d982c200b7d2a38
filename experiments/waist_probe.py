"""What a G1 policy's waist does for its heading: plain-MuJoCo episodes with its waist action scaled.

    python experiments/waist_probe.py --policy results/g1/g1_swaq_f0 [--scales 1 0] [--scene flat]
        [--command 0.5 0 0] [--seconds 20] [--episodes 3] [--json out.json]

Runs `swaqjax.sim2sim` episodes of a policy folder with the network's `waist_yaw_joint` action
multiplied by each scale (1: the policy as it is; 0: the waist held at its default angle: a
probe out of the policy's training distribution, not a fix) and reports per scale the mean of
the episodes' distance, forward progress, v_x, mean yaw rate, the base's yaw-rate standard
deviation about its mean (the gait's yaw oscillation) and the heading turned [rad].
"""

from __future__ import annotations

import argparse
import dataclasses
import json
from pathlib import Path

import numpy as np

from swaqjax.deploy.mujoco_obs import base_velocity
from swaqjax.deploy.scenes import SCENES
from swaqjax.sim2sim import Sim2SimConfig, Simulation

WAIST = "waist_yaw_joint"
KEYS = ("distance", "forward", "vx_mean", "yaw_rate_mean", "yaw_rate_std", "turned")


def probe(policy: Path, scale: float, cfg: Sim2SimConfig) -> dict:
    """Mean episode statistics (`KEYS`, falls) with the waist action times `scale`."""
    sim = Simulation(policy, None, cfg)
    names = list(sim.binding.joint_names)
    if WAIST not in names:
        raise SystemExit(f"{policy}: no {WAIST} among the policy's joints ({', '.join(names)})")
    waist, step = names.index(WAIST), sim.policy.step

    def scaled(obs):
        action = np.array(step(obs), dtype=np.float32)
        action[waist] *= scale
        return action

    sim.policy.step = scaled
    episodes = []
    for i in range(cfg.episodes):
        rates = []

        def record():
            rates.append(base_velocity(sim.model, sim.data, sim.binding.base_body)[0][2])

        e = sim.episode(i, on_step=record)
        e["yaw_rate_std"] = float(np.std(rates))
        episodes.append(e)
    out = {k: float(np.mean([e[k] for e in episodes if e[k] is not None])) for k in KEYS}
    out.update(scale=scale, falls=sum(e["fell"] for e in episodes), episodes=len(episodes))
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--policy", type=Path, required=True, help="a G1 policy folder")
    p.add_argument("--scales", type=float, nargs="+", default=[1.0, 0.0])
    p.add_argument("--scene", default="flat", choices=SCENES)
    p.add_argument("--command", type=float, nargs=3, default=(0.5, 0.0, 0.0), metavar=("VX", "VY", "WZ"))
    p.add_argument("--seconds", type=float, default=20.0)
    p.add_argument("--episodes", type=int, default=3)
    p.add_argument("--json", type=Path)
    args = p.parse_args(argv)
    cfg = dataclasses.replace(Sim2SimConfig(), scene=args.scene, command=tuple(args.command),
                              seconds=args.seconds, episodes=args.episodes)
    rows = []
    for s in args.scales:
        r = probe(args.policy, s, cfg)
        rows.append(r)
        print(f"waist x{s:g}: falls {r['falls']}/{r['episodes']}; " + ", ".join(f"{k} {r[k]:+.3f}" for k in KEYS),
              flush=True)
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps({"policy": str(args.policy), "config": dataclasses.asdict(cfg),
                                         "rows": rows}, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
