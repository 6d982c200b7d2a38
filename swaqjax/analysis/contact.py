"""First foot-riser contact on stairs (the paper's contact figure).

In every recorded stairs-up episode with risers the first riser contact t_c is the first step of
the first episode at which some foot both pushes horizontally harder than `force_fraction` of the
robot's weight (|F_xy|, the simulator's contact force, which the policy never sees) and stands
within `collect.FOOT_EDGE_RADIUS` of a stair edge: the terrain height around the sole varies by
more than `edge_fraction` of the tile's riser height (`first_riser_contact`). Around t_c
(`before_s` .. `after_s`) the horizontal force of each foot, the forward grade of the target and
of the reconstructed height scan (`targets.forward_grade`) and the height-map RMSE are aligned;
steps outside the episode are NaN.

contact.json (schema "swaqjax.analysis.contact/1"): the run header, thresholds {force_fraction,
force_N, edge_fraction}, weight_N, feet, searched (stairs-up envs with risers), events [{env,
level, step_height, t_c_s, foot, force_xy_N}], window_s [W], mean {grade_true, grade_recon, rmse}
[W] over the events, example {env, force_xy [W][nf], grade_true, grade_recon, rmse} (the first
event). contact.png: the example's forces, grades and RMSE, the event mean, and the target and
reconstructed height maps at four moments around t_c.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from swaqjax.analysis.collect import Recording, Session, require_groups
from swaqjax.analysis.targets import Layout, forward_grade, scan_grid, scan_rmse, split_groups
from swaqjax.plots import save_figure

SCHEMA = "swaqjax.analysis.contact/1"
DEFAULT_FORCE_FRACTION = 0.3  # of the robot's weight
DEFAULT_EDGE_FRACTION = 0.5  # of the tile's riser height
DEFAULT_BEFORE_S, DEFAULT_AFTER_S = 0.5, 1.5
MAP_MOMENTS_S = (-0.2, 0.0, 0.5, 1.0)  # height maps shown at t_c + these
GRAVITY = 9.81
NEEDS = ("height_scan",)  # decoder groups read, and why
WHY = "it compares the reconstructed forward grade and height map with the target"


def first_riser_contact(force_xy: np.ndarray, edge: np.ndarray, valid: np.ndarray, force_min: float,
                        edge_min: float) -> tuple[int, int] | None:
    """(step, foot) of the first step where a foot has |F_xy| > force_min [N] and an edge height
    > edge_min [m] under it, among the `valid` steps; None if there is none.
    force_xy, edge [T, nf]; valid [T] bool. Of several feet at that step, the one pushing hardest."""
    hit = (force_xy > force_min) & (edge > edge_min) & np.asarray(valid, bool)[:, None]
    steps = np.flatnonzero(hit.any(axis=1))
    if steps.size == 0:
        return None
    t = int(steps[0])
    return t, int(np.argmax(np.where(hit[t], force_xy[t], -np.inf)))


def window(series: np.ndarray, t: int, before: int, after: int, valid: np.ndarray) -> np.ndarray:
    """series [T, ...] at steps t - before .. t + after, NaN where outside [0, T) or not `valid` [T]."""
    idx = np.arange(t - before, t + after + 1)
    inside = (idx >= 0) & (idx < series.shape[0])
    out = np.full((idx.size, *series.shape[1:]), np.nan)
    ok = inside.copy()
    ok[inside] = valid[idx[inside]]
    out[ok] = series[idx[ok]]
    return out


def robot_weight(session: Session) -> float:
    """[N] the nominal total mass times g."""
    return float(np.sum(session.env.em.mj_model.body_mass) * GRAVITY)


def detect_events(session: Session, rec: Recording, force_min: float, edge_fraction: float) -> tuple[list, np.ndarray]:
    """([(env, step, foot)], searched envs): the first riser contact of every stairs-up env with risers."""
    tiles = session.tiles
    envs = np.array([e for e in tiles.select("stairs_up") if tiles.step_height[e] > 0], int)
    force_xy = np.linalg.norm(rec.foot_force[..., :2], axis=-1)
    alive = rec.first_episode
    events = []
    for e in envs:
        hit = first_riser_contact(force_xy[:, e], rec.foot_edge[:, e], alive[:, e], force_min,
                                  edge_fraction * tiles.step_height[e])
        if hit is not None:
            events.append((int(e), *hit))
    return events, envs


def _series(session: Session, rec: Recording) -> dict[str, np.ndarray]:
    """force_xy [T, N, nf], grade_true / grade_recon / rmse [T, N], and the scans [T, N, P]."""
    require_groups(session.method, NEEDS, "contact", WHY)
    target = split_groups(rec.target, session.layout)["height_scan"]
    recon = split_groups(rec.recon, session.layout, session.method)["height_scan"]
    return {"force_xy": np.linalg.norm(rec.foot_force[..., :2], axis=-1),
            "grade_true": forward_grade(target, session.layout), "grade_recon": forward_grade(recon, session.layout),
            "rmse": scan_rmse(recon, target), "scan_true": target, "scan_recon": recon}


def run_contact(session: Session, rec: Recording, out_dir: Path, force_fraction: float = DEFAULT_FORCE_FRACTION,
                edge_fraction: float = DEFAULT_EDGE_FRACTION, before_s: float = DEFAULT_BEFORE_S,
                after_s: float = DEFAULT_AFTER_S) -> dict:
    """contact.json's dict; writes contact.png into `out_dir`."""
    series = _series(session, rec)
    weight = robot_weight(session)
    events, searched = detect_events(session, rec, force_fraction * weight, edge_fraction)
    before, after = int(round(before_s / rec.dt)), int(round(after_s / rec.dt))
    alive = rec.first_episode
    cut = {k: [window(series[k][:, e], t, before, after, alive[:, e]) for e, t, _ in events]
           for k in ("force_xy", "grade_true", "grade_recon", "rmse", "scan_true", "scan_recon")}
    feet = [s.removesuffix("_site") for s in session.env.robot.feet_sites]
    tiles = session.tiles
    report = {
        "schema": SCHEMA, **session.describe(),
        "thresholds": {"force_fraction": force_fraction, "force_N": force_fraction * weight,
                       "edge_fraction": edge_fraction},
        "weight_N": weight, "feet": feet, "searched": searched.tolist(),
        "events": [{"env": e, "level": int(tiles.level[e]), "step_height": float(tiles.step_height[e]),
                    "t_c_s": t * rec.dt, "foot": feet[f], "force_xy_N": float(series["force_xy"][t, e, f])}
                   for e, t, f in events],
        "window_s": ((np.arange(-before, after + 1)) * rec.dt).tolist(),
        "mean": {k: _nanmean(cut[k]) for k in ("grade_true", "grade_recon", "rmse")},
        "example": ({k: cut[k][0].tolist() for k in ("force_xy", "grade_true", "grade_recon", "rmse")}
                    | {"env": events[0][0]}) if events else None,
    }
    report["plots"] = [str(plot_contact(report, cut, session, Path(out_dir) / "contact.png"))]
    return report


def _nanmean(windows: list[np.ndarray]) -> list | None:
    """Mean over the events of aligned windows [W], NaN-aware (NaN where no event has a value)."""
    if not windows:
        return None
    stack = np.stack(windows)
    seen = np.isfinite(stack)
    total = np.where(seen, stack, 0.0).sum(0)
    return np.where(seen.any(0), total / np.maximum(seen.sum(0), 1), np.nan).tolist()


def plot_contact(report: dict, cut: dict, session: Session, path: Path) -> Path:
    """The contact figure (module docstring); a note instead when no event was found."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(12, 7.6) if report["events"] else (7, 2.2), dpi=110, layout="constrained")
    title = (f"first riser contact: {session.title}, {len(report['events'])} event(s) in "
             f"{len(report['searched'])} stairs-up episode(s)")
    fig.suptitle(title, fontsize=10)
    if not report["events"]:
        ax = fig.subplots()
        th = report["thresholds"]
        ax.text(0.5, 0.5, f"no riser contact found\n(|F_xy| > {th['force_N']:.0f} N = {th['force_fraction']:g} x weight "
                f"at a stair edge > {th['edge_fraction']:g} x riser height)", ha="center", va="center", fontsize=10)
        ax.set_axis_off()
    else:
        top, bottom = fig.subfigures(2, 1, height_ratios=[1.0, 1.5])
        a, b, c = top.subplots(1, 3, width_ratios=[1.5, 1, 1])
        w = np.asarray(report["window_s"])
        _forces(a, w, cut["force_xy"][0], report["feet"])
        _grades(b, w, cut["grade_true"][0], cut["grade_recon"][0], cut["rmse"][0], _first_event(report))
        mean = report["mean"]
        _grades(c, w, np.asarray(mean["grade_true"], float), np.asarray(mean["grade_recon"], float),
                np.asarray(mean["rmse"], float), f"mean of {len(report['events'])} event(s)")
        _maps(bottom, w, cut["scan_true"][0], cut["scan_recon"][0], session.layout)
    return save_figure(fig, path)


def _first_event(report: dict) -> str:
    e = report["events"][0]
    return f"first event: env {e['env']} (level {e['level']}), {e['foot']} at {e['t_c_s']:.2f} s"


def _forces(ax, w, force_xy, feet) -> None:
    for f, name in enumerate(feet):
        ax.plot(w, force_xy[:, f], lw=1.2, label=name)
    ax.axvline(0.0, color="k", lw=0.8, ls=":")
    ax.set_title("horizontal contact force per foot (simulator only)", fontsize=9)
    ax.set_xlabel("t − t_c [s]", fontsize=8)
    ax.set_ylabel("|F_xy| [N]", fontsize=8)
    ax.legend(fontsize=7, ncol=2)


def _grades(ax, w, true, recon, rmse, what) -> None:
    ax.plot(w, true, color="tab:red", lw=1.3, label="grade, target")
    ax.plot(w, recon, color="tab:cyan", lw=1.3, label="grade, reconstruction")
    ax.axvline(0.0, color="k", lw=0.8, ls=":")
    ax.set_xlabel("t − t_c [s]", fontsize=8)
    ax.set_ylabel("forward grade [rad]", fontsize=8)
    ax.set_title(what, fontsize=9)
    twin = ax.twinx()
    twin.plot(w, rmse, color="0.4", lw=1.0, ls="--", label="height-map RMSE")
    twin.set_ylabel("RMSE [m]", fontsize=8)
    lines = ax.get_legend_handles_labels()
    more = twin.get_legend_handles_labels()
    ax.legend(lines[0] + more[0], lines[1] + more[1], fontsize=6, loc="best")


def _maps(fig, w, true, recon, layout: Layout) -> None:
    """Target (top row) and reconstructed (bottom row) height maps at t_c + MAP_MOMENTS_S, x forward up."""
    both = np.concatenate([true, recon])
    lo, hi = np.nanmin(both), np.nanmax(both)
    extent = (layout.scan_y[-1], layout.scan_y[0], layout.scan_x[0], layout.scan_x[-1])
    axes = fig.subplots(2, len(MAP_MOMENTS_S))
    for k, dt in enumerate(MAP_MOMENTS_S):
        i = int(np.argmin(np.abs(w - dt)))
        for row, (scan, label) in enumerate(((true, "target"), (recon, "reconstruction"))):
            ax = axes[row, k]
            im = ax.imshow(scan_grid(scan[i], layout), origin="lower", extent=extent, vmin=lo, vmax=hi,
                           cmap="viridis", aspect="equal")
            ax.set_title(f"{label}, t_c {w[i]:+.2f} s", fontsize=8)
            ax.tick_params(labelsize=7)
            if k == 0:
                ax.set_ylabel("forward x [m]", fontsize=8)
            if row == 1:
                ax.set_xlabel("left y [m]", fontsize=8)
    fig.colorbar(im, ax=axes, fraction=0.03, label="height − base [m]")
