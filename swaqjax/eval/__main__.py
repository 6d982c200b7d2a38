"""`python -m swaqjax.eval --run DIR | --policy DIR [...]`: the CLI of swaqjax.eval (see its
__init__.py). Run as a script, it first chooses MuJoCo's OpenGL backend (EGL on a GPU host or a
headless Linux box, unless MUJOCO_GL is set), before anything imports mujoco; imported as a
module (`swaqjax.eval.main`), it leaves MUJOCO_GL to the caller. Errors print `error: ...`
and exit 2.
"""

from __future__ import annotations

import os
import sys

from swaqjax import render


def _choose_gl_backend() -> None:
    """MuJoCo's OpenGL backend for the CLI (`render.choose_gl_backend`), before mujoco is first
    imported: EGL on a GPU host (asked of JAX) or on a headless Linux box with libEGL."""
    if "MUJOCO_GL" in os.environ or "mujoco" in sys.modules:
        return
    try:
        import jax

        gpu = jax.default_backend() == "gpu"
    except Exception:  # no backend at all: the eval itself will say so
        gpu = False
    render.choose_gl_backend(gpu)


if __name__ == "__main__":  # the CLI: before mujoco is imported below (a library caller sets MUJOCO_GL itself)
    _choose_gl_backend()

import argparse  # noqa: E402
from typing import Sequence  # noqa: E402

import swaqjax.eval as package  # noqa: E402  (only its docstring: the package imports nothing eagerly)
from swaqjax.checkpoint import CheckpointError  # noqa: E402
from swaqjax.env.backend import CapacityOverflow, configure_warp  # noqa: E402
from swaqjax.eval.pipeline import evaluate  # noqa: E402
from swaqjax.eval.report import format_report  # noqa: E402
from swaqjax.eval.tiles import DEFAULT_COMMAND, DEFAULT_EPISODES, DEFAULT_MAX_SECONDS  # noqa: E402


def parse_args(argv: Sequence[str] | None = None) -> argparse.Namespace:
    p = argparse.ArgumentParser(prog="python -m swaqjax.eval", description=package.__doc__.split("\n")[0])
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--run", help="run directory (runs/<name>) with config.json and checkpoints/")
    src.add_argument("--policy", help="a policy folder (python -m swaqjax.export), e.g. policies/go1_swaq, "
                                      "instead of a run")
    p.add_argument("--checkpoint", type=int, help="iteration of the checkpoint to evaluate (default: latest)")
    p.add_argument("--episodes-per-tile", type=int, default=DEFAULT_EPISODES)
    p.add_argument("--levels", help="comma-separated levels or 'all' (default: 4 spread from 0 to the top: 0,3,6,9)")
    p.add_argument("--types", help="comma-separated terrain types (default: every type of the grid), e.g. "
                                   "stairs_up,stairs_down with many --episodes-per-tile for a tight interval")
    p.add_argument("--command", type=float, default=DEFAULT_COMMAND, help="forward velocity command v_x [m/s]")
    p.add_argument("--max-seconds", type=float, default=DEFAULT_MAX_SECONDS, help="episode length [s]")
    p.add_argument("--no-randomization", action="store_true", help="disable domain randomisation and pushes")
    p.add_argument("--hold-heading", action="store_true",
                   help="steer the yaw-rate command back to each robot's spawn heading every step, as training's "
                        "heading commands do, instead of a fixed 0 (climbing measured apart from yaw drift)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--video", help="render one episode to this mp4")
    p.add_argument("--video-tile", help="TYPE:LEVEL of the video (default stairs_up at the middle evaluated level)")
    p.add_argument("--frames", help="that episode as one PNG: a frame every 2 s, three a row (with or without --video)")
    p.add_argument("--no-plots", action="store_true")
    p.add_argument("--out", help="output directory for eval.json / eval_success.png (default: the run dir; "
                                 "runs/<policy folder name>_eval with --policy)")
    p.add_argument("--stochastic", action="store_true",
                   help="draw the actions as in training (mean + std * N(0, 1): what the curriculum promotes and "
                        "demotes on) instead of the deployed mean")
    p.add_argument("--max-action-std", type=float, default=0.0,
                   help="with --stochastic: bound each joint's std of the draw (as ppo.max_action_std trains it)")
    p.add_argument("--set", nargs="+", default=[], metavar="KEY=VALUE", dest="overrides",
                   help="change the run's env for this evaluation, e.g. env.physics.solver_iterations=2 "
                        "(env.physics / terrain / randomization / noise fields and env.fall_height_over only)")
    return p.parse_args(argv)


def main(argv: Sequence[str] | None = None) -> int:
    args = parse_args(argv)
    configure_warp()  # Warp's kernel cache under runs/ (before the first Warp model is built)
    try:
        report = evaluate(
            args.run, checkpoint=args.checkpoint, levels=args.levels, types=args.types,
            episodes_per_tile=args.episodes_per_tile, command=args.command, max_seconds=args.max_seconds,
            randomization=not args.no_randomization,
            seed=args.seed, video=args.video, video_tile=args.video_tile, frames_png=args.frames, plots=not args.no_plots,
            out_dir=args.out, overrides=args.overrides, log=lambda s: print(s, file=sys.stderr), policy=args.policy,
            stochastic=args.stochastic, max_action_std=args.max_action_std, hold_heading=args.hold_heading)
    except (FileNotFoundError, CheckpointError, ValueError, CapacityOverflow) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    print(format_report(report))
    print(f"\nwrote {report['json']}" + (f" and {len(report['plots'])} plots" if report["plots"] else ""))
    return 0


if __name__ == "__main__":
    sys.exit(main())
