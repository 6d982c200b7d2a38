"""One env of warp_parity.py's rollout, traced step by step: where a blow-up starts.

    python experiments/warp_parity.py --robot g1 --num-envs 92 --steps 200     # names the env and step
    python experiments/warp_blowup.py --robot g1 --num-envs 92 --env 37 --steps 140 [--impls warp jax]
        [--set env.physics.solver_iterations=10 ...]

The rollout is warp_parity's (same spawns, domains and open-loop actions for the same N and seed),
so the env that blew up there blows up here. Printed per impl, for the 15 control steps before
`--steps`: the largest |qvel| of the env (rad/s or m/s), its weighted joint-acceleration penalty,
whether it terminated, the base height (world z, m); then the first blown-up step (penalty
magnitude > warp_parity.BLOWUP) with the velocities that led into it.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import warp_parity as W  # noqa: E402

from swaqjax.env.backend import configure_warp, warp_status  # noqa: E402


def trace(args: argparse.Namespace, impl: str) -> dict[str, np.ndarray]:
    """{qvel [T, nv], pre_qvel [T, nv], joint_acc [T], terminated [T], z [T]} of env `args.env`."""
    env = W.make_env(args, impl)
    levels, cols = W.tiles(env, args.num_envs)
    k_reset, k_act = jax.random.split(jax.random.key(args.seed))
    state = jax.jit(jax.vmap(env.reset_on))(jax.random.split(k_reset, args.num_envs), jnp.asarray(levels),
                                            jnp.asarray(cols))
    actions = args.action_std * jax.random.normal(k_act, (args.steps, args.num_envs, env.action_size))
    vstep, e = jax.vmap(env.step), args.env

    def one(s, a):
        nxt = vstep(s, a)
        return nxt, {"qvel": nxt.data.qvel[e], "pre_qvel": s.data.qvel[e], "z": nxt.data.qpos[e, 2],
                     "joint_acc": nxt.metrics["reward/joint_acc"][e], "terminated": nxt.terminated[e]}

    _, rec = jax.jit(lambda s, a: jax.lax.scan(one, s, a))(state, actions)
    print(f"[blowup] {impl}: env {e} on level {levels[e]}, column {cols[e]}", flush=True)
    return {k: np.asarray(v) for k, v in rec.items()}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--robot", default="g1")
    p.add_argument("--preset", default="paper")
    p.add_argument("--num-envs", type=int, default=512)
    p.add_argument("--env", type=int, required=True)
    p.add_argument("--steps", type=int, default=200)
    p.add_argument("--action-std", type=float, default=0.5)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--impls", nargs="+", default=["warp", "jax"], choices=["warp", "jax"])
    p.add_argument("--set", nargs="*", default=[], metavar="PATH=VALUE", help="config overrides (every impl)")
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
            print(f"{impl:5} step {t:4}  max|qvel| {np.abs(r['qvel'][t]).max():9.3g}  joint_acc {r['joint_acc'][t]:10.3g}"
                  f"  terminated {int(r['terminated'][t])}  z {r['z'][t]:6.3f}")
        blown = np.nonzero(np.abs(r["joint_acc"]) > W.BLOWUP)[0]
        if blown.size:
            t = int(blown[0])
            print(f"{impl}: first blown-up step {t}; qvel entering it: {np.round(r['pre_qvel'][t].astype(float), 1).tolist()}")
        else:
            print(f"{impl}: no blown-up step in {args.steps}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
