"""Generalised advantage estimation, rsl_rl convention.

Time-out bootstrapping (rsl_rl's approximation): when an episode is truncated at step t (time
limit / edge of the terrain, not a failure) the value of the true next state s_{t+1} should be
bootstrapped, but the env has already reset and the pre-reset observation is not available.
rsl_rl therefore adds `gamma * V(s_t) * truncated_t` to the reward of that step, using the value
of the *current* state as a stand-in for V(s_{t+1}). We do the same.

After that the recursion treats every done (terminated | truncated) as the end of the episode:

    delta_t = r'_t + gamma * V_{t+1} * (1 - done_t) - V_t
    A_t     = delta_t + gamma * lam * (1 - done_t) * A_{t+1}
    V_T     = last_value,   A_T = 0
    returns = A + V

with r'_t = r_t + gamma * V_t * truncated_t.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp


def compute_gae(
    rewards: jax.Array,
    values: jax.Array,
    terminated: jax.Array,
    truncated: jax.Array,
    last_value: jax.Array,
    gamma: float,
    lam: float,
) -> tuple[jax.Array, jax.Array]:
    """rewards, values, terminated, truncated: [T, B]; last_value: [B] = V(s_T).
    Returns (advantages [T, B], returns [T, B]) in the dtype of `values`."""
    values = values.astype(jnp.result_type(values, jnp.float32))
    dtype = values.dtype
    terminated = terminated.astype(bool)
    truncated = truncated.astype(bool)
    rewards = rewards.astype(dtype) + gamma * values * truncated.astype(dtype)
    not_done = 1.0 - (terminated | truncated).astype(dtype)
    next_values = jnp.concatenate([values[1:], last_value.astype(dtype)[None]], axis=0)
    deltas = rewards + gamma * next_values * not_done - values

    def body(adv_next, inp):
        delta, nd = inp
        adv = delta + gamma * lam * nd * adv_next
        return adv, adv

    _, advantages = jax.lax.scan(body, jnp.zeros_like(last_value, dtype), (deltas, not_done), reverse=True)
    return advantages, advantages + values


def normalize(x: jax.Array, eps: float = 1e-8) -> jax.Array:
    """(x - mean) / (std + eps) over all elements (population std, ddof = 0; rsl_rl uses torch's
    unbiased std, a negligible difference at PPO batch sizes)."""
    return (x - jnp.mean(x)) / (jnp.std(x) + eps)
