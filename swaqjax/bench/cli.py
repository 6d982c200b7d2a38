"""The command line `python -m swaqjax.bench {ceiling,env,train,all,capacity,update,stages} ...`: its flags,
and `main`, which runs the command, prints the tables and says where the JSON went (`error: ...`
and exit status 2 on bad input)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Sequence

from swaqjax.bench.report import default_json_path
from swaqjax.bench.runner import PAPER_NUM_ENVS, run
from swaqjax.bench.update_bench import DEFAULT_VARIANTS
from swaqjax.env.backend import WARP_CACHE_DIR

COMMANDS = ("ceiling", "env", "train", "all", "capacity", "update", "stages")
DESCRIPTION = "Throughput benchmark: `python -m swaqjax.bench {ceiling,env,train,all,capacity,update,stages} --robot go1|g1 ...`."


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m swaqjax.bench", description=DESCRIPTION,
                                formatter_class=argparse.RawDescriptionHelpFormatter,
                                epilog="Each number is described in the package docstring (python -c "
                                       "'import swaqjax.bench as b; print(b.__doc__)').")
    p.add_argument("command", choices=COMMANDS)
    p.add_argument("--robot", default="go1")
    p.add_argument("--method", default="swaq")
    p.add_argument("--preset", default="paper", help="config preset (paper|smoke); ceiling/env use its env config")
    p.add_argument("--num-envs", type=int, nargs="+", metavar="N",
                   help=f"env counts (default {PAPER_NUM_ENVS}; `all` always adds {PAPER_NUM_ENVS}); for "
                        "--scaling weak the per-device count")
    p.add_argument("--steps", type=int, help="ceiling/env: control steps K per timed call (default 100 on GPU)")
    p.add_argument("--iterations", type=int, help="train: PPO iterations per timed call (default 5)")
    p.add_argument("--reps", type=int, default=3, help="timed calls after the warm-up (>= 2; median reported)")
    p.add_argument("--devices", type=int, nargs="+", metavar="K",
                   help="train: use the first K local devices, N being the total (several K: a scaling "
                        "sweep); ceiling/env always run on one device")
    p.add_argument("--scaling", choices=("weak", "strong"), help="with several --devices (default weak)")
    p.add_argument("--impl", nargs="+", default=["jax"], choices=("auto", "jax", "warp"),
                   help="MJX implementation(s) each phase runs on, one after another in this process (default "
                        "jax, what training runs by default; auto: warp on a CUDA GPU with warp-lang, else jax)")
    p.add_argument("--warp-nconmax", type=int, help="= --set env.physics.nconmax=N: MJX-Warp contact slots per env "
                                                    "(default: the scene's maximum)")
    p.add_argument("--warp-njmax", type=int, help="= --set env.physics.njmax=N: MJX-Warp constraint rows per env "
                                                  "(default: the scene's maximum)")
    p.add_argument("--warp-cache", metavar="DIR", default=str(WARP_CACHE_DIR),
                   help="Warp's kernel cache (default %(default)s; WARP_CACHE_PATH overrides it): a later run loads "
                        "the compiled kernels instead of building them")
    p.add_argument("--level", type=int, help="capacity: terrain level to measure on (default: the top one)")
    p.add_argument("--no-split", action="store_true", help="train: skip the rollout/update split")
    p.add_argument("--seeds", type=int, nargs="+", default=[1], metavar="S",
                   help="train: S independent runs vmapped in one program, aggregate rate (e.g. 1 3: against one run)")
    p.add_argument("--variants", nargs="+", default=list(DEFAULT_VARIANTS), metavar="SET[,SET...]",
                   help="update: the ways to run the update, each comma-separated ppo settings (the first is the "
                        "reference; default: every recurrence, unroll and precision choice)")
    p.add_argument("--no-cpu-cap", action="store_true", help="run the sizes given even on a CPU backend")
    p.add_argument("--compile-cache", metavar="DIR",
                   help="JAX persistent compilation cache: a later run with the same programs loads them "
                        "(compile_s then measures the load; recorded in the JSON)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--set", nargs="*", default=[], metavar="PATH=VALUE", help="config overrides by dotted path")
    p.add_argument("--json", help="output path (default runs/bench/<command>_<robot>_<timestamp>.json)")
    return p


def parse_args(argv: Sequence[str] | None = None) -> argparse.Namespace:
    """The flags of `argv` (sys.argv[1:] when None); argparse exits 2 on unknown ones."""
    return _parser().parse_args(argv)


def _print_report(report: dict, path: Path) -> None:
    s, p = report["system"], report["physics"]
    print(f"\n{report['command']} {report['robot']}/{report['method']} on {s['device_kind']} ({s['backend']}), "
          f"jax {s['jax']}, mjx {s['mujoco_mjx']}, solver {p['solver_iterations']}/{p['ls_iterations']} iterations")
    for note in report["notes"]:
        print(f"note: {note}")
    print(report["table"])
    if "summary_table" in report:
        print("\n" + report["summary_table"])
    print(f"\nwrote {path}", flush=True)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command of `argv`; 0, or 2 after `error: ...` on stderr for bad input or an unwritable JSON."""
    args = parse_args(argv)
    path = Path(args.json or default_json_path(args.command, args.robot))
    try:
        report = run(args, path)
    except (ValueError, FileNotFoundError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    except OSError as err:  # the JSON (written after every phase) cannot be written
        print(f"error: {err.filename or path}: {err.strerror or err}", file=sys.stderr)
        return 2
    _print_report(report, path)
    return 0
