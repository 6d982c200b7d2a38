"""The trainer's rollout and loss on real env steps, without a training run: reset alignment, the
next-step target, replay of the rollout's log-probs and values, and gradient isolation through the
real loss. (Split from tests/test_train.py, whose fixtures are training runs: pytest-xdist runs one
file per worker, so the two halves run side by side.)

Two consecutive 4-step rollouts of the trainer of test_train.py's config (`rollouts`): one jitted
program, compiled once (see `_committed`).
"""

from __future__ import annotations

import dataclasses
from types import SimpleNamespace

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from conftest import train_config
from swaqjax import config as C
from swaqjax import train as T
from swaqjax.algo import update as U
from swaqjax.algo.losses import gaussian_log_prob
from swaqjax.algo.rollout import RolloutCarry, rollout
from swaqjax.methods import actor_obs

_CFG = train_config()


def _committed(tree):
    """`tree` placed on the default device explicitly (committed), as a jitted call's outputs are: an
    uncommitted input lowers to another program, so feeding a call's output back in (rollout 2 from
    rollout 1's end) would compile the rollout a second time (~30 s on the 2-core CPU)."""
    return jax.device_put(tree, jax.devices()[0])


@pytest.fixture(scope="module")
def trainer():
    return T.build_trainer(_CFG)


@pytest.fixture(scope="module")
def rollouts(trainer):
    """Two consecutive 4-step rollouts from a fresh state, with episode ends forced inside them.

    Env 0 is two steps from the time limit (truncated at step 1 of rollout 1), env 2 four steps
    (truncated at its last step: rollout 2 starts on a first observation), env 1 six steps
    (truncated at step 1 of rollout 2, whose carries are non-zero by then); env 3 starts its
    episode (`init_state` draws random episode steps; these overwrite them).
    """
    tr, steps = trainer, _CFG.ppo.num_steps
    ts = T.init_state(tr, jax.random.key(7))
    ep = _CFG.env.physics.episode_steps
    info = ts.env_state.info
    info = info.replace(step=jnp.array([ep - 2, ep - steps - 2, ep - steps, 0], info.step.dtype))
    start = _committed(RolloutCarry(ts.env_state.replace(info=info), ts.actor_carry, ts.critic_carry, ts.is_first,
                                    ts.rng))
    roll = jax.jit(lambda p, c: rollout(tr.policy, p, jax.vmap(tr.env.step), c, steps))
    mid, traj1, _ = roll(ts.params, start)
    end, traj2, sums = roll(ts.params, mid)
    return SimpleNamespace(params=ts.params, starts=(start, mid), ends=(mid, end), trajs=(traj1, traj2), sums=sums)


# ----------------------------------------------------------------------------------- rollout


def test_rollout_reset_alignment(rollouts):
    for start, end, traj in zip(rollouts.starts, rollouts.ends, rollouts.trajs):
        done = np.asarray(traj.terminated | traj.truncated)
        first = np.asarray(traj.is_first)
        np.testing.assert_array_equal(first[0], np.asarray(start.is_first))
        np.testing.assert_array_equal(first[1:], done[:-1])
        np.testing.assert_array_equal(np.asarray(end.is_first), done[-1])
    t1, t2 = rollouts.trajs
    # the forced time limits: episode ends where they were put, each followed by a first observation
    assert bool(t1.truncated[1, 0]) and bool(t1.is_first[2, 0])
    assert bool(t1.truncated[3, 2]) and bool(t2.is_first[0, 2])
    assert bool(t2.truncated[1, 1]) and bool(t2.is_first[2, 1])
    assert not bool(np.asarray(t2.is_first[0, [0, 1, 3]]).any())
    # a new episode starts from the time-limit counter 0 (then 1 after its first step)
    assert int(rollouts.ends[1].env_state.info.step[0]) == 2 * _CFG.ppo.num_steps - 2
    assert float(rollouts.sums["episode/done"].sum()) >= 1


def test_rollout_stores_the_next_step_target(trainer, rollouts):
    """traj.target[t] is y_{t+1}: the target of the state step t led to, measured before any reset,
    not y_t. On steps that continue the episode it equals the clean features of obs[t+1] (the critic
    obs holds the clean policy obs, the scaled base velocity and the shifted height scan). On every
    step, those that end an episode included, its previous-action entries are a_t and its gait phase
    is obs[t]'s clock advanced by one control step, while after an episode end obs[t+1] is a new
    episode (previous action 0) that the target is not taken from."""
    env, nc = trainer.env, _CFG.env.noise
    o, nj = env.observation_size["policy"], env.action_size
    last_action, phase = slice(3 + 9 + 2 * nj, 3 + 9 + 3 * nj), slice(3 + o - 2, 3 + o)  # slices of y
    h0, step = env.robot.init_base_height, env.dt / env.robot.gait_period
    for traj, end in zip(rollouts.trajs, rollouts.ends):
        y, critic = np.asarray(traj.target), np.asarray(traj.obs["critic"])
        after = np.concatenate([critic[1:], np.asarray(end.env_state.obs["critic"])[None]])  # obs[t+1]
        done = np.asarray(traj.terminated | traj.truncated)
        assert done.any() and (~done).any()
        go = ~done
        np.testing.assert_allclose(y[go][:, 3:3 + o], after[go][:, :o], atol=1e-5)
        np.testing.assert_allclose(y[go][:, :3] * nc.scale_lin_vel, after[go][:, o:o + 3], atol=1e-4)
        np.testing.assert_allclose((y[go][:, 3 + o:] + h0) * nc.scale_height, after[go][:, o + 3:], atol=1e-4)

        np.testing.assert_allclose(y[..., last_action], np.asarray(traj.action), atol=1e-6)
        clock = np.arctan2(critic[..., o - 2], critic[..., o - 1]) / (2 * np.pi) + step  # obs[t]'s, advanced
        np.testing.assert_allclose(y[..., phase], np.stack([np.sin(2 * np.pi * clock), np.cos(2 * np.pi * clock)], -1),
                                   atol=1e-4)
        np.testing.assert_array_equal(after[done][:, 9 + 2 * nj:9 + 3 * nj], 0.0)  # the new episode's obs
        assert np.abs(y[done][:, last_action]).max() > 0.1


def _replay(tr, params, start, traj, is_first):
    """What `loss_fn` computes: both networks over the whole [T, N] sequence from the stored carries."""
    _, out = tr.policy.actor.apply(params["actor"], start.actor_carry, actor_obs(tr.policy.method, traj.obs),
                                   is_first)
    _, values = tr.policy.critic.apply(params["critic"], start.critic_carry, traj.obs["critic"], is_first)
    return gaussian_log_prob(out.mean, out.log_std, traj.action), values, out.mean


def test_replay_reproduces_rollout_log_probs_and_values(trainer, rollouts):
    tr, params = trainer, rollouts.params
    replay = jax.jit(lambda s, t, f: _replay(tr, params, s, t, f))
    for start, traj in zip(rollouts.starts, rollouts.trajs):
        log_prob, values, mean = replay(start, traj, traj.is_first)
        np.testing.assert_allclose(np.asarray(log_prob), np.asarray(traj.log_prob), rtol=1e-5, atol=1e-5)
        np.testing.assert_allclose(np.asarray(values), np.asarray(traj.value), rtol=1e-5, atol=1e-5)
        np.testing.assert_allclose(np.asarray(mean), np.asarray(traj.mean), rtol=1e-5, atol=1e-5)

    # rollout 2 starts from non-zero carries and resets env 1 at step 2: both matter
    start, traj = rollouts.starts[1], rollouts.trajs[1]
    assert float(jnp.abs(start.actor_carry[1]).max()) > 0
    no_reset = traj.is_first.at[2, 1].set(False)
    lp, v, _ = replay(start, traj, no_reset)
    assert float(jnp.abs(lp[2:, 1] - traj.log_prob[2:, 1]).max()) > 1e-3
    assert float(jnp.abs(v[2:, 1] - traj.value[2:, 1]).max()) > 1e-4
    zero = jax.tree.map(jnp.zeros_like, (start.actor_carry, start.critic_carry))
    lp, v, _ = replay(start._replace(actor_carry=zero[0], critic_carry=zero[1]), traj, traj.is_first)
    assert float(jnp.abs(lp[0, 0] - traj.log_prob[0, 0])) > 1e-3

    # and through the real loss: ratio 1 -> policy loss -mean(A), KL 0
    adv = jax.random.normal(jax.random.key(1), traj.value.shape)
    batch = U.Batch(traj, adv, traj.value, start.actor_carry, start.critic_carry)
    log_std = params["actor"]["params"]["log_std"]
    _, (parts, _) = jax.jit(lambda b: U.loss_fn(params, tr.policy, b, log_std, jnp.asarray(tr.recon_index),
                                                jnp.ones(len(tr.recon_index)), _CFG.ppo))(batch)
    assert float(parts["loss/policy"]) == pytest.approx(-float(jnp.mean(adv)), abs=1e-5)
    assert abs(float(parts["ppo/kl"])) < 1e-8


def test_a_fresh_state_spreads_its_first_episodes_and_does_not_judge_them(trainer):
    """init_state (a run's start, and a portable restore through from_portable_view) begins each
    env part-way through an episode, and exactly those shortened episodes are not judged by the
    curriculum (test_env.py: an unjudged end keeps its level)."""
    info = T.init_state(trainer, jax.random.key(11)).env_state.info
    step, judged = np.asarray(info.step), np.asarray(info.judged)
    assert (step > 0).any()
    np.testing.assert_array_equal(judged, step == 0)


# ----------------------------------------------------------------------------------- gradient isolation


def test_recon_gradient_isolated_through_trainer_loss(rollouts):
    cfg = C.apply_overrides(_CFG, ["method=swaq_no_terrain"])
    tr = T.build_trainer(cfg)
    dims = tr.env.target_dims
    np.testing.assert_array_equal(tr.recon_index, np.arange(dims["velocity"] + dims["observation"]))
    ts = T.init_state(tr, jax.random.key(3))
    params = ts.params
    assert params["actor"]["params"]["decoder_out"]["kernel"].shape[-1] == 3 + dims["observation"]

    traj = rollouts.trajs[1]  # a real sequence with a reset inside
    k1, k2 = jax.random.split(jax.random.key(4))
    batch = U.Batch(traj, jax.random.normal(k1, traj.value.shape), jax.random.normal(k2, traj.value.shape),
                    ts.actor_carry, ts.critic_carry)
    old_log_std = params["actor"]["params"]["log_std"]
    index = jnp.asarray(tr.recon_index)
    weight = jnp.linspace(0.5, 2.0, len(tr.recon_index))

    no_rec = dataclasses.replace(cfg.ppo, lambda_rec=0.0)
    split = dims["velocity"] + dims["observation"]  # y = [velocity, observation | height scan]

    def recon_loss(p, b):
        return U.loss_fn(p, tr.policy, b, old_log_std, index, weight, cfg.ppo)[1][0]["loss/recon"]

    def ppo_loss(p, b):  # the total with lambda_rec = 0
        return U.loss_fn(p, tr.policy, b, old_log_std, index, weight, no_rec)[0]

    @jax.jit  # one compile for everything
    def probe(p, b):
        recon, g_recon = jax.value_and_grad(recon_loss)(p, b)
        y = b.traj.target
        poked = [recon_loss(p, b._replace(traj=b.traj.replace(target=t)))
                 for t in (y.at[..., split:].add(10.0), y.at[..., 0].add(10.0), y.at[..., 3].add(10.0))]
        return recon, g_recon, jax.grad(ppo_loss)(p, b), poked

    recon, g_recon, g_ppo, (scan_poked, vel_poked, obs_poked) = probe(params, batch)

    def norms(g):
        return {k: max(float(jnp.abs(x).max()) for x in jax.tree.leaves(v)) for k, v in g["params"].items()}

    # the reconstruction part alone: only the shared lstm + trunk and the decoder
    assert float(recon) > 0
    actor = norms(g_recon["actor"])
    for name in ("head_0", "head_1", "mean", "log_std"):
        assert actor[name] == 0.0, name
    assert all(v == 0.0 for v in norms(g_recon["critic"]).values())
    for name in ("lstm", "trunk", "decoder_0", "decoder_1", "decoder_out"):
        assert actor[name] > 0.0, name

    # the PPO part alone (lambda_rec = 0): nothing reaches the decoder, the policy and critic learn
    actor = norms(g_ppo["actor"])
    assert all(actor[n] == 0.0 for n in actor if n.startswith("decoder_"))
    assert all(actor[n] > 0.0 for n in ("lstm", "trunk", "head_0", "head_1", "mean", "log_std"))
    assert all(v > 0.0 for v in norms(g_ppo["critic"]).values())

    # the method's target selection: velocity + observation are reconstructed, the height scan is not
    assert float(scan_poked) == float(recon)
    assert float(vel_poked) > float(recon) and float(obs_poked) > float(recon)
