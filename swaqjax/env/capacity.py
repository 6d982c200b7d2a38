"""How many contacts and constraint rows one env uses on the hardest terrain: what MJX-Warp's
buffers (`env.physics.nconmax`, `env.physics.njmax`, per env) must hold.

    report = measure_capacity(env, num_envs=256, steps=200)     # python -m swaqjax.bench capacity

N envs spawn on the top level of the curriculum, spread over every terrain column, with
randomised domains, and run `steps` control steps of the env's PD physics (`_physics`: 4
substeps) with random joint targets (actions N(0, 1), the flailing of an untrained policy; no
resets, so a robot that falls keeps lying on the stairs). After every control step the usage of
every env is read: MJX-Warp counts the contacts it made (`nacon`, split by world) and the
constraint rows (`nefc`) including any it had to drop, so an overflow still measures the need;
the JAX impl allocates fixed sizes, so only its penetrating contacts (distance < 0) are counted.
"""

from __future__ import annotations

import math
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from swaqjax.settings import TERRAIN_TYPES


def usage(data: Any, num_envs: int) -> tuple[jax.Array, jax.Array | None]:
    """([N] contacts, [N] constraint rows or None) of the batched `data` at its last substep."""
    impl = data._impl
    if hasattr(impl, "contact__worldid"):  # MJX-Warp: one contact array shared by all worlds
        slot = jnp.arange(impl.contact__worldid.shape[0])
        made = (slot < impl.nacon[0]).astype(jnp.int32)
        world = jnp.clip(impl.contact__worldid, 0, num_envs - 1)
        return jnp.zeros(num_envs, jnp.int32).at[world].add(made), impl.nefc.reshape(num_envs)
    return jnp.sum(impl.contact.dist < 0, axis=-1).astype(jnp.int32), None


def measure_capacity(env: Any, num_envs: int, steps: int, seed: int = 0, level: int | None = None) -> dict[str, Any]:
    """Per terrain type and overall: max and mean contacts / constraint rows per env (see module)."""
    n, k = int(num_envs), int(steps)
    if n < 1 or k < 1:
        raise ValueError(f"measure_capacity: num_envs = {n} and steps = {k} must be positive")
    grid = env.grid
    level = grid.num_levels - 1 if level is None else int(level)
    cols = np.arange(n) % grid.num_cols
    k_reset, k_act = jax.random.split(jax.random.key(seed))
    state = jax.jit(jax.vmap(env.reset_on))(jax.random.split(k_reset, n), jnp.full(n, level), jnp.asarray(cols))

    def one(carry, _):
        data, key = carry
        key, k = jax.random.split(key)
        data, _, _ = jax.vmap(env._physics)(data, jax.random.normal(k, (n, env.action_size)), state.info)
        return (data, key), usage(data, n)

    (data, _), (contacts, rows) = jax.jit(lambda d, key: jax.lax.scan(one, (d, key), None, length=k))(state.data, k_act)
    contacts = np.asarray(contacts)  # [T, N]
    rows = None if rows is None else np.asarray(rows)
    types = np.asarray(grid.col_types)[cols]

    def stats(mask: np.ndarray) -> dict[str, Any]:
        out = {"envs": int(mask.sum()), "max_contacts": int(contacts[:, mask].max()),
               "mean_contacts": float(contacts[:, mask].mean())}
        if rows is not None:
            out.update(max_rows=int(rows[:, mask].max()), mean_rows=float(rows[:, mask].mean()))
        return out

    per_type = {name: stats(types == i) for i, name in enumerate(TERRAIN_TYPES) if (types == i).any()}
    overall = stats(np.ones(n, bool))
    cap, bound = env.em.capacity, env.em.capacity_bound
    report = {
        "impl": env.impl, "robot": env.robot.name, "level": level, "num_envs": n, "steps": k,
        "capacity": {"nconmax": cap.nconmax, "njmax": cap.njmax},
        "bound": {"nconmax": bound.nconmax, "njmax": bound.njmax},
        "per_type": per_type, "overall": overall,
        "finite_qpos": bool(np.isfinite(np.asarray(data.qpos)).all()),
    }
    report["suggested"] = suggest(overall, bound.nconmax, bound.njmax)
    return report


def suggest(overall: dict[str, Any], bound_nconmax: int, bound_njmax: int, headroom: float = 1.25) -> dict[str, int]:
    """Per-env sizes: `headroom` x the measured maximum, rounded up to a multiple of 4, never above
    the scene's bound (which cannot overflow)."""
    def size(measured: int | None, bound: int) -> int:
        if measured is None:
            return bound
        return min(bound, 4 * math.ceil(headroom * measured / 4))

    return {"nconmax": size(overall["max_contacts"], bound_nconmax), "njmax": size(overall.get("max_rows"), bound_njmax)}
