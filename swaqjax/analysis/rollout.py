"""The decoder-actor rollout: one second in which the actor reads its own reconstruction.

From the actor's state at a step t of a recorded episode (its memory of the real history) and
the real o_t, the decoder predicts y_{t+1}; the observation part of that prediction is fed back
as the actor's next input, and so on for `HORIZON` = 50 control steps (1 s), without the env
(`collect.imagine`), as the paper does. The k-th prediction is compared with the real y_{t+k+1}
of the recorded episode ("open loop") and, as a reference, with the decoder's one-step
prediction along the real trajectory ("teacher forced"; both agree at k = 0). Windows start at
every segment boundary from `start_s` on whose 50 steps are recorded; only windows whose 50
steps all belong to the episode running at t are kept.

rollout.json (schema "swaqjax.analysis.rollout/1"): the run header, horizon_s [H], starts [steps],
scale {component: std of its target over the recording}, per_type {type: {windows, components:
{component: {open_loop_rmse [H], teacher_forced_rmse [H], open_loop_nrmse [H],
teacher_forced_nrmse [H]}}}}: RMSE over the component's dimensions, the complete windows and
the envs of the type (NaN: none); nrmse = rmse / scale. Components: base_lin_vel (velocity group), base_ang_vel,
projected_gravity, joint_pos, joint_vel, prev_action (observation parts) and height_scan (when
reconstructed).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from swaqjax.analysis.collect import SEGMENT, Recording, Session, imagine, pick_episode, require_groups
from swaqjax.analysis.targets import probe_targets, split_groups
from swaqjax.plots import save_figure

SCHEMA = "swaqjax.analysis.rollout/1"
HORIZON = SEGMENT  # steps
COMPONENTS = ("base_lin_vel", "base_ang_vel", "projected_gravity", "joint_pos", "joint_vel", "prev_action",
              "height_scan")
DEFAULT_START_S = 1.0
NEEDS = ("observation",)  # decoder groups read, and why
WHY = "the actor is fed the reconstructed observation"


def components(session: Session, y: np.ndarray, full: bool) -> dict[str, np.ndarray]:
    """COMPONENTS of y [..., Y] (the env's target if `full`, else the method's reconstruction)."""
    groups = split_groups(y, session.layout, None if full else session.method)
    named = probe_targets(groups, session.layout)
    return {c: named[c] for c in COMPONENTS if c in named}


def start_steps(rec: Recording, start_s: float) -> list[int]:
    """Segment boundaries t0 >= start_s with t0 + HORIZON recorded steps."""
    t = rec.target.shape[0]
    first = int(np.ceil(start_s / rec.dt / SEGMENT - 1e-9)) * SEGMENT
    return [t0 for t0 in range(max(first, 0), t - HORIZON + 1, SEGMENT)]


def complete_windows(rec: Recording, t0: int) -> np.ndarray:
    """[N] bool: all HORIZON steps from t0 belong to the episode running at t0 (it may end on the last)."""
    return ~rec.done[t0:t0 + HORIZON - 1].any(axis=0)


def run_rollout(session: Session, rec: Recording, out_dir: Path, start_s: float = DEFAULT_START_S) -> dict:
    """rollout.json's dict; writes rollout.png into `out_dir`."""
    require_groups(session.method, NEEDS, "rollout", WHY)
    if session.method.actor_inputs != ("policy",):
        raise ValueError(f"method {session.method.name!r}: its actor reads {session.method.actor_inputs}, not the "
                         "policy observation alone that the decoder predicts")
    starts = start_steps(rec, start_s)
    if not starts:
        raise ValueError(f"the recording has {rec.target.shape[0]} steps: a {HORIZON}-step rollout from "
                         f"{start_s:g} s needs {start_s:g} s + {HORIZON * rec.dt:g} s (raise --seconds)")
    truth = components(session, rec.target, full=True)
    scale = {c: float(np.sqrt(np.mean(np.var(v.reshape(-1, v.shape[-1]), axis=0)))) for c, v in truth.items()}
    sums, example = _accumulate(session, rec, starts, truth)
    per_type = {name: _summarise(sums, session.tiles.select(name), scale) for name in sorted(set(session.tiles.type_name))}
    report = {"schema": SCHEMA, **session.describe(), "horizon_s": (np.arange(1, HORIZON + 1) * rec.dt).tolist(),
              "starts": starts, "scale": scale, "per_type": per_type}
    report["plots"] = [str(plot_rollout(report, example, Path(out_dir) / "rollout.png", session))]
    return report


def _accumulate(session: Session, rec: Recording, starts: list[int], truth: dict) -> tuple[dict, dict]:
    """Per component: squared errors summed over the complete windows, [2 (open loop, teacher
    forced), H, N], the count of complete windows per env ("_count" [N]), and the example: the
    first complete window of the first env of `_example_order` that has one."""
    teacher = components(session, rec.recon, full=False)
    names = list(teacher)
    sums = {c: np.zeros((2, HORIZON, rec.target.shape[1])) for c in names}
    count = np.zeros(rec.target.shape[1])
    candidates = _example_order(session, rec)
    example = None
    for t0 in starts:
        open_loop = components(session, imagine(session, rec.snapshots[t0]), full=False)
        valid = complete_windows(rec, t0)
        count += valid
        for c in names:
            ref = truth[c][t0:t0 + HORIZON]
            for i, pred in enumerate((open_loop[c], teacher[c][t0:t0 + HORIZON])):
                sums[c][i] += np.where(valid, np.mean((pred - ref) ** 2, axis=-1), 0.0)
        complete = [e for e in candidates if valid[e]]
        if example is None and complete and "joint_pos" in open_loop:
            env = complete[0]
            example = {"env": env, "type": str(session.tiles.type_name[env]), "t0": t0,
                       "true": truth["joint_pos"][t0:t0 + HORIZON, env], "open_loop": open_loop["joint_pos"][:, env]}
    sums["_count"] = count
    return sums, example


def _example_order(session: Session, rec: Recording) -> list[int]:
    """Envs in the order they are tried for the example: the stairs-up episode the terrain figure
    follows, the other stairs-up envs, then all others."""
    first = pick_episode(session, rec, "stairs_up", None)
    up = [int(e) for e in session.tiles.select("stairs_up")]
    rest = [e for e in range(session.tiles.col.size) if e not in up]
    return ([first] if first is not None else []) + [e for e in up if e != first] + rest


def _summarise(sums: dict, envs: np.ndarray, scale: dict) -> dict:
    count = float(sums["_count"][envs].sum())
    out = {"windows": int(count), "components": {}}
    for c, s in sums.items():
        if c == "_count":
            continue
        rmse = np.sqrt(s[:, :, envs].sum(-1) / count) if count else np.full(s.shape[:2], np.nan)
        norm = max(scale[c], 1e-12)
        out["components"][c] = {"open_loop_rmse": rmse[0].tolist(), "teacher_forced_rmse": rmse[1].tolist(),
                                "open_loop_nrmse": (rmse[0] / norm).tolist(),
                                "teacher_forced_nrmse": (rmse[1] / norm).tolist()}
    return out


def plot_rollout(report: dict, example: dict | None, path: Path, session: Session) -> Path:
    """One panel per component (normalised RMSE over the horizon, per terrain type: open loop
    solid, teacher forced dashed) and the example: joint positions imagined vs true."""
    from matplotlib.figure import Figure
    from matplotlib.lines import Line2D

    types = list(report["per_type"])
    comps = list(report["per_type"][types[0]]["components"])
    ncols = 4
    nrows = int(np.ceil((len(comps) + 1) / ncols))
    fig = Figure(figsize=(3.2 * ncols, 2.7 * nrows + 0.4), dpi=110, layout="constrained")
    axes = fig.subplots(nrows, ncols, squeeze=False).ravel()
    h = np.asarray(report["horizon_s"])
    colors = dict(zip(types, ("tab:red", "tab:blue", "tab:green", "tab:orange", "tab:purple", "tab:brown")))
    for ax, c in zip(axes, comps):
        for t in types:
            got = report["per_type"][t]["components"][c]
            ax.plot(h, got["open_loop_nrmse"], color=colors[t], lw=1.3, label=f"{t}: {per_type_windows(report, t)}")
            ax.plot(h, got["teacher_forced_nrmse"], color=colors[t], lw=0.9, ls="--")
        ax.set_title(c.replace("_", " "), fontsize=9)
        ax.set_xlabel("horizon [s]", fontsize=8)
        ax.set_ylabel("RMSE / std", fontsize=8)
        ax.tick_params(labelsize=7)
    handles, labels = axes[0].get_legend_handles_labels()
    handles.append(Line2D([], [], color="k", lw=0.9, ls="--"))
    labels.append("dashed: teacher forced (solid: open loop)")
    fig.legend(handles, labels, loc="outside lower center", ncol=len(labels), fontsize=7)
    _example(axes[len(comps)], example, session.env.dt)
    for ax in axes[len(comps) + 1:]:
        ax.set_visible(False)
    fig.suptitle(f"decoder-actor rollout, {HORIZON} steps: {session.title}, windows from {len(report['starts'])} "
                 "start(s)", fontsize=10)
    return save_figure(fig, path)


def per_type_windows(report: dict, type_name: str) -> str:
    return f"{report['per_type'][type_name]['windows']} windows"


def _example(ax, example: dict | None, dt: float) -> None:
    if example is None:
        ax.text(0.5, 0.5, "no complete window\nto show", ha="center", va="center", fontsize=9)
        ax.set_axis_off()
        return
    true, pred = example["true"], example["open_loop"]
    joints = np.argsort(-true.std(0))[:3]
    t = np.arange(1, true.shape[0] + 1) * dt
    for j, color in zip(joints, ("tab:red", "tab:blue", "tab:green")):
        ax.plot(t, true[:, j], color=color, lw=1.3, label=f"joint {j}")
        ax.plot(t, pred[:, j], color=color, lw=1.0, ls=":")
    ax.set_title(f"{example['type']} env {example['env']} from {example['t0'] * dt:.1f} s:\n"
                 "true (solid), open loop (dotted)", fontsize=8)
    ax.set_xlabel("horizon [s]", fontsize=8)
    ax.set_ylabel("q − q0 [rad]", fontsize=8)
    ax.tick_params(labelsize=7)
    ax.legend(fontsize=6)
