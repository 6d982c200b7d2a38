"""The two history methods (dwaq, transformer) through the trainer.

1. The rollout -> update hand-over with a history window as the policy carry, on a tiny
   stand-in env (pure jnp, compiles in seconds): `is_first` aligned with the episode ends, the
   replay from the stored start window reproduces the rollout's log-probs exactly (ratio 1),
   and both the stored window and the resets matter.
2. A CPU smoke run per method on the real env (the smoke preset, tiny networks): two training
   iterations with finite losses, checkpoints, a resume that equals the uninterrupted run bit
   for bit (the window is part of the checkpoint), and an evaluation of the deployed path with
   the training-only parts dropped and verified absent.

Cost: each smoke run compiles one training chunk (the resumed run hits the module's persistent
compilation cache) and one evaluation rollout: ~2 CPU-minutes per method.
"""

from __future__ import annotations

import dataclasses
import math
import shutil
from pathlib import Path
from types import SimpleNamespace

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from swaqjax import config as C
from swaqjax import eval as E
from swaqjax import train as T
from swaqjax.algo import update as U
from swaqjax.algo.rollout import Policy, RolloutCarry, rollout
from swaqjax.checkpoint import Checkpointer
from swaqjax.config import NetworkConfig
from swaqjax.methods import get_method, make_networks
from swaqjax.metrics import read_metrics
from swaqjax.networks import is_training_only_name
from swaqjax.types import EnvState

from conftest import np_leaves, quiet

TINY = dict(dwaq_history=3, dwaq_encoder_sizes=(16,), dwaq_latent_dim=4, dwaq_decoder_sizes=(16,),
            dwaq_actor_sizes=(16,), transformer_context=4, transformer_dim=16, transformer_layers=1,
            transformer_heads=2, transformer_mlp=32, transformer_head_sizes=(16,))
METHODS = ("dwaq", "transformer")

# ----------------------------------------------------------------------------------- 1 stand-in env

N, STEPS, OBS, CRITIC, ACT = 4, 6, 5, 7, 2
EPISODE = jnp.array([2, 4, 9, 3])  # each env's episode length in steps: several ends inside the rollout
TARGETS = {"velocity": 3, "observation": OBS, "height_scan": 2}


def _fake_state(obs: jax.Array, step: jax.Array, done=None) -> EnvState:
    done = jnp.zeros((N,), bool) if done is None else done
    return EnvState(data=None, obs={"policy": obs, "critic": jnp.concatenate([obs, obs[:, :2]], -1)},
                    reward=jnp.zeros((N,)), terminated=jnp.zeros((N,), bool), truncated=done,
                    target=jnp.zeros((N, sum(TARGETS.values()))), metrics={"episode/done": done.astype(jnp.float32)},
                    info=step)


def _fake_step(state: EnvState, action: jax.Array) -> EnvState:
    """obs' = tanh(0.9 obs + 0.5 a); a time limit per env; on its end a fixed first observation."""
    step = state.info + 1
    done = step >= EPISODE
    moved = jnp.tanh(0.9 * state.obs["policy"] + 0.5 * jnp.tile(action, (1, 3))[:, :OBS])
    first = jnp.linspace(-1.0, 1.0, N * OBS).reshape(N, OBS)
    return _fake_state(jnp.where(done[:, None], first, moved), jnp.where(done, 0, step), done)


@pytest.mark.parametrize("name", METHODS)
def test_history_rollout_replay(name):
    net = dataclasses.replace(NetworkConfig(), **TINY)
    method = get_method(name)
    actor, critic = make_networks(method, net, ACT, TARGETS, {"policy": OBS, "critic": CRITIC})
    policy = Policy(actor, critic, method)
    k = jax.random.split(jax.random.key(0), 4)
    obs0 = jax.random.normal(k[0], (N, OBS))
    first = jnp.ones((1, N), bool)
    params = {"actor": actor.init(k[1], actor.initialize_carry(N), obs0[None], first),
              "critic": critic.init(k[2], critic.initialize_carry(N), jnp.zeros((1, N, CRITIC)), first)}
    start = RolloutCarry(_fake_state(obs0, jnp.zeros((N,), jnp.int32)), actor.initialize_carry(N),
                         critic.initialize_carry(N), jnp.ones((N,), bool), k[3])

    @jax.jit
    def run(start):
        mid, traj1, _ = rollout(policy, params, _fake_step, start, STEPS)
        end, traj2, _ = rollout(policy, params, _fake_step, mid, STEPS)
        return mid, end, traj1, traj2

    mid, end, traj1, traj2 = run(start)
    for s, e, traj in ((start, mid, traj1), (mid, end, traj2)):
        done = np.asarray(traj.truncated)
        np.testing.assert_array_equal(np.asarray(traj.is_first[0]), np.asarray(s.is_first))
        np.testing.assert_array_equal(np.asarray(traj.is_first[1:]), done[:-1])
        np.testing.assert_array_equal(np.asarray(e.is_first), done[-1])
    assert np.asarray(traj2.is_first[1:]).any()  # episodes end inside the second rollout too
    assert float(jnp.abs(mid.actor_carry.window).max()) > 0  # it starts from a full window

    index = jnp.arange(3 + OBS) if method.has_decoder else jnp.zeros(0, jnp.int32)
    log_std = params["actor"]["params"]["log_std"]
    cfg = dataclasses.replace(C.PPOConfig(), num_minibatches=1)

    @jax.jit
    def replay(start, traj):
        adv = jnp.linspace(0.0, 1.0, STEPS * N).reshape(STEPS, N)  # mean 0.5
        batch = U.Batch(traj, adv, traj.value, start.actor_carry, start.critic_carry)
        return U.loss_fn(params, policy, batch, log_std, index, jnp.ones(index.shape), cfg, jax.random.key(1))[1][0]

    parts = replay(mid, traj2)
    # ratio 1 everywhere: the clipped surrogate is -mean(A) and the KL to the rollout's policy 0
    assert float(parts["loss/policy"]) == pytest.approx(-0.5, abs=1e-6)
    assert abs(float(parts["ppo/kl"])) < 1e-8
    # the stored start window and the resets both matter: replaying without them is not the rollout
    empty = mid._replace(actor_carry=actor.initialize_carry(N))
    assert abs(float(replay(empty, traj2)["ppo/kl"])) > 1e-6
    no_reset = traj2.replace(is_first=jnp.zeros_like(traj2.is_first))
    assert abs(float(replay(mid, no_reset)["ppo/kl"])) > 1e-6


# ----------------------------------------------------------------------------------- 2 smoke runs

OVERRIDES = ["env.num_envs=4", "ppo.num_steps=4", "ppo.num_epochs=1", "ppo.num_minibatches=2", "iterations=2",
             "chunk=1", "checkpoint_every=1", "ppo.schedule=fixed"]


def _cfg(name: str) -> C.TrainConfig:
    tiny = [f"network.{k}={','.join(map(str, v)) if isinstance(v, tuple) else v}" for k, v in TINY.items()]
    return C.apply_overrides(C.preset("go1", name, "smoke"), OVERRIDES + tiny)




@pytest.fixture(scope="module", params=METHODS)
def smoke(request, tmp_path_factory):
    """Run A: 2 iterations (checkpoints 1 and 2). Run B: a copy of A cut back to checkpoint 1
    (as if it had stopped there), resumed to 2: the same program, so it hits the cache."""
    name = request.param
    base = tmp_path_factory.mktemp(name)
    ts_a = T.train(_cfg(name), base / "a", **quiet())
    shutil.copytree(base / "a", base / "b")
    shutil.rmtree(base / "b" / "checkpoints" / "2")
    ts_b = T.train(_cfg(name), base / "b", resume=True, **quiet())
    yield SimpleNamespace(name=name, dir=base / "a", ts=ts_a, ts_b=ts_b, rows=read_metrics(base / "a" / "metrics.jsonl"),
                          rows_b=read_metrics(base / "b" / "metrics.jsonl"))
    E.clear_cache()


def test_smoke_trains_checkpoints_and_resumes(smoke):
    losses = ["loss/total", "loss/policy", "loss/value", "loss/entropy", "loss/recon"]
    if smoke.name == "dwaq":
        losses += ["loss/latent_kl", "recon/velocity", "recon/observation"]
    assert [r["iteration"] for r in smoke.rows] == [0, 1]
    for r in smoke.rows:
        bad = [k for k in losses if not (isinstance(r.get(k), float) and math.isfinite(r[k]))]
        assert not bad, (r["iteration"], bad)
    assert (smoke.rows[-1]["loss/recon"] > 0) == (smoke.name == "dwaq")
    with Checkpointer(smoke.dir, keep=3) as ck:
        assert ck.all_iterations() == [1, 2]
    window = smoke.ts.actor_carry.window
    assert window.shape[:2] == (4, TINY["dwaq_history" if smoke.name == "dwaq" else "transformer_context"])
    # resumed == uninterrupted, metrics and the whole state (the history window included)
    drop = lambda r: {k: v for k, v in r.items() if not k.startswith("time/")}  # noqa: E731
    assert [drop(r) for r in smoke.rows_b] == [drop(r) for r in smoke.rows]
    for x, y in zip(np_leaves(T.checkpoint_view(smoke.ts_b)), np_leaves(T.checkpoint_view(smoke.ts))):
        np.testing.assert_array_equal(x, y)


def test_smoke_evaluates_the_deployed_path(smoke):
    report = E.evaluate(smoke.dir, levels=[0], episodes_per_tile=1, max_seconds=0.5, plots=False, write=False)
    d = report["deployed_policy"]
    params = smoke.ts.params["actor"]["params"]
    removed = sum(int(np.prod(x.shape)) for k, v in params.items() if is_training_only_name(k) for x in jax.tree.leaves(v))
    assert d["decoder_leaves_in_evaluated_params"] == 0 and d["matches_complexity"]
    assert d["decoder_params_removed"] == removed and (removed > 0) == (smoke.name == "dwaq")
    assert d["params"] == report["complexity"]["params_deploy"]
    assert d["actor"] == {"dwaq": "DWAQActor", "transformer": "TransformerActor"}[smoke.name]
    overall = report["summary"]["overall"]
    assert overall["episodes"] >= 1 and 0.0 <= overall["fall_rate"] <= 1.0 and math.isfinite(overall["distance"])
    assert Path(smoke.dir, "config.json").is_file()
