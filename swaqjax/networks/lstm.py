"""A PyTorch-compatible LSTM in `flax.linen`, single step and scanned over time with resets.

Parameters (one layer), named and laid out so they map one-to-one onto `torch.nn.LSTM`:

    w_ih [D, 4H]   = weight_ih_l0.T      (torch: [4H, D])
    w_hh [H, 4H]   = weight_hh_l0.T      (torch: [4H, H])
    b_ih [4H]      = bias_ih_l0
    b_hh [4H]      = bias_hh_l0

Gates are stacked in PyTorch's order i, f, g, o along the 4H axis:

    z = x @ w_ih + b_ih + h @ w_hh + b_hh          # [B, 4H]
    i, f, g, o = sigmoid(z_i), sigmoid(z_f), tanh(z_g), sigmoid(z_o)
    c' = f * c + i * g
    h' = o * tanh(c')

Initialisation is PyTorch's: every parameter ~ U(-1/sqrt(H), 1/sqrt(H)).

The carry is `LSTMCarry = (c, h)`, each [B, H] (PyTorch's (h, c) order is NOT used here; the
torch export only concerns the weights).
"""

from __future__ import annotations

import math
from typing import Any, Mapping

import flax.linen as nn
import jax
import jax.numpy as jnp
import numpy as np

LSTMCarry = tuple[jax.Array, jax.Array]  # (c [B, H], h [B, H])

PARAM_NAMES = ("w_ih", "w_hh", "b_ih", "b_hh")


def zero_carry(batch: int, features: int, dtype: Any = jnp.float32) -> LSTMCarry:
    """The all-zeros carry `(c, h)`, each [batch, features]."""
    z = jnp.zeros((batch, features), dtype)
    return (z, z)


def torch_uniform(features: int):
    """Initializer U(-1/sqrt(H), 1/sqrt(H)) (PyTorch's LSTM init), any shape."""
    bound = 1.0 / math.sqrt(features)

    def init(key, shape, dtype=jnp.float32):
        return jax.random.uniform(key, shape, dtype, -bound, bound)

    return init


def _lstm_params(module: nn.Module, in_dim: int, features: int) -> dict:
    """Create (or fetch) the four LSTM parameters on `module`."""
    init = torch_uniform(features)
    return {
        "w_ih": module.param("w_ih", init, (in_dim, 4 * features)),
        "w_hh": module.param("w_hh", init, (features, 4 * features)),
        "b_ih": module.param("b_ih", init, (4 * features,)),
        "b_hh": module.param("b_hh", init, (4 * features,)),
    }


def lstm_step(params: Mapping[str, jax.Array], carry: LSTMCarry, x: jax.Array) -> tuple[LSTMCarry, jax.Array]:
    """One LSTM step, a pure function. params: w_ih [D,4H], w_hh [H,4H], b_ih, b_hh [4H];
    carry (c, h) each [B, H]; x [B, D]. Returns ((c', h'), h' [B, H])."""
    c, h = carry
    z = x @ params["w_ih"] + params["b_ih"] + h @ params["w_hh"] + params["b_hh"]
    zi, zf, zg, zo = jnp.split(z, 4, axis=-1)
    i, f, g, o = jax.nn.sigmoid(zi), jax.nn.sigmoid(zf), jnp.tanh(zg), jax.nn.sigmoid(zo)
    c_new = f * c + i * g
    h_new = o * jnp.tanh(c_new)
    return (c_new, h_new), h_new


def reset_carry(carry: LSTMCarry, reset: jax.Array) -> LSTMCarry:
    """Zero c and h of the envs where `reset` [B] (bool) is true."""
    return tuple(jnp.where(reset[:, None], jnp.zeros_like(x), x) for x in carry)


class LSTMCell(nn.Module):
    """One PyTorch-compatible LSTM step.

    `__call__(carry, x[B, D]) -> (carry, h[B, H])`, carry = (c, h) each [B, H].
    Params: `w_ih` [D, 4H], `w_hh` [H, 4H], `b_ih` [4H], `b_hh` [4H] (same tree as `ScannedLSTM`).
    """

    features: int

    @nn.compact
    def __call__(self, carry: LSTMCarry, x: jax.Array) -> tuple[LSTMCarry, jax.Array]:
        params = _lstm_params(self, x.shape[-1], self.features)
        return lstm_step(params, carry, x)

    def initialize_carry(self, batch: int) -> LSTMCarry:
        return zero_carry(batch, self.features)


class ScannedLSTM(nn.Module):
    """An LSTM scanned over time, with per-env resets.

    `__call__(carry, xs[T, B, D], resets[T, B]) -> (carry, hs[T, B, H])`

    `resets[t]` (bool) zeroes the carry (c and h) of that env *before* step t, i.e. step t of a
    reset env starts from zeros exactly as a fresh episode does. The returned carry is the one
    after the last step (not reset). Params are the same four as `LSTMCell` (shared by all steps:
    they are created once and closed over by `jax.lax.scan`; the scan body is a pure function,
    so no Flax lifting is needed).
    """

    features: int

    @nn.compact
    def __call__(
        self, carry: LSTMCarry, xs: jax.Array, resets: jax.Array
    ) -> tuple[LSTMCarry, jax.Array]:
        params = _lstm_params(self, xs.shape[-1], self.features)

        def body(carry, inp):
            x, reset = inp
            carry = reset_carry(carry, reset)
            return lstm_step(params, carry, x)

        carry, hs = jax.lax.scan(body, tuple(carry), (xs, resets.astype(bool)))
        return carry, hs

    def initialize_carry(self, batch: int) -> LSTMCarry:
        return zero_carry(batch, self.features)


def to_torch_state_dict(params: Mapping[str, Any], layer: int = 0, prefix: str = "") -> dict[str, np.ndarray]:
    """LSTM params {w_ih, w_hh, b_ih, b_hh} -> `torch.nn.LSTM` state dict of NumPy arrays:
    `{prefix}weight_ih_l{layer}` [4H, D], `weight_hh_l{layer}` [4H, H], `bias_ih_l{layer}` [4H],
    `bias_hh_l{layer}` [4H]. Load with `lstm.load_state_dict({k: torch.from_numpy(v) ...})`."""
    return {
        f"{prefix}weight_ih_l{layer}": np.ascontiguousarray(np.asarray(params["w_ih"]).T),
        f"{prefix}weight_hh_l{layer}": np.ascontiguousarray(np.asarray(params["w_hh"]).T),
        f"{prefix}bias_ih_l{layer}": np.array(params["b_ih"]),
        f"{prefix}bias_hh_l{layer}": np.array(params["b_hh"]),
    }


def from_torch_state_dict(state: Mapping[str, Any], layer: int = 0, prefix: str = "") -> dict[str, jax.Array]:
    """Inverse of `to_torch_state_dict`: torch.nn.LSTM state dict (NumPy arrays or anything
    `np.asarray` accepts, e.g. CPU tensors) -> {w_ih, w_hh, b_ih, b_hh} as jnp arrays."""
    return {
        "w_ih": jnp.asarray(np.asarray(state[f"{prefix}weight_ih_l{layer}"]).T),
        "w_hh": jnp.asarray(np.asarray(state[f"{prefix}weight_hh_l{layer}"]).T),
        "b_ih": jnp.asarray(np.asarray(state[f"{prefix}bias_ih_l{layer}"])),
        "b_hh": jnp.asarray(np.asarray(state[f"{prefix}bias_hh_l{layer}"])),
    }
