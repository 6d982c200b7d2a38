"""Terrain reconstruction along a stair ascent and a stair descent (the paper's terrain figure).

For each of `TRAJECTORIES` one recorded episode is followed (the longest first episode among the
envs of that type at the chosen level, by default the top recorded level with risers): the
height-scan target y_{t+1} against the decoder's reconstruction at every step. Figures
(terrain_<type>.png): the across-averaged forward profile of target and reconstruction over time
(images, x forward), the RMSE over time, and side views of all scan points (target red,
reconstruction cyan) at four moments.

terrain.json (schema "swaqjax.analysis.terrain/1"): the run header, trajectories {type: {env,
level, step_height, steps, time_s [T], rmse [T], shape_rmse [T], relief [T], mean_rmse} | null},
summary {type: {envs, mean_rmse, mean_shape_rmse, mean_relief}} over the first episodes of all
recorded envs of the type, and the definitions: rmse is sqrt(mean over points (h_hat - h)^2)
[m]; shape_rmse the same after each scan's mean is removed from both (the error of the shape,
not of the height offset); relief the std of the target scan (what a flat estimate at the right
height scores).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from swaqjax.analysis.collect import Recording, Session, episode_length, pick_episode, require_groups
from swaqjax.analysis.targets import Layout, forward_profile, scan_grid, scan_rmse, split_groups
from swaqjax.plots import save_figure

SCHEMA = "swaqjax.analysis.terrain/1"
TRAJECTORIES = ("stairs_up", "stairs_down")
SNAPSHOTS = 4  # side views per figure
NEEDS = ("height_scan",)  # decoder groups read, and why
WHY = "it compares the decoder's height scan with the target"


def scans(session: Session, rec: Recording) -> tuple[np.ndarray, np.ndarray]:
    """(target, reconstruction) height scans [T, N, P] [m]."""
    require_groups(session.method, NEEDS, "terrain", WHY)
    target = split_groups(rec.target, session.layout)["height_scan"]
    return target, split_groups(rec.recon, session.layout, session.method)["height_scan"]


def errors(target: np.ndarray, recon: np.ndarray) -> dict[str, np.ndarray]:
    """rmse, shape_rmse, relief [...] of scans [..., P] (module docstring)."""
    centred = lambda a: a - a.mean(-1, keepdims=True)  # noqa: E731
    return {"rmse": scan_rmse(recon, target), "shape_rmse": scan_rmse(centred(recon), centred(target)),
            "relief": target.std(-1)}


def run_terrain(session: Session, rec: Recording, out_dir: Path, level: int | None = None) -> dict:
    """terrain.json's dict; writes terrain_<type>.png into `out_dir`."""
    target, recon = scans(session, rec)
    alive = rec.first_episode
    trajectories, summary, plots = {}, {}, []
    for name in TRAJECTORIES:
        env = pick_episode(session, rec, name, level)
        if env is None:
            trajectories[name] = summary[name] = None
            continue
        steps = episode_length(rec, env)
        err = errors(target[:steps, env], recon[:steps, env])
        trajectories[name] = {"env": env, "level": int(session.tiles.level[env]),
                              "step_height": float(session.tiles.step_height[env]), "steps": steps,
                              "time_s": (np.arange(steps) * rec.dt).tolist(),
                              **{k: v.tolist() for k, v in err.items()}, "mean_rmse": float(err["rmse"].mean())}
        envs = session.tiles.select(name)
        mask = alive[:, envs]
        all_err = errors(target[:, envs][mask], recon[:, envs][mask])
        summary[name] = {"envs": int(envs.size), **{f"mean_{k}": float(v.mean()) for k, v in all_err.items()}}
        path = Path(out_dir) / f"terrain_{name}.png"
        plots.append(str(plot_trajectory(target[:steps, env], recon[:steps, env], err, session.layout, rec.dt,
                                         f"{name} (level {trajectories[name]['level']}, riser "
                                         f"{trajectories[name]['step_height']:.3f} m, env {env})",
                                         session.title, path)))
    return {"schema": SCHEMA, **session.describe(), "trajectories": trajectories, "summary": summary,
            "plots": plots}


def plot_trajectory(target: np.ndarray, recon: np.ndarray, err: dict, layout: Layout, dt: float, what: str,
                    run: str, path: Path) -> Path:
    """The figure of one trajectory: target [T, P] and reconstruction [T, P] (module docstring)."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(10, 8.2), dpi=110, layout="constrained")
    grid = fig.add_gridspec(4, SNAPSHOTS, height_ratios=[1, 1, 0.8, 1.1])
    t_end = target.shape[0] * dt
    lo, hi = float(min(target.min(), recon.min())), float(max(target.max(), recon.max()))
    for row, (scan, label) in enumerate(((target, "target"), (recon, "reconstruction"))):
        ax = fig.add_subplot(grid[row, :])
        im = ax.imshow(forward_profile(scan, layout).T, origin="lower", aspect="auto", cmap="viridis", vmin=lo,
                       vmax=hi, extent=(0, t_end, layout.scan_x[0], layout.scan_x[-1]))
        ax.set_ylabel("forward x [m]", fontsize=8)
        ax.set_title(f"{label}: scan averaged across, over time", fontsize=9)
        fig.colorbar(im, ax=ax, fraction=0.03, pad=0.01, label="height − base [m]")
    ax = fig.add_subplot(grid[2, :])
    time = np.arange(target.shape[0]) * dt
    ax.plot(time, err["rmse"], color="tab:red", lw=1.2, label="RMSE")
    ax.plot(time, err["shape_rmse"], color="tab:purple", lw=1.0, label="RMSE of the shape (means removed)")
    ax.plot(time, err["relief"], color="0.5", lw=1.0, ls="--", label="relief (std of the target)")
    ax.set_xlim(0, t_end)
    ax.set_xlabel("time [s]", fontsize=8)
    ax.set_ylabel("[m]", fontsize=8)
    ax.legend(fontsize=7, loc="best", ncol=3)
    moments = np.linspace(0, target.shape[0] - 1, SNAPSHOTS + 2)[1:-1].astype(int)
    x = np.repeat(np.asarray(layout.scan_x), len(layout.scan_y))
    for k, t in enumerate(moments):
        ax = fig.add_subplot(grid[3, k])
        ax.scatter(x, scan_grid(target[t], layout).ravel(), s=6, color="tab:red", label="target")
        ax.scatter(x, scan_grid(recon[t], layout).ravel(), s=6, color="tab:cyan", label="reconstruction")
        ax.set_ylim(lo - 0.02, hi + 0.02)
        ax.set_title(f"t = {t * dt:.2f} s", fontsize=8)
        ax.set_xlabel("forward x [m]", fontsize=8)
        if k == 0:
            ax.set_ylabel("height − base [m]", fontsize=8)
            ax.legend(fontsize=7, loc="lower left")
    fig.suptitle(f"terrain reconstruction, {what}: {run}", fontsize=10)
    return save_figure(fig, path)
