"""SWAQ actor: a recurrent policy on proprioception with a training-only reconstruction decoder.

    obs [T, B, D] -> lstm (ScannedLSTM 256) -> trunk Dense 256 + ELU = h_t
        h_t -> head_0 Dense 256 + ELU -> head_1 Dense 128 + ELU -> mean Dense A     (deployed)
        h_t -> decoder_0 Dense 128 + ELU -> decoder_1 Dense 256 + ELU -> decoder_out Dense Y
                                                                  = y_hat_{t+1}  (training only)
    log_std [A]: state-independent parameter, init `init_log_std`.

Submodule / parameter names (top level of `params`):
    lstm/{w_ih, w_hh, b_ih, b_hh}, trunk/{kernel, bias}, head_{i}/{kernel, bias},
    mean/{kernel, bias}, decoder_{i}/{kernel, bias}, decoder_out/{kernel, bias}, log_std.
No decoder_* params exist when `target_dim == 0`.

The reconstruction path shares only lstm + trunk with the policy, so a loss on `recon` has
zero gradient on head_*, mean, log_std (and on any critic) by construction.

Dense layers are initialised like `torch.nn.Linear` (kernel and bias ~ U(-1/sqrt(fan_in),
1/sqrt(fan_in))), so the whole actor matches an rsl_rl-style PyTorch network at init.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any, Optional, Sequence

import flax.linen as nn
import jax
import jax.numpy as jnp
from flax import struct

from swaqjax.networks.lstm import LSTMCarry, ScannedLSTM, zero_carry

DECODER_PREFIX = "decoder_"
# submodules that exist for training only and are dropped from the deployed policy: the
# reconstruction decoders (SWAQ, DWAQ) and the posterior variance heads of DWAQ's estimator
TRAINING_ONLY_PREFIXES = (DECODER_PREFIX, "logvar_")


def _torch_uniform(fan_in: int):
    bound = 1.0 / math.sqrt(fan_in)

    def init(key, shape, dtype=jnp.float32):
        return jax.random.uniform(key, shape, dtype, -bound, bound)

    return init


class TorchDense(nn.Module):
    """`nn.Dense` with PyTorch's `nn.Linear` init. x [..., in] -> [..., features].
    Params: `kernel` [in, features] (= torch weight.T), `bias` [features]."""

    features: int

    @nn.compact
    def __call__(self, x: jax.Array) -> jax.Array:
        init = _torch_uniform(x.shape[-1])
        kernel = self.param("kernel", init, (x.shape[-1], self.features))
        bias = self.param("bias", init, (self.features,))
        return x @ kernel + bias


@struct.dataclass
class ActorOutput:
    """What an actor returns for a [T, B] block.

    mean [T, B, A]: action mean; log_std [A]: log standard deviation (state independent);
    recon [T, B, Y] or None: the decoder's prediction y_hat_{t+1} (None without decoder or on
    the deployed path); features: dict of intermediate activations for linear probes
    (RecurrentActor: "trunk" [T,B,256], "hidden1" [T,B,256], "hidden2" [T,B,128]);
    latent_kl [T, B] or None: KL(q(z | history) || N(0, I)) of a variational latent (DWAQ's
    estimator; None for the other actors and on the deployed path), weighted by ppo.vae_beta.
    """

    mean: jax.Array
    log_std: jax.Array
    recon: Optional[jax.Array]
    features: dict
    latent_kl: Optional[jax.Array] = None


class RecurrentActor(nn.Module):
    """The SWAQ actor.

    `__call__(carry, obs[T,B,D], resets[T,B]) -> (carry, ActorOutput)`; carry = (c, h) each
    [B, lstm_size]; `resets[t]` zeroes an env's carry before step t. `hidden=hs` [T, B, lstm_size]
    skips the LSTM and runs the rest on its outputs `hs` (computed with the `lstm` params by
    `lstm_sequence` or `lstm_sequences`); the carry is then returned as given.
    `policy(carry, obs, resets)`: the deployed path only (no decoder evaluated, recon None).
    """

    num_actions: int
    target_dim: int = 0
    lstm_size: int = 256
    trunk_size: int = 256
    head_sizes: Sequence[int] = (256, 128)
    decoder_sizes: Sequence[int] = (128, 256)
    init_log_std: float = 0.0

    @nn.compact
    def __call__(
        self, carry: LSTMCarry, obs: jax.Array, resets: jax.Array, decode: bool = True,
        hidden: Optional[jax.Array] = None,
    ) -> tuple[LSTMCarry, ActorOutput]:
        if hidden is None:
            carry, hs = ScannedLSTM(self.lstm_size, name="lstm")(carry, obs, resets)
        else:  # the LSTM's outputs [T, B, lstm_size], computed outside (the update's `recurrence`)
            hs = hidden
        trunk = nn.elu(TorchDense(self.trunk_size, name="trunk")(hs))
        features = {"trunk": trunk}
        x = trunk
        for i, size in enumerate(self.head_sizes):
            x = nn.elu(TorchDense(size, name=f"head_{i}")(x))
            features[f"hidden{i + 1}"] = x
        mean = TorchDense(self.num_actions, name="mean")(x)
        log_std = self.param(
            "log_std", nn.initializers.constant(self.init_log_std), (self.num_actions,)
        )
        recon = None
        if decode and self.target_dim > 0:
            y = trunk
            for i, size in enumerate(self.decoder_sizes):
                y = nn.elu(TorchDense(size, name=f"{DECODER_PREFIX}{i}")(y))
            recon = TorchDense(self.target_dim, name=f"{DECODER_PREFIX}out")(y)
        return carry, ActorOutput(mean=mean, log_std=log_std, recon=recon, features=features)

    def policy(
        self, carry: LSTMCarry, obs: jax.Array, resets: jax.Array
    ) -> tuple[LSTMCarry, ActorOutput]:
        """Deployed path: `actor.apply(params, carry, obs, resets, method=RecurrentActor.policy)`.
        Works with the full training params or with `deployed_params(params)`."""
        return self(carry, obs, resets, decode=False)

    def initialize_carry(self, batch: int) -> LSTMCarry:
        """Zero carry (c, h), each [batch, lstm_size]."""
        return zero_carry(batch, self.lstm_size)


class MLPActor(nn.Module):
    """The `mlp` baseline: obs -> layer_0..n (ELU) -> mean; log_std param. No memory.

    Same signature as `RecurrentActor`: `__call__(carry=(), obs[T,B,D], resets[T,B]) ->
    ((), ActorOutput)` (resets ignored, recon None); works on any leading shape.
    features: "hidden1".."hidden{n}" = outputs of layer_0..layer_{n-1}.
    """

    num_actions: int
    sizes: Sequence[int] = (256, 256, 128)
    init_log_std: float = 0.0

    @nn.compact
    def __call__(
        self, carry: tuple, obs: jax.Array, resets: Any = None, decode: bool = True
    ) -> tuple[tuple, ActorOutput]:
        del resets, decode
        x = obs
        features = {}
        for i, size in enumerate(self.sizes):
            x = nn.elu(TorchDense(size, name=f"layer_{i}")(x))
            features[f"hidden{i + 1}"] = x
        mean = TorchDense(self.num_actions, name="mean")(x)
        log_std = self.param(
            "log_std", nn.initializers.constant(self.init_log_std), (self.num_actions,)
        )
        return (), ActorOutput(mean=mean, log_std=log_std, recon=None, features=features)

    def policy(self, carry: tuple, obs: jax.Array, resets: Any = None) -> tuple[tuple, ActorOutput]:
        return self(carry, obs, resets)

    def initialize_carry(self, batch: int) -> tuple:
        return ()


def is_decoder_name(name: str) -> bool:
    """True for the reconstruction decoder submodules (decoder_0, ..., decoder_out)."""
    return name.startswith(DECODER_PREFIX)


def is_training_only_name(name: str) -> bool:
    """True for every submodule the deployed policy drops (`TRAINING_ONLY_PREFIXES`: the
    decoders, and DWAQ's posterior variance heads logvar_vel / logvar_latent)."""
    return name.startswith(TRAINING_ONLY_PREFIXES)


def deployed_params(variables: dict) -> dict:
    """Drop the training-only parts from actor params. Accepts `{"params": {...}}` or the inner
    dict; returns the same nesting. The result runs the actor's `policy` method unchanged."""
    if "params" in variables and isinstance(variables["params"], Mapping) and "log_std" not in variables:
        return {**variables, "params": deployed_params(variables["params"])}
    return {k: v for k, v in variables.items() if not is_training_only_name(k)}
