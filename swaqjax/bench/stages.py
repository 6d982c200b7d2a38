"""The `stages` command: where one MJX-JAX physics step's time goes.

`mjx.step` (JAX impl, Euler integrator) cut into its six consecutive stages in its own order
(position, collision, constraint, velocity, solver, integrate: `swaqjax.env.mjx_stages`, whose
docstring says what each holds), with the collision stage the config's
`env.physics.hfield_sphere` picks (MJX's, or env/terrain_contact.py's one contact per sphere).

Each prefix (stages 1..k) is its own jitted vmapped program on the same N states; the six and
`mjx.step` are compiled and warmed up, then timed round-robin (`reps` rounds of one call each, so
a drift of the machine's speed falls on all alike; the median of each); a stage's time is its
prefix's median minus the previous prefix's (XLA fuses within a program, so a difference is what the
stage adds to the step, not what it costs alone). The last prefix is the whole step: the entry
checks that its output equals the env's physics step's (`matches_step`: `mjx.step` under
MJX's collider), so an MJX version that reorders its step fails loudly instead of timing
something else. The states are the ceiling's (N robots
after `settle` control steps of random PD targets on their spawn tiles: the feet on the
ground), one physics step each, not donated (every call starts from the same states).
"""

from __future__ import annotations

from typing import Any, Callable

import jax
import jax.numpy as jnp

from swaqjax import config as C
from swaqjax.bench.ceiling import ceiling_program
from swaqjax.bench.envs import make_env, reset_batch
from swaqjax.bench.system import physics_info
from swaqjax.bench.timing import interleaved, log
from swaqjax.env.mjx_stages import collision_stage, stages, step_function

SETTLE_STEPS = 25  # control steps (0.5 s) of the ceiling's random PD targets before timing


def stage_names() -> list[str]:
    """The stage names, in `mjx.step`'s order."""
    return [name for name, _ in stages()]


def prefix_program(model, k: int, collision: Callable | None = None) -> Callable:
    """data [N] -> data [N] after the first `k` stages of one physics step (k = 6: the whole step;
    `collision`: the collision stage, None for MJX's)."""
    fns = [f for _, f in stages(collision)[:k]]

    def one(d):
        for f in fns:
            d = f(model, d)
        return d

    return jax.vmap(one)


def _check_supported(model, impl: str) -> None:
    from mujoco.mjx._src.types import IntegratorType

    if impl != "jax":
        raise ValueError(f"stages: times MJX-JAX's step by its parts; impl {impl!r} runs as one Warp call "
                         "(use `bench ceiling --impl warp` for its rate)")
    if model.opt.integrator != IntegratorType.EULER:
        raise ValueError(f"stages: the Euler integrator only (this model's is {model.opt.integrator})")


def settled_states(cfg: C.TrainConfig, n: int, seed: int, settle: int = SETTLE_STEPS):
    """N physics states after `settle` control steps of the ceiling's random PD targets."""
    env = make_env(cfg)
    carry = (reset_batch(env, n, seed).data, jax.random.key(seed + 1))
    run = jax.jit(ceiling_program(env.em, n, settle, cfg.env.physics.substeps))
    return jax.block_until_ready(run(carry)[0])


def _same(a, b) -> bool:
    """qpos, qvel and qacc of two batched states agree to float32 rounding."""
    return all(bool(jnp.allclose(getattr(a, f), getattr(b, f), rtol=1e-4, atol=1e-5)) for f in ("qpos", "qvel", "qacc"))


def bench_stages(cfg: C.TrainConfig, num_envs: int, reps: int = 3, seed: int = 0,
                 settle: int = SETTLE_STEPS) -> dict[str, Any]:
    """One physics step of `num_envs` envs cut into its stages (module docstring), as a result
    entry: stages [{name, ms, share}] (share of the whole step's median), step_ms (`mjx.step`
    itself), sum_ms (the last prefix), matches_step, compile_s (every program)."""
    env = make_env(cfg)
    model, n = env.em.mjx_model, int(num_envs)
    _check_supported(env.em.mj_model, env.impl)
    what = f"stages {cfg.robot} N={n} impl={env.impl}"
    log(f"{what}: settling {settle} control steps")
    data = settled_states(cfg, n, seed, settle)
    contacts = int(jnp.max(jnp.sum(data._impl.contact.dist < 0, axis=-1)))
    names, collision = stage_names(), collision_stage(cfg.env.physics.hfield_sphere)
    programs = [jax.jit(prefix_program(model, k, collision)) for k in range(1, len(names) + 1)]
    step = step_function(cfg.env.physics.hfield_sphere)
    programs.append(jax.jit(jax.vmap(lambda d: step(model, d))))
    log(f"{what}: compiling {len(programs)} programs (each prefix of the step, and mjx.step), then "
        f"{max(reps, 2)} interleaved rounds")
    labels = [f"up to {name}" for name in names] + ["mjx.step"]
    timings, compiled = interleaved([(fn, data) for fn in programs], reps, labels, what)
    medians = [t.median for t in timings[:-1]]
    step_t = timings[-1]
    matches = _same(compiled[-2](data), compiled[-1](data))
    stages = [{"name": name, "ms": 1e3 * (m - prev), "share": (m - prev) / step_t.median}
              for name, m, prev in zip(names, medians, [0.0] + medians[:-1])]
    log(f"{what}: mjx.step {1e3 * step_t.median:.3f} ms, the prefixes' last {1e3 * medians[-1]:.3f} ms"
        + ("" if matches else "; THE STAGES' OUTPUT DIFFERS FROM mjx.step'S"))
    return {"phase": "stages", "impl": env.impl, "num_envs": n, "steps": 1, "reps": max(reps, 2), "devices": 1,
            "robot": cfg.robot, "physics": physics_info(cfg, env.impl), "settle_steps": settle,
            "constraint_rows": int(data._impl.nefc), "contact_slots": int(data._impl.ncon),
            "active_contacts_max": contacts, "stages": stages, "step_ms": 1e3 * step_t.median,
            "sum_ms": 1e3 * medians[-1], "matches_step": matches,
            "compile_s": sum(t.compile_s for t in timings), "seconds": step_t.summary(),
            "prefix_seconds": {name: t.summary() for name, t in zip(names, timings)}}
