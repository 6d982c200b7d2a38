"""The learning loop's direction on a fixed tiny batch, through the trainer's own `learn` (GAE ->
advantage normalisation -> epochs of minibatch steps).

The other algorithm tests check that the loss pieces have the right values and that a training run
produces finite numbers that change; neither fails when the loop learns *the wrong way* (the sign of
the parameter step, of a loss term or of the entropy bonus; the GAE flags swapped; advantages not
normalised). These tests do: one update must lower the losses it optimises, move the policy toward
the actions with higher advantage, raise the entropy (also away from log-std 0, where a wrong
entropy formula can still have the right slope), and hand GAE its flags in the right order.

Cost: no env is stepped. The batch is synthetic (random observations of the Go1's sizes, actions
drawn from the tiny networks themselves), the networks have 16 units, and three jitted programs
(collect, learn, loss) serve every test.
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from swaqjax import config as C
from swaqjax import train as T
from swaqjax.algo import update as U
from swaqjax.algo.gae import compute_gae, normalize
from swaqjax.algo.losses import RunningStats, gaussian_log_prob
from swaqjax.methods import actor_obs
from swaqjax.types import Transition, TrainState

T_STEPS, N_ENVS = 8, 16
OVERRIDES = [
    f"env.num_envs={N_ENVS}", f"ppo.num_steps={T_STEPS}", "ppo.num_epochs=2", "ppo.num_minibatches=2",
    "ppo.schedule=fixed", "ppo.gamma=0.9", "ppo.gae_lambda=0.5",
    "ppo.max_action_std=0",  # the unbounded learner: test 3's entropy climb, and the cap test's reference
    "network.lstm_size=16", "network.trunk_size=16", "network.head_sizes=(16,)", "network.decoder_sizes=(16,)",
    "network.critic_lstm_size=16", "network.critic_sizes=(16,)",
]
CFG = C.apply_overrides(C.preset("go1", name="smoke"), OVERRIDES)
LR = 1e-3


# ====================================================================================== fixtures
class Lab:
    """The tiny SWAQ trainer, its initial parameters and the three jitted programs of the module."""

    def __init__(self):
        self.tr = tr = T.build_trainer(CFG)
        sizes = tr.env.observation_size
        self.sizes = dict(sizes, target=sum(tr.env.target_dims.values()))
        self.num_actions = tr.env.action_size
        k_actor, k_critic = jax.random.split(jax.random.key(0))
        first = jnp.ones((1, N_ENVS), bool)
        actor_in = jnp.zeros((1, N_ENVS, sum(sizes[k] for k in tr.policy.method.actor_inputs)))
        self.params = {
            "actor": tr.policy.actor.init(k_actor, self.carries()[0], actor_in, first),
            "critic": tr.policy.critic.init(k_critic, self.carries()[1], jnp.zeros((1, N_ENVS, sizes["critic"])),
                                            first),
        }
        index = jnp.asarray(tr.recon_index)
        self.collect = jax.jit(self._collect)
        self.learn = jax.jit(lambda ts, traj, last_value, key: T.learn(tr, ts, traj, last_value, key)[0].params)
        self.loss = jax.jit(lambda params, batch, weight: U.loss_fn(
            params, tr.policy, batch, params["actor"]["params"]["log_std"], index, weight, CFG.ppo)[1][0])

    def carries(self):
        return self.tr.policy.actor.initialize_carry(N_ENVS), self.tr.policy.critic.initialize_carry(N_ENVS)

    def _collect(self, params, obs, is_first, key):
        """What the rollout stores, for the whole [T, N] block at once: (action, log_prob, value, mean)."""
        a_carry, c_carry = self.carries()
        policy = self.tr.policy
        _, out = policy.actor.apply(params["actor"], a_carry, actor_obs(policy.method, obs), is_first, decode=False)
        _, value = policy.critic.apply(params["critic"], c_carry, obs["critic"], is_first)
        action = out.mean + jnp.exp(out.log_std) * jax.random.normal(key, out.mean.shape)
        return action, gaussian_log_prob(out.mean, out.log_std, action), value, out.mean

    def train_state(self, params) -> TrainState:
        """What `learn` reads of a TrainState (the env state is not needed: nothing is stepped)."""
        a_carry, c_carry = self.carries()
        return TrainState(params=params, opt_state=self.tr.optimizer.init(params),
                          target_stats=RunningStats.create(self.sizes["target"]),
                          learning_rate=jnp.asarray(LR, jnp.float32), env_state=None, actor_carry=a_carry,
                          critic_carry=c_carry, is_first=jnp.ones((N_ENVS,), bool), rng=jax.random.key(1),
                          iteration=jnp.zeros((), jnp.int32))


@pytest.fixture(scope="module")
def lab() -> Lab:
    return Lab()


def _with_log_std(params: dict, value: float) -> dict:
    actor = params["actor"]["params"]
    log_std = jnp.full_like(actor["log_std"], value)
    return {**params, "actor": {**params["actor"], "params": {**actor, "log_std": log_std}}}


def _rollout(lab: Lab, params: dict, seed: int) -> SimpleNamespace:
    """Random observations and targets [T, N, ...], actions drawn from `params` (one episode per env:
    is_first only at t = 0), no rewards or flags yet (see `_traj`)."""
    keys = jax.random.split(jax.random.key(seed), 5)
    obs = {k: jax.random.normal(kk, (T_STEPS, N_ENVS, lab.sizes[k]))
           for k, kk in zip(("policy", "critic", "height_scan"), keys[:3])}
    is_first = jnp.zeros((T_STEPS, N_ENVS), bool).at[0].set(True)
    action, log_prob, value, mean = lab.collect(params, obs, is_first, keys[3])
    target = 1.0 + 2.0 * jax.random.normal(keys[4], (T_STEPS, N_ENVS, lab.sizes["target"]))
    return SimpleNamespace(obs=obs, is_first=is_first, action=action, log_prob=log_prob, value=value, mean=mean,
                           target=target)


def _traj(r: SimpleNamespace, reward, terminated=None, truncated=None, value=None) -> Transition:
    no = jnp.zeros((T_STEPS, N_ENVS), bool)
    return Transition(obs=r.obs, is_first=r.is_first, action=r.action, log_prob=r.log_prob,
                      value=r.value if value is None else jnp.asarray(value, jnp.float32), mean=r.mean,
                      reward=jnp.asarray(reward, jnp.float32), terminated=no if terminated is None else terminated,
                      truncated=no if truncated is None else truncated, target=r.target)


def _batch_and_weight(lab: Lab, traj: Transition, last_value) -> tuple[U.Batch, jax.Array]:
    """The batch and reconstruction weights `learn` builds from `traj` (library GAE and statistics,
    both tested on their own in test_algo_pieces), to evaluate the losses before and after."""
    adv, ret = compute_gae(traj.reward, traj.value, traj.terminated, traj.truncated, last_value,
                           CFG.ppo.gamma, CFG.ppo.gae_lambda)
    stats = RunningStats.create(lab.sizes["target"]).update(traj.target)
    weight = stats.weights(CFG.ppo.target_norm_eps)[lab.tr.recon_index]
    a_carry, c_carry = lab.carries()
    return U.Batch(traj, normalize(adv), ret, a_carry, c_carry), weight


def _log_std(params) -> np.ndarray:
    return np.asarray(params["actor"]["params"]["log_std"])


# ====================================================================================== 1. losses go down
def test_one_update_lowers_the_ppo_and_reconstruction_losses(lab):
    """One `learn` call (2 epochs x 2 minibatches) on a fixed batch lowers, on that batch, the policy
    surrogate, the value loss, the reconstruction loss and the total: the parameter step goes
    down the gradient and each loss term enters the total with the sign that minimises it."""
    r = _rollout(lab, lab.params, seed=10)
    reward = jax.random.normal(jax.random.key(11), (T_STEPS, N_ENVS))
    last_value = jnp.zeros(N_ENVS)
    traj = _traj(r, reward)
    new = lab.learn(lab.train_state(lab.params), traj, last_value, jax.random.key(12))
    batch, weight = _batch_and_weight(lab, traj, last_value)
    before, after = lab.loss(lab.params, batch, weight), lab.loss(new, batch, weight)
    assert abs(float(before["loss/policy"])) < 1e-5  # ratio 1: -mean of normalised advantages = 0
    for k in ("loss/policy", "loss/value", "loss/recon", "loss/total"):
        assert float(after[k]) < float(before[k]), (k, float(before[k]), float(after[k]))
    # and by a margin that one Adam step of 1e-3 per weight can give, not round-off
    assert float(before["loss/recon"]) - float(after["loss/recon"]) > 1e-3
    assert float(before["loss/value"]) - float(after["loss/value"]) > 1e-3
    assert float(after["loss/policy"]) < -1e-3


# ====================================================================================== 2. policy direction
def test_policy_moves_toward_higher_advantage_actions(lab):
    """Actions whose first component lies above the policy mean earn +1, below it -1 (every step
    ends its episode, so A = r - V). After one update the mean of that action component has risen
    over the batch, and the log-probability of the rewarded actions has risen relative to that of
    the punished ones."""
    r = _rollout(lab, lab.params, seed=20)
    above = np.asarray(r.action[..., 0] > r.mean[..., 0])
    assert 0.3 < above.mean() < 0.7
    reward = np.where(above, 1.0, -1.0)
    done = jnp.ones((T_STEPS, N_ENVS), bool)
    traj = _traj(r, reward, terminated=done)
    new = lab.learn(lab.train_state(lab.params), traj, jnp.zeros(N_ENVS), jax.random.key(21))

    _, _, _, mean_new = lab.collect(new, r.obs, r.is_first, jax.random.key(0))
    shift = np.asarray(mean_new - r.mean)  # [T, N, A]
    assert shift[..., 0].mean() > 0, shift[..., 0].mean()
    log_std = jnp.asarray(_log_std(new))
    gain = np.asarray(gaussian_log_prob(mean_new, log_std, r.action) - r.log_prob)
    assert gain[above].mean() > gain[~above].mean(), (gain[above].mean(), gain[~above].mean())


# ====================================================================================== 3. entropy
@pytest.mark.parametrize("log_std", [-0.5, 0.0, 0.7])
def test_entropy_bonus_raises_the_entropy(lab, log_std):
    """With every advantage exactly 0 (r_t = V_t, every step terminal) and the value targets met, only
    the entropy bonus acts on the log-std: one update raises every component of it, so the
    Gaussian's entropy sum_j (0.5 log(2 pi e) + log_std_j) rises. Checked at log-std -0.5 and +0.7
    too: an entropy written in a form that is right at 0 (e.g. log_std**2) turns the other way."""
    params = _with_log_std(lab.params, log_std)
    r = _rollout(lab, params, seed=30)
    done = jnp.ones((T_STEPS, N_ENVS), bool)
    traj = _traj(r, reward=r.value, terminated=done)
    adv, _ = compute_gae(traj.reward, traj.value, traj.terminated, traj.truncated, jnp.zeros(N_ENVS),
                         CFG.ppo.gamma, CFG.ppo.gae_lambda)
    assert not np.any(np.asarray(adv))  # no policy gradient at all
    new = lab.learn(lab.train_state(params), traj, jnp.zeros(N_ENVS), jax.random.key(31))
    step = _log_std(new) - log_std
    assert np.all(step > 0.5 * LR), step  # Adam: ~LR per minibatch step in every component
    entropy = lambda ls: float(np.sum(0.5 * math.log(2 * math.pi * math.e) + ls))  # noqa: E731
    assert entropy(_log_std(new)) > entropy(_log_std(params))


def test_max_action_std_caps_the_entropy_climb_and_leaves_lower_joints_to_the_gradient(lab):
    """The G1's ankles (docs/RESULTS.md, sixteenth session): where the torque limits saturate a
    joint's noise, only the entropy bonus acts on its log-std, which then climbs without end.
    `ppo.max_action_std` projects each log-std onto <= log(cap) after every step: with only the
    entropy bonus acting (as in test 3), joints that start at the cap stay exactly there, while a
    joint below it still rises as it does without the cap."""
    import dataclasses

    cap = 1.5
    start = np.full(lab.num_actions, math.log(cap))
    start[0] = -0.5
    actor = lab.params["actor"]["params"]
    params = {**lab.params, "actor": {**lab.params["actor"], "params": {**actor, "log_std": jnp.asarray(start)}}}
    r = _rollout(lab, params, seed=30)
    done = jnp.ones((T_STEPS, N_ENVS), bool)
    traj = _traj(r, reward=r.value, terminated=done)
    capped_tr = lab.tr._replace(cfg=dataclasses.replace(CFG, ppo=dataclasses.replace(CFG.ppo, max_action_std=cap)))
    learn = jax.jit(lambda ts, key: T.learn(capped_tr, ts, traj, jnp.zeros(N_ENVS), key)[0].params)
    capped = _log_std(learn(lab.train_state(params), jax.random.key(31)))
    free = _log_std(lab.learn(lab.train_state(params), traj, jnp.zeros(N_ENVS), jax.random.key(31)))
    assert np.all(free[1:] > math.log(cap) + 0.5 * LR), free  # without the cap the entropy raises them
    np.testing.assert_allclose(capped[1:], math.log(cap), rtol=0, atol=1e-6)
    assert capped[0] > -0.5 + 0.5 * LR
    np.testing.assert_allclose(capped[0], free[0], rtol=0, atol=1e-6)


def test_the_std_bound_is_on_by_default_and_off_for_runs_saved_before_it_existed():
    """Both robots train with each joint's std <= 1 (the Go1's hind calves climbed to 7.7 without
    it, and its deployed mean stopped being the gait training rewarded: docs/RESULTS.md,
    twenty-first session); a config.json written before the field existed resumes unbounded."""
    for robot in ("go1", "g1"):
        assert C.preset(robot).ppo.max_action_std == 1.0
    data = C.to_dict(C.preset("go1"))
    del data["ppo"]["max_action_std"]
    assert C.validate(C.from_dict(C.TrainConfig, data)).ppo.max_action_std == 0.0


def test_cap_action_std_is_off_at_zero_and_projects_only_the_actor_log_std():
    params = {"actor": {"params": {"log_std": jnp.asarray([-1.0, 0.0, 2.0]), "mean": {"bias": jnp.full(3, 9.0)}}},
              "critic": {"params": {"log_std": jnp.asarray([5.0])}}}
    assert U.cap_action_std(params, 0.0) is params
    out = U.cap_action_std(params, 1.0)
    np.testing.assert_array_equal(np.asarray(out["actor"]["params"]["log_std"]), [-1.0, 0.0, 0.0])
    np.testing.assert_array_equal(np.asarray(out["actor"]["params"]["mean"]["bias"]), np.full(3, 9.0))
    np.testing.assert_array_equal(np.asarray(out["critic"]["params"]["log_std"]), [5.0])


# ====================================================================================== 4. GAE flags
# gamma 0.9, lambda 0.5 (gamma * lambda = 0.45), every reward 1, T = 4, two envs with values
# V = (0.5, 1, 1.5, 2) and V(s_T) = 3. Env 1 never ends an episode:
#   d3 = 1 + .9*3 - 2 = 1.7        A3 = 1.7
#   d2 = 1 + .9*2 - 1.5 = 1.3      A2 = 1.3 + .45*1.7 = 2.065
#   d1 = 1 + .9*1.5 - 1 = 1.35     A1 = 1.35 + .45*2.065 = 2.27925
#   d0 = 1 + .9*1 - .5 = 1.4       A0 = 1.4 + .45*2.27925 = 2.4256625
# Env 0 ends its episode at t = 1 (A2, A3 as env 1's):
#   truncated (time-out: bootstrap r_1 += .9 * V_1):  d1 = 1.9 - 1 = 0.9, A1 = 0.9;  A0 = 1.4 + .45*.9 = 1.805
#   terminated (a fall: no bootstrap):                d1 = 1 - 1 = 0,     A1 = 0;    A0 = 1.4
ENV1_ADV = [2.4256625, 2.27925, 2.065, 1.7]
GAE_CASES = {
    "truncated": [1.805, 0.9, 2.065, 1.7],
    "terminated": [1.4, 0.0, 2.065, 1.7],
}


@pytest.mark.parametrize("flag", list(GAE_CASES))
def test_learn_hands_gae_its_flags_in_order_and_normalises_advantages(lab, monkeypatch, flag):
    """A batch where only `flag` occurs (env 0 at t = 1). `learn` must give the update the returns
    A + V of the hand example above (so terminated and truncated reach GAE each in its own slot)
    and the advantages normalised as `normalize` documents: (A - mean) / (std + 1e-8) over all
    T x N elements with the population std. The update itself is replaced by a spy."""
    values = np.tile(np.array([0.5, 1.0, 1.5, 2.0], np.float32)[:, None], (1, 2))
    flags = {k: np.zeros((4, 2), bool) for k in GAE_CASES}
    flags[flag][1, 0] = True
    zeros, y = jnp.zeros((4, 2, 3)), lab.sizes["target"]
    traj = Transition(obs={"policy": zeros, "critic": zeros, "height_scan": zeros}, is_first=jnp.zeros((4, 2), bool),
                      action=zeros, log_prob=jnp.zeros((4, 2)), value=jnp.asarray(values), mean=zeros,
                      reward=jnp.ones((4, 2)), terminated=jnp.asarray(flags["terminated"]),
                      truncated=jnp.asarray(flags["truncated"]), target=jnp.ones((4, 2, y)))
    seen = {}

    def spy(carry, batch, *args, **kwargs):
        seen["batch"] = batch
        return carry, {}, jnp.zeros(y)

    monkeypatch.setattr(U, "update", spy)
    ts = TrainState(params={}, opt_state=(), target_stats=RunningStats.create(y), learning_rate=jnp.float32(LR),
                    env_state=None, actor_carry=(), critic_carry=(), is_first=jnp.ones(2, bool),
                    rng=jax.random.key(0), iteration=jnp.int32(0))
    T.learn(lab.tr, ts, traj, jnp.array([3.0, 3.0]), jax.random.key(1))

    adv = np.stack([GAE_CASES[flag], ENV1_ADV], axis=1)  # [T, N]
    batch = seen["batch"]
    np.testing.assert_allclose(np.asarray(batch.returns), adv + values, rtol=1e-6)
    expected = (adv - adv.mean()) / (adv.std() + 1e-8)
    np.testing.assert_allclose(np.asarray(batch.advantages), expected, rtol=1e-5, atol=1e-6)
