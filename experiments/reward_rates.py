"""Per-term reward rates of a fresh robot under open-loop Gaussian actions: what a policy meets first.

    python experiments/reward_rates.py --robot g1 --action-std 0 1
    python experiments/reward_rates.py --robot g1 --action-std 0 1 --set env.rewards.feet_distance_sigma=0.2

`--num-envs` robots are reset on the preset's curriculum (levels 0-4) and stepped `--steps` control
steps with actions N(0, std^2) per joint (std 0: the default pose held by the PD law, plus the
spawn noise), auto-resets included. Prints, per std: the share of non-terminal steps whose
reward is exactly 0 (clipped, under `env.rewards.only_positive_total`), falls per step, the mean
episode length of the episodes that ended, every term's mean weighted rate per second of
simulated time, largest penalty first, and for each `--sigmas` value the spread of the factor
exp(r_neg / sigma) that `env.rewards.negative_sigma = sigma` puts on the positive terms (near 0
on most steps: that form carries as little signal as the clip). A CPU takes about a minute per std for the G1.
docs/DESIGN.md ("The reward terms") and docs/RESULTS.md (seventh session) quote its numbers.
"""

from __future__ import annotations

import argparse
import time

import jax
import numpy as np

from swaqjax import config as C
from swaqjax.env import LocomotionEnv
from swaqjax.robots import get_robot


def rates(env: LocomotionEnv, std: float, num_envs: int, steps: int, seed: int = 0) -> dict:
    """Open-loop rollout statistics (see the module docstring) for one action std."""
    reset, step = jax.jit(jax.vmap(env.reset)), jax.jit(jax.vmap(env.step))
    state = reset(jax.random.split(jax.random.key(seed), num_envs))
    key = jax.random.key(seed + 1)
    rewards, terminated, metrics = [], [], []
    for _ in range(steps):
        key, k = jax.random.split(key)
        state = step(state, std * jax.random.normal(k, (num_envs, env.action_size)))
        r, t, m = jax.device_get((state.reward, state.terminated, state.metrics))
        rewards.append(r)
        terminated.append(t)
        metrics.append(m)
    rew, term = np.stack(rewards), np.stack(terminated)
    met = {k: np.stack([m[k] for m in metrics]) for k in metrics[0]}
    alive = ~term
    weights = env.cfg.rewards.weights()
    sign = {k[len("reward/"):]: np.sign(weights[k[len("reward/"):]]) for k in met if k.startswith("reward/")}
    r_neg = sum(v for k, v in met.items() if k.startswith("reward/") and k != "reward/terminated"
                and sign[k[len("reward/"):]] < 0)
    return {
        "r_neg": r_neg[alive],  # [alive env-steps] the step's summed penalties (w * term * dt, <= 0)
        "clipped": float(np.sum((rew == 0) & alive) / max(np.sum(alive), 1)),
        "falls_per_step": float(term.mean()),
        "episode_length": float(met["episode/length"].sum() / max(met["episode/done"].sum(), 1)),
        "per_second": {k[len("reward/"):]: float(v.mean() / env.dt) for k, v in met.items() if k.startswith("reward/")},
    }


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--robot", default="g1")
    p.add_argument("--action-std", type=float, nargs="+", default=[0.0, 1.0])
    p.add_argument("--num-envs", type=int, default=128)
    p.add_argument("--steps", type=int, default=150)
    p.add_argument("--sigmas", type=float, nargs="*", default=[0.02, 0.05, 0.1, 0.2, 0.5],
                   help="env.rewards.negative_sigma values: the spread of the factor exp(r_neg / sigma) that "
                        "multiplies the positive terms under that total form (r_neg: a step's summed penalties)")
    p.add_argument("--set", nargs="*", default=[], metavar="FIELD=VALUE", help="env.* overrides of the preset")
    a = p.parse_args()
    cfg = C.apply_overrides(C.preset(a.robot), a.set)
    env = LocomotionEnv(get_robot(a.robot), cfg.env)
    for std in a.action_std:
        t0 = time.perf_counter()
        r = rates(env, std, a.num_envs, a.steps)
        ranked = sorted(r["per_second"].items(), key=lambda kv: kv[1])
        rest = sum(v for k, v in r["per_second"].items() if k != "terminated")
        print(f"{a.robot}, action std {std} {' '.join(a.set)} ({time.perf_counter() - t0:.0f} s)")
        print(f"  clipped {r['clipped']:.3f}, falls per step {r['falls_per_step']:.4f}, "
              f"episode length {r['episode_length']:.0f} steps")
        print("  per second: " + ", ".join(f"{k} {v:+.2f}" for k, v in ranked))
        print(f"  sum of the non-termination terms {rest:+.2f} /s")
        for sigma in a.sigmas:
            f = np.exp(r["r_neg"] / sigma)
            q10, q50, q90 = np.quantile(f, [0.1, 0.5, 0.9])
            print(f"  negative_sigma {sigma}: exp(r_neg / sigma) median {q50:.3f} (10-90 % {q10:.3f}-{q90:.3f}), "
                  f"< 0.01 on {np.mean(f < 0.01):.0%} of the steps")


if __name__ == "__main__":
    main()
