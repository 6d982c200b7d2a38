"""Does a policy walk as fast as it is told? The base's forward speed against its v_x command, per env.

    python experiments/vx_tracking.py --policy policies/g1_swaq [--levels 0,1] [--episodes-per-tile 12]
        [--stochastic [--max-action-std X]] [--seconds 9] [--terms] [--json out.json]

The policy walks the TRAINING command distribution (v_x drawn from env.commands.lin_vel_x, zero
below zero_below; the yaw rate steered to a drawn heading, as training does), randomisation and
pushes on, on every terrain type at the given levels, one command per env (`--seconds` below the
commands' resample time). Per env: the mean of the base's body-frame forward speed after the
first second. Reported, over the envs alive to the end: the least-squares slope and intercept of
that mean on the command (1 and 0: it walks as told), their correlation, and per command bin
(`BINS`, m/s) the envs, the mean command, the mean speed and its ratio to the command; the
envs with no planar command (v_x = v_y = 0: told to stand) give their mean speed; envs told to
walk backward are counted, not fitted. `--terms` adds, per bin, every reward
term's weighted rate per second of simulated time over the same steps (what the policy is paid
and charged at that speed: the train metrics' `reward/<term>`). The sim2sim counterpart on flat
ground is `python -m swaqjax.sim2sim --scene flat --command VX 0 0 --hold-heading`.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import jax
import numpy as np

from swaqjax.env.observations import base_state
from swaqjax.eval.pipeline import action_sample
from swaqjax.eval.rollout import _action

sys.path.insert(0, str(Path(__file__).resolve().parent))
import curriculum_rates as CR  # noqa: E402

BINS = (0.2, 0.4, 0.6, 0.8, 1.0)  # m/s: the edges of the command bins (the last bin includes its upper edge)


def forward_speeds(env, actor, method, variables, keys, levels, cols, steps: int,
                   sample: float | None) -> tuple[np.ndarray, dict[str, np.ndarray], np.ndarray]:
    """(command (v_x, v_y) [N, 2] m/s at the start, {"vx": base body-frame v_x [steps, N] m/s, "reward/<term>":
    its weighted reward per step [steps, N]}, alive to the end [N]). Actions: the mean (`sample`
    None), or mean + min(std, sample) * N(0, 1) (eval's `_action`)."""
    def record(state, nxt, alive):
        terms = {k: v for k, v in nxt.metrics.items() if k.startswith("reward/")}
        return {"vx": jax.vmap(base_state)(nxt.data.qpos, nxt.data.qvel).lin_vel[:, 0], **terms}

    start, records, alive = CR.walk(env, actor, method, variables, keys, levels, cols, steps,
                                    lambda out, key: _action(out, key, sample), record)
    return np.asarray(start.command[:, :2]), records, alive


def _bin_masks(c: np.ndarray, bins: tuple[float, ...]) -> list[tuple[float, float, np.ndarray]]:
    """(from, to, mask of `c` in [from, to); the last bin includes its upper edge) per bin."""
    last = len(bins) - 2
    return [(lo, hi, (c >= lo) & ((c < hi) | ((k == last) & (c <= hi))))
            for k, (lo, hi) in enumerate(zip(bins[:-1], bins[1:]))]


def term_rates(command: np.ndarray, terms: dict[str, np.ndarray], alive: np.ndarray, skip: int, dt: float,
               bins: tuple[float, ...] = BINS) -> list[dict]:
    """Per command bin with envs: {"from", "to", "rates": {term: mean weighted reward per second}}
    over the alive envs' steps after the first `skip` (`terms`: name -> [steps, N] per step)."""
    c = command[alive]
    out = []
    for lo, hi, inside in _bin_masks(c, bins):
        if inside.any():
            rates = {k.removeprefix("reward/"): float(v[skip:, alive][:, inside].mean() / dt) for k, v in terms.items()}
            out.append({"from": lo, "to": hi, "rates": rates})
    return out


def summarize(command: np.ndarray, vx: np.ndarray, alive: np.ndarray, skip: int,
              bins: tuple[float, ...] = BINS, standing: np.ndarray | None = None) -> dict:
    """The slope, correlation and bins of the module docstring; `command` the v_x commands [N],
    `vx` [steps, N], the first `skip` steps left out; the fit over the alive envs with a forward
    command (> 0). `standing` [N]: the envs told to stand (default: v_x command 0; with a v_y
    command the caller says which); envs told to walk backward are counted, not fitted."""
    c, v = command[alive], vx[skip:, alive].mean(0)
    still = (command == 0 if standing is None else standing)[alive]
    walking = c > 0
    out: dict = {"envs": int(alive.sum()), "walking_envs": int(walking.sum()), "backward_envs": int((c < 0).sum())}
    if walking.sum() >= 2:
        slope, intercept = np.linalg.lstsq(np.stack([c[walking], np.ones(walking.sum())], 1), v[walking],
                                           rcond=None)[0]
        out.update(slope=float(slope), intercept=float(intercept),
                   correlation=float(np.corrcoef(c[walking], v[walking])[0, 1]))
    else:
        out.update(slope=math.nan, intercept=math.nan, correlation=math.nan)
    out["bins"] = []
    for lo, hi, inside in _bin_masks(c, bins):
        if inside.any():
            out["bins"].append({"from": lo, "to": hi, "envs": int(inside.sum()), "command": float(c[inside].mean()),
                                "speed": float(v[inside].mean()), "ratio": float(v[inside].mean() / c[inside].mean())})
    out["standing"] = {"envs": int(still.sum()), "speed": float(v[still].mean()) if still.any() else None}
    return out


def format_summary(out: dict) -> str:
    """The lines the script prints."""
    back = f", {out['backward_envs']} backward, not fitted" if out["backward_envs"] else ""
    lines = [f"{out['actions']} actions, {out['envs']} envs ({out['walking_envs']} forward{back}): mean forward speed = "
             f"{out['slope']:.3f} x command {out['intercept']:+.3f} m/s (correlation {out['correlation']:.3f})"]
    lines += [f"  command {b['from']:.1f}-{b['to']:.1f} m/s: {b['envs']:4d} envs, commanded {b['command']:.3f}, "
              f"walked {b['speed']:.3f} m/s ({b['ratio']:.2f} of it)" for b in out["bins"]]
    s = out["standing"]
    if s["envs"]:
        lines.append(f"  standing (command 0): {s['envs']:4d} envs, v_x {s['speed']:+.3f} m/s")
    for b in out.get("term_rates", []):
        terms = sorted(b["rates"].items(), key=lambda kv: -abs(kv[1]))
        lines.append(f"  reward terms at {b['from']:.1f}-{b['to']:.1f} m/s [/s]: "
                     + ", ".join(f"{k} {v:+.3f}" for k, v in terms))
    return "\n".join(lines)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    CR.add_tracking_args(p)
    p.add_argument("--terms", action="store_true", help="every reward term's rate per command bin too")
    args = p.parse_args(argv)

    t = CR.policy_tiles(args.policy, args.levels, args.episodes_per_tile, args.seed)
    if args.seconds >= t.cfg.env.commands.resample_s:
        p.error(f"--seconds {args.seconds:g}: must be below the commands' resample time "
                f"({t.cfg.env.commands.resample_s:g} s) so that each env keeps one command")
    env = CR.tiles_env(t, heading=True)
    sample = action_sample(args.stochastic, args.max_action_std)
    steps = int(round(args.seconds / env.dt))
    c, records, alive = forward_speeds(env, t.actor, t.method, t.variables, t.keys, t.levels, t.cols, steps, sample)
    skip = int(round(1.0 / env.dt))
    out = summarize(c[:, 0], records.pop("vx"), alive, skip, standing=(c == 0).all(1))
    if args.terms:
        out["term_rates"] = term_rates(c[:, 0], records, alive, skip, env.dt)
    out.update(policy=str(args.policy), levels=args.levels, episodes_per_tile=args.episodes_per_tile,
               actions="mean" if sample is None else f"sampled (std bound {sample:g})", seconds=args.seconds)
    print(format_summary(out))
    CR.write_json(args.json, out)
    return 0 if math.isfinite(out["slope"]) else 1


if __name__ == "__main__":
    raise SystemExit(main())
