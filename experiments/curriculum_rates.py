"""What the curriculum decides for a trained policy's episodes, under drawn yaw rates and under headings.

    python experiments/curriculum_rates.py --policy policies/g1_swaq [--levels 1,3,5] [--episodes-per-tile 8]
        [--stochastic] [--json out.json]

The policy (a policy folder: python -m swaqjax.export) walks one 20 s training episode per env
on each terrain type and level, under the TRAINING command distribution (not eval's fixed
forward command), domain randomisation and pushes on, once with env.commands.heading false and
once true; its actions are the mean, or with --stochastic drawn as in training (mean + std *
N(0, 1)). Each episode's curriculum decision is the env's own: the level it respawns on after
its first episode ends, against the level it started on (up, down or stay). Per type and level:
P(up), P(down); per type the stationary mean level of its rates over the evaluated levels
(`terrain.equilibrium_mean_level`, as if the rates held on every level: a rough gauge; the
perfect tracker's ceiling is experiments/curriculum_ceiling.py's). Levels must be >= 1 and below
the top (a demotion from 0 and a promotion from the top are not visible as a level change).

Per type the same rates are also split by the direction of each episode's first planar command
(in the base's heading frame; it holds for the first `resample_s` of the 20 s): forward (within
45 degrees of +x), backward, sideways, or standing (zeroed under `zero_below`). `--lin-vel-x LO
HI` / `--lin-vel-y LO HI` replace the policy's command ranges, e.g. Isaac Lab's G1 rough task's
forward-only commands: --lin-vel-x 0 1 --lin-vel-y 0 0.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import time
from pathlib import Path
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from swaqjax.deploy.jax_policy import actor_module, load_policy_folder
from swaqjax.env import LocomotionEnv
from swaqjax.eval.rollout import _action, episode_keys
from swaqjax.eval.tiles import env_layout, resolve_levels, type_columns
from swaqjax.methods import actor_obs
from swaqjax.robots import get_robot
from swaqjax.terrain import equilibrium_mean_level, generate


class PolicyTiles(NamedTuple):
    """A policy folder and one env per (terrain type, level, episode) for it to walk."""

    cfg: Any  # the policy's training config
    variables: dict  # its deployed actor's variables
    method: Any
    actor: Any
    robot: Any
    grid: Any  # the training terrain grid
    layout: Any  # eval.tiles.EnvLayout
    keys: jax.Array  # [N] one PRNG key per env (eval's episode_keys)
    levels: jax.Array  # [N] int32
    cols: jax.Array  # [N] int32


def policy_tiles(policy: Path, levels: str, episodes_per_tile: int, seed: int) -> PolicyTiles:
    """Load `policy` and lay out `episodes_per_tile` envs on each type's first column at `levels`."""
    cfg, variables, _ = load_policy_folder(policy)
    method, actor, _ = actor_module(cfg)
    robot, grid = get_robot(cfg.robot), generate(cfg.env.terrain)
    layout = env_layout(type_columns(grid.col_types), resolve_levels(levels, grid.num_levels), episodes_per_tile, None)
    type_idx, col, lvl, ep = layout.arrays()
    return PolicyTiles(cfg, variables, method, actor, robot, grid, layout, episode_keys(seed, type_idx, lvl, ep),
                       jnp.asarray(lvl), jnp.asarray(col))


def tiles_env(t: PolicyTiles, heading: bool, pushes: bool = True, **ranges) -> LocomotionEnv:
    """The policy's training env, one env per tile of `t`, its yaw rate steered to headings or drawn;
    `ranges` (lin_vel_x=(lo, hi), ...) replace the policy's command ranges; `pushes` False zeroes
    the pushes' kicks and forces (the rest of the randomisation stays)."""
    r = t.cfg.env.randomization
    if not pushes:
        r = dataclasses.replace(r, push_force=0.0, push_lin_vel=0.0, push_ang_vel=0.0)
    env_cfg = dataclasses.replace(t.cfg.env, num_envs=len(t.layout.rows), randomization=r,
                                  commands=dataclasses.replace(t.cfg.env.commands, heading=heading, **ranges))
    return LocomotionEnv(t.robot, env_cfg, grid=t.grid)


def add_tracking_args(p: argparse.ArgumentParser) -> None:
    """The arguments experiments/yaw_tracking.py and vx_tracking.py share: the policy folder, its
    tiles, the actions (mean, or --stochastic bounded by --max-action-std), the seconds walked
    under one command, the seed and the JSON output."""
    p.add_argument("--policy", type=Path, required=True, help="a policy folder, e.g. policies/g1_swaq")
    p.add_argument("--levels", default="0,1")
    p.add_argument("--episodes-per-tile", type=int, default=12)
    p.add_argument("--stochastic", action="store_true", help="actions drawn as in training, not the mean")
    p.add_argument("--max-action-std", type=float, default=0.0)
    p.add_argument("--seconds", type=float, default=9.0, help="< env.commands.resample_s: one command per env")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--json", type=Path)


def write_json(path: Path | None, out: dict) -> None:
    """`out` as indented JSON at `path` (its folder made), if a path is given."""
    if path:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(out, indent=1))


def walk(env: LocomotionEnv, actor, method, variables, keys, levels, cols, steps: int, draw, record):
    """The policy rolled out for `steps` control steps from a reset on each env's tile (its LSTM
    state reset where an episode ends). `draw(out, key) -> [N, A]` makes the actions of the
    actor's output; `record(state, nxt, alive) -> arrays` is stacked over the steps (`alive`: the
    env's first episode had not ended before this step). Returns (the reset state's task state
    `LocoInfo`, the records and alive to the end [N], these two as numpy)."""
    def run(keys, levels, cols):
        start = jax.vmap(env.reset_on)(keys, levels, cols)
        n = keys.shape[0]

        def one(carry, _):
            state, a_carry, first, alive, key = carry
            key, k_noise = jax.random.split(key)
            a_carry, out = actor.apply(variables, a_carry, actor_obs(method, state.obs)[None], first[None],
                                       method="policy")
            nxt = jax.vmap(env.step)(state, draw(out, k_noise))
            done = nxt.terminated | nxt.truncated
            return (nxt, a_carry, done, alive & ~done, key), record(state, nxt, alive)

        carry = (start, actor.initialize_carry(n), jnp.ones(n, bool), jnp.ones(n, bool), jax.random.fold_in(keys[0], 1))
        carry, records = jax.lax.scan(one, carry, None, length=steps)
        return start.info, records, carry[3]

    info, records, alive = jax.jit(run)(keys, levels, cols)
    return info, jax.tree.map(np.asarray, records), np.asarray(alive)


def first_episode_moves(env: LocomotionEnv, actor, method, variables, keys, levels, cols, steps: int,
                        sample: float | None) -> tuple[np.ndarray, np.ndarray]:
    """([N] int: each env's first-episode curriculum move (+1 up, -1 down, 0 stay; 0 also where
    the episode did not end within `steps`), [N, 3] its first command (v_x, v_y m/s, yaw rate))."""
    def move(state, nxt, alive):  # nonzero only at the step the first episode ends
        ended = alive & (nxt.terminated | nxt.truncated)
        return jnp.where(ended, jnp.sign(nxt.info.level - state.info.level), 0)

    info, moves, _ = walk(env, actor, method, variables, keys, levels, cols, steps,
                          lambda out, key: _action(out, key, sample), move)
    return moves.sum(0), np.asarray(info.command)


COMMAND_CLASSES = ("forward", "sideways", "backward", "standing")


def command_classes(command: np.ndarray) -> np.ndarray:
    """[N] str: each planar command (v_x, v_y) [N, >=2] of the base's heading frame as forward
    (within 45 degrees of +x), backward (of -x), sideways (the rest) or standing (zero)."""
    v = np.asarray(command, np.float64)[:, :2]
    angle = np.abs(np.degrees(np.arctan2(v[:, 1], v[:, 0])))
    out = np.where(angle <= 45, "forward", np.where(angle >= 135, "backward", "sideways"))
    return np.where(np.linalg.norm(v, axis=1) == 0, "standing", out)


def move_rates(m: np.ndarray) -> dict:
    """{p_up, p_down, episodes} of an array of curriculum moves (+1, -1, 0)."""
    return {"p_up": float(np.mean(m > 0)), "p_down": float(np.mean(m < 0)), "episodes": int(m.size)}


def rates_by_command(moves: np.ndarray, classes: np.ndarray, layout, level_list: list[int]) -> dict:
    """{type: {class: {p_up, p_down, episodes}}}: the moves of each type's envs at `level_list`,
    pooled over the levels, by their first command's class (`command_classes`)."""
    out = {}
    for t in layout.present:
        envs = np.concatenate([layout.envs_of(t, lv) for lv in level_list])
        out[t] = {}
        for c in COMMAND_CLASSES:
            m = moves[envs][classes[envs] == c]
            if m.size:
                out[t][c] = move_rates(m)
    return out


def rates(moves: np.ndarray, layout, level_list: list[int], num_levels: int) -> dict:
    """{type: {"levels": {level: {p_up, p_down, episodes}}, p_up, p_down, mean_level}}."""
    out = {}
    for t in layout.present:
        per, ups, downs = {}, [], []
        for lv in level_list:
            m = moves[layout.envs_of(t, lv)]
            per[str(lv)] = move_rates(m)
            ups.append(per[str(lv)]["p_up"])
            downs.append(per[str(lv)]["p_down"])
        p_up, p_down = float(np.mean(ups)), float(np.mean(downs))
        mean_level = equilibrium_mean_level(p_up, p_down, num_levels) if p_up + p_down > 0 else math.nan
        out[t] = {"levels": per, "p_up": p_up, "p_down": p_down, "mean_level": mean_level}
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--policy", type=Path, required=True, help="a policy folder, e.g. policies/g1_swaq")
    p.add_argument("--levels", default="1,3,5")
    p.add_argument("--episodes-per-tile", type=int, default=8)
    p.add_argument("--stochastic", action="store_true", help="actions drawn as in training, not the mean")
    p.add_argument("--lin-vel-x", type=float, nargs=2, metavar=("LO", "HI"), help="v_x command range [m/s]")
    p.add_argument("--lin-vel-y", type=float, nargs=2, metavar=("LO", "HI"), help="v_y command range [m/s]")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--json", type=Path)
    args = p.parse_args(argv)
    ranges = {k: tuple(v) for k, v in (("lin_vel_x", args.lin_vel_x), ("lin_vel_y", args.lin_vel_y)) if v}
    for k, (lo, hi) in ranges.items():
        if lo > hi:
            raise SystemExit(f"--{k.replace('_', '-')} {lo:g} {hi:g}: LO must be <= HI")

    t = policy_tiles(args.policy, args.levels, args.episodes_per_tile, args.seed)
    num_levels = t.grid.num_levels
    level_list = resolve_levels(args.levels, num_levels)
    if min(level_list) < 1 or max(level_list) >= num_levels - 1:
        raise SystemExit(f"--levels {args.levels}: each in 1..{num_levels - 2} (a move off level 0 or the top "
                         "is not visible as a level change)")
    sample = math.inf if args.stochastic else None
    report = {"policy": str(args.policy), "levels": level_list, "episodes_per_tile": args.episodes_per_tile,
              "actions": "sampled" if args.stochastic else "mean", "runs": {}, "by_command": {}}
    for heading in (False, True):
        env = tiles_env(t, heading, **ranges)
        c = env.cfg.commands
        report["commands"] = {"lin_vel_x": list(c.lin_vel_x), "lin_vel_y": list(c.lin_vel_y),
                              "ang_vel_yaw": list(c.ang_vel_yaw)}
        t0 = time.perf_counter()
        moves, command = first_episode_moves(env, t.actor, t.method, t.variables, t.keys, t.levels, t.cols,
                                             env.cfg.physics.episode_steps, sample)
        name = "heading" if heading else "yaw_rate"
        report["runs"][name] = rates(moves, t.layout, level_list, num_levels)
        report["by_command"][name] = rates_by_command(moves, command_classes(command), t.layout, level_list)
        print(f"commands {name} (v_x {c.lin_vel_x}, v_y {c.lin_vel_y}; {time.perf_counter() - t0:.0f} s), "
              f"{report['actions']} actions, levels {level_list}:")
        for terrain, r in report["runs"][name].items():
            per = ", ".join(f"L{lv} {v['p_up']:.2f}/{v['p_down']:.2f}" for lv, v in r["levels"].items())
            print(f"  {terrain:12s} up/down {per}; over them {r['p_up']:.2f}/{r['p_down']:.2f} -> ~{r['mean_level']:.2f}")
            split = ", ".join(f"{k} {v['p_up']:.2f}/{v['p_down']:.2f} (n {v['episodes']})"
                              for k, v in report["by_command"][name][terrain].items())
            print(f"  {'':12s} by first command: {split}")
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(report, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
