"""What `env.physics.max_contacts` and `env.physics.hfield_sphere` save MJX-JAX's physics step
(issue 13; CPU or GPU):

    python experiments/contact_cap_cost.py [--robot g1] [--variants prisms:0 prisms:20 nearest:0 ...]
        [--num-envs 128] [--reps 20] [--json F]

For each variant COLLIDER:K (K = 0: every slot MJX allocates; the G1 on sphere feet 32 contacts,
141 constraint rows; "nearest": one contact per foot sphere, env/terrain_contact.py), the
robot's paper-preset physics with `env.physics.hfield_sphere=COLLIDER`, `max_contacts=K`: its contact slots and
constraint rows, and the time of one vmapped physics step over `--num-envs` envs settled for 0.5 s
under random PD targets on their spawn tiles (`swaqjax.bench.stages.settled_states`), each variant's
step compiled apart and all timed round-robin (`swaqjax.bench.timing.interleaved`: the median of
`--reps` rounds, and the median over rounds of each variant's time over the first's in that round),
so a drift of the machine's speed falls on every variant alike. How many contacts a
cap must hold is eval's `contacts` line (docs/TRAINING.md, "Cap the contacts MJX-JAX solves").
"""

from __future__ import annotations

import argparse
import json
import statistics
from pathlib import Path

import jax
import jax.numpy as jnp


def main(argv: list[str] | None = None) -> int:
    from swaqjax.bench.stages import settled_states
    from swaqjax.bench.timing import interleaved
    from swaqjax.config import apply_overrides, preset
    from swaqjax.env.locomotion import LocomotionEnv
    from swaqjax.env.mjx_stages import step_function
    from swaqjax.robots import get_robot

    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--robot", default="g1")
    p.add_argument("--variants", nargs="+", default=["prisms:0", "prisms:16", "prisms:20", "prisms:24", "nearest:0"],
                   help="COLLIDER:K each (env.physics.hfield_sphere, env.physics.max_contacts); the first is the reference")
    p.add_argument("--num-envs", type=int, default=128)
    p.add_argument("--reps", type=int, default=20)
    p.add_argument("--json", type=Path)
    args = p.parse_args(argv)
    calls, rows = [], []
    for variant in args.variants:
        collider, cap = variant.split(":")
        cfg = apply_overrides(preset(args.robot), ["env.physics.impl=jax", f"env.physics.max_contacts={cap}",
                                                   f"env.physics.hfield_sphere={collider}"])
        model = LocomotionEnv(get_robot(args.robot), cfg.env, worlds=1).em.mjx_model
        data = settled_states(cfg, args.num_envs, seed=0)
        step = step_function(collider)
        calls.append((jax.jit(jax.vmap(lambda d, model=model, step=step: step(model, d))), data))
        rows.append({"variant": variant, "hfield_sphere": collider, "max_contacts": int(cap),
                     "contact_slots": int(data._impl.ncon), "constraint_rows": int(data._impl.nefc),
                     "active_contacts_max": int(jnp.max(jnp.sum(data._impl.contact.dist < 0, axis=-1)))})
    timings, _ = interleaved(calls, args.reps, args.variants, f"{args.robot} physics step")
    base = timings[0]
    for row, t in zip(rows, timings):
        paired = statistics.median(a / b for a, b in zip(t.times, base.times))  # within each round
        row.update(step_ms=1e3 * t.median, of_first=t.median / base.median, of_first_paired=paired,
                   seconds=t.summary())
        print(f"{args.robot} {row['variant']:>11}: {row['contact_slots']} contact slots, "
              f"{row['constraint_rows']} constraint rows; physics step {row['step_ms']:.2f} ms "
              f"({row['of_first']:.2f} x the first; {paired:.2f} x within a round), {args.num_envs} envs, "
              f"{jax.devices()[0].device_kind}", flush=True)
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps({"robot": args.robot, "num_envs": args.num_envs, "reps": args.reps,
                                         "device": jax.devices()[0].device_kind, "rows": rows}, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
