"""Critics on the privileged observation `obs["critic"]`.

RecurrentCritic: obs [T,B,D] -> lstm (ScannedLSTM) -> layer_0..n Dense + ELU -> value Dense 1.
MLPCritic:       obs [...,D] -> layer_0..n Dense + ELU -> value Dense 1.

Param names: lstm/{w_ih, w_hh, b_ih, b_hh} (recurrent only), layer_{i}/{kernel, bias},
value/{kernel, bias}. Dense layers use PyTorch's nn.Linear init (see `swaq.TorchDense`).
"""

from __future__ import annotations

from typing import Any, Optional, Sequence

import flax.linen as nn
import jax

from swaqjax.networks.lstm import LSTMCarry, ScannedLSTM, zero_carry
from swaqjax.networks.swaq import TorchDense


def _mlp_value(x: jax.Array, sizes: Sequence[int]) -> jax.Array:
    for i, size in enumerate(sizes):
        x = nn.elu(TorchDense(size, name=f"layer_{i}")(x))
    return TorchDense(1, name="value")(x)[..., 0]


class RecurrentCritic(nn.Module):
    """`__call__(carry, obs[T,B,D], resets[T,B]) -> (carry, value[T,B])`; carry = (c, h) each
    [B, lstm_size]; `resets[t]` zeroes an env's carry before step t; `hidden=hs` [T, B, lstm_size]
    skips the LSTM (see `RecurrentActor`)."""

    lstm_size: int = 256
    sizes: Sequence[int] = (512, 256, 128)

    @nn.compact
    def __call__(
        self, carry: LSTMCarry, obs: jax.Array, resets: jax.Array, hidden: Optional[jax.Array] = None
    ) -> tuple[LSTMCarry, jax.Array]:
        if hidden is None:
            carry, hs = ScannedLSTM(self.lstm_size, name="lstm")(carry, obs, resets)
        else:  # the LSTM's outputs [T, B, lstm_size], computed outside (as RecurrentActor's `hidden`)
            hs = hidden
        return carry, _mlp_value(hs, self.sizes)

    def initialize_carry(self, batch: int) -> LSTMCarry:
        return zero_carry(batch, self.lstm_size)


class MLPCritic(nn.Module):
    """`__call__(carry=(), obs[T,B,D], resets) -> ((), value[T,B])` (resets ignored)."""

    sizes: Sequence[int] = (512, 256, 128)

    @nn.compact
    def __call__(self, carry: tuple, obs: jax.Array, resets: Any = None) -> tuple[tuple, jax.Array]:
        del resets
        return (), _mlp_value(obs, self.sizes)

    def initialize_carry(self, batch: int) -> tuple:
        return ()
