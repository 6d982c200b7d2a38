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
from typing import Any, Mapping, Sequence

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
    return projected_step(params, carry, input_projection(params, x))


def input_projection(params: Mapping[str, jax.Array], xs: jax.Array) -> jax.Array:
    """The input half of the gates, x @ w_ih + b_ih: xs [..., D] -> [..., 4H]. It does not depend
    on the carry, so a whole [T, B, D] sequence can be projected in one matrix product."""
    return xs @ params["w_ih"] + params["b_ih"]


def projected_step(params: Mapping[str, jax.Array], carry: LSTMCarry, zx: jax.Array) -> tuple[LSTMCarry, jax.Array]:
    """One LSTM step from the projected input zx = x @ w_ih + b_ih [B, 4H] (`input_projection`);
    carry (c, h) each [B, H]. Returns ((c', h'), h' [B, H]); `lstm_step` is this after the projection."""
    c, h = carry
    z = zx + h @ params["w_hh"] + params["b_hh"]
    zi, zf, zg, zo = jnp.split(z, 4, axis=-1)
    i, f, g, o = jax.nn.sigmoid(zi), jax.nn.sigmoid(zf), jnp.tanh(zg), jax.nn.sigmoid(zo)
    c_new = f * c + i * g
    h_new = o * jnp.tanh(c_new)
    return (c_new, h_new), h_new


def reset_carry(carry: LSTMCarry, reset: jax.Array) -> LSTMCarry:
    """Zero c and h of the envs where `reset` [B] (bool) is true."""
    return tuple(jnp.where(reset[:, None], jnp.zeros_like(x), x) for x in carry)


def lstm_sequence(params: Mapping[str, jax.Array], carry: LSTMCarry, xs: jax.Array, resets: jax.Array, *,
                  unroll: int = 1, hoist_input: bool = False) -> tuple[LSTMCarry, jax.Array]:
    """The LSTM over a sequence with per-env resets, a pure function (what `ScannedLSTM` runs).

    carry (c, h) each [B, H]; xs [T, B, D]; resets [T, B] (bool): `resets[t]` zeroes that env's
    carry before step t. Returns (the carry after the last step, hs [T, B, H]).
    `unroll`: steps per iteration of the `lax.scan` loop (the same values, fewer loop trips);
    `hoist_input`: project the whole input sequence before the loop (`input_projection` over
    [T, B, D] in one product) so that each step only multiplies the carry by w_hh.
    """
    return lstm_sequences((params,), (carry,), (xs,), resets, unroll=unroll, hoist_input=hoist_input)[0]


def lstm_sequences(params: Sequence[Mapping[str, jax.Array]], carries: Sequence[LSTMCarry],
                   xs: Sequence[jax.Array], resets: jax.Array, *, unroll: int = 1,
                   hoist_input: bool = False) -> tuple[tuple[LSTMCarry, jax.Array], ...]:
    """Several LSTMs over sequences of the same envs in ONE `lax.scan` (e.g. the actor's and the
    critic's in the update: one loop of T steps instead of two, forward and backward).

    params[k], carries[k] ((c, h) each [B, H_k]), xs[k] [T, B, D_k] for LSTM k; resets [T, B]
    shared (the envs' `is_first`). Returns ((carry_k after, hs_k [T, B, H_k]) for each k), each equal
    to `lstm_sequence(params[k], carries[k], xs[k], resets)`; `unroll` and `hoist_input` as there.
    """
    inputs = tuple(input_projection(p, x) for p, x in zip(params, xs)) if hoist_input else tuple(xs)
    step = projected_step if hoist_input else lstm_step

    def body(cs, inp):
        ins, reset = inp
        out = tuple(step(p, reset_carry(c, reset), x) for p, c, x in zip(params, cs, ins))
        return tuple(o[0] for o in out), tuple(o[1] for o in out)

    ends, hs = jax.lax.scan(body, tuple(tuple(c) for c in carries), (inputs, resets.astype(bool)), unroll=unroll)
    return tuple(zip(ends, hs))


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
    they are created once and passed to the pure `lstm_sequence`, so no Flax lifting is needed).
    """

    features: int

    @nn.compact
    def __call__(
        self, carry: LSTMCarry, xs: jax.Array, resets: jax.Array
    ) -> tuple[LSTMCarry, jax.Array]:
        params = _lstm_params(self, xs.shape[-1], self.features)
        return lstm_sequence(params, carry, xs, resets)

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
