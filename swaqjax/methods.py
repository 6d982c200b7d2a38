"""The methods compared in the paper: a visible registry and the networks each one builds.

Reconstruction targets. The env always produces the full target vector

    y = [velocity (3), observation (obs dim), height_scan (num_scan)]        # [..., Y_full]

(in that order, group sizes given by `target_dims`). A method reconstructs the concatenation of
its `recon_groups`, in that same canonical order, whatever order they are listed in: its
decoder output has size `sum(target_dims[g] for g in recon_groups)` and
`select_targets(method, target_dims, y)` (built from `target_slices`) cuts that out of y.

    m = get_method("swaq_no_terrain")
    actor, critic = make_networks(m, NetworkConfig(), num_actions, target_dims)
    y_m = select_targets(m, target_dims, y)                 # [..., 3 + obs dim]
"""

from __future__ import annotations

import dataclasses
from typing import Mapping, Union

import jax.numpy as jnp

from swaqjax.config import NetworkConfig
from swaqjax.networks import MLPActor, MLPCritic, RecurrentActor, RecurrentCritic

TARGET_GROUPS = ("velocity", "observation", "height_scan")  # the order of y
ACTORS = ("lstm", "mlp")
CRITICS = ("lstm", "mlp")


@dataclasses.dataclass(frozen=True)
class Method:
    """One method.

    actor: "lstm" (RecurrentActor) or "mlp" (MLPActor).
    actor_inputs: observation keys concatenated (in this order, last axis) for the actor.
    recon_groups: subset of TARGET_GROUPS reconstructed by the decoder; () means no decoder.
    critic: "lstm" (RecurrentCritic) or "mlp" (MLPCritic).
    critic_inputs: observation keys concatenated for the critic.
    """

    name: str
    actor: str
    actor_inputs: tuple[str, ...]
    recon_groups: tuple[str, ...]
    critic: str = "lstm"
    critic_inputs: tuple[str, ...] = ("critic",)
    description: str = ""

    def __post_init__(self):
        if self.actor not in ACTORS:
            raise ValueError(f"method {self.name!r}: actor {self.actor!r} not in {ACTORS}")
        if self.critic not in CRITICS:
            raise ValueError(f"method {self.name!r}: critic {self.critic!r} not in {CRITICS}")
        bad = [g for g in self.recon_groups if g not in TARGET_GROUPS]
        if bad:
            raise ValueError(f"method {self.name!r}: unknown recon groups {bad}; known: {TARGET_GROUPS}")
        if self.recon_groups and self.actor != "lstm":
            raise ValueError(f"method {self.name!r}: a decoder needs the lstm actor")

    @property
    def groups(self) -> tuple[str, ...]:
        """recon_groups in the canonical order of y."""
        return tuple(g for g in TARGET_GROUPS if g in self.recon_groups)

    @property
    def has_decoder(self) -> bool:
        return bool(self.recon_groups)


METHODS: dict[str, Method] = {
    m.name: m
    for m in (
        Method("swaq", "lstm", ("policy",), ("velocity", "observation", "height_scan"),
               description="SWAQ: LSTM actor on proprioception, reconstructs velocity, next "
                           "observation and height scan"),
        Method("swaq_no_terrain", "lstm", ("policy",), ("velocity", "observation"),
               description="ablation: no height-scan target"),
        Method("swaq_no_state", "lstm", ("policy",), ("height_scan",),
               description="ablation: only the height-scan target"),
        Method("swaq_no_recon", "lstm", ("policy",), (),
               description="ablation: no decoder (plain recurrent PPO)"),
        Method("mlp", "mlp", ("policy",), (),
               description="baseline: MLP actor on proprioception, LSTM critic"),
        Method("lstm_heightmap", "lstm", ("policy", "height_scan"), (),
               description="oracle: LSTM actor that also sees the height scan"),
    )
}


def get_method(name: Union[str, Method]) -> Method:
    """The registered `Method` called `name` (a `Method` is returned unchanged)."""
    if isinstance(name, Method):
        return name
    if name not in METHODS:
        raise ValueError(f"unknown method {name!r}; known methods: {', '.join(METHODS)}")
    return METHODS[name]


def target_slices(method: Union[str, Method], target_dims: Mapping[str, int]) -> dict[str, slice]:
    """group -> slice into the FULL target vector y = [velocity, observation, height_scan], for
    the method's groups only (canonical order). `target_dims` must name all three groups."""
    method = get_method(method)
    missing = [g for g in TARGET_GROUPS if g not in target_dims]
    if missing:
        raise ValueError(f"target_dims lacks {missing}; needs all of {TARGET_GROUPS}")
    starts, pos = {}, 0
    for g in TARGET_GROUPS:
        starts[g] = slice(pos, pos + int(target_dims[g]))
        pos += int(target_dims[g])
    return {g: starts[g] for g in method.groups}


def target_dim(method: Union[str, Method], target_dims: Mapping[str, int]) -> int:
    """Decoder output size: the summed sizes of the method's groups (0: no decoder)."""
    method = get_method(method)
    return sum(int(target_dims[g]) for g in method.groups)


def select_targets(method: Union[str, Method], target_dims: Mapping[str, int], y: jnp.ndarray) -> jnp.ndarray:
    """y [..., Y_full] -> the method's targets [..., target_dim] (groups concatenated in order)."""
    sl = target_slices(method, target_dims)
    if not sl:
        return y[..., :0]
    return jnp.concatenate([y[..., s] for s in sl.values()], axis=-1)


def actor_obs(method: Union[str, Method], obs: Mapping[str, jnp.ndarray]) -> jnp.ndarray:
    """Concatenate the method's actor inputs on the last axis (a name, a `Method`, or any object
    with `actor_inputs`)."""
    method = get_method(method) if isinstance(method, str) else method
    return jnp.concatenate([obs[k] for k in method.actor_inputs], axis=-1)


def critic_obs(method: Union[str, Method], obs: Mapping[str, jnp.ndarray]) -> jnp.ndarray:
    """Concatenate the method's critic inputs on the last axis."""
    method = get_method(method)
    return jnp.concatenate([obs[k] for k in method.critic_inputs], axis=-1)


def make_networks(
    method: Union[str, Method],
    net_cfg: NetworkConfig,
    num_actions: int,
    target_dims: Mapping[str, int],
):
    """(actor_module, critic_module) for `method`. Both take `(carry, obs[T,B,D], resets[T,B])`;
    MLP modules use the empty carry `()`. The actor's decoder size is `target_dim(method, ...)`."""
    method = get_method(method)
    if method.actor == "lstm":
        actor = RecurrentActor(
            num_actions=num_actions,
            target_dim=target_dim(method, target_dims) if method.has_decoder else 0,
            lstm_size=net_cfg.lstm_size,
            trunk_size=net_cfg.trunk_size,
            head_sizes=tuple(net_cfg.head_sizes),
            decoder_sizes=tuple(net_cfg.decoder_sizes),
            init_log_std=net_cfg.init_log_std,
        )
    else:
        actor = MLPActor(num_actions=num_actions, sizes=tuple(net_cfg.mlp_sizes),
                         init_log_std=net_cfg.init_log_std)
    if method.critic == "lstm":
        critic = RecurrentCritic(lstm_size=net_cfg.critic_lstm_size, sizes=tuple(net_cfg.critic_sizes))
    else:
        critic = MLPCritic(sizes=tuple(net_cfg.critic_sizes))
    return actor, critic
