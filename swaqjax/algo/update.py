"""The PPO + reconstruction update: epochs of minibatches of whole env sequences.

    L = L_PPO + lambda_rec * mean (W (y_{t+1} - y_hat_{t+1}))^2 [+ vae_beta * mean KL],   W = 1 / std of the target

(the KL term only for actors with a variational latent, `ActorOutput.latent_kl`: DWAQ).

Three named levels (STYLE 10): `update` (one iteration: epochs) -> `_epoch` (shuffled
minibatches over envs) -> `_minibatch` (loss, gradient, adaptive-KL learning rate, step).
Each minibatch replays its envs' whole T-step sequences from the hidden state stored at the
start of the rollout (truncated BPTT), resetting at `is_first`; `ppo.recurrence` chooses how the
LSTMs' loops run (`_lstm_outputs`: one scan per network, one for both, or cuDNN), not what they compute.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import optax

from swaqjax.algo import losses as L
from swaqjax.algo.rollout import Policy
from swaqjax.settings import PPOConfig
from swaqjax.methods import actor_obs
from swaqjax.networks.critic import RecurrentCritic
from swaqjax.networks.cudnn_lstm import segmented_lstm
from swaqjax.networks.dwaq import LATENT_RNG
from swaqjax.networks.lstm import lstm_sequence, lstm_sequences
from swaqjax.networks.swaq import RecurrentActor
from swaqjax.types import Transition

LOSS_KEYS = ("loss/total", "loss/policy", "loss/value", "loss/entropy", "loss/recon", "ppo/kl", "ppo/learning_rate",
             "ppo/grad_norm")


class Batch(NamedTuple):
    """One iteration's learning data; every leaf [T, N, ...] except the carries [N, ...]."""

    traj: Transition
    advantages: jax.Array
    returns: jax.Array
    actor_carry: Any  # carries at the start of the rollout
    critic_carry: Any


def make_optimizer(cfg: PPOConfig) -> optax.GradientTransformation:
    """Global-norm clip + Adam direction; the (adaptive) learning rate is applied in `_minibatch`."""
    return optax.chain(optax.clip_by_global_norm(cfg.max_grad_norm), optax.scale_by_adam(eps=1e-8))


def _lstm_outputs(params: dict, policy: Policy, batch: Batch, actor_in: jax.Array, cfg: PPOConfig) -> dict:
    """The replayed LSTM outputs of the actor and the critic where they have one, computed as
    `cfg.recurrence` says: {"actor": hs [T, N, H], "critic": hs [T, N, H_c]} (a key per LSTM
    network; empty for networks without one). Every choice gives the values `ScannedLSTM` gives."""
    tr = batch.traj
    seqs = {}  # network -> (lstm params, carry at the rollout's start, inputs [T, N, D])
    if isinstance(policy.actor, RecurrentActor):
        seqs["actor"] = (params["actor"]["params"]["lstm"], batch.actor_carry, actor_in)
    if isinstance(policy.critic, RecurrentCritic):
        seqs["critic"] = (params["critic"]["params"]["lstm"], batch.critic_carry, tr.obs["critic"])
    if not seqs:
        return {}
    if cfg.recurrence == "cudnn":  # a CUDA GPU: build_trainer refuses it elsewhere
        return {k: segmented_lstm(p, c, x, tr.is_first, max_segments=cfg.cudnn_max_segments)[1]
                for k, (p, c, x) in seqs.items()}
    opts = {"unroll": cfg.scan_unroll, "hoist_input": cfg.hoist_input}
    if cfg.recurrence == "fused":
        outs = lstm_sequences(*zip(*seqs.values()), tr.is_first, **opts)
        return {k: hs for k, (_, hs) in zip(seqs, outs)}
    return {k: lstm_sequence(p, c, x, tr.is_first, **opts)[1] for k, (p, c, x) in seqs.items()}


def loss_fn(params: dict, policy: Policy, batch: Batch, old_log_std: jax.Array, recon_index: jax.Array,
            recon_weight: jax.Array, cfg: PPOConfig, key: jax.Array | None = None):
    """Total loss on a minibatch and its parts. `recon_index` [Y'] selects the method's target dims;
    `key` feeds the actor's "latent" rng stream (the reparameterised sample of a variational
    estimator; required by those actors, unused by the others)."""
    tr = batch.traj
    rngs = {LATENT_RNG: key} if key is not None else {}
    actor_in = actor_obs(policy.method, tr.obs)
    hidden = _lstm_outputs(params, policy, batch, actor_in, cfg)
    a_kw = {"hidden": hidden["actor"]} if "actor" in hidden else {}
    c_kw = {"hidden": hidden["critic"]} if "critic" in hidden else {}
    _, out = policy.actor.apply(params["actor"], batch.actor_carry, actor_in, tr.is_first, rngs=rngs, **a_kw)
    _, values = policy.critic.apply(params["critic"], batch.critic_carry, tr.obs["critic"], tr.is_first, **c_kw)
    log_prob = L.gaussian_log_prob(out.mean, out.log_std, tr.action)
    l_policy = L.policy_loss(log_prob, tr.log_prob, batch.advantages, cfg.clip_eps)
    l_value = L.value_loss(values, tr.value, batch.returns, cfg.clip_eps, cfg.clip_value)
    entropy = jnp.mean(L.gaussian_entropy(out.log_std, log_prob.shape))
    total = l_policy + cfg.value_coef * l_value - cfg.entropy_coef * entropy
    recon_err = jnp.zeros(tr.target.shape[-1])
    l_recon = jnp.zeros(())
    if out.recon is not None:
        target = jnp.take(tr.target, recon_index, axis=-1)
        l_recon, per_dim = L.reconstruction_loss(out.recon, target, recon_weight)
        total = total + cfg.lambda_rec * l_recon
        recon_err = recon_err.at[recon_index].set(per_dim)
    latent = {}
    if out.latent_kl is not None:
        latent["loss/latent_kl"] = jnp.mean(out.latent_kl)
        total = total + cfg.vae_beta * latent["loss/latent_kl"]
    kl = jnp.mean(L.gaussian_kl(jax.lax.stop_gradient(tr.mean), old_log_std,
                                jax.lax.stop_gradient(out.mean), jax.lax.stop_gradient(out.log_std)))
    parts = {"loss/total": total, "loss/policy": l_policy, "loss/value": l_value, "loss/entropy": entropy,
             "loss/recon": l_recon, "ppo/kl": kl, **latent}
    return total, (parts, recon_err)


def adapt_learning_rate(lr: jax.Array, kl: jax.Array, cfg: PPOConfig) -> jax.Array:
    """rsl_rl's adaptive schedule: /1.5 when KL > 2 desired, x1.5 when KL < desired / 2."""
    if cfg.schedule != "adaptive":
        return lr
    lr = jnp.where(kl > 2.0 * cfg.desired_kl, lr / 1.5, lr)
    lr = jnp.where((kl < 0.5 * cfg.desired_kl) & (kl > 0.0), lr * 1.5, lr)
    return jnp.clip(lr, cfg.lr_min, cfg.lr_max)


class UpdateCarry(NamedTuple):
    params: dict
    opt_state: Any
    learning_rate: jax.Array
    rng: jax.Array


def _minibatch(carry: UpdateCarry, mb: Batch, key: jax.Array, policy: Policy, optimizer, old_log_std, recon_index,
               recon_weight, cfg: PPOConfig):
    grads, (parts, recon_err) = jax.grad(loss_fn, has_aux=True)(
        carry.params, policy, mb, old_log_std, recon_index, recon_weight, cfg, key)
    lr = adapt_learning_rate(carry.learning_rate, parts["ppo/kl"], cfg)
    updates, opt_state = optimizer.update(grads, carry.opt_state, carry.params)
    params = cap_action_std(jax.tree.map(lambda p, u: p - lr * u, carry.params, updates), cfg.max_action_std)
    parts = dict(parts, **{"ppo/learning_rate": lr, "ppo/grad_norm": optax.global_norm(grads)})
    return UpdateCarry(params, opt_state, lr, carry.rng), (parts, recon_err)


def cap_action_std(params: dict, max_std: float) -> dict:
    """`params` with the actor's log_std [A] projected onto <= log(max_std) (`ppo.max_action_std`);
    unchanged for max_std = 0. A projection after the step, not a clamp in the forward pass: a
    clamped joint would get no gradient at all, while a projected one is lowered by the policy
    gradient as soon as that outweighs the entropy bonus."""
    if max_std <= 0:
        return params
    actor = params["actor"]["params"]
    capped = jnp.minimum(actor["log_std"], jnp.log(max_std))
    return {**params, "actor": {**params["actor"], "params": {**actor, "log_std": capped}}}


def _select_envs(batch: Batch, idx: jax.Array) -> Batch:
    """The sub-batch of env indices `idx` (time axis kept whole)."""
    return Batch(
        traj=jax.tree.map(lambda x: x[:, idx], batch.traj),
        advantages=batch.advantages[:, idx],
        returns=batch.returns[:, idx],
        actor_carry=jax.tree.map(lambda x: x[idx], batch.actor_carry),
        critic_carry=jax.tree.map(lambda x: x[idx], batch.critic_carry),
    )


def _epoch(carry: UpdateCarry, _, batch: Batch, policy: Policy, optimizer, old_log_std, recon_index, recon_weight,
           cfg: PPOConfig):
    rng, k_perm = jax.random.split(carry.rng)
    n = batch.advantages.shape[1]
    perm = jax.random.permutation(k_perm, n).reshape(cfg.num_minibatches, n // cfg.num_minibatches)
    # one key per minibatch for the actor's latent samples, folded off the permutation key so
    # that the permutations (and every method without latent samples) stay what they were
    keys = jax.random.split(jax.random.fold_in(k_perm, 1), cfg.num_minibatches)

    def body(c, inp):
        idx, key = inp
        return _minibatch(c, _select_envs(batch, idx), key, policy, optimizer, old_log_std, recon_index, recon_weight,
                          cfg)

    return jax.lax.scan(body, carry._replace(rng=rng), (perm, keys))


def update(carry: UpdateCarry, batch: Batch, policy: Policy, optimizer, recon_index: jax.Array,
           recon_weight: jax.Array, cfg: PPOConfig) -> tuple[UpdateCarry, dict[str, jax.Array], jax.Array]:
    """`num_epochs` epochs x `num_minibatches` minibatches. Returns (carry, mean loss metrics,
    mean per-dim reconstruction squared error [Y] of the last epoch)."""
    old_log_std = jax.lax.stop_gradient(carry.params["actor"]["params"]["log_std"])

    def epoch(c, x):
        return _epoch(c, x, batch, policy, optimizer, old_log_std, recon_index, recon_weight, cfg)

    carry, (parts, recon_err) = jax.lax.scan(epoch, carry, None, length=cfg.num_epochs)
    metrics = {k: jnp.mean(v) for k, v in parts.items()}
    metrics["ppo/learning_rate"] = carry.learning_rate
    return carry, metrics, jnp.mean(recon_err[-1], axis=0)
