"""The `update` layer: the PPO + reconstruction update alone (`swaqjax.train.learn` on one stored
rollout batch: GAE, target statistics, epochs x minibatches), timed under each way of running
it that keeps the paper's math: how the LSTMs are replayed (`ppo.recurrence`, `ppo.scan_unroll`,
`ppo.hoist_input`) and the matmul precision.

Every variant updates from the same state on the same batch, so their parameters after the
update must agree up to float rounding: each result carries the largest parameter difference
from the first variant's (`max_param_diff`) beside the largest step the update took
(`max_param_step`), which is what checks a GPU-only variant (cuDNN) on the GPU. Adam divides
each gradient by its running RMS, so a parameter whose gradient is near zero can move by a
fraction of the step on rounding alone: a difference of ~1e-3 of the step is rounding, one of
the step's size is a different update.
"""

from __future__ import annotations

import gc
from typing import Any, Callable, Sequence

import jax
import jax.numpy as jnp

from swaqjax import config as C
from swaqjax.bench.system import physics_info
from swaqjax.bench.timing import device_memory, log, measure
from swaqjax.bench.train_bench import placed_state
from swaqjax.networks.cudnn_lstm import on_cuda
from swaqjax.train import build_trainer, collect, learn

# comma-separated ppo.* settings, each on top of PLAIN_SCAN (so a variant names only what it
# changes); the first is the reference: the plain scan, the default until the twenty-ninth session
PLAIN_SCAN = ("recurrence=scan", "hoist_input=false", "scan_unroll=1")
DEFAULT_VARIANTS = (
    "recurrence=scan",
    "recurrence=scan,hoist_input=true",
    "recurrence=scan,scan_unroll=4",
    "recurrence=fused",
    "recurrence=fused,hoist_input=true",
    "recurrence=fused,hoist_input=true,scan_unroll=4",
    "recurrence=fused,hoist_input=true,scan_unroll=24",
    "recurrence=cudnn",
    "matmul_precision=bfloat16",
)


def variant_overrides(variant: str) -> list[str]:
    """"recurrence=fused,hoist_input=true" -> the ppo overrides of PLAIN_SCAN, then the variant's:
    [..., "ppo.recurrence=fused", "ppo.hoist_input=true"] (whatever the config's defaults are)."""
    items = [x.strip() for x in variant.split(",") if x.strip()]
    bad = [x for x in items if "=" not in x]
    if not items or bad:
        raise ValueError(f"--variants {variant!r}: each variant is NAME=VALUE[,NAME=VALUE...] of ppo settings "
                         "(e.g. recurrence=fused,hoist_input=true)")
    return [f"ppo.{x}" for x in (*PLAIN_SCAN, *items)]


def _max_abs_diff(a: Any, b: Any) -> float:
    return float(max(jnp.max(jnp.abs(x - y)) for x, y in zip(jax.tree.leaves(a), jax.tree.leaves(b))))


def _skipped(cfg: C.TrainConfig, variant: str, why: str) -> dict[str, Any]:
    return {"phase": "update", "impl": cfg.env.physics.impl, "variant": variant, "num_envs": cfg.env.num_envs,
            "iterations": 1, "error": why}


def bench_update(cfg: C.TrainConfig, variants: Sequence[str] = DEFAULT_VARIANTS, reps: int = 3,
                 on_result: Callable[[list[dict[str, Any]]], None] | None = None) -> list[dict[str, Any]]:
    """One result per variant: the update alone timed `reps` times (median) from one rollout of
    `cfg` (its N envs x T steps), with its parameter difference from the first variant.

    `on_result([result])` is called as each variant ends (the bench rewrites its JSON then, so a
    time-boxed run keeps the variants it finished). A variant that fails to compile or run (a
    GPU-only kernel on a card it does not support) is an entry with `error`, and the next one runs."""
    configs = [C.validate(C.apply_overrides(cfg, variant_overrides(v))) for v in variants]
    n, t = cfg.env.num_envs, cfg.ppo.num_steps
    log(f"update {cfg.robot}/{cfg.method} N={n} T={t}: building the trainer and one rollout")
    trainer = build_trainer(cfg)
    ts = placed_state(trainer, cfg, 1)
    key = jax.random.key(cfg.seed + 1)
    _, traj, _, last_value = jax.jit(lambda s: collect(trainer, s, key))(ts)
    results, first = [], None

    def done(entry: dict[str, Any]) -> None:
        results.append(entry)
        if on_result is not None:
            on_result([entry])

    for variant, vcfg in zip(variants, configs):
        if vcfg.ppo.recurrence == "cudnn" and not on_cuda():
            done(_skipped(cfg, variant, f"cuDNN needs a CUDA GPU (backend {jax.default_backend()})"))
            continue
        tr = trainer._replace(cfg=vcfg)
        fn = jax.jit(lambda s, tj, lv, tr=tr: learn(tr, s, tj, lv, key)[0].params)
        try:
            params, _, timing, _ = measure(fn, (ts, traj, last_value), reps, carry=None, what=f"update [{variant}]")
        except Exception as err:  # noqa: BLE001 - a benchmark reports a variant that cannot run and goes on
            log(f"update [{variant}]: failed: {type(err).__name__}: {err}")
            done(_skipped(cfg, variant, f"{type(err).__name__}: {str(err)[:400]}"))
            continue
        if first is None:  # the reference: the first variant that ran, and the step it took from ts
            first, step = params, _max_abs_diff(params, ts.params)
        base = results[0]["seconds"]["median"] if results and "seconds" in results[0] else None
        done({
            "phase": "update", "impl": trainer.env.impl, "variant": variant, "overrides": variant_overrides(variant),
            "num_envs": n, "num_steps": t, "batch": cfg.batch_size, "iterations": 1, "reps": max(reps, 2),
            "robot": cfg.robot, "method": cfg.method, "physics": physics_info(cfg, trainer.env.impl),
            "ppo": {"num_epochs": vcfg.ppo.num_epochs, "num_minibatches": vcfg.ppo.num_minibatches,
                    "recurrence": vcfg.ppo.recurrence, "scan_unroll": vcfg.ppo.scan_unroll,
                    "hoist_input": vcfg.ppo.hoist_input, "matmul_precision": vcfg.ppo.matmul_precision},
            "compile_s": timing.compile_s, "warmup_s": timing.warmup_s, "seconds": timing.summary(),
            "update_s": timing.median, "transitions_per_s": timing.rate(cfg.batch_size),
            "over_first": None if base is None else base / timing.median,
            "max_param_diff": _max_abs_diff(params, first), "max_param_step": step,
            "memory": device_memory(jax.local_devices()[:1]),
        })
        del params
    del ts, traj, last_value, first
    gc.collect()
    return results
