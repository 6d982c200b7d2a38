"""The `train` layer: whole PPO iterations (`swaqjax.train.make_chunk_fn`: rollout, GAE, target
statistics, epochs x minibatches of updates) timed end to end, optionally split into the rollout
and the update timed alone; S independent runs vmapped in one program (`--seeds`), and their
aggregate rate against the single run; the wall-clock of the paper's 6000 iterations at the
measured rate."""

from __future__ import annotations

import gc
from typing import Any, Sequence

import jax
import numpy as np

from swaqjax import config as C
from swaqjax.bench.system import physics_info
from swaqjax.bench.timing import Timing, device_memory, log, measure, program_bytes
from swaqjax.bench.warp_stats import kernel_cache_entries, warp_results
from swaqjax.seeds import stack
from swaqjax.train import build_trainer, collect, init_program, learn, make_chunk_fn, place


def _hm(seconds: float) -> dict[str, Any]:
    h, m = divmod(seconds / 60.0, 60.0)
    return {"seconds": seconds, "hours": seconds / 3600.0, "minutes": seconds / 60.0, "text": f"{int(h)}h{int(m):02d}m"}


def _projected_6000(cfg: C.TrainConfig, seeds: int, per_s: float, iteration_s: float) -> dict[str, Any]:
    """The paper protocol's wall-clock (all `seeds` runs) at `per_s` transitions/s and at `iteration_s`."""
    paper = C.preset(cfg.robot, cfg.method, "paper")
    return {
        "iterations": paper.iterations, "batch": paper.batch_size, "seeds": seeds,
        "at_paper_batch": _hm(seeds * paper.iterations * paper.batch_size / per_s),
        "at_this_batch": _hm(paper.iterations * iteration_s),
        "note": "paper iterations x paper batch / measured transitions_per_s (at_paper_batch); "
                "paper iterations x measured iteration_s (at_this_batch); host logging excluded",
    }


def placed_state(trainer, cfg: C.TrainConfig, seeds: int):
    """The initial train state of `seeds` runs (seeds cfg.seed, cfg.seed + 1, ...), stacked for
    S > 1 and placed on the trainer's devices."""
    init = init_program(trainer)
    states = [init(jax.random.key(cfg.seed + k)) for k in range(seeds)]
    return place(trainer, states[0] if seeds == 1 else stack(states))


def _split_timing(trainer, ts, reps: int, what: str, n: int, t: int, iteration_s: float) -> dict[str, Any]:
    """The two halves of `train.iteration`, with the same keys, jitted and timed alone from `ts`:
    the rollout (`collect`: rollout + bootstrap value) and the update (`learn` on its batch)."""
    def rollout_only(s):
        return collect(trainer, s, jax.random.split(s.rng, 3)[1])

    def update_only(s, traj, last_value):
        upd, _, loss_metrics, recon_err = learn(trainer, s, traj, last_value, jax.random.split(s.rng, 3)[2])
        return upd, loss_metrics, recon_err

    r_out, _, r_time, _ = measure(jax.jit(rollout_only), (ts,), reps, carry=None, what=f"{what} [rollout]")
    _, traj, _, last_value = r_out
    del r_out
    u_out, _, u_time, _ = measure(jax.jit(update_only), (ts, traj, last_value), reps, carry=None,
                                  what=f"{what} [update alone]")
    del u_out, traj, last_value
    rollout_s = r_time.median
    return {"rollout": {"compile_s": r_time.compile_s, "seconds": r_time.summary(), "steps_per_s": r_time.rate(n * t)},
            "update_alone": {"compile_s": u_time.compile_s, "seconds": u_time.summary()},
            "rollout_s": rollout_s, "update_s": iteration_s - rollout_s, "update_alone_s": u_time.median,
            "rollout_fraction": rollout_s / iteration_s, "rollout_steps_per_s": n * t / rollout_s}


def _chunk_result(cfg: C.TrainConfig, env, timing: Timing, metrics, it: int, reps: int, devices: int,
                  seeds: int) -> dict[str, Any]:
    """The entries of a train result that the timed chunk gives (rates, loss, sizes)."""
    loss = np.asarray(metrics.get("loss/total", np.zeros(1)))
    return {
        "phase": "train", "impl": env.impl, "seeds": seeds, "num_envs": cfg.env.num_envs,
        "num_steps": cfg.ppo.num_steps, "batch": cfg.batch_size, "iterations": it, "reps": max(reps, 2),
        "devices": devices, "robot": cfg.robot, "method": cfg.method, "physics": physics_info(cfg, env.impl),
        "ppo": {"num_epochs": cfg.ppo.num_epochs, "num_minibatches": cfg.ppo.num_minibatches},
        "compile_s": timing.compile_s, "warmup_s": timing.warmup_s, "seconds": timing.summary(),
        "transitions_per_s": timing.rate(seeds * it * cfg.batch_size), "iteration_s": timing.median / it,
        "finite_loss": bool(np.all(np.isfinite(loss))),
    }


def bench_train(cfg: C.TrainConfig, iterations: int, reps: int = 3, devices: Sequence[jax.Device] | None = None,
                split: bool = True, seeds: int = 1) -> dict[str, Any]:
    """Whole PPO iterations via `make_chunk_fn(trainer, iterations)` on `init_state`, timed end to end.

    `cfg.env.num_envs` is the total N (sharded over `devices`). One call = `iterations`
    iterations in one jit (state donated), as `swaqjax.train` runs a chunk. With `split`, the
    rollout (`rollout` + `bootstrap_value`) and the update (GAE, statistics, `update`, on the
    batch that rollout produced) are also jitted and timed alone, from the same state.
    `seeds` > 1: that many runs (seeds cfg.seed, cfg.seed + 1, ...) stacked and vmapped in one
    program, as `train --seeds` runs them (no split).
    """
    devices = list(devices if devices is not None else jax.local_devices()[:1])
    n, t, it = cfg.env.num_envs, cfg.ppo.num_steps, int(iterations)
    what = (f"train {cfg.robot}/{cfg.method} N={n} T={t} iterations={it} devices={len(devices)} "
            f"impl={cfg.env.physics.impl}" + (f" seeds={seeds}" if seeds > 1 else ""))
    log(f"{what}: building the trainer")
    trainer = build_trainer(cfg, devices=devices, seeds=seeds)
    ts = placed_state(trainer, cfg, seeds)
    before = kernel_cache_entries()
    out, (ts,), timing, compiled = measure(make_chunk_fn(trainer, it), (ts,), reps,
                                             carry=lambda o: o[0], what=what)
    metrics = jax.device_get(out[1])
    del out
    res = _chunk_result(cfg, trainer.env, timing, metrics, it, reps, len(devices), seeds)
    res["program_bytes"] = program_bytes(compiled)
    del compiled
    # the seeds' envs share one Warp array: its size is the trainer env's worlds
    res.update(warp_results(trainer.env, trainer.env.worlds, before, timing, ts.env_state.data, what))
    per_s = res["transitions_per_s"]["median"]
    if seeds > 1:
        res["transitions_per_s_per_seed"] = per_s / seeds
    res["projected_6000"] = _projected_6000(cfg, seeds, per_s, res["iteration_s"])
    if split and seeds == 1:
        res.update(_split_timing(trainer, ts, reps, what, n, t, res["iteration_s"]))
    res["memory"] = device_memory(devices)
    res["peak_bytes_in_use"] = res["memory"]["peak_bytes_in_use"]
    del ts
    gc.collect()
    return res


def seeds_over_single(results: Sequence[dict[str, Any]]) -> None:
    """Set `over_single` on each several-seed train result: its aggregate transitions/s over the
    median of the 1-seed result in `results` (one N, one card); nothing without that result."""
    single = next((r for r in results if r.get("seeds", 1) == 1 and "transitions_per_s" in r), None)
    for r in results:
        if single is not None and r.get("seeds", 1) > 1:
            r["over_single"] = r["transitions_per_s"]["median"] / single["transitions_per_s"]["median"]
