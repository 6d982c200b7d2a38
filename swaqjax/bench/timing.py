"""How the benchmarks time and size a program: the progress log, `Timing` (compile, warm-up and
timed-call seconds of one jitted function), `measure` (compile, warm up, time `reps` calls), the
control-step rates of `ceiling` and `env`, and device / compiled-program memory.

Imports nothing of swaqjax: every benchmark module builds on it.
"""

from __future__ import annotations

import dataclasses
import statistics
import sys
import time
from typing import Any, Callable, Sequence

import jax
import jax.numpy as jnp

_T0 = time.perf_counter()


def log(msg: str) -> None:
    """A progress line on stderr, flushed, with seconds since the module was imported."""
    print(f"[bench {time.perf_counter() - _T0:8.1f}s] {msg}", file=sys.stderr, flush=True)


@dataclasses.dataclass
class Timing:
    """Compile, warm-up and timed-call seconds of one jitted function."""

    compile_s: float
    warmup_s: float
    times: list[float]

    @property
    def median(self) -> float:
        return statistics.median(self.times)

    def summary(self) -> dict[str, Any]:
        med = self.median
        return {"median": med, "min": min(self.times), "max": max(self.times),
                "spread": (max(self.times) - min(self.times)) / med if med > 0 else 0.0,
                "all": list(self.times)}

    def rate(self, work: float) -> dict[str, float]:
        """work / seconds: the median call and the range over calls (min/max)."""
        return {"median": work / self.median, "min": work / max(self.times), "max": work / min(self.times)}


def interleaved(calls: Sequence[tuple[Callable, Any]], reps: int, names: Sequence[str],
                what: str) -> tuple[list[Timing], list[Callable]]:
    """Compile and warm up each `(jitted fn, its one argument)` of `calls` (a progress line each:
    a run cut short still says how far it got and what a compile costs), then time them
    round-robin `reps` times (one call of each per round), so a drift of the machine's speed
    falls on all of them alike. Returns the timings and the compiled programs."""
    timings, compiled = [], []
    for i, ((fn, arg), name) in enumerate(zip(calls, names), start=1):
        t0 = time.perf_counter()
        c = fn.lower(arg).compile()
        compile_s = time.perf_counter() - t0
        t0 = time.perf_counter()
        jax.block_until_ready(c(arg))
        timings.append(Timing(compile_s, time.perf_counter() - t0, []))
        compiled.append(c)
        log(f"{what}: {i}/{len(calls)} compiled ({name}: {compile_s:.1f} s, its first call "
            f"{timings[-1].warmup_s:.3f} s)")
    for _ in range(max(int(reps), 2)):
        for c, t, (_, arg) in zip(compiled, timings, calls):
            t0 = time.perf_counter()
            jax.block_until_ready(c(arg))
            t.times.append(time.perf_counter() - t0)
    return timings, compiled


def measure(fn: Callable, args: tuple, reps: int, carry: Callable[[Any], Any] | None, what: str,
            ) -> tuple[Any, tuple, Timing, Any]:
    """Compile `fn` (a `jax.jit` function) for `args`, warm it up with one call, then time `reps`.

    With `carry` (output -> the next first argument), each call continues from the previous
    call's output (the first argument being donated); with None every call gets the same `args`.
    Returns (last output, args for a next call, timing, compiled function).
    """
    reps = max(int(reps), 2)
    log(f"{what}: compiling")
    t0 = time.perf_counter()
    compiled = fn.lower(*args).compile()
    compile_s = time.perf_counter() - t0
    log(f"{what}: compiled in {compile_s:.1f} s; warm-up call")

    def advance(a: tuple, out: Any) -> tuple:
        return a if carry is None else (carry(out),) + tuple(a[1:])

    t0 = time.perf_counter()
    out = jax.block_until_ready(compiled(*args))
    warmup_s = time.perf_counter() - t0
    args = advance(args, out)
    times = []
    for _ in range(reps):
        if carry is None:
            out = None  # free the previous output before the next call allocates its own
        t0 = time.perf_counter()
        out = jax.block_until_ready(compiled(*args))
        times.append(time.perf_counter() - t0)
        args = advance(args, out)
    log(f"{what}: warm-up {warmup_s:.2f} s; {reps} timed calls, median {statistics.median(times):.3f} s")
    return out, args, Timing(compile_s, warmup_s, times), compiled


def step_rates(timing: Timing, n: int, k: int, sub: int, ctrl_dt: float) -> dict[str, Any]:
    """`ceiling` / `env` numbers of `k` control steps of `n` envs per call: steps/s (N K / seconds),
    physics steps/s (x `sub` substeps) and the real-time factor (simulated s per wall s)."""
    rate = timing.rate(n * k)
    return {"compile_s": timing.compile_s, "warmup_s": timing.warmup_s, "seconds": timing.summary(),
            "steps_per_s": rate, "physics_steps_per_s": rate["median"] * sub,
            "realtime_factor": rate["median"] * ctrl_dt}


def fresh(tree: Any) -> Any:
    """A copy of every leaf in its own buffer, so the tree can be donated (XLA refuses to donate
    one buffer twice, and jitted outputs may share buffers)."""
    return jax.tree.map(lambda x: jnp.array(x, copy=True), tree)


def program_bytes(compiled: Any) -> dict[str, int] | None:
    """XLA's memory analysis of a compiled program (None where the backend gives none)."""
    try:
        m = compiled.memory_analysis()
    except Exception:  # noqa: BLE001 - optional backend feature
        return None
    if m is None:
        return None
    keys = ("argument_size_in_bytes", "output_size_in_bytes", "temp_size_in_bytes", "alias_size_in_bytes",
            "generated_code_size_in_bytes")
    out = {k: int(getattr(m, k)) for k in keys if hasattr(m, k)}
    if {"argument_size_in_bytes", "output_size_in_bytes", "temp_size_in_bytes"} <= out.keys():
        out["total_bytes"] = (out["argument_size_in_bytes"] + out["output_size_in_bytes"]
                              + out["temp_size_in_bytes"] - out.get("alias_size_in_bytes", 0))
    return out


def device_memory(devices: Sequence[jax.Device] | None = None) -> dict[str, Any]:
    """`memory_stats()` of device 0 (and the peak of each device used); nulls where unavailable."""
    devices = list(devices or jax.local_devices()[:1])

    def stats(d):
        try:
            return d.memory_stats() or {}
        except Exception:  # noqa: BLE001 - not all backends implement it
            return {}

    s0 = stats(devices[0])
    out = {k: s0.get(k) for k in ("peak_bytes_in_use", "bytes_in_use", "bytes_limit")}
    if len(devices) > 1:
        out["peak_bytes_in_use_per_device"] = [stats(d).get("peak_bytes_in_use") for d in devices]
    return out
