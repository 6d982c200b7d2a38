"""What the feet's collision geometry costs MJX-JAX's physics step (issue 13; CPU or GPU):

    python experiments/foot_collision_cost.py [--num-envs 128] [--json F]

For the G1 with its sole capsules, the G1 with `env.physics.sphere_feet` (each capsule two
spheres) and the Go1 (sphere feet), at the paper preset's physics: the contact slots and
constraint rows of one env, and the time of one vmapped `mjx.step` and of its collision stage
alone (`mjx._src.collision_driver.collision`) over `--num-envs` envs standing at their spawn: the
median of 10 calls after a warm-up (`swaqjax.bench.timing.measure`). MJX-JAX collides a heightfield with a geom by testing it
against the two prisms of every cell of a subgrid as wide as the geom's bounding diameter: a G1
sole capsule (radius 1 cm, half-length 8 cm) spans 5 x 5 cells of the 5 cm terrain grid, a 1 cm
sphere 2 x 2 (docs/PERFORMANCE.md, thirtieth session).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import jax
import jax.numpy as jnp

from swaqjax.bench.timing import measure as time_calls
from swaqjax.config import apply_overrides, preset
from swaqjax.env.locomotion import LocomotionEnv
from swaqjax.robots import get_robot

CASES = (("g1", False), ("g1", True), ("go1", False))
REPS = 10  # timed calls of each function after its warm-up (the median is reported)


def measure(robot: str, sphere_feet: bool, num_envs: int) -> dict:
    from mujoco import mjx
    from mujoco.mjx._src import collision_driver

    cfg = apply_overrides(preset(robot), ["env.physics.impl=jax", f"env.physics.sphere_feet={str(sphere_feet).lower()}"])
    env = LocomotionEnv(get_robot(robot), cfg.env, worlds=1)
    mx = env.em.mjx_model
    one = env.reset(jax.random.key(0)).data
    data = jax.tree_util.tree_map(lambda x: jnp.broadcast_to(x, (num_envs,) + x.shape), one)
    step = jax.jit(jax.vmap(lambda d: mjx.step(mx, d)))
    collide = jax.jit(jax.vmap(lambda d: collision_driver.collision(mx, d)))
    what = f"{robot} sphere_feet={sphere_feet}"
    step_t = time_calls(step, (data,), REPS, None, f"{what} mjx.step")[2]
    collide_t = time_calls(collide, (data,), REPS, None, f"{what} collision")[2]
    return {"robot": robot, "sphere_feet": sphere_feet, "foot_geoms": len(env.em.foot_geoms),
            "contact_slots": int(one._impl.ncon), "constraint_rows": int(one._impl.nefc), "num_envs": num_envs,
            "step_ms": step_t.median * 1e3, "collision_ms": collide_t.median * 1e3,
            "step_s": step_t.summary(), "collision_s": collide_t.summary(), "device": jax.devices()[0].device_kind}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--num-envs", type=int, default=128)
    p.add_argument("--json", type=Path)
    args = p.parse_args(argv)
    rows = []
    for robot, sphere in CASES:
        r = measure(robot, sphere, args.num_envs)
        rows.append(r)
        print(f"{robot} sphere_feet={str(sphere).lower():5s}: {r['foot_geoms']} foot geoms, {r['contact_slots']} contact "
              f"slots, {r['constraint_rows']} constraint rows; mjx.step {r['step_ms']:.2f} ms, its collision "
              f"{r['collision_ms']:.2f} ms ({args.num_envs} envs, {r['device']})", flush=True)
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps({"rows": rows}, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
