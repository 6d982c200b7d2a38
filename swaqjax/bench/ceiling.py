"""The `ceiling` layer: bare vmapped MJX physics with random PD targets on the env's own model
and heightfield, no env logic (no observations, rewards, pushes or resets): the upper bound on
what the env can reach with this physics."""

from __future__ import annotations

from typing import Any, Callable

import jax
import jax.numpy as jnp

from swaqjax import config as C
from swaqjax.bench.envs import make_env, reset_batch
from swaqjax.bench.system import physics_info
from swaqjax.bench.timing import device_memory, measure, step_rates
from swaqjax.bench.warp_stats import kernel_cache_entries, warp_capacity, warp_results
from swaqjax.env.mjx_stages import step_function

TARGET_NOISE = 0.25  # [rad] ceiling: joint targets q0 + TARGET_NOISE * N(0, 1)


def _model_info(mj_model) -> dict[str, Any]:
    """The sizes of the compiled MjModel (the result's `model`)."""
    return {"nq": int(mj_model.nq), "nv": int(mj_model.nv), "ngeom": int(mj_model.ngeom), "nu": int(mj_model.nu),
            "hfield_shape": [int(mj_model.hfield_nrow[0]), int(mj_model.hfield_ncol[0])]
            if mj_model.nhfield else None}


def ceiling_program(em, n: int, k: int, substeps: int) -> Callable:
    """(data [N], key) -> (data, key) after `k` control steps of `n` robots: each draws PD targets
    q* = q0 + TARGET_NOISE N(0, 1) held for the step, and each of its `substeps` physics steps
    recomputes tau = clip(kp (q* - q) - kd qdot, +-effort) (nominal gains) before the env's
    physics step (`mjx.step`, or with its `hfield_sphere` collider)."""
    model = em.mjx_model
    q0 = jnp.asarray(em.default_pose)
    kp, kd, effort = jnp.asarray(em.kp), jnp.asarray(em.kd), jnp.asarray(em.effort_limit)
    qadr, dadr = jnp.asarray(em.qpos_adr), jnp.asarray(em.dof_adr)
    vstep = jax.vmap(step_function(em.hfield_sphere), in_axes=(None, 0))

    def control_step(c, _):
        d, key = c
        key, k_t = jax.random.split(key)
        target = q0 + TARGET_NOISE * jax.random.normal(k_t, (n, q0.shape[0]))

        def substep(d, _):
            q, qd = d.qpos[:, qadr], d.qvel[:, dadr]
            tau = jnp.clip(kp * (target - q) - kd * qd, -effort, effort)
            return vstep(model, d.replace(ctrl=tau)), None

        d, _ = jax.lax.scan(substep, d, None, length=substeps)
        return (d, key), None

    def run(c):
        return jax.lax.scan(control_step, c, None, length=k)[0]

    return run


def bench_ceiling(cfg: C.TrainConfig, num_envs: int, steps: int, reps: int = 3, seed: int = 0) -> dict[str, Any]:
    """Bare vmapped `mjx.step` x substeps with random PD targets: control steps/s, no env logic.

    Same compiled MjModel, heightfield and MJX implementation (`cfg.env.physics.impl`, resolved)
    as `LocomotionEnv(cfg.env)`; initial data from `jax.vmap(env.reset)`. One call = `steps`
    control steps of `num_envs` robots in one jitted `lax.scan` (state donated).
    """
    env = make_env(cfg)
    em, sub, impl = env.em, cfg.env.physics.substeps, env.impl
    n, k = int(num_envs), int(steps)
    what = f"ceiling {cfg.robot} N={n} K={k} impl={impl}"
    res: dict[str, Any] = {"phase": "ceiling", "impl": impl, "num_envs": n, "steps": k, "substeps": sub,
                           "reps": max(reps, 2), "devices": 1, "robot": cfg.robot,
                           "physics": physics_info(cfg, impl), "model": _model_info(em.mj_model)}
    if impl == "warp":
        res["warp"] = warp_capacity(env, n)
    carry = (reset_batch(env, n, seed).data, jax.random.key(seed + 1))
    before = kernel_cache_entries()
    out, _, timing, _ = measure(jax.jit(ceiling_program(em, n, k, sub), donate_argnums=0), (carry,), reps,
                                carry=lambda o: o, what=what)
    finite = bool(jnp.all(jnp.isfinite(out[0].qpos)))
    res.update(step_rates(timing, n, k, sub, cfg.env.physics.ctrl_dt), finite_qpos=finite,
               memory=device_memory())
    res.update(warp_results(env, n, before, timing, out[0], what))
    del out
    return res
