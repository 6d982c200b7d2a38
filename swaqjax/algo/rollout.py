"""Rollout: T control steps of N envs with `jax.lax.scan`, carrying env state and both LSTM states.

Alignment (the recurrent-PPO bug STYLE warns about): `is_first[t]` is True when `obs[t]` is the
first observation of an episode, i.e. when the previous step ended it. The actor and critic
reset their carry *before* consuming such an observation, in the rollout and in the replay.
"""

from __future__ import annotations

from typing import Any, Callable, NamedTuple

import flax.linen as nn
import jax
import jax.numpy as jnp

from swaqjax import metrics as M
from swaqjax.algo.losses import gaussian_log_prob
from swaqjax.methods import Method, actor_obs
from swaqjax.types import EnvState, Transition


class Policy(NamedTuple):
    """The two networks and the method, bundled for rollouts and losses."""

    actor: nn.Module
    critic: nn.Module
    method: Method


class RolloutCarry(NamedTuple):
    env_state: EnvState  # batched [N]
    actor_carry: Any
    critic_carry: Any
    is_first: jax.Array  # [N] bool
    rng: jax.Array


def act(policy: Policy, params: dict, carry: RolloutCarry, key: jax.Array, deterministic: bool = False):
    """One policy step on the current observation: (actor carry, critic carry, action, log_prob, value, mean)."""
    obs, first = carry.env_state.obs, carry.is_first[None]
    a_carry, out = policy.actor.apply(params["actor"], carry.actor_carry, actor_obs(policy.method, obs)[None],
                                      first, decode=False)
    c_carry, value = policy.critic.apply(params["critic"], carry.critic_carry, obs["critic"][None], first)
    mean = out.mean[0]
    noise = jax.random.normal(key, mean.shape)
    action = mean if deterministic else mean + jnp.exp(out.log_std) * noise
    return a_carry, c_carry, action, gaussian_log_prob(mean, out.log_std, action), value[0], mean


def rollout(
    policy: Policy, params: dict, env_step: Callable[[EnvState, jax.Array], EnvState], carry: RolloutCarry,
    num_steps: int,
) -> tuple[RolloutCarry, Transition, dict[str, jax.Array]]:
    """Collect `num_steps` transitions. Returns (carry after, Transition [T, N], env metric sums [T]).

    `env_step` is the batched env step (vmapped over N). The env metrics are reduced on device:
    each metric summed over envs at every step, so no [T, N] copy is kept; those of
    `metrics.MAXED_ENV_METRICS` also by their maximum over envs, under their name + "@max".
    """

    def one_step(c: RolloutCarry, _):
        key, k_act = jax.random.split(c.rng)
        a_carry, c_carry, action, log_prob, value, mean = act(policy, params, c, k_act)
        nxt = env_step(c.env_state, action)
        tr = Transition(
            obs=c.env_state.obs, is_first=c.is_first, action=action, log_prob=log_prob, value=value, mean=mean,
            reward=nxt.reward, terminated=nxt.terminated, truncated=nxt.truncated, target=nxt.target,
        )
        sums = {k: jnp.sum(v) for k, v in nxt.metrics.items()}
        sums.update({k + M.MAX_SUFFIX: jnp.max(nxt.metrics[k]) for k in M.MAXED_ENV_METRICS if k in nxt.metrics})
        return RolloutCarry(nxt, a_carry, c_carry, nxt.terminated | nxt.truncated, key), (tr, sums)

    carry, (traj, sums) = jax.lax.scan(one_step, carry, None, length=num_steps)
    return carry, traj, sums


def bootstrap_value(policy: Policy, params: dict, carry: RolloutCarry) -> jax.Array:
    """[N] V(s_T) of the observation after the rollout (the carry itself is not advanced)."""
    obs = carry.env_state.obs
    _, value = policy.critic.apply(params["critic"], carry.critic_carry, obs["critic"][None], carry.is_first[None])
    return value[0]
