"""Does a policy follow its yaw-rate command? The base's yaw rate against the command, per env.

    python experiments/yaw_tracking.py --policy policies/g1_swaq [--levels 0,1] [--episodes-per-tile 12]
        [--stochastic [--max-action-std X] [--noise-free waist ankle ...]] [--seconds 9] [--no-pushes]
        [--json out.json]

The policy walks the TRAINING command distribution with drawn yaw rates (env.commands.heading
false: one command per env for the first 10 s), randomisation and pushes on, on every terrain
type at the given levels. Per env: the mean of the base's body-frame yaw rate (qvel[5]) after
the first second, and its standard deviation (the oscillation about that mean). Reported: the
least-squares slope and correlation of the mean yaw rate on the command (1: it turns as told;
0: it ignores the command), the median oscillation, and the mean of the tracking reward's kernel
exp(-(command - yaw rate)^2 / tracking_sigma) on the instantaneous rate (what training rewards)
and on the rate averaged over one gait period. `--noise-free` names joints (substrings of their
names) whose actions are drawn without noise, to find which joints' noise swings the base.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
from numpy.lib.stride_tricks import sliding_window_view

from swaqjax.env import LocomotionEnv
from swaqjax.eval.pipeline import action_sample

sys.path.insert(0, str(Path(__file__).resolve().parent))
import curriculum_rates as CR  # noqa: E402


def noise_mask(joint_names: tuple[str, ...], noise_free: list[str]) -> np.ndarray:
    """[A] 0.0 for the joints whose name contains one of `noise_free`, else 1.0; ValueError for a
    name that matches no joint."""
    for part in noise_free:
        if not any(part in j for j in joint_names):
            raise ValueError(f"--noise-free {part}: no joint of {', '.join(joint_names)} contains it")
    return np.array([0.0 if any(p in j for p in noise_free) else 1.0 for j in joint_names], np.float32)


def yaw_rates(env: LocomotionEnv, actor, method, variables, keys, levels, cols, steps: int,
              sample: float | None, mask: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(command yaw rate [N] at the start, base yaw rate [steps, N] rad/s, alive to the end [N]).
    Actions: the mean (`sample` None), or mean + mask * min(std, sample) * N(0, 1)."""
    def draw(out, key):
        if sample is None:
            return out.mean[0]
        std = jnp.minimum(jnp.exp(out.log_std), sample) * mask
        return out.mean[0] + std * jax.random.normal(key, out.mean[0].shape)

    start, wz, alive = CR.walk(env, actor, method, variables, keys, levels, cols, steps, draw,
                               lambda state, nxt, alive: nxt.data.qvel[:, 5])
    return np.asarray(start.command[:, 2]), wz, alive


def summarize(command: np.ndarray, wz: np.ndarray, alive: np.ndarray, skip: int, period: int,
              sigma: float) -> dict[str, float]:
    """The slope, correlation and kernels of the module docstring, over the envs `alive` to the end."""
    c, w = command[alive], wz[skip:, alive]
    mean = w.mean(0)
    slope, intercept = np.linalg.lstsq(np.stack([c, np.ones_like(c)], 1), mean, rcond=None)[0]
    smooth = sliding_window_view(w, period, axis=0).mean(-1)
    return {"envs": int(alive.sum()), "slope": float(slope), "intercept": float(intercept),
            "correlation": float(np.corrcoef(c, mean)[0, 1]), "oscillation_std": float(np.median(w.std(0))),
            "kernel": float(np.exp(-np.square(c[None] - w) / sigma).mean()),
            "kernel_period_mean": float(np.exp(-np.square(c[None] - smooth) / sigma).mean())}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    CR.add_tracking_args(p)
    p.add_argument("--noise-free", nargs="*", default=[], metavar="JOINT", help="with --stochastic: joints "
                   "(substrings of their names, e.g. waist ankle) drawn without noise")
    p.add_argument("--no-pushes", action="store_true", help="zero the pushes' kicks and forces")
    args = p.parse_args(argv)

    t = CR.policy_tiles(args.policy, args.levels, args.episodes_per_tile, args.seed)
    env, robot = CR.tiles_env(t, heading=False, pushes=not args.no_pushes), t.robot
    sample = action_sample(args.stochastic, args.max_action_std)
    mask = noise_mask(robot.joint_names, args.noise_free)
    steps = int(round(args.seconds / env.dt))
    c, wz, alive = yaw_rates(env, t.actor, t.method, t.variables, t.keys, t.levels, t.cols, steps, sample, mask)
    period = max(int(round(robot.gait_period / env.dt)), 1)
    out = summarize(c, wz, alive, int(round(1.0 / env.dt)), period, t.cfg.env.rewards.tracking_sigma)
    out.update(policy=str(args.policy), levels=args.levels, episodes_per_tile=args.episodes_per_tile,
               actions="mean" if sample is None else f"sampled (std bound {sample:g})", seconds=args.seconds,
               noise_free=[j for j, m in zip(robot.joint_names, mask) if m == 0], pushes=not args.no_pushes)
    quiet = f", no noise on {', '.join(out['noise_free'])}" if out["noise_free"] else ""
    print(f"{out['actions']} actions{quiet}, {out['envs']} envs: mean yaw rate = {out['slope']:.3f} x command "
          f"{out['intercept']:+.3f} rad/s (correlation {out['correlation']:.3f}); oscillation std "
          f"{out['oscillation_std']:.2f} rad/s; tracking kernel {out['kernel']:.3f} on the instantaneous rate, "
          f"{out['kernel_period_mean']:.3f} on its mean over one gait period")
    CR.write_json(args.json, out)
    return 0 if math.isfinite(out["slope"]) else 1


if __name__ == "__main__":
    raise SystemExit(main())
