"""Layerwise linear probes of the actor's activations (the paper's probe figures).

For every layer the actor exposes (`ActorOutput.features`: SWAQ's trunk, hidden1, hidden2; the
last is the one before the action) a ridge probe is fitted from the activations on o_t to each
named target (`targets.probe_targets`) of

  ground_truth   the env's y_{t+1} of the same transition;
  reconstructed  the decoder's prediction of it (the method's groups only; none without a decoder),

on the steps of the training envs, with lambda by cross-validation over training envs, and
scored by the variance-weighted R^2 on the held-out envs (`ridge`). Every recorded step of
every env counts (after a fall an env starts a new episode, with a reset carry).

probes.json (schema "swaqjax.analysis.probes/1"): the run header (`Session.describe`),
layers [{name, dim}], action_layer, targets {"robot": [...], "terrain": [...]},
split {train_envs, test_envs, folds, test_fraction, samples_train, samples_test, stride, alphas},
results {layer: {kind: {target: {r2, lambda, cv_r2, dims}}}} (a kind is absent without its
targets), definitions {target: text}.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from swaqjax.analysis import ridge
from swaqjax.analysis.collect import Recording, Session
from swaqjax.analysis.targets import ROBOT_TARGETS, TERRAIN_TARGETS, probe_targets, split_groups
from swaqjax.plots import save_figure

SCHEMA = "swaqjax.analysis.probes/1"
KINDS = ("ground_truth", "reconstructed")
NEEDS, WHY = (), ""  # no decoder needed: without one only the ground truth is probed
DEFINITIONS = {
    "base_lin_vel": "base linear velocity, base frame [m/s] (y's velocity group)",
    "base_ang_vel": "base angular velocity (observation part, x 0.25)",
    "projected_gravity": "gravity direction in the base frame (observation part)",
    "joint_pos": "joint positions minus the default pose [rad] (observation part)",
    "joint_vel": "joint velocities (observation part, x 0.05)",
    "prev_action": "previous action (observation part)",
    "observation": "the whole clean policy observation",
    "height_scan": "terrain height minus base height at the scan points [m]",
    "height_features": "mean, std, min and max of the height scan [m]",
    "forward_grade": "atan of the least-squares slope of the height scan along the heading [rad]",
    "step_edge": "signed largest row-to-row change of the across-averaged scan along the heading [m]",
}


def probe_data(session: Session, rec: Recording, stride: int = 1) -> tuple[dict, dict, np.ndarray]:
    """(features layer -> [n, F], targets kind -> name -> [n, d], env [n]) of every `stride`-th
    step of every env, steps with a non-finite value left out."""
    keep = slice(None, None, max(int(stride), 1))
    t, n = rec.target[keep].shape[:2]
    env = np.tile(np.arange(n), t)
    flat = lambda a: a[keep].reshape(t * n, *a.shape[2:])  # noqa: E731
    feats = {k: flat(v) for k, v in rec.features.items()}
    kinds = {"ground_truth": probe_targets(split_groups(flat(rec.target), session.layout), session.layout)}
    if session.method.has_decoder:
        groups = split_groups(flat(rec.recon), session.layout, session.method)
        kinds["reconstructed"] = probe_targets(groups, session.layout)
    ok = np.all([np.isfinite(a).all(-1) for a in (*feats.values(), *_columns(kinds))], axis=0)
    return ({k: v[ok] for k, v in feats.items()},
            {kind: {name: a[ok] for name, a in d.items()} for kind, d in kinds.items()}, env[ok])


def _columns(kinds: dict) -> list[np.ndarray]:
    return [a for d in kinds.values() for a in d.values()]


def _stack(kinds: dict) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """All targets side by side [n, k] and "kind/name" -> their columns."""
    arrays, groups, start = [], {}, 0
    for kind, d in kinds.items():
        for name, a in d.items():
            arrays.append(a)
            groups[f"{kind}/{name}"] = np.arange(start, start + a.shape[-1])
            start += a.shape[-1]
    return np.concatenate(arrays, axis=-1), groups


def run_probes(session: Session, rec: Recording, folds: int = 5, test_fraction: float = 0.25, stride: int = 1,
               seed: int = 0, log=lambda s: None) -> dict:
    """The probes.json dict (module docstring)."""
    feats, kinds, env = probe_data(session, rec, stride)
    split = ridge.split_envs(session.tiles.stratum, test_fraction, folds, seed)
    y, groups = _stack(kinds)
    results = {}
    for layer, x in feats.items():
        fitted = ridge.fit_probes(x, y, groups, env, split)
        results[layer] = {kind: {name: fitted[f"{kind}/{name}"] for name in d} for kind, d in kinds.items()}
        log(f"probes: {layer} ({x.shape[1]}-D) fitted to {len(groups)} targets")
    return {
        "schema": SCHEMA, **session.describe(),
        "layers": [{"name": k, "dim": int(v.shape[1])} for k, v in feats.items()],
        "action_layer": list(feats)[-1],
        "targets": {"robot": [t for t in ROBOT_TARGETS if t in kinds["ground_truth"]],
                    "terrain": [t for t in TERRAIN_TARGETS if t in kinds["ground_truth"]]},
        "split": {"train_envs": split.train.tolist(), "test_envs": split.test.tolist(), "folds": len(split.folds),
                  "test_fraction": test_fraction, "samples_train": int(np.isin(env, split.train).sum()),
                  "samples_test": int(np.isin(env, split.test).sum()), "stride": int(stride),
                  "alphas": list(ridge.ALPHAS)},
        "results": results, "definitions": DEFINITIONS,
    }


def r2_table(report: dict, kind: str, names: list[str]) -> np.ndarray | None:
    """[targets, layers] R^2 of one kind (NaN: not fitted); None if the run has none of that kind."""
    layers = [layer["name"] for layer in report["layers"]]
    if not any(kind in report["results"][layer] for layer in layers):
        return None
    out = np.full((len(names), len(layers)), np.nan)
    for j, layer in enumerate(layers):
        got = report["results"][layer].get(kind, {})
        for i, name in enumerate(names):
            r2 = got.get(name, {}).get("r2")
            out[i, j] = np.nan if r2 is None else r2
    return out


def plot_probes(report: dict, path: Path) -> Path:
    """Heat maps of held-out R^2: rows targets, columns layers; robot and terrain targets (rows
    of panels) x ground truth and reconstruction (columns)."""
    from matplotlib.figure import Figure

    layers = [layer["name"] for layer in report["layers"]]
    groups = [(g, report["targets"][g]) for g in ("robot", "terrain") if report["targets"][g]]
    heights = [max(len(n), 2) for _, n in groups]
    fig = Figure(figsize=(3.2 + 1.6 * len(layers), 1.4 + 0.42 * sum(heights)), dpi=110, layout="constrained")
    axes = fig.subplots(len(groups), 2, squeeze=False, gridspec_kw={"height_ratios": heights})
    for row, (group, names) in enumerate(groups):
        for col, kind in enumerate(KINDS):
            _heat(axes[row, col], r2_table(report, kind, names), names, layers,
                  f"{group} targets, {kind.replace('_', ' ')}")
    fig.suptitle(f"held-out ridge-probe R² by layer: {report['robot']} / {report['method']} @ {report['checkpoint']}"
                 f" ({len(report['split']['test_envs'])} test envs, {report['split']['samples_test']} steps)",
                 fontsize=9)
    return save_figure(fig, path)


def _heat(ax, table, names, layers, title) -> None:
    ax.set_title(title, fontsize=9)
    if table is None:
        ax.text(0.5, 0.5, "no decoder:\nnothing reconstructed", ha="center", va="center", fontsize=9)
        ax.set_xticks([])
        ax.set_yticks([])
        return
    ax.imshow(np.clip(table, 0, 1), vmin=0, vmax=1, cmap="RdYlGn", aspect="auto")
    for i in range(table.shape[0]):
        for j in range(table.shape[1]):
            v = table[i, j]
            ax.text(j, i, "–" if np.isnan(v) else f"{v:.2f}", ha="center", va="center", fontsize=8)
    ax.set_xticks(range(len(layers)), layers, fontsize=8)
    ax.set_yticks(range(len(names)), [n.replace("_", " ") for n in names], fontsize=8)
