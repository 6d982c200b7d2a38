"""The causal Transformer actor (swaqjax/networks/transformer.py) against a NumPy re-implementation
of its forward pass, its masks (causal; padding after a reset), reset alignment and replay ==
step by step, the MAC count by hand, and that the PPO gradient reaches every parameter."""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from swaqjax.algo.losses import gaussian_log_prob
from swaqjax.networks import TransformerActor
from swaqjax.networks.history import HistoryCarry
from swaqjax.networks.transformer import CausalSelfAttention, attention_mask

T, B, D, A = 6, 3, 5, 2
CTX, DIM, LAYERS, HEADS, MLP = 4, 8, 2, 2, 16


@pytest.fixture(scope="module")
def setup():
    actor = TransformerActor(num_actions=A, input_dim=D, context=CTX, dim=DIM, layers=LAYERS, heads=HEADS, mlp=MLP,
                             head_sizes=(8,))
    k = jax.random.split(jax.random.key(0), 2)
    obs = jax.random.normal(k[0], (T, B, D))
    resets = jnp.zeros((T, B), bool).at[0].set(True).at[3, 1].set(True)
    params = actor.init(k[1], actor.initialize_carry(B), obs, resets)
    return actor, params, obs, resets


def _np(tree):
    return jax.tree.map(lambda x: np.asarray(x, np.float64), tree)


def _layer_norm(x, p):
    mu = x.mean(-1, keepdims=True)
    var = ((x - mu) ** 2).mean(-1, keepdims=True)
    return (x - mu) / np.sqrt(var + 1e-5) * p["scale"] + p["bias"]


def _gelu(x):  # flax's default (tanh approximation)
    return 0.5 * x * (1 + np.tanh(np.sqrt(2 / np.pi) * (x + 0.044715 * x**3)))


def _dense(x, p):
    return x @ p["kernel"] + p["bias"]


def reference_mean(p, window: np.ndarray, length: int) -> np.ndarray:
    """The action mean of one window [H, D] whose last `length` slots are real, written out."""
    x = _dense(window, p["embed"]) + p["pos_embed"]
    hd = DIM // HEADS
    for i in range(LAYERS):
        b = p[f"block_{i}"]
        y = _layer_norm(x, b["norm_1"])
        q, k, v = np.split(_dense(y, b["attn"]["qkv"]), 3, axis=-1)
        out = np.zeros_like(y)
        for h in range(HEADS):
            s = slice(h * hd, (h + 1) * hd)
            for qi in range(CTX):
                keys = [j for j in range(CTX) if j <= qi and j >= CTX - length]
                if not keys:  # a padding query: masked everywhere (never reaches a real token)
                    keys = list(range(CTX))
                logits = np.array([q[qi, s] @ k[j, s] / math.sqrt(hd) for j in keys])
                w = np.exp(logits - logits.max())
                out[qi, s] = (w / w.sum()) @ v[keys, s]
        x = x + _dense(out, b["attn"]["proj"])
        x = x + _dense(_gelu(_dense(_layer_norm(x, b["norm_2"]), b["fc_1"])), b["fc_2"])
    y = np.where((z := _dense(_layer_norm(x[-1], p["final_norm"]), p["head_0"])) > 0, z, np.expm1(z))  # ELU
    return _dense(y, p["mean"])


def test_forward_matches_numpy_reference(setup):
    actor, params, _, _ = setup
    rng = np.random.default_rng(1)
    lengths = np.array([1, 2, CTX])
    window = rng.normal(size=(B, CTX, D)).astype(np.float32)
    for b, n in enumerate(lengths):
        window[b, : CTX - n] = 0.0  # what a window holds n steps after a reset
    # push the last observation through the actor: the window it sees is `window`
    carry = HistoryCarry(jnp.concatenate([jnp.zeros((B, 1, D)), jnp.asarray(window[:, :-1])], axis=1),
                         jnp.asarray(lengths - 1, jnp.int32))
    _, out = actor.apply(params, carry, jnp.asarray(window[None, :, -1]), jnp.zeros((1, B), bool), method="policy")
    p = _np(params["params"])
    for b, n in enumerate(lengths):
        np.testing.assert_allclose(np.asarray(out.mean[0, b]), reference_mean(p, window[b].astype(np.float64), n),
                                   rtol=1e-4, atol=1e-5)


def test_attention_is_causal_and_ignores_padding():
    attn = CausalSelfAttention(HEADS)
    x = jax.random.normal(jax.random.key(2), (1, CTX, DIM))
    full = attention_mask(jnp.array([CTX]), CTX)
    params = attn.init(jax.random.key(3), x, full)
    y = attn.apply(params, x, full)
    poked = attn.apply(params, x.at[0, 2].add(5.0), full)
    np.testing.assert_allclose(np.asarray(poked[0, :2]), np.asarray(y[0, :2]), atol=1e-6)  # the past ignores t = 2
    assert not np.allclose(np.asarray(poked[0, 2:]), np.asarray(y[0, 2:]))
    # two real observations at the end: whatever the padding holds, the real tokens do not see it
    short = attention_mask(jnp.array([2]), CTX)
    y2 = attn.apply(params, x, short)
    garbage = attn.apply(params, x.at[0, :2].set(100.0), short)
    np.testing.assert_allclose(np.asarray(garbage[0, 2:]), np.asarray(y2[0, 2:]), atol=1e-5)
    assert np.isfinite(np.asarray(garbage)).all()


def test_reset_alignment_and_replay_equals_single_steps(setup):
    actor, params, obs, resets = setup
    full = HistoryCarry(jnp.full((B, CTX, D), 4.0), jnp.full((B,), CTX, jnp.int32))
    no_first = resets.at[0].set(False)
    carry_s, out = actor.apply(params, full, obs, no_first)
    carry = full
    for t in range(T):
        carry, o = actor.apply(params, carry, obs[t:t + 1], no_first[t:t + 1])
        np.testing.assert_allclose(np.asarray(o.mean[0]), np.asarray(out.mean[t]), atol=1e-5)
    np.testing.assert_array_equal(np.asarray(carry.window), np.asarray(carry_s.window))
    # after its reset env 1 acts as a fresh start: neither the carried 4s nor o_0..o_2 reach it
    _, fresh = actor.apply(params, actor.initialize_carry(B), obs[3:], jnp.zeros((T - 3, B), bool))
    np.testing.assert_allclose(np.asarray(out.mean[3:, 1]), np.asarray(fresh.mean[:, 1]), atol=1e-5)
    # and a first step is the same whatever was in the window before the reset
    _, a = actor.apply(params, full, obs[:1], jnp.ones((1, B), bool))
    _, b = actor.apply(params, actor.initialize_carry(B), obs[:1], jnp.ones((1, B), bool))
    np.testing.assert_array_equal(np.asarray(a.mean), np.asarray(b.mean))
    assert not np.allclose(np.asarray(out.mean[:3, 1]), np.asarray(fresh.mean[:3, 1]))


def test_macs_by_hand(setup):
    actor, params, _, _ = setup
    per_token = D * DIM + LAYERS * (3 * DIM * DIM + DIM * DIM + 2 * DIM * MLP)
    attention = LAYERS * 2 * CTX * CTX * DIM
    head = DIM * 8 + 8 * A
    assert actor.macs_per_step(params["params"]) == CTX * per_token + attention + head


def test_policy_gradient_reaches_every_parameter(setup):
    actor, params, obs, resets = setup
    action = jax.random.normal(jax.random.key(4), (T, B, A))

    def loss(p):
        _, out = actor.apply(p, actor.initialize_carry(B), obs, resets)
        return -jnp.mean(gaussian_log_prob(out.mean, out.log_std, action))

    g = jax.grad(loss)(params)
    for path, leaf in jax.tree_util.tree_leaves_with_path(g):
        assert float(jnp.abs(leaf).max()) > 0, jax.tree_util.keystr(path)


def test_the_last_block_on_the_last_token_alone_is_the_same_actor(setup):
    """The default computes only the last token's row of the last block (its keys and values from
    every token): the same mean, features and gradients as running every row, the same params."""
    actor, params, obs, resets = setup
    full = actor.clone(last_block_last_token=False)
    assert actor.last_block_last_token
    carry = actor.initialize_carry(B)
    _, a = actor.apply(params, carry, obs, resets)
    _, b = full.apply(params, carry, obs, resets)
    np.testing.assert_allclose(a.mean, b.mean, atol=1e-6)
    jax.tree.map(lambda x, y: np.testing.assert_allclose(x, y, atol=1e-6), a.features, b.features)

    def loss(p, module):
        return jnp.sum(module.apply(p, carry, obs, resets)[1].mean ** 2)

    ga, gb = jax.grad(loss)(params, actor), jax.grad(loss)(params, full)
    jax.tree.map(lambda x, y: np.testing.assert_allclose(x, y, atol=1e-5), ga, gb)
    last = ga["params"][f"block_{LAYERS - 1}"]
    assert float(jnp.abs(last["fc_1"]["kernel"]).max()) > 0  # the pruned block still learns
