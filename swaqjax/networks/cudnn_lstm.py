"""`ScannedLSTM`'s recurrence (resets included) run as one cuDNN LSTM call (`jax.experimental.rnn`).

`segmented_lstm(params, carry, xs, resets)` returns what `lstm.ScannedLSTM` returns for the same
parameters, i.e. a `lax.scan` of `lstm.lstm_step` with `lstm.reset_carry` before each step.

Why segments. cuDNN runs whole sequences, each from its own initial state and up to its own
length (`seq_lengths`), but it cannot zero a carry in the middle of one. So each env's window is
cut before every reset into segments; every segment becomes one sequence of a cuDNN batch of
K = B * max_segments slots, left-aligned (its first step at position 0) and zero-padded to T:

    env b, resets at t = 5 and t = 17, T = 24  ->  3 segments [0, 5), [5, 17), [17, 24)
    slot s      <- steps 0..4 of env b, initial state = the stored carry (zeros if resets[0, b])
    slot s + 1  <- steps 5..16, initial state zeros, seq_length 12
    slot s + 2  <- steps 17..23, initial state zeros; its final state is env b's final carry

Slots are handed out in env-major order over the whole batch (env 0's segments, then env 1's,
...), so `max_segments` is an average: the layout fits while the batch holds at most
B * max_segments segments in total (B plus the number of resets at t >= 1), however they are
spread over envs. Unused slots get seq_length 1, zero input and zero state (JAX's GPU test of
this call draws lengths >= 1; a zero length is not relied on), and their outputs are never read.

Exactness when it does not fit: `jax.lax.cond` on the segment count runs the scan instead, for
the whole batch. Both branches are compiled into the one program (one compile per shape), only
one runs. Under `jax.vmap` with a batched predicate JAX turns the cond into a select that runs
both; `jax.experimental.rnn.lstm` has no batching rule anyway, so vmap the "reference" kernel
only. With max_segments >= T every window fits and no cond is built.

Kernels: "cudnn" is `jax.experimental.rnn.lstm` (CUDA GPUs only: its shapes are planned by
cuDNN at trace time); "reference" is `jax.experimental.rnn.lstm_ref`, JAX's pure-jnp model of
the same call (seq_lengths, final state at each sequence's last valid step, zeros after it)
with the weights unpacked from the same packed vector, so the segmentation, the weight
packing and the gathers are all tested on the CPU; only cuDNN itself is left to the GPU check
(experiments/cudnn_check.py).

Weights: cuDNN's packed vector for one unidirectional layer is
[W_ih (4H, D) row-major, W_hh (4H, H), b_ih (4H), b_hh (4H)] with gates i, f, g, o, i.e.
PyTorch's layout, which is ours transposed (see lstm.py); `pack_weights` builds it inside the
traced function, so gradients flow back to {w_ih, w_hh, b_ih, b_hh}.

Precision: cuDNN takes one switch, TF32 allowed or not. It follows
`jax.default_matmul_precision` as the scan's dots do: "highest" / "float32" -> plain f32 FMA,
every other setting (None, "default", "high", "tensorfloat32", "bfloat16", ...) -> TF32
allowed (cuDNN has no bf16 LSTM here: `jax.experimental.rnn` raises on Precision.DEFAULT,
which is what "default" and "bfloat16" canonicalise to, so those are mapped to TF32 here).
"""

from __future__ import annotations

from typing import Callable, Mapping

import jax
import jax.numpy as jnp
from flax import struct
from jax.experimental import rnn

from swaqjax.networks.lstm import LSTMCarry, lstm_sequence, reset_carry

KERNELS = ("cudnn", "reference")

# jax.default_matmul_precision values under which cuDNN must not use TF32
_FULL_F32 = ("highest", "float32", "F32_F32_F32")


@struct.dataclass
class SegmentLayout:
    """Where each step of a [T, B] window goes in the cuDNN batch of K slots
    (K = B * min(max_segments, T)).

    slot [T, B] int32: the slot (cuDNN sequence) holding step t of env b; >= K where the window
        does not fit (those steps are dropped by the scatters and read as zeros by the gathers).
    pos [T, B] int32: step t's position in its slot (steps since the segment began).
    lengths [K] int32: each slot's seq_length (>= 1; unused slots 1).
    count [] int32: segments in the window (B + resets at t >= 1); it fits iff count <= K.
    """

    slot: jax.Array
    pos: jax.Array
    lengths: jax.Array
    count: jax.Array


def segment_layout(resets: jax.Array, num_slots: int) -> SegmentLayout:
    """The layout of a window's segments, env-major, in `num_slots` slots. resets [T, B] bool."""
    T, B = resets.shape
    t = jnp.arange(T, dtype=jnp.int32)[:, None]
    starts = resets.astype(bool).at[0].set(True)  # [T, B]: a segment begins before step t
    slot = (jnp.cumsum(starts.T.reshape(-1), dtype=jnp.int32) - 1).reshape(B, T).T  # env-major
    began = jax.lax.cummax(jnp.where(starts, t, 0), axis=0)  # [T, B]: when t's segment began
    lengths = jnp.zeros((num_slots,), jnp.int32).at[slot].add(1, mode="drop")
    return SegmentLayout(slot=slot, pos=t - began, lengths=jnp.maximum(lengths, 1), count=slot[-1, -1] + 1)


def pack_weights(params: Mapping[str, jax.Array]) -> jax.Array:
    """{w_ih [D,4H], w_hh [H,4H], b_ih [4H], b_hh [4H]} -> cuDNN's flat vector for one layer
    (`jax.experimental.rnn` layout: W_ih [4H, D], W_hh [4H, H], b_ih, b_hh; gates i, f, g, o)."""
    return jnp.concatenate([params["w_ih"].T.reshape(-1), params["w_hh"].T.reshape(-1),
                            params["b_ih"], params["b_hh"]])


def cudnn_precision(setting: str | None) -> str:
    """The precision handed to cuDNN for a `jax.default_matmul_precision` setting: "highest"
    (no TF32) for "highest" / "float32" / "F32_F32_F32", "high" (TF32 allowed) otherwise."""
    return "highest" if setting in _FULL_F32 else "high"


def on_cuda() -> bool:
    """Whether this JAX backend can run the cuDNN kernel (a CUDA GPU)."""
    return jax.default_backend() in ("gpu", "cuda")


Kernel = Callable[..., tuple[jax.Array, jax.Array, jax.Array]]


def _cudnn_kernel(x, h0, c0, weights, lengths, input_size: int, hidden_size: int):
    return rnn.lstm(x, h0, c0, weights, lengths, input_size=input_size, hidden_size=hidden_size,
                    num_layers=1, dropout=0.0, bidirectional=False,
                    precision=cudnn_precision(jax.config.jax_default_matmul_precision))


def _reference_kernel(x, h0, c0, weights, lengths, input_size: int, hidden_size: int):
    w_ih, w_hh, b_ih, b_hh = rnn.unpack_lstm_weights(weights, input_size, hidden_size, 1, False)
    return rnn.lstm_ref(x, h0, c0, w_ih, w_hh, b_ih, b_hh, lengths, input_size, hidden_size, 1, 0.0, False)


_KERNELS: dict[str, Kernel] = {"cudnn": _cudnn_kernel, "reference": _reference_kernel}


def check_kernel(kernel: str) -> None:
    """ValueError unless `kernel` is one of KERNELS and can run here ("cudnn": a CUDA GPU)."""
    if kernel not in _KERNELS:
        raise ValueError(f"kernel must be one of {', '.join(KERNELS)}, got {kernel!r}")
    if kernel == "cudnn" and not on_cuda():
        raise ValueError(f"kernel='cudnn' needs a CUDA GPU (JAX's default backend is "
                         f"{jax.default_backend()!r}); use kernel='reference' elsewhere")


def kernel_call(kernel: str, x: jax.Array, h0: jax.Array, c0: jax.Array, weights: jax.Array,
                lengths: jax.Array) -> tuple[jax.Array, jax.Array, jax.Array]:
    """One call of a kernel on a cuDNN-layout batch of N sequences: x [N, T, D] (batch-major),
    h0, c0 [1, N, H], weights = pack_weights(...), lengths [N] int32 in 1..T.
    Returns (y [N, T, H], zeros after each length; h_n, c_n [1, N, H] at each last valid step)."""
    check_kernel(kernel)
    return _KERNELS[kernel](x, h0, c0, weights, lengths.astype(jnp.int32), x.shape[-1], h0.shape[-1])


def scan_lstm(params: Mapping[str, jax.Array], carry: LSTMCarry, xs: jax.Array,
              resets: jax.Array) -> tuple[LSTMCarry, jax.Array]:
    """`ScannedLSTM`'s recurrence as a pure function (the fallback; `lstm.lstm_sequence`):
    carry (c, h) [B, H], xs [T, B, D], resets [T, B] -> (carry after step T-1, hs [T, B, H])."""
    return lstm_sequence(params, carry, xs, resets)


def _segmented(kernel: Kernel, params, carry: LSTMCarry, xs: jax.Array, resets: jax.Array,
               layout: SegmentLayout, num_slots: int) -> tuple[LSTMCarry, jax.Array]:
    """The window as one kernel call over `num_slots` left-aligned segments (exact if it fits)."""
    T, B, D = xs.shape
    H = params["w_hh"].shape[0]
    c, h = reset_carry(carry, resets[0])  # a reset at t = 0 starts the first segment from zeros
    first = layout.slot[0]  # [B]: each env's first slot; the others start from zeros
    h0 = jnp.zeros((num_slots, H), h.dtype).at[first].set(h, mode="drop", unique_indices=True)
    c0 = jnp.zeros((num_slots, H), c.dtype).at[first].set(c, mode="drop", unique_indices=True)
    x = jnp.zeros((num_slots, T, D), xs.dtype).at[layout.slot, layout.pos].set(
        xs, mode="drop", unique_indices=True)  # [K, T, D], batch-major, zero padding
    y, h_n, c_n = kernel(x, h0[None], c0[None], pack_weights(params), layout.lengths, D, H)
    hs = y.at[layout.slot, layout.pos].get(mode="fill", fill_value=0, unique_indices=True)  # [T, B, H]
    last = layout.slot[-1]  # [B]: each env's last slot holds its final carry
    take = dict(mode="fill", fill_value=0, unique_indices=True)
    return (c_n[0].at[last].get(**take), h_n[0].at[last].get(**take)), hs


def segmented_lstm(params: Mapping[str, jax.Array], carry: LSTMCarry, xs: jax.Array, resets: jax.Array,
                   *, max_segments: int = 4, kernel: str = "cudnn") -> tuple[LSTMCarry, jax.Array]:
    """`ScannedLSTM`'s result, with the recurrence in one cuDNN (or reference) LSTM call.

    params {w_ih [D,4H], w_hh [H,4H], b_ih [4H], b_hh [4H]} (lstm.py's layout); carry (c, h)
    each [B, H]; xs [T, B, D]; resets [T, B] bool, resets[t] zeroes an env's carry before step t.
    Returns (carry (c, h) after the last step, hs [T, B, H]), equal to `scan_lstm`.
    max_segments: slots per env on average (see the module docstring); a window with more than
    B * max_segments segments runs `scan_lstm` instead (exact, through `jax.lax.cond`).
    kernel: "cudnn" (CUDA GPU) or "reference" (`jax.experimental.rnn.lstm_ref`, any backend).
    Jit-able, differentiable in params, carry and xs.
    """
    check_kernel(kernel)
    if isinstance(max_segments, bool) or not isinstance(max_segments, int) or max_segments < 1:
        raise ValueError(f"max_segments must be an int >= 1, got {max_segments!r}")
    T, B = resets.shape
    if xs.shape[:2] != (T, B):
        raise ValueError(f"xs [T, B, D] and resets [T, B] disagree: {xs.shape} vs {resets.shape}")
    num_slots = B * min(max_segments, T)  # T segments per env is the most a window can hold
    layout = segment_layout(resets, num_slots)
    run = _KERNELS[kernel]
    carry, resets = tuple(carry), resets.astype(bool)
    if max_segments >= T:
        return _segmented(run, params, carry, xs, resets, layout, num_slots)
    return jax.lax.cond(
        layout.count <= num_slots,
        lambda p, cr, x, r: _segmented(run, p, cr, x, r, layout, num_slots),
        scan_lstm,
        params, carry, xs, resets)
