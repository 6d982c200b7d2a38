"""PPO and reconstruction losses: small pure functions (rsl_rl formulas), plus running target
statistics for the reconstruction weights.

Shapes: `...` is any batch shape (e.g. [T, B] or [N]); A = action dim; Y = target dim.
"""

from __future__ import annotations

import math
from typing import Optional

import jax
import jax.numpy as jnp
from flax import struct

_LOG_2PI = math.log(2.0 * math.pi)


def gaussian_log_prob(mean: jax.Array, log_std: jax.Array, action: jax.Array) -> jax.Array:
    """Diagonal Gaussian log-density. mean [..., A], log_std [A] or [..., A], action [..., A]
    -> [...] (summed over A)."""
    z = (action - mean) * jnp.exp(-log_std)
    return jnp.sum(-0.5 * z**2 - log_std - 0.5 * _LOG_2PI, axis=-1)


def gaussian_entropy(log_std: jax.Array, batch_shape: tuple = ()) -> jax.Array:
    """Entropy of a diagonal Gaussian, summed over A: sum(0.5 + 0.5 log 2pi + log_std).
    log_std [A] -> broadcast to `batch_shape` (log_std [..., A] -> [...] also works)."""
    ent = jnp.sum(0.5 + 0.5 * _LOG_2PI + log_std, axis=-1)
    return jnp.broadcast_to(ent, tuple(batch_shape) + ent.shape) if ent.ndim == 0 else ent


def gaussian_kl(
    mean_old: jax.Array, log_std_old: jax.Array, mean: jax.Array, log_std: jax.Array
) -> jax.Array:
    """KL(old || new) of diagonal Gaussians, rsl_rl's formula, summed over A -> [...]:
    sum(log(s/s_old) + (s_old^2 + (m_old - m)^2) / (2 s^2) - 0.5)."""
    var = jnp.exp(2.0 * log_std)
    var_old = jnp.exp(2.0 * log_std_old)
    kl = log_std - log_std_old + (var_old + (mean_old - mean) ** 2) / (2.0 * var) - 0.5
    return jnp.sum(kl, axis=-1)


def policy_loss(
    log_prob: jax.Array, old_log_prob: jax.Array, advantages: jax.Array, clip_eps: float
) -> jax.Array:
    """Clipped surrogate (to minimise), all [...] -> scalar mean:
    mean(max(-A r, -A clip(r, 1-eps, 1+eps))), r = exp(log_prob - old_log_prob)."""
    ratio = jnp.exp(log_prob - old_log_prob)
    surr = -advantages * ratio
    surr_clipped = -advantages * jnp.clip(ratio, 1.0 - clip_eps, 1.0 + clip_eps)
    return jnp.mean(jnp.maximum(surr, surr_clipped))


def value_loss(
    values: jax.Array, old_values: jax.Array, returns: jax.Array, clip_eps: float, clip_value: bool = True
) -> jax.Array:
    """rsl_rl value loss, all [...] -> scalar mean (no 0.5 factor).
    clip_value: mean(max((v - R)^2, (v_old + clip(v - v_old, -eps, eps) - R)^2)); else mean((v - R)^2)."""
    losses = (values - returns) ** 2
    if not clip_value:
        return jnp.mean(losses)
    clipped = old_values + jnp.clip(values - old_values, -clip_eps, clip_eps)
    return jnp.mean(jnp.maximum(losses, (clipped - returns) ** 2))


def reconstruction_loss(
    pred: jax.Array, target: jax.Array, weight: jax.Array, mask: Optional[jax.Array] = None
) -> tuple[jax.Array, jax.Array]:
    """Weighted reconstruction loss: the MEAN over all elements (T, B and Y) of (w * (y - y_hat))^2.

    pred, target [T, B, Y] (any leading shape); weight [Y] (e.g. 1/std of the target, treat it
    as a constant: wrap it in stop_gradient if it comes from learnable state); mask [T, B]
    optional (1 = valid step; e.g. 0 where the next state belongs to a new episode). With a mask
    the mean is over valid steps only (and Y).

    Returns (loss scalar, per_dim_sq_err [Y]) where per_dim_sq_err is the UNWEIGHTED mean
    squared error per target dimension (in target units, for logging), so that
    loss == mean(weight**2 * per_dim_sq_err).
    """
    sq = (target - pred) ** 2
    y = sq.shape[-1]
    sq = sq.reshape(-1, y)
    if mask is None:
        per_dim = jnp.mean(sq, axis=0)
    else:
        m = mask.reshape(-1).astype(sq.dtype)
        per_dim = jnp.sum(sq * m[:, None], axis=0) / jnp.maximum(jnp.sum(m), 1.0)
    w2 = jax.lax.stop_gradient(weight) ** 2
    return jnp.mean(w2 * per_dim), per_dim


@struct.dataclass
class RunningStats:
    """Running mean / variance per dimension (population variance), merged batch by batch with
    Chan et al.'s parallel Welford update. count: scalar float32; mean, var: [Y].

        stats = RunningStats.create(Y)
        stats = stats.update(x)          # x [N, Y] or [T, B, Y]; also RunningStats.update(stats, x)
        w = stats.weights(eps)           # [Y] = 1 / max(std, eps)
    """

    count: jax.Array
    mean: jax.Array
    var: jax.Array

    @classmethod
    def create(cls, dim: int, dtype=jnp.float32) -> "RunningStats":
        """Empty statistics (count 0, mean 0, var 1: weights are 1 before the first update)."""
        return cls(count=jnp.zeros((), dtype), mean=jnp.zeros((dim,), dtype), var=jnp.ones((dim,), dtype))

    def update(self, x: jax.Array) -> "RunningStats":
        """Merge a batch x [..., Y] (all leading axes are samples)."""
        x = x.reshape(-1, x.shape[-1]).astype(self.mean.dtype)
        n = jnp.asarray(x.shape[0], self.mean.dtype)
        b_mean = jnp.mean(x, axis=0)
        b_var = jnp.mean((x - b_mean) ** 2, axis=0)
        tot = self.count + n
        delta = b_mean - self.mean
        mean = self.mean + delta * (n / tot)
        m2 = self.var * self.count + b_var * n + delta**2 * (self.count * n / tot)
        return RunningStats(count=tot, mean=mean, var=m2 / tot)

    @property
    def std(self) -> jax.Array:
        return jnp.sqrt(self.var)

    def weights(self, eps: float) -> jax.Array:
        """[Y] = 1 / max(std, eps)."""
        return 1.0 / jnp.maximum(self.std, eps)


def update_stats(stats: RunningStats, x: jax.Array) -> RunningStats:
    """Functional alias of `RunningStats.update`."""
    return stats.update(x)


def stats_weights(stats: RunningStats, eps: float) -> jax.Array:
    """Functional alias of `RunningStats.weights`."""
    return stats.weights(eps)
