"""The mean terrain level a perfect tracker reaches under the curriculum: what the command process allows.

    python experiments/curriculum_ceiling.py --robot g1 [--speed-factors 1 0.5] [--json out.json] [--set ...]

A kinematic robot that never falls walks the commands of the run's config exactly (base-frame
v_x, v_y and yaw rate; the yaw rate steered to a heading where env.commands.heading, else drawn
uniform), times a speed factor (1: perfect; 0.5: half the commanded speed, as a robot slowed by
stairs), for one episode (env.physics.episode_length_s, commands resampled on their timer). The
env's own sampler (`swaqjax.env.commands`) and promotion rule (`terrain.curriculum.update_levels`:
up past tile_size / 2, down under half the commanded distance) decide each episode; the
stationary mean level of those rates (`equilibrium_mean_level`) is the ceiling of the training
metric terrain/mean_level for any policy that tracks that well, on every terrain type. Each
setting is run with env.commands.heading false and true.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
from pathlib import Path

import jax
import jax.numpy as jnp

from swaqjax import config as C
from swaqjax.env import commands as cmd
from swaqjax.terrain import equilibrium_mean_level, update_levels


def episode_outcomes(key: jax.Array, cfg: C.EnvConfig, n: int, speed_factor: float) -> dict[str, float]:
    """Shares of `n` perfect-tracker episodes under `cfg`'s commands that go up, down, or stay."""
    c, p = cfg.commands, cfg.physics
    steps = int(round(p.episode_length_s / p.ctrl_dt))
    every = cmd.resample_steps(c, p.ctrl_dt)

    def draw(k):
        """(the planar command and drawn yaw rate [3], the heading []) of one resample."""
        k_cmd, k_head = jax.random.split(k)
        heading = cmd.sample_heading(k_head)
        return cmd.sample_command(k_cmd, c), heading

    def walk(k):
        k_yaw, k_run = jax.random.split(k)
        yaw = jax.random.uniform(k_yaw, (), minval=-jnp.pi, maxval=jnp.pi)
        command, heading = draw(jax.random.fold_in(k_run, 0))

        def body(carry, t):
            pos, yaw, command, heading = carry
            fresh_cmd, fresh_head = draw(jax.random.fold_in(k_run, t))
            resample = (t > 0) & (t % every == 0)
            command = jnp.where(resample, fresh_cmd, command)
            heading = jnp.where(resample, fresh_head, heading)
            command = cmd.steer(command, heading, yaw, c)
            v = speed_factor * command
            world = jnp.array([jnp.cos(yaw) * v[0] - jnp.sin(yaw) * v[1], jnp.sin(yaw) * v[0] + jnp.cos(yaw) * v[1]])
            return (pos + world * p.ctrl_dt, yaw + v[2] * p.ctrl_dt, command, heading), None

        (pos, _, command, _), _ = jax.lax.scan(body, (jnp.zeros(2), yaw, command, heading), jnp.arange(steps))
        return jnp.linalg.norm(pos), jnp.linalg.norm(command[:2]) * p.episode_length_s

    distance, command_distance = jax.jit(jax.vmap(walk))(jax.random.split(key, n))
    # the env's rule, read at level 1 of 3: 2 is up, 0 is down
    new = update_levels(key, jnp.ones(n, jnp.int32), distance, command_distance, jnp.ones(n, bool),
                        tile_size=cfg.terrain.tile_size, num_levels=3)
    return {"p_up": float(jnp.mean(new == 2)), "p_down": float(jnp.mean(new == 0)),
            "mean_distance_m": float(jnp.mean(distance))}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--robot", default="go1")
    p.add_argument("--episodes", type=int, default=20000)
    p.add_argument("--speed-factors", type=float, nargs="+", default=[1.0, 0.75, 0.5])
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--set", nargs="*", default=[], metavar="KEY=VALUE", help="config overrides (env.commands.*, ...)")
    p.add_argument("--json", type=Path)
    args = p.parse_args(argv)
    base = C.validate(C.apply_overrides(C.preset(args.robot), args.set)).env
    rows = []
    for heading in (False, True):
        cfg = dataclasses.replace(base, commands=dataclasses.replace(base.commands, heading=heading))
        for f in args.speed_factors:
            r = episode_outcomes(jax.random.PRNGKey(args.seed), cfg, args.episodes, f)
            r.update(heading=heading, speed_factor=f,
                     mean_level=equilibrium_mean_level(r["p_up"], r["p_down"], cfg.terrain.num_levels))
            rows.append(r)
            print(f"commands {'heading' if heading else 'yaw rate'}, speed x{f:g}: P(up) {r['p_up']:.3f}, "
                  f"P(down) {r['p_down']:.3f}, mean distance {r['mean_distance_m']:.2f} m -> mean terrain level "
                  f"{r['mean_level']:.2f} (of 0..{cfg.terrain.num_levels - 1}; always up: "
                  f"{equilibrium_mean_level(1.0, 0.0, cfg.terrain.num_levels):.2f})")
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps({"robot": args.robot, "episodes": args.episodes, "overrides": args.set,
                                         "commands": dataclasses.asdict(base.commands), "rows": rows}, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
