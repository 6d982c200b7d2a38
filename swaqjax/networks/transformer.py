"""The causal Transformer baseline (Radosavovic et al., Science Robotics 2024): causal
self-attention over an explicit window of the last H observations; the action comes from the
last token (o_t).

    carry: HistoryCarry, the last H observations (networks/history.py; H = 16 in the paper)

    window [T,B,H,D] -> embed Dense d + pos_embed [H, d]                      (tokens x_0..x_{H-1})
    block_l (l = 0..n-1), pre-norm:
        x = x + proj(attention(qkv(norm_1(x))))      causal; keys only real observations
        x = x + fc_2(gelu(fc_1(norm_2(x))))          fc_1: d -> mlp, fc_2: mlp -> d
    final_norm(x_{H-1}) -> head_0..k Dense + ELU -> mean Dense A;   log_std [A] parameter.

The mask lets token i attend to tokens j <= i that hold real observations (j >= H - length):
right after a reset the window is [0, ..., 0, o_t] and o_t attends to itself only, so nothing
of the previous episode and no padding reaches the action. Padding queries are computed (their
rows are all masked and give a uniform, finite average) but never reach a real token.

Every step runs all H tokens (the window slides, so no key/value cache carries over): the
multiply-accumulates per step are H x (embedding + per-token block weights) + per block the
attention products QK^T and AV over the H tokens (2 H^2 d) + the head on the last token
(`macs_per_step`). There are no training-only parts; `policy` is the same computation.

Parameter names: embed, pos_embed, block_{l}/{norm_1, qkv, proj, norm_2, fc_1, fc_2},
final_norm, head_{i}, mean, log_std.
"""

from __future__ import annotations

import math
from typing import Any, Mapping, Sequence

import flax.linen as nn
import jax
import jax.numpy as jnp

from swaqjax.networks.history import HistoryCarry, scan_history, valid_positions, zero_history
from swaqjax.networks.swaq import ActorOutput, TorchDense

MASKED = -1e9  # attention logit of a masked key (finite: an all-masked padding row stays finite)


def attention_mask(length: jax.Array, size: int) -> jax.Array:
    """[..., H, H] bool: query i may attend key j iff j <= i and slot j holds a real observation."""
    causal = jnp.tril(jnp.ones((size, size), bool))
    return causal & valid_positions(length, size)[..., None, :]


class CausalSelfAttention(nn.Module):
    """x [..., H, d], mask [..., H, H] -> [..., Q, d]; `heads` heads of d / heads dims. Q = H, or
    1 with `last_only` (the last token's query alone: what the action reads of the last block)."""

    heads: int

    @nn.compact
    def __call__(self, x: jax.Array, mask: jax.Array, last_only: bool = False) -> jax.Array:
        *lead, size, dim = x.shape
        hd = dim // self.heads
        q, k, v = jnp.split(TorchDense(3 * dim, name="qkv")(x), 3, axis=-1)
        q, k, v = (y.reshape(*lead, size, self.heads, hd) for y in (q, k, v))
        if last_only:
            q, mask = q[..., -1:, :, :], mask[..., -1:, :]
        logits = jnp.einsum("...qhc,...khc->...hqk", q, k) / math.sqrt(hd)
        logits = jnp.where(mask[..., None, :, :], logits, MASKED)
        weights = jax.nn.softmax(logits, axis=-1)
        out = jnp.einsum("...hqk,...khc->...qhc", weights, v).reshape(*lead, q.shape[-3], dim)
        return TorchDense(dim, name="proj")(out)


class Block(nn.Module):
    """One pre-norm Transformer block: x [..., H, d] -> [..., H, d], or [..., 1, d] (the last
    token's row alone) with `last_only`: the keys and values still come from every token."""

    heads: int
    mlp: int

    @nn.compact
    def __call__(self, x: jax.Array, mask: jax.Array, last_only: bool = False) -> jax.Array:
        attn = CausalSelfAttention(self.heads, name="attn")(nn.LayerNorm(epsilon=1e-5, name="norm_1")(x), mask, last_only)
        x = (x[..., -1:, :] if last_only else x) + attn
        y = nn.LayerNorm(epsilon=1e-5, name="norm_2")(x)
        y = TorchDense(x.shape[-1], name="fc_2")(nn.gelu(TorchDense(self.mlp, name="fc_1")(y)))
        return x + y


class TransformerActor(nn.Module):
    """`__call__(carry, obs[T,B,D], resets[T,B], decode=True) -> (carry, ActorOutput)`.

    carry: `HistoryCarry` [B, context, input_dim]; `resets[t]` empties an env's window before
    o_t is pushed. `decode` is accepted for the common actor signature (there is no decoder).
    features: "token" [T,B,d] (the last token after final_norm), "hidden{i}" (head layers).
    """

    num_actions: int
    input_dim: int
    context: int = 16
    dim: int = 128
    layers: int = 3
    heads: int = 4
    mlp: int = 256
    head_sizes: Sequence[int] = (128,)
    init_log_std: float = 0.0
    # the last block computes the last token's row only (the action reads nothing else of it):
    # the same action, ~19 % fewer multiply-accumulates than `macs_per_step` counts (the paper's
    # count: every token through every block); False runs every row (tests hold the two equal)
    last_block_last_token: bool = True

    @nn.compact
    def __call__(
        self, carry: HistoryCarry, obs: jax.Array, resets: jax.Array, decode: bool = True
    ) -> tuple[HistoryCarry, ActorOutput]:
        del decode
        if obs.shape[-1] != self.input_dim:
            raise ValueError(f"TransformerActor: observation size {obs.shape[-1]} != input_dim {self.input_dim}")
        if self.dim % self.heads:
            raise ValueError(f"TransformerActor: dim {self.dim} is not a multiple of heads {self.heads}")
        carry, windows, lengths = scan_history(carry, obs, resets)
        pos = self.param("pos_embed", nn.initializers.normal(0.02), (self.context, self.dim))
        x = TorchDense(self.dim, name="embed")(windows) + pos
        mask = attention_mask(lengths, self.context)
        for i in range(self.layers):
            last = self.last_block_last_token and i == self.layers - 1
            x = Block(self.heads, self.mlp, name=f"block_{i}")(x, mask, last)
        token = nn.LayerNorm(epsilon=1e-5, name="final_norm")(x[..., -1, :])
        features, y = {"token": token}, token
        for i, size in enumerate(self.head_sizes):
            y = nn.elu(TorchDense(size, name=f"head_{i}")(y))
            features[f"hidden{i + 1}"] = y
        mean = TorchDense(self.num_actions, name="mean")(y)
        log_std = self.param("log_std", nn.initializers.constant(self.init_log_std), (self.num_actions,))
        return carry, ActorOutput(mean=mean, log_std=log_std, recon=None, features=features)

    def policy(self, carry: HistoryCarry, obs: jax.Array, resets: jax.Array) -> tuple[HistoryCarry, ActorOutput]:
        return self(carry, obs, resets, decode=False)

    def initialize_carry(self, batch: int) -> HistoryCarry:
        """The empty window [batch, context, input_dim]."""
        return zero_history(batch, self.context, self.input_dim)

    def input_label(self, dims: Sequence[int]) -> str:
        """The paper's "input dimension" notation: context length x observation size."""
        return f"{self.context}x{sum(dims)}"

    def macs_per_step(self, params: Mapping[str, Any]) -> int:
        """Multiply-accumulates of one control step (one env) from the parameter shapes: every
        token through the embedding and the blocks' dense layers, the attention products over
        the window, and the head on the last token. Biases, norms and activations ignored."""

        def kernel(p: Mapping[str, Any]) -> int:
            return math.prod(p["kernel"].shape)

        tokens = kernel(params["embed"])
        attention = 0
        for i in range(self.layers):
            b = params[f"block_{i}"]
            tokens += kernel(b["attn"]["qkv"]) + kernel(b["attn"]["proj"]) + kernel(b["fc_1"]) + kernel(b["fc_2"])
            attention += 2 * self.context * self.context * params["embed"]["kernel"].shape[-1]
        head = sum(kernel(params[f"head_{i}"]) for i in range(len(self.head_sizes))) + kernel(params["mean"])
        return self.context * tokens + attention + head
