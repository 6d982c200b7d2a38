"""`python -m swaqjax.experiments {run,report,keep,restore,rename}`: the paper's experiments in one command.

    python -m swaqjax.experiments run --robot g1 --methods swaq dwaq mlp lstm_heightmap transformer --seeds 0 1 2 \\
        [--ablations] [--iterations N] [--time-limit-min M] [--set PATH=VALUE ...] [--dry-run]
    python -m swaqjax.experiments report --robot g1 [--out DIR] [--results DIR] [--iterations N] [--include-partial]
    python -m swaqjax.experiments keep --run runs/g1_swaq_s0 [runs/...] [--results DIR] [--resumable]
    python -m swaqjax.experiments restore --kept results/g1/g1_swaq_s0 [...] [--runs-dir DIR] [--force]
    python -m swaqjax.experiments rename --run runs/g1_sf_s0 --to g1_swaq_s0 --why "..."

`run` trains or resumes every (method, seed) run under runs/ (swaqjax.experiments.grid) and
keeps each finished one in results/<robot>/ (swaqjax.experiments.keep); `report` aggregates
whatever runs exist (swaqjax.experiments.report). `keep --resumable` keeps an unfinished run with its
latest checkpoint, and `restore` puts it back under runs/ on another machine, so a run trained in
time-boxed sessions on machines that do not outlive them goes on where the last one stopped. `rename`
moves a run directory to another name (a run of another protocol than the grid's name now means,
or a one-off run that becomes a grid run), recording why in its sessions.jsonl. Bad input: `error: ...` and exit status 2;
Ctrl-C: the running run stops after its chunk with a checkpoint, exit status 130.
"""

from __future__ import annotations

import argparse
import shlex
import sys
from functools import partial
from pathlib import Path
from typing import Sequence

from swaqjax.experiments import paper as P
from swaqjax.experiments import runs as R

EXIT_BAD_INPUT, EXIT_FAILED, EXIT_INTERRUPTED = 2, 1, 130


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m swaqjax.experiments", description=__doc__.split("\n")[0])
    sub = p.add_subparsers(dest="command", required=True)

    run = sub.add_parser("run", help="train or resume the grid of (method, seed) runs")
    run.add_argument("--robot", default="g1", help="robot (default g1, the paper's humanoid)")
    run.add_argument("--methods", nargs="+", default=list(P.SYSTEMS), metavar="METHOD",
                     help="methods (default: the five systems); trained in the paper's priority order")
    run.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2], metavar="SEED", help="seeds (default 0 1 2)")
    run.add_argument("--ablations", action="store_true", help="add swaq_no_terrain, swaq_no_state, swaq_no_recon")
    run.add_argument("--iterations", type=int, help="iterations per run (default: the preset's, 6000)")
    run.add_argument("--time-limit-min", type=float, help="stop the whole grid after this many minutes, resumably")
    run.add_argument("--set", nargs="*", default=[], metavar="PATH=VALUE", help="config overrides for every run")
    run.add_argument("--preset", default="paper", help="paper (default) or smoke (a CPU check)")
    run.add_argument("--tag", default="", help="run-name suffix: a separate grid (e.g. other --set values)")
    run.add_argument("--runs-dir", default=str(R.RUNS_DIR), help="where the runs train (default runs)")
    run.add_argument("--results", default=str(R.RESULTS_DIR), help="where finished runs are kept (default results)")
    run.add_argument("--no-keep", action="store_true", help="do not keep finished runs in --results")
    run.add_argument("--dry-run", action="store_true", help="print the plan and the ETA, train nothing")
    run.add_argument("--seeds-together", action="store_true",
                     help="train the seeds of a method that start from the same iteration as ONE program "
                          "(swaqjax.train.train_seeds); each seed's run is still its own run dir")

    rep = sub.add_parser("report", help="aggregate the runs into the paper's Table, figures and tests")
    rep.add_argument("--robot", default="g1")
    rep.add_argument("--out", help="output folder (default docs/results/<robot>)")
    rep.add_argument("--results", default=str(R.RESULTS_DIR), help="kept runs' root (default results)")
    rep.add_argument("--runs-dir", default=str(R.RUNS_DIR), help="training runs (default runs)")
    rep.add_argument("--tag", default="", help="the grid's run-name suffix (default none)")
    rep.add_argument("--include-partial", action="store_true", help="aggregate unfinished runs too")
    rep.add_argument("--iterations", type=int, help="the protocol's iterations: runs trained less far are listed, "
                     "not aggregated (default the paper's 6000; the grid's --iterations if it had one)")
    rep.add_argument("--smooth", type=int, help="moving-average window of the curves (default 50)")

    keep = sub.add_parser("keep", help="keep finished runs in compact form under --results")
    keep.add_argument("--run", nargs="+", required=True, metavar="DIR", help="run directories (runs/NAME)")
    keep.add_argument("--results", default=str(R.RESULTS_DIR), help="kept runs' root (default results)")
    keep.add_argument("--allow-unfinished", action="store_true", help="keep a run that has not finished")
    keep.add_argument("--resumable", action="store_true",
                      help="also keep its latest checkpoint (resume.tar.xz) so that another machine trains it further")

    res = sub.add_parser("restore", help="put kept runs' checkpoints back under --runs-dir to train them further")
    res.add_argument("--kept", nargs="+", required=True, metavar="DIR", help="kept folders (results/<robot>/NAME)")
    res.add_argument("--runs-dir", default=str(R.RUNS_DIR), help="where to restore them (default runs)")
    res.add_argument("--force", action="store_true", help="replace a run directory that is behind the kept checkpoint")
    ren = sub.add_parser("rename", help="move a run directory to another name, recording why in its sessions.jsonl")
    ren.add_argument("--run", required=True, metavar="DIR", help="the run directory (runs/NAME)")
    ren.add_argument("--to", required=True, metavar="NAME", help="its new name, beside it")
    ren.add_argument("--why", required=True, help="why (recorded)")
    ren.add_argument("--results", default=str(R.RESULTS_DIR), help="kept runs' root, to name a kept copy left behind")
    return p


def _run(args: argparse.Namespace, argv: Sequence[str], log) -> int:
    from swaqjax.experiments import grid as G

    methods = list(args.methods) + (list(P.ABLATIONS) if args.ablations else [])
    overrides = list(args.set) + ([f"iterations={args.iterations}"] if args.iterations is not None else [])
    if args.time_limit_min is not None and not args.time_limit_min > 0:
        raise ValueError(f"--time-limit-min {args.time_limit_min}: give a positive number of minutes")
    plan = G.plan_grid(args.robot, methods, args.seeds, args.preset, overrides, Path(args.runs_dir), args.tag,
                       Path(args.results), log=log)
    command = "python -m swaqjax.experiments " + shlex.join(argv)
    if args.dry_run:
        import jax

        rates = G.measure_rates(plan, jax.devices()[0].device_kind)
        for r in plan:
            at = r.kept if r.state == "waiting" else (r.done or 0)
            log(f"  {r.name:<32} {r.state:<8} {at:>6}/{r.cfg.iterations}" + (" (kept elsewhere)" if r.state == "waiting" else ""))
        log(f"grid: {G.summary_text(plan)}; {G.eta_text(plan, rates, args.seeds_together)}")
        return 0
    limit = None if args.time_limit_min is None else 60.0 * args.time_limit_min
    result = G.run_grid(plan, limit, log=log, results_root=None if args.no_keep else Path(args.results),
                        command=command, seeds_in_one_program=args.seeds_together)
    return EXIT_FAILED if result.failed else 0


def _report(args: argparse.Namespace, log) -> int:
    from swaqjax.experiments.report import make_report

    if args.smooth is not None and args.smooth < 1:
        raise ValueError(f"--smooth {args.smooth}: a window of at least 1 iteration")
    report, paths = make_report(args.robot, None if args.out is None else Path(args.out), Path(args.runs_dir),
                                Path(args.results), args.tag, args.include_partial, args.smooth, log=log,
                                iterations=args.iterations)
    used = sum(e["used"] for e in report["runs"])
    others = len(report["other_runs"])
    log(f"report of {used} run(s) ({len(report['runs'])} found) for {args.robot}"
        + (f", and {others} kept run(s) outside the grid listed apart:" if others else ":"))
    for p in paths:
        log(f"  {p}")
    return 0


def _keep(args: argparse.Namespace, log) -> int:
    from swaqjax.experiments.keep import keep_run

    for run in args.run:
        keep_run(Path(run), Path(args.results), allow_unfinished=args.allow_unfinished or args.resumable, log=log,
                 resumable=args.resumable)
    return 0


def _restore(args: argparse.Namespace, log) -> int:
    from swaqjax.experiments.keep import restore_run

    for kept in args.kept:
        restore_run(Path(kept), Path(args.runs_dir), force=args.force, log=log)
    return 0


def _rename(args: argparse.Namespace, log) -> int:
    from swaqjax.checkpoint import read_config

    old = Path(args.run)
    dest = R.rename_run(old, args.to, args.why)
    log(f"renamed {old} to {dest} (recorded in {dest / R.SESSIONS_FILE})")
    kept = R.results_dir_for(Path(args.results), read_config(dest).get("robot", "")) / old.name
    if (kept / R.KEPT_MANIFEST).is_file():
        log(f"note: {kept} still keeps it under its old name: python -m swaqjax.experiments keep --run {dest} "
            f"[--resumable], then remove {kept}")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    args = _parser().parse_args(argv)
    log = partial(print, flush=True)
    from swaqjax.checkpoint import CheckpointError

    try:
        if args.command == "run":
            return _run(args, argv, log)
        if args.command == "report":
            return _report(args, log)
        if args.command == "restore":
            return _restore(args, log)
        if args.command == "rename":
            return _rename(args, log)
        return _keep(args, log)
    except KeyboardInterrupt:
        print(f"\ninterrupted: continue with: python -m swaqjax.experiments {shlex.join(argv)}", file=sys.stderr)
        return EXIT_INTERRUPTED
    except (ValueError, FileNotFoundError, FileExistsError, CheckpointError) as err:
        print(f"error: {err}", file=sys.stderr)
        return EXIT_BAD_INPUT


if __name__ == "__main__":
    sys.exit(main())
