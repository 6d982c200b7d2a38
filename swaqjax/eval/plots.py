"""The pictures of an evaluation: `eval_success.png` (success rate per terrain type x level),
the run's training curves (swaqjax.plots), and the video of one episode (swaqjax.render).
None of them is fatal: a failure is logged (plots) or recorded in the returned dict (video).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from swaqjax import render
from swaqjax.env import LocomotionEnv
from swaqjax.env.model import compile_scene
from swaqjax.terrain import crop
from swaqjax.plots import save_figure

VIDEO_SIZE = render.VIDEO_SIZE  # width, height
VIDEO_FPS = render.VIDEO_FPS
VIDEO_MARGIN = 6.0  # [m] of terrain drawn around the episode's path, beyond the camera's distance


def plot_success(report: dict, path: Path) -> Path:
    """Heat-map of the success rate per terrain type (rows) x level (columns), annotated."""
    from matplotlib.figure import Figure

    levels = report["settings"]["levels"]
    types = report["settings"].get("types") or list(report["results"])  # the evaluated types
    grid = np.full((len(types), len(levels)), np.nan)
    for i, t in enumerate(types):
        for j, lvl in enumerate(levels):
            if report["results"][t] is not None:
                grid[i, j] = report["results"][t][str(lvl)]["success_rate"]
    fig = Figure(figsize=(max(4.0, 1.6 + 0.8 * len(levels)), 1.2 + 0.45 * len(types)), dpi=110, layout="constrained")
    ax = fig.subplots()
    im = ax.imshow(grid, vmin=0.0, vmax=1.0, cmap="RdYlGn", aspect="auto")
    for i in range(len(types)):
        for j in range(len(levels)):
            ax.text(j, i, "n/a" if np.isnan(grid[i, j]) else f"{grid[i, j]:.2f}", ha="center", va="center", fontsize=8)
    ax.set_xticks(range(len(levels)), [str(x) for x in levels], fontsize=8)
    ax.set_yticks(range(len(types)), types, fontsize=8)
    ax.set_xlabel("level", fontsize=9)
    s = report["settings"]
    ax.set_title(f"success rate, {report['robot']} / {report['method']} @ {report['checkpoint']}\n"
                 f"v_x = {s['command'][0]:g} m/s, {s['episodes_per_tile']} episode(s) per tile", fontsize=9)
    fig.colorbar(im, ax=ax, fraction=0.05)
    return save_figure(fig, path)


def write_plots(report: dict, run_dir: Path | None, out_dir: Path, log) -> list[str]:
    """The training curves into `run_dir` (none for a policy folder) and eval_success.png into
    `out_dir`; the paths written (a failure is logged as a warning and left out)."""
    from swaqjax.plots import plot_training_curves

    paths: list[str] = []
    try:
        if run_dir is not None:  # a policy folder has no metrics.jsonl
            paths += [str(p) for p in plot_training_curves(run_dir / "metrics.jsonl", run_dir)]
    except (FileNotFoundError, ValueError, OSError) as e:
        log(f"warning: no training curves ({e})")
    try:
        paths.append(str(plot_success(report, out_dir / "eval_success.png")))
    except OSError as e:
        log(f"warning: could not write eval_success.png ({e})")
    return paths


def render_episode(env: LocomotionEnv, frames: np.ndarray, alive: np.ndarray, path: Path | str | None,
                   tile: tuple[str, int], log, sheet: Path | str | None = None) -> dict:
    """Render the first episode of the video env (`frames` [T+1, nq] its qpos, `alive` [T+1]
    whether that episode still runs) with `swaqjax.render` to the mp4 `path` and / or the contact
    sheet `sheet` (PNG); never raises (errors go into the dict)."""
    last = int(np.flatnonzero(alive)[-1]) if alive.any() else 0
    stride = render.frame_stride(env.dt, VIDEO_FPS)
    qpos = frames[: last + 1 : stride]
    distance = 1.2 + 4.0 * env.robot.init_base_height
    model, window = video_scene(env, qpos, VIDEO_MARGIN + distance)
    log(f"rendering {len(qpos)} frames of {tile[0]}:{tile[1]} on {window[0]} x {window[1]} terrain samples")
    info = render.render_video(model, qpos, int(env.em.base_body), path, 1.0 / (env.dt * stride),
                               distance, VIDEO_SIZE, log, sheet=sheet)
    return {"tile": f"{tile[0]}:{tile[1]}", "terrain_samples": list(window), **info}


def video_scene(env: LocomotionEnv, qpos: np.ndarray, margin: float) -> tuple[object, tuple[int, int]]:
    """A render-only `mujoco.MjModel` of `env`'s robot on the terrain within `margin` m of the base
    path of `qpos` [F >= 1, nq] (free base first), and its heightfield's (rows, cols). The training
    terrain is one heightfield of millions of samples, which software GL cannot draw at a frame a
    second; the crop holds the same ground at the same place, so `qpos` renders as it is."""
    xy = np.asarray(qpos)[:, :2]
    grid = crop(env.grid, xy.min(axis=0) - margin, xy.max(axis=0) + margin)
    return compile_scene(env.robot, grid, env.cfg.physics), grid.heights.shape
