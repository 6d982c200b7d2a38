"""How the update replays the LSTMs (`ppo.recurrence`, `ppo.scan_unroll`, `ppo.hoist_input`) changes
the loops, never the values: the sequence functions equal `ScannedLSTM` with resets inside the
window, and the update's loss and gradient under every choice equal those of the default scan.

Cost: tiny networks (8 units), a synthetic batch (no env), one jitted loss+gradient per variant.
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from swaqjax import config as C
from swaqjax.algo import update as U
from swaqjax.algo.rollout import Policy
from swaqjax.methods import get_method, make_networks, target_dim
from swaqjax.networks.lstm import ScannedLSTM, lstm_sequence, lstm_sequences
from swaqjax.settings import NetworkConfig, PPOConfig
from swaqjax.types import Transition

T, B, H = 6, 4, 8
# envs 0 and 1 start from the stored carry (env 0 never resets, env 1 restarts at t = 2); env 2
# restarts at t = 0, 1 and 4; env 3 at every step
RESETS = np.zeros((T, B), bool)
RESETS[0, 2:] = True
RESETS[2, 1] = RESETS[1, 2] = RESETS[4, 2] = True
RESETS[:, 3] = True


def _lstm(d: int, seed: int):
    rng = np.random.default_rng(seed)
    xs = jnp.asarray(rng.normal(size=(T, B, d)), jnp.float32)
    carry = tuple(jnp.asarray(rng.normal(size=(B, H)), jnp.float32) for _ in range(2))
    mod = ScannedLSTM(H)
    params = mod.init(jax.random.key(seed), carry, xs, jnp.asarray(RESETS))
    return mod, params, carry, xs


@pytest.mark.parametrize("unroll,hoist", [(1, True), (3, False), (4, True)])
def test_lstm_sequence_equals_the_scanned_module(unroll, hoist):
    mod, params, carry, xs = _lstm(5, 0)
    want_carry, want_hs = mod.apply(params, carry, xs, jnp.asarray(RESETS))
    got_carry, got_hs = lstm_sequence(params["params"], carry, xs, jnp.asarray(RESETS), unroll=unroll,
                                      hoist_input=hoist)
    np.testing.assert_allclose(got_hs, want_hs, atol=1e-6)
    for g, w in zip(got_carry, want_carry):
        np.testing.assert_allclose(g, w, atol=1e-6)


def test_several_lstms_in_one_scan_equal_each_alone():
    """Two LSTMs of different input sizes (the actor's and the critic's) in one loop: each one's
    outputs and final carry are what it computes alone, for both the plain and the hoisted step."""
    resets = jnp.asarray(RESETS)
    nets = [_lstm(3, 1), _lstm(7, 2)]
    alone = [m.apply(p, c, x, resets) for m, p, c, x in nets]
    for hoist in (False, True):
        together = lstm_sequences([p["params"] for _, p, _, _ in nets], [c for _, _, c, _ in nets],
                                  [x for *_, x in nets], resets, unroll=2, hoist_input=hoist)
        for (got_carry, got_hs), (want_carry, want_hs) in zip(together, alone):
            np.testing.assert_allclose(got_hs, want_hs, atol=1e-6)
            for g, w in zip(got_carry, want_carry):
                np.testing.assert_allclose(g, w, atol=1e-6)


# ============================================================================ the update's loss
NET = NetworkConfig(lstm_size=H, trunk_size=H, head_sizes=(H,), decoder_sizes=(H,), critic_lstm_size=H,
                    critic_sizes=(H,))
DIMS = {"policy": 5, "critic": 9, "height_scan": 4}
TARGET_DIMS = {"velocity": 3, "observation": DIMS["policy"], "height_scan": DIMS["height_scan"]}
NUM_ACTIONS = 3


def _policy_and_batch(method_name: str):
    method = get_method(method_name)
    actor, critic = make_networks(method, NET, NUM_ACTIONS, TARGET_DIMS, DIMS)
    policy = Policy(actor, critic, method)
    keys = jax.random.split(jax.random.key(3), 8)
    obs = {k: jax.random.normal(kk, (T, B, n)) for (k, n), kk in zip(DIMS.items(), keys)}
    first = jnp.asarray(RESETS)
    a_in = jnp.concatenate([obs[k] for k in method.actor_inputs], -1)
    a_carry, c_carry = actor.initialize_carry(B), critic.initialize_carry(B)
    params = {"actor": actor.init(keys[3], a_carry, a_in, first), "critic": critic.init(keys[4], c_carry,
                                                                                          obs["critic"], first)}
    # a carry at the window's start that is not zero, as after an earlier rollout
    a_carry = jax.tree.map(lambda x: 0.5 * jax.random.normal(keys[5], x.shape), a_carry)
    y = sum(TARGET_DIMS.values())
    traj = Transition(obs=obs, is_first=first, action=jax.random.normal(keys[6], (T, B, NUM_ACTIONS)),
                      log_prob=jnp.zeros((T, B)), value=jnp.zeros((T, B)), mean=jnp.zeros((T, B, NUM_ACTIONS)),
                      reward=jnp.zeros((T, B)), terminated=jnp.zeros((T, B), bool), truncated=jnp.zeros((T, B), bool),
                      target=jax.random.normal(keys[7], (T, B, y)))
    adv = jax.random.normal(keys[0], (T, B))
    batch = U.Batch(traj, adv, adv + 1.0, a_carry, c_carry)
    index = jnp.arange(target_dim(method, TARGET_DIMS)) if method.has_decoder else jnp.zeros((0,), jnp.int32)
    return policy, params, batch, index


def _loss_and_grad(method_name: str, ppo: PPOConfig):
    policy, params, batch, index = _policy_and_batch(method_name)
    weight = jnp.ones(index.shape)

    def loss(p):
        return U.loss_fn(p, policy, batch, p["actor"]["params"]["log_std"], index, weight, ppo)[0]

    return jax.jit(jax.value_and_grad(loss))(params)


# the reference: one plain lax.scan per LSTM, a step per loop trip (the default until the
# twenty-ninth session); the plain fused loop, without hoisting or unrolling, is held to it in
# test_several_lstms_in_one_scan_equal_each_alone
SCAN = dict(recurrence="scan", hoist_input=False, scan_unroll=1)
VARIANTS = [{"recurrence": "fused", "hoist_input": True, "scan_unroll": 3},
            {"recurrence": "scan", "hoist_input": True, "scan_unroll": 6},
            {},  # the default: fused, hoisted, unrolled past the T = 6 steps (24)
            {"recurrence": "fused", "hoist_input": False, "scan_unroll": 24}]


@pytest.mark.parametrize("method,variants", [("swaq", VARIANTS), ("mlp", VARIANTS[:1])])
def test_every_recurrence_gives_the_scans_loss_and_gradient(method, variants):
    """SWAQ (LSTM actor and critic) and the MLP baseline (an LSTM critic alone): the loss and every
    parameter's gradient under each variant equal those of `recurrence=scan`."""
    assert PPOConfig().recurrence == "fused" and PPOConfig().scan_unroll == 24 and PPOConfig().hoist_input
    want_loss, want_grad = _loss_and_grad(method, PPOConfig(**SCAN))
    assert np.isfinite(want_loss) and any(float(jnp.abs(g).max()) > 0 for g in jax.tree.leaves(want_grad))
    for variant in variants:
        loss, grad = _loss_and_grad(method, dataclasses.replace(PPOConfig(), **variant))
        np.testing.assert_allclose(loss, want_loss, rtol=1e-5, err_msg=str(variant))
        jax.tree.map(lambda g, w: np.testing.assert_allclose(g, w, atol=1e-5, err_msg=str(variant)), grad, want_grad)


def test_the_replayed_lstm_is_the_one_the_loss_reads():
    """Guard against a variant that computes the outputs but never feeds them to the heads: the
    replay's hidden state depends on the carry stored at the rollout's start."""
    policy, params, batch, index = _policy_and_batch("swaq")
    ppo = dataclasses.replace(PPOConfig(), recurrence="fused")
    weight = jnp.ones(index.shape)
    loss = U.loss_fn(params, policy, batch, params["actor"]["params"]["log_std"], index, weight, ppo)[0]
    moved = batch._replace(actor_carry=jax.tree.map(lambda x: x + 1.0, batch.actor_carry))
    loss_moved = U.loss_fn(params, policy, moved, params["actor"]["params"]["log_std"], index, weight, ppo)[0]
    assert abs(float(loss_moved) - float(loss)) > 1e-4


@pytest.mark.skipif(jax.default_backend() == "gpu", reason="cuDNN runs here")
def test_cudnn_off_a_gpu_says_what_to_use():
    from swaqjax.train import build_trainer

    cfg = C.apply_overrides(C.preset("go1", name="smoke"), ["env.num_envs=4", "ppo.recurrence=cudnn"])
    with pytest.raises(ValueError, match=r"ppo.recurrence = 'cudnn' needs a CUDA GPU.*scan or fused"):
        build_trainer(cfg)


@pytest.mark.parametrize("override,field", [("ppo.recurrence=loop", "ppo.recurrence"),
                                            ("ppo.scan_unroll=0", "ppo.scan_unroll"),
                                            ("ppo.cudnn_max_segments=0", "ppo.cudnn_max_segments")])
def test_bad_recurrence_settings_name_the_field(override, field):
    with pytest.raises(ValueError, match=rf"config {field} = .* is invalid"):
        C.validate(C.apply_overrides(C.preset("go1", name="smoke"), [override]))


def test_cudnn_is_refused_for_several_seeds_in_one_program():
    from swaqjax.train import build_trainer

    cfg = C.apply_overrides(C.preset("go1", name="smoke"), ["env.num_envs=4", "ppo.recurrence=cudnn"])
    with pytest.raises(ValueError, match="ppo.recurrence = 'cudnn' cannot run several seeds.*fused or scan"):
        build_trainer(cfg, seeds=3)
