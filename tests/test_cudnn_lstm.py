"""segmented_lstm (cudnn_lstm.py) against today's path, ScannedLSTM: outputs, final carry and
gradients for resets at t = 0, mid-window, several per env, all envs at once and more segments
than the slots hold (the scan fallback); the segment layout by hand; the weight packing against
jax.experimental.rnn's own unpacking. On the CPU the kernel is "reference" (jax.experimental.rnn.
lstm_ref); the cuDNN kernel itself is compared on a GPU by experiments/cudnn_check.py.

Shapes T=8, B=4, D=3, H=5 and max_segments=2, i.e. 8 slots: each program compiles once."""

from __future__ import annotations

from functools import partial

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from jax.experimental import rnn

from swaqjax.networks.cudnn_lstm import (
    cudnn_precision,
    pack_weights,
    scan_lstm,
    segment_layout,
    segmented_lstm,
)
from swaqjax.networks.lstm import ScannedLSTM

T, B, D, H, S = 8, 4, 3, 5, 2  # S = max_segments: B * S = 8 slots
TRACES = []


@partial(jax.jit, static_argnames="max_segments")
def segmented(params, carry, xs, resets, max_segments=S):
    TRACES.append(max_segments)
    return segmented_lstm(params, carry, xs, resets, max_segments=max_segments, kernel="reference")


@jax.jit
def scanned(params, carry, xs, resets):
    """Today's path: ScannedLSTM (a lax.scan of lstm_step with reset_carry)."""
    return ScannedLSTM(H).apply({"params": params}, carry, xs, resets)


def resets_of(*steps: tuple[int, int]) -> np.ndarray:
    r = np.zeros((T, B), bool)
    for t, b in steps:
        r[t, b] = True
    return r


# name -> (resets, segments in the window); 8 slots, so > 8 segments takes the scan fallback
CASES = {
    "none": (resets_of(), 4),
    "at_t0": (resets_of((0, 0), (0, 2)), 4),
    "mid_window": (resets_of((3, 1)), 5),
    "several_in_one_env": (resets_of((1, 0), (2, 0), (5, 0), (7, 0)), 8),  # env 0: 5 segments > S
    "several_each": (resets_of((0, 1), (2, 1), (6, 1), (4, 3), (7, 2)), 8),
    "all_envs_same_step": (resets_of(*[(4, b) for b in range(B)]), 8),
    "overflow": (resets_of((1, 0), (3, 0), (2, 1), (5, 1), (6, 2), (7, 3)), 10),
}


@pytest.fixture(scope="module")
def setup():
    k = jax.random.split(jax.random.key(0), 4)
    zero = (jnp.zeros((B, H)),) * 2
    params = ScannedLSTM(H).init(k[0], zero, jnp.zeros((T, B, D)), jnp.zeros((T, B), bool))["params"]
    xs = jax.random.normal(k[1], (T, B, D))
    carry = (jax.random.normal(k[2], (B, H)), jax.random.normal(k[3], (B, H)))
    return params, carry, xs


def assert_close(got, want, atol=1e-6):
    for g, w in zip(jax.tree.leaves(got), jax.tree.leaves(want), strict=True):
        np.testing.assert_allclose(np.asarray(g), np.asarray(w), rtol=1e-5, atol=atol)


def test_segment_layout_by_hand():
    # env 0: reset at 2 -> [0,2) [2,6); env 1: reset at 0 -> one segment from zeros; env 2: resets at 3, 4
    r = np.zeros((6, 3), bool)
    r[2, 0] = r[0, 1] = r[3, 2] = r[4, 2] = True
    lay = segment_layout(jnp.asarray(r), 6)
    np.testing.assert_array_equal(np.asarray(lay.slot).T, [[0, 0, 1, 1, 1, 1], [2] * 6, [3, 3, 3, 4, 5, 5]])
    np.testing.assert_array_equal(np.asarray(lay.pos).T, [[0, 1, 0, 1, 2, 3], [0, 1, 2, 3, 4, 5], [0, 1, 2, 0, 0, 1]])
    np.testing.assert_array_equal(np.asarray(lay.lengths), [2, 4, 6, 3, 1, 2])
    assert int(lay.count) == 6
    # fewer slots than segments: the count says so, lengths hold only the slots that exist
    small = segment_layout(jnp.asarray(r), 4)
    assert int(small.count) == 6
    np.testing.assert_array_equal(np.asarray(small.lengths), [2, 4, 6, 3])
    # unused slots get length 1
    np.testing.assert_array_equal(np.asarray(segment_layout(jnp.zeros((6, 3), bool), 5).lengths), [6, 6, 6, 1, 1])


@pytest.mark.parametrize("name", list(CASES))
def test_equals_scanned_lstm(setup, name):
    params, carry, xs = setup
    resets, segments = CASES[name]
    assert int(segment_layout(jnp.asarray(resets), B * S).count) == segments  # the branch the case takes
    (c, h), hs = segmented(params, carry, xs, resets)
    (c_ref, h_ref), hs_ref = scanned(params, carry, xs, resets)
    assert_close((c, h, hs), (c_ref, h_ref, hs_ref))
    if resets.any():  # the case really resets (the reference differs from a run without resets)
        assert not np.allclose(np.asarray(hs_ref), np.asarray(scanned(params, carry, xs, np.zeros_like(resets))[1]))


def test_compiles_once_for_every_reset_pattern(setup):
    params, carry, xs = setup
    for resets, _ in CASES.values():  # fitting and overflowing windows: one program (a lax.cond)
        jax.block_until_ready(segmented(params, carry, xs, resets))
    assert TRACES.count(S) == 1


def test_enough_slots_for_any_window_needs_no_fallback(setup):
    params, carry, xs = setup
    resets = np.ones((T, B), bool)  # every step of every env its own segment: B * T segments
    resets[:, 1] = False
    out = segmented(params, carry, xs, resets, max_segments=T)
    assert_close(out, scanned(params, carry, xs, resets))


def test_scan_lstm_is_scanned_lstm(setup):
    params, carry, xs = setup
    resets = CASES["several_each"][0]
    assert_close(jax.jit(scan_lstm)(params, carry, xs, resets), scanned(params, carry, xs, resets), atol=0)


def _loss(fn, params, carry, xs, resets, w_hs, w_c, w_h):
    (c, h), hs = fn(params, carry, xs, resets)
    return jnp.sum(hs * w_hs) + jnp.sum(c * w_c) + jnp.sum(h * w_h)


@pytest.mark.parametrize("name", ["several_each", "overflow"])
def test_gradients_equal_scanned_lstm(setup, name):
    params, carry, xs = setup
    resets = CASES[name][0]
    k = jax.random.split(jax.random.key(1), 3)
    weights = (jax.random.normal(k[0], (T, B, H)), jax.random.normal(k[1], (B, H)), jax.random.normal(k[2], (B, H)))
    grad = jax.jit(jax.grad(_loss, argnums=(1, 2, 3)), static_argnums=0)
    got = grad(segmented, params, carry, xs, resets, *weights)
    want = grad(scanned, params, carry, xs, resets, *weights)
    assert_close(got, want, atol=1e-5)
    # an env reset at t = 0 gets no gradient into its stored carry
    if resets[0].any():
        b = int(np.flatnonzero(resets[0])[0])
        assert not np.any(np.asarray(got[1][0][b])) and not np.any(np.asarray(got[1][1][b]))


def test_pack_weights_is_jax_rnn_layout(setup):
    params = setup[0]
    w = pack_weights(params)
    assert w.shape == (rnn.get_num_params_in_lstm(D, H, 1, False),)
    w_ih, w_hh, b_ih, b_hh = rnn.unpack_lstm_weights(w, D, H, 1, False)
    np.testing.assert_array_equal(np.asarray(w_ih[0]), np.asarray(params["w_ih"]).T)  # [4H, D], gates i f g o
    np.testing.assert_array_equal(np.asarray(w_hh[0]), np.asarray(params["w_hh"]).T)
    np.testing.assert_array_equal(np.asarray(b_ih[0]), np.asarray(params["b_ih"]))
    np.testing.assert_array_equal(np.asarray(b_hh[0]), np.asarray(params["b_hh"]))


def test_cudnn_precision_follows_default_matmul_precision():
    assert [cudnn_precision(p) for p in (None, "default", "high", "tensorfloat32", "bfloat16")] == ["high"] * 5
    assert [cudnn_precision(p) for p in ("highest", "float32")] == ["highest"] * 2


def test_bad_arguments_are_refused(setup):
    params, carry, xs = setup
    resets = np.zeros((T, B), bool)
    with pytest.raises(ValueError, match="cudnn, reference"):
        segmented_lstm(params, carry, xs, resets, kernel="torch")
    with pytest.raises(ValueError, match="max_segments"):
        segmented_lstm(params, carry, xs, resets, max_segments=0, kernel="reference")
    with pytest.raises(ValueError, match="disagree"):
        segmented_lstm(params, carry, xs[:, :2], resets, kernel="reference")
    if jax.default_backend() == "cpu":
        with pytest.raises(ValueError, match="kernel='reference'"):
            segmented_lstm(params, carry, xs, resets, kernel="cudnn")
