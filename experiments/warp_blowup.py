"""One env of warp_parity.py's rollout, traced step by step: where a blow-up starts.

    python experiments/warp_parity.py --robot g1 --num-envs 92 --steps 200     # names the env and step
    python experiments/warp_blowup.py --robot g1 --num-envs 92 --env 37 --steps 140 [--impls warp jax]
        [--set env.physics.solver_iterations=10 ...]

The rollout is warp_parity's (same spawns, domains and open-loop actions for the same N and seed),
so the env that blew up there blows up here. Printed per impl, for the 15 control steps before
`--steps`: the largest |qvel| of the env (rad/s or m/s), its weighted joint-acceleration penalty,
whether it terminated, the base height (world z, m); then the first blown-up step (by
warp_parity's criterion, `blown`) with the velocities that led into it.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import jax
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import warp_parity as W  # noqa: E402

from swaqjax.env.backend import configure_warp, warp_status  # noqa: E402


def trace(args: argparse.Namespace, impl: str) -> dict[str, np.ndarray]:
    """{qvel [T, nv], pre_qvel [T, nv], z [T], terminated [T], reward/* [T]} of env `args.env`."""
    env = W.make_env(args, impl)
    levels, cols = W.tiles(env, args.num_envs)
    state, actions = W.start(env, args)
    vstep, e = jax.vmap(env.step), args.env

    def one(s, a):
        nxt = vstep(s, a)
        rewards = {k: v[e] for k, v in nxt.metrics.items() if k.startswith("reward/")}
        return nxt, {"qvel": nxt.data.qvel[e], "pre_qvel": s.data.qvel[e], "z": nxt.data.qpos[e, 2],
                     "terminated": nxt.terminated[e], **rewards}

    _, rec = jax.jit(lambda s, a: jax.lax.scan(one, s, a))(state, actions)
    print(f"[blowup] {impl}: env {e} on level {levels[e]}, column {cols[e]}", flush=True)
    return {k: np.asarray(v) for k, v in rec.items()}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    W.add_rollout_args(p, steps=200)
    p.add_argument("--env", type=int, required=True)
    p.add_argument("--impls", nargs="+", default=["warp", "jax"], choices=["warp", "jax"])
    args = p.parse_args(argv)
    if "warp" in args.impls:
        ok, why = warp_status()
        if not ok:
            print(f"error: {why}", file=sys.stderr)
            return 2
        configure_warp()
    for impl in args.impls:
        r = trace(args, impl)
        for t in range(max(0, args.steps - 15), args.steps):
            print(f"{impl:5} step {t:4}  max|qvel| {np.abs(r['qvel'][t]).max():9.3g}  joint_acc {r['reward/joint_acc'][t]:10.3g}"
                  f"  terminated {int(r['terminated'][t])}  z {r['z'][t]:6.3f}")
        bad = np.nonzero(W.blown(np.stack([v[:, None] for k, v in r.items() if k.startswith("reward/")]))[:, 0])[0]
        if bad.size:
            t = int(bad[0])
            print(f"{impl}: first blown-up step {t}; qvel entering it: {np.round(r['pre_qvel'][t].astype(float), 1).tolist()}")
        else:
            print(f"{impl}: no blown-up step in {args.steps}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
