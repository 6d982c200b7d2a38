"""One bench command from its parsed arguments: the sizes (defaults, `all`'s N = 4096, the CPU
caps), the config of each N and impl, the phases run one after another in this process, and the
report they fill (rewritten to the JSON after every phase)."""

from __future__ import annotations

import argparse
import functools
from pathlib import Path
from typing import Any, Callable, Sequence

import jax

from swaqjax import config as C
from swaqjax.bench.capacity import CAPACITY_DEFAULTS, bench_capacity
from swaqjax.bench.ceiling import bench_ceiling
from swaqjax.bench.env_bench import bench_env
from swaqjax.bench.report import format_table, summary_table, write_json
from swaqjax.bench.scaling import bench_scaling
from swaqjax.bench.stages import bench_stages
from swaqjax.bench.system import physics_info, system_info
from swaqjax.bench.timing import log
from swaqjax.bench.train_bench import bench_train, seeds_over_single
from swaqjax.bench.update_bench import bench_update
from swaqjax.env.backend import configure_warp, resolve_impl, with_resolved_impl

PAPER_NUM_ENVS = 4096
GPU_DEFAULTS = {"num_envs": PAPER_NUM_ENVS, "steps": 100, "iterations": 5}
CPU_CAPS = {"num_envs": 32, "steps": 10, "iterations": 2}  # the CPU default and ceiling of each
PHASES = {"all": ("ceiling", "env", "train")}  # the phases of a command (else the command alone)


def resolve_sizes(args: argparse.Namespace) -> tuple[list[int], int, int, list[str]]:
    """(env counts, steps, iterations, notes): defaults, `all`'s N=4096, and the CPU caps."""
    notes = []
    cpu = jax.default_backend() == "cpu" and not args.no_cpu_cap
    given = list(args.num_envs or [])
    default_n = CAPACITY_DEFAULTS["num_envs"] if args.command == "capacity" else PAPER_NUM_ENVS
    ns = sorted(set(given + [PAPER_NUM_ENVS])) if args.command == "all" else (given or [default_n])
    steps = args.steps if args.steps is not None else (
        CAPACITY_DEFAULTS["steps"] if args.command == "capacity" else GPU_DEFAULTS["steps"])
    iters = args.iterations if args.iterations is not None else GPU_DEFAULTS["iterations"]
    if cpu:
        capped = sorted(set(min(n, CPU_CAPS["num_envs"]) for n in ns))
        if capped != ns:
            notes.append(f"CPU backend: num_envs {ns} capped to {capped} (--no-cpu-cap to run them)")
        ns = capped
        if steps > CPU_CAPS["steps"]:
            if args.command not in ("train", "update", "stages"):
                notes.append(f"CPU backend: steps {steps} capped to {CPU_CAPS['steps']}")
            steps = CPU_CAPS["steps"]
        if iters > CPU_CAPS["iterations"]:
            if args.command in ("train", "all"):
                notes.append(f"CPU backend: iterations {iters} capped to {CPU_CAPS['iterations']}")
            iters = CPU_CAPS["iterations"]
    if min(ns) < 1 or steps < 1 or iters < 1 or min(args.seeds) < 1:
        raise ValueError("--num-envs, --steps, --iterations and --seeds must be positive")
    if args.seeds != [1] and (args.scaling or len(args.devices or [1]) > 1):
        raise ValueError("--seeds times one device count: run the --devices sweep and --seeds apart")
    return ns, steps, iters, notes


def base_config(args: argparse.Namespace, num_envs: int | None = None, impl: str | None = None) -> C.TrainConfig:
    """The preset with --seed, --set, N, --warp-nconmax/njmax and `impl` applied (impl resolved)."""
    cfg = C.preset(args.robot, args.method, args.preset)
    overrides = [f"seed={args.seed}"] + list(args.set)
    if num_envs is not None:
        overrides.append(f"env.num_envs={num_envs}")
    if getattr(args, "warp_nconmax", None):
        overrides.append(f"env.physics.nconmax={args.warp_nconmax}")
    if getattr(args, "warp_njmax", None):
        overrides.append(f"env.physics.njmax={args.warp_njmax}")
    if impl is not None:
        overrides.append(f"env.physics.impl={impl}")
    return with_resolved_impl(C.validate(C.apply_overrides(cfg, overrides)))


def resolve_impls(names: Sequence[str]) -> list[tuple[str, str | None]]:
    """[(impl, why it cannot run or None)] for --impl, "auto" resolved, duplicates dropped."""
    out: dict[str, str | None] = {}
    for name in names:
        try:
            out.setdefault(resolve_impl(name), None)
        except ValueError as err:
            out.setdefault(name, str(err))
    return list(out.items())


def _skipped(phase: str, impl: str, n: int, k: int, why: str) -> dict[str, Any]:
    log(f"{phase} impl={impl} N={n}: skipped: {why}")
    key = "iterations" if phase == "train" else "steps"
    return {"phase": phase, "impl": impl, "num_envs": n, key: k, "error": why}


def _new_report(args: argparse.Namespace, ns: list[int], steps: int, iters: int, notes: list[str],
                impls: list[tuple[str, str | None]], warp_cache: Any) -> dict[str, Any]:
    """The report before any phase ran (`complete` false, no results)."""
    runnable = [impl for impl, why in impls if why is None]
    cfg0 = base_config(args, impl=runnable[0] if runnable else "jax")
    return {
        "command": args.command, "robot": args.robot, "method": args.method, "preset": args.preset,
        "system": system_info(), "physics": physics_info(cfg0), "impl": [impl for impl, _ in impls],
        "overrides": list(args.set), "seed": args.seed, "num_envs": ns, "steps": steps, "iterations": iters,
        "reps": max(args.reps, 2), "compile_cache": getattr(args, "compile_cache", None), "warp_cache": warp_cache,
        "notes": notes, "complete": False, "results": [],
    }


def record(report: dict[str, Any], json_path: str | Path | None, new: Sequence[dict[str, Any]]) -> None:
    """Add the results `new` to `report`, refresh its tables, log their rows, rewrite the JSON."""
    report["results"].extend(new)
    report["table"] = format_table(report["results"])
    if report["command"] == "all":
        report["summary_table"], report["summary"] = summary_table(report["results"])
    for line in format_table(new).splitlines()[1:]:
        log(f"result: {line}")
    if json_path is not None:
        write_json(report, json_path)


def _run_train(args: argparse.Namespace, cfg: C.TrainConfig, iters: int, ks: list[int], report: dict[str, Any],
               finish: Callable[[Sequence[dict[str, Any]]], None]) -> None:
    """The train phase of one N and impl: a --devices scaling sweep, or each --seeds count on ks[0] devices."""
    if len(ks) > 1 or args.scaling:
        sc = bench_scaling(cfg, ks, args.scaling or "weak", iters, args.reps, split=not args.no_split)
        report.setdefault("scaling", []).append(dict(sc, num_envs=cfg.env.num_envs, runs=len(sc["runs"])))
        finish(sc["runs"])
        return
    timed: list[dict[str, Any]] = []
    for seeds in args.seeds:
        timed.append(bench_train(cfg, iters, args.reps, devices=jax.local_devices()[:ks[0]],
                                 split=not args.no_split, seeds=seeds))
        seeds_over_single(timed)
        finish(timed[-1:])


def _run_phases(args: argparse.Namespace, cfg: C.TrainConfig, phases: Sequence[str], steps: int, iters: int,
                ks: list[int], report: dict[str, Any], finish: Callable[[Sequence[dict[str, Any]]], None]) -> None:
    """Every phase of the command on `cfg` (one N, one runnable impl), each recorded as it ends."""
    n = cfg.env.num_envs
    if "capacity" in phases:
        finish([bench_capacity(cfg, n, steps, args.seed, args.level)])
    if "ceiling" in phases:
        finish([bench_ceiling(cfg, n, steps, args.reps, args.seed)])
    if "env" in phases:
        finish([bench_env(cfg, n, steps, args.reps, args.seed)])
    if "train" in phases:
        _run_train(args, cfg, iters, ks, report, finish)
    if "update" in phases:
        bench_update(cfg, args.variants, args.reps, on_result=finish)
    if "stages" in phases:
        finish([bench_stages(cfg, n, args.reps, args.seed)])


def run(args: argparse.Namespace, json_path: str | Path | None = None) -> dict[str, Any]:
    """Run the command of `args`; returns the report (what goes into the JSON).

    With `json_path`, the report is (re)written there after every phase with `complete` false,
    so a run cut short (a time-boxed job) keeps what it measured; the last write has it true.
    """
    if getattr(args, "compile_cache", None):
        jax.config.update("jax_compilation_cache_dir", str(args.compile_cache))
        jax.config.update("jax_persistent_cache_min_compile_time_secs", 1.0)
    warp_cache = configure_warp(getattr(args, "warp_cache", None))
    ns, steps, iters, notes = resolve_sizes(args)
    for note in notes:
        log(note)
    impls = resolve_impls(args.impl)
    report = _new_report(args, ns, steps, iters, notes, impls, warp_cache)
    log(f"{args.command}: {args.robot}/{args.method} preset={args.preset} on {report['system']['device_kind']} "
        f"({report['system']['backend']}), N={ns}, K={steps}, iterations={iters}")
    finish = functools.partial(record, report, json_path)
    ks = args.devices or [1]
    if max(ks) > jax.local_device_count() or min(ks) < 1:
        raise ValueError(f"--devices {ks}: this host has {jax.local_device_count()} local devices")
    phases = PHASES.get(args.command, (args.command,))
    for n in ns:
        for impl, why in impls:
            if why is not None:
                finish([_skipped(p, impl, n, iters if p == "train" else steps, why) for p in phases])
            else:
                _run_phases(args, base_config(args, n, impl), phases, steps, iters, ks, report, finish)
    report["complete"] = True
    if json_path is not None:
        write_json(report, json_path)
    return report
