"""How much learning signal a checkpoint's rollouts carry: the share of step rewards clipped to 0,
and the gradient of the loss on the action log-std split into its PPO and entropy parts.

    python experiments/reward_signal.py --run runs/g1_swaq_gpu --checkpoint 780 --num-envs 256
    python experiments/reward_signal.py --run runs/g1_swaq_gpu --checkpoint -1     # a fresh policy
    python experiments/reward_signal.py --run runs/g1_swaq_gpu --checkpoint -1 --set network.init_log_std=-0.69
    python experiments/reward_signal.py --run runs/g1_swaq_gpu --checkpoint 780 --action-std 0.01

It rolls out `--rollouts` consecutive rollouts of the run's `ppo.num_steps` steps (the first ones
bring the envs and recurrent state into their steady state) and measures the last one. Runs on
a CPU in a few minutes. docs/RESULTS.md (sixth session) reports its numbers.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from swaqjax import config as C
from swaqjax.algo import losses as L
from swaqjax.algo.gae import compute_gae, normalize
from swaqjax.eval import load_run, restore_params
from swaqjax.methods import actor_obs
from swaqjax.train import build_trainer, collect, env_metrics, init_state, zero_reward_frac


def with_log_std(params: dict, log_std: jax.Array) -> dict:
    """`params` ({"actor", "critic"}) with the actor's log-std [A] replaced (no input is changed)."""
    actor = {**params["actor"], "params": {**params["actor"]["params"], "log_std": log_std}}
    return {**params, "actor": actor}


def log_std_gradients(tr, params, actor_carry, traj, advantages) -> tuple[np.ndarray, np.ndarray]:
    """d/d log_std [A] of the clipped surrogate and of -entropy_coef * entropy on one rollout."""
    ppo = tr.cfg.ppo
    log_std = params["actor"]["params"]["log_std"]

    def parts(delta):
        actor = with_log_std(params, log_std + delta)["actor"]
        _, out = tr.policy.actor.apply(actor, actor_carry, actor_obs(tr.policy.method, traj.obs), traj.is_first,
                                       decode=False)
        log_prob = L.gaussian_log_prob(out.mean, out.log_std, traj.action)
        surrogate = L.policy_loss(log_prob, traj.log_prob, advantages, ppo.clip_eps)
        return surrogate, -ppo.entropy_coef * jnp.mean(L.gaussian_entropy(out.log_std, log_prob.shape))

    zero = jnp.zeros_like(log_std)
    return (np.asarray(jax.grad(lambda d: parts(d)[0])(zero)), np.asarray(jax.grad(lambda d: parts(d)[1])(zero)))


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--run", type=Path, required=True)
    p.add_argument("--checkpoint", type=int, required=True, help="iteration; -1 for a fresh initialisation")
    p.add_argument("--num-envs", type=int, default=256)
    p.add_argument("--rollouts", type=int, default=4)
    p.add_argument("--action-std", type=float, default=None,
                   help="replace the policy's action std on every joint (e.g. 0.01: nearly its mean actions)")
    p.add_argument("--set", nargs="*", default=[], metavar="FIELD=VALUE",
                   help="settings to measure under, e.g. env.rewards.feet_distance=-10 (any field with --checkpoint -1)")
    a = p.parse_args()
    if a.checkpoint >= 0 and any(not item.startswith("env.") for item in a.set):
        p.error("with a checkpoint --set takes env.* fields only: its network and PPO settings are fixed")

    cfg = load_run(a.run)
    params = restore_params(build_trainer(cfg, devices=jax.devices()[:1]), a.run, a.checkpoint) \
        if a.checkpoint >= 0 else None
    tr = build_trainer(C.apply_overrides(cfg, [*a.set, f"env.num_envs={a.num_envs}"]), devices=jax.devices()[:1])
    ts = init_state(tr, jax.random.key(0))
    if params is not None:
        ts = ts.replace(params=params)
    if a.action_std is not None:
        log_std = jnp.full_like(ts.params["actor"]["params"]["log_std"], np.log(a.action_std))
        ts = ts.replace(params=with_log_std(ts.params, log_std))
    step = jax.jit(lambda ts, k: collect(tr, ts, k))
    for k in jax.random.split(jax.random.key(1), a.rollouts):
        carry_before = ts.actor_carry
        end, traj, sums, last_value = step(ts, k)
        ts = ts.replace(env_state=end.env_state, actor_carry=end.actor_carry, critic_carry=end.critic_carry,
                        is_first=end.is_first)

    ppo = tr.cfg.ppo
    adv, _ = compute_gae(traj.reward, traj.value, traj.terminated, traj.truncated, last_value, ppo.gamma, ppo.gae_lambda)
    g_pg, g_ent = log_std_gradients(tr, ts.params, carry_before, traj, normalize(adv))
    std = np.exp(np.asarray(ts.params["actor"]["params"]["log_std"]))
    std_note = f" action std {a.action_std}" if a.action_std is not None else ""
    print(f"{a.run} checkpoint {a.checkpoint}{std_note} {' '.join(a.set)}: {traj.reward.size} transitions of the last rollout")
    print(f"  step rewards clipped to 0 (non-terminal steps): {float(zero_reward_frac(traj.reward, traj.terminated)):.3f}")
    print(f"  falls per step {float(jnp.mean(traj.terminated)):.4f}, mean step reward {float(jnp.mean(traj.reward)):.4f}")
    rates = {k[len("reward/"):]: float(v) for k, v in env_metrics(sums, a.num_envs, tr.env.dt).items()
             if k.startswith("reward/")}
    ranked = sorted(rates.items(), key=lambda kv: kv[1])
    print("  reward per second, largest penalties: " + ", ".join(f"{k} {v:+.2f}" for k, v in ranked[:5])
          + f"; tracking: lin {rates['tracking_lin_vel']:+.2f}, ang {rates['tracking_ang_vel']:+.2f}")
    print(f"  action std per joint       {np.array2string(std, precision=2, max_line_width=200)} "
          f"(mean {std.mean():.2f})")
    print(f"  d(surrogate)/d log_std     {np.array2string(g_pg, precision=4, max_line_width=200)} "
          f"(mean {g_pg.mean():+.4f})")
    print(f"  d(-c_ent entropy)/d log_std {np.array2string(g_ent, precision=4, max_line_width=200)}")


if __name__ == "__main__":
    main()
