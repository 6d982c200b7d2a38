"""How high a policy lifts its feet, in native MuJoCo (sim2sim's loop, flat ground by default):

    python experiments/swing_clearance.py --policy policies/g1_swaq [--policy results/g1/g1_swaq_f0]
        [--scene flat] [--seconds 10] [--episodes 3]

For each foot site (the sole centre, `robot.feet_sites`) it records the height above the ground
under it at every control step, splits the steps into swings (site higher than `--contact` m,
default 1 cm), and prints the number of swings per foot and second, the median and the 10th /
90th percentiles of the swing apex (its highest point) and of the swing length. A riser higher
than the apex stops a blind foot that swings straight forward."""

from __future__ import annotations

import argparse

import numpy as np


def swings(height: np.ndarray, contact: float) -> list[tuple[int, int]]:
    """(start, stop) index pairs of the runs of `height` [T] above `contact` that begin and end
    inside the record (a swing cut by its start or end is left out)."""
    up = height > contact
    edges = np.flatnonzero(np.diff(up.astype(np.int8)))
    runs = []
    for a, b in zip(edges[:-1], edges[1:]):
        if up[a + 1]:
            runs.append((int(a + 1), int(b + 1)))
    return runs


def measure(policy: str, scene: str, seconds: float, episodes: int, contact: float) -> dict:
    import mujoco

    from swaqjax.robots import get_robot
    from swaqjax.sim2sim import Sim2SimConfig, Simulation

    sim = Simulation(policy, None, Sim2SimConfig(scene=scene, seconds=seconds, episodes=episodes))
    sites = [mujoco.mj_name2id(sim.model, mujoco.mjtObj.mjOBJ_SITE, s)
             for s in get_robot(sim.contract["robot"]).feet_sites]
    apex, length, count, t_total = [], [], 0, 0.0
    for ep in range(episodes):
        heights: list[list[float]] = []

        def record():
            xyz = sim.data.site_xpos[sites]
            heights.append([float(p[2] - sim.scene.ground(p[:2])) for p in xyz])

        e = sim.episode(ep, on_step=record)
        t_total += e["time_s"]
        h = np.asarray(heights)
        for f in range(h.shape[1]):
            for a, b in swings(h[:, f], contact):
                apex.append(h[a:b, f].max())
                length.append((b - a) * sim.dt)
                count += 1
    apex, length = np.asarray(apex), np.asarray(length)
    pct = lambda x: [float(np.percentile(x, q)) for q in (10, 50, 90)] if x.size else [None] * 3  # noqa: E731
    return {"policy": policy, "scene": scene, "swings": count, "swings_per_foot_s": count / max(t_total * len(sites), 1e-9),
            "apex_m_p10_p50_p90": pct(apex), "swing_s_p10_p50_p90": pct(length)}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--policy", action="append", required=True, help="policy folder (repeat to compare)")
    p.add_argument("--scene", default="flat")
    p.add_argument("--seconds", type=float, default=10.0)
    p.add_argument("--episodes", type=int, default=3)
    p.add_argument("--contact", type=float, default=0.01, help="site height [m] above which a foot swings")
    args = p.parse_args()
    for policy in args.policy:
        r = measure(policy, args.scene, args.seconds, args.episodes, args.contact)
        a, s = r["apex_m_p10_p50_p90"], r["swing_s_p10_p50_p90"]
        print(f"{policy} ({r['scene']}): {r['swings']} swings, {r['swings_per_foot_s']:.2f} per foot and second; "
              f"apex p10/p50/p90 {a[0] * 100:.1f} / {a[1] * 100:.1f} / {a[2] * 100:.1f} cm; "
              f"swing {s[0]:.2f} / {s[1]:.2f} / {s[2]:.2f} s")


if __name__ == "__main__":
    main()
