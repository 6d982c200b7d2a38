"""The report of an evaluation: statistics per tile (terrain type x level), per type and overall;
the training summary of metrics.jsonl; eval.json (assembled, made strict JSON, written
atomically); and `format_report`, the text table the CLI prints.

eval.json (schema "swaqjax.eval/1"):
    run_dir, policy (the policy folder or null), checkpoint, robot, method, device
    settings: levels, types (evaluated), grid_types (the grid has), episodes_per_tile,
              command [vx, vy, yaw], hold_heading (the yaw rate steered to the spawn heading instead of
              the command's yaw), max_seconds, steps, ctrl_dt, randomization, noise_level, seed,
              tile_size, success_distance, num_envs
    deployed_policy: actor, method ("policy"), deterministic, params, decoder_params_removed
              (all training-only params: decoder_*, logvar_*), decoder_leaves_in_evaluated_params
              (training-only submodules left: 0), matches_complexity
    results: {type: {level (str): {success_rate, success_ci95 [lo, hi] (Wilson), fall_rate,
              vx_error, distance, time_s, episodes, contacts_max (the most contacts active at once
              in an episode, MJX-JAX), capped_rate (share of episodes that filled
              settings.physics.max_contacts), col}} | null if the grid has no column of that type or
              it was not among `settings.types`}
    summary: {"per_type": {type: same stats averaged over the levels (contacts_max: the most)},
              "overall": {...}}
    training: iterations_trained, last_iteration, peak_mean_level, vx_error_last100,
              final_return, final_return_iteration, peak_return (null: no metrics.jsonl)
    complexity: swaqjax.complexity.network_complexity for the run's robot/method/network
    plots: [paths], video: null | {path, frames, fps, tile[, sheet]} | {error}, timing: {...}
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Any, Sequence

import jax
import numpy as np

from swaqjax import config as C
from swaqjax import metrics as M
from swaqjax.eval.tiles import TERRAIN_TYPES, EnvLayout

SCHEMA = "swaqjax.eval/1"
STAT_KEYS = ("success_rate", "fall_rate", "vx_error", "distance", "time_s")
EVAL_FILE = "eval.json"


def tile_results(stats: dict[str, np.ndarray], layout: EnvLayout, cols: dict[str, int | None],
                 level_list: list[int], dt: float) -> tuple[dict[str, Any], dict[str, Any]]:
    """(results, summary) of eval.json from the rollout's per-env `_Stats` (numpy arrays [N]):
    per tile, averaged over its episodes; per type and overall, averaged over the tiles."""
    results: dict[str, Any] = {}
    per_type: dict[str, Any] = {}
    for t in TERRAIN_TYPES:
        if t not in layout.present:  # no column of it in the grid, or left out by --types
            results[t] = None
            per_type[t] = None
            continue
        results[t] = {str(lvl): {**_tile_stats(stats, layout.envs_of(t, lvl), dt), "col": cols[t]}
                      for lvl in level_list}
        per_type[t] = _average(list(results[t].values()))
    overall = _average([s for t in layout.present for s in results[t].values()])
    return results, {"per_type": per_type, "overall": overall}


def wilson_interval(successes: int, n: int, z: float = 1.959964) -> list[float]:
    """The Wilson score interval [lo, hi] of a success rate of `successes` in `n` episodes (95 %
    for the default z): where the rate of a tile's policy lies, given how few episodes it had
    (10 episodes at 0.5: [0.24, 0.76]). [0, 1] for n = 0."""
    if n <= 0:
        return [0.0, 1.0]
    p = successes / n
    denom = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    return [max(0.0, centre - half), min(1.0, centre + half)]


def _tile_stats(st: dict[str, np.ndarray], idx: np.ndarray, dt: float) -> dict[str, Any]:
    """The stats of one tile: rates and means over its episodes `idx` (`dt` the control step [s])."""
    counted = st["vx_steps"][idx]
    per_episode = st["vx_error"][idx][counted > 0] / counted[counted > 0]
    return {
        "success_rate": float(np.mean(st["success"][idx])),
        "success_ci95": wilson_interval(int(np.sum(st["success"][idx])), int(idx.size)),
        "fall_rate": float(np.mean(st["fell"][idx])),
        "vx_error": float(np.mean(per_episode)) if per_episode.size else None,
        "distance": float(np.mean(st["distance"][idx])),
        "time_s": float(np.mean(st["steps"][idx]) * dt),
        "episodes": int(idx.size),
        "contacts_max": int(np.max(st["contacts"][idx])) if idx.size else 0,
        "capped_rate": float(np.mean(st["capped"][idx])) if idx.size else 0.0,
    }


def _average(stats: Sequence[dict]) -> dict[str, Any] | None:
    """Unweighted mean over tiles (None values left out)."""
    if not stats:
        return None
    out = {}
    for k in STAT_KEYS:
        vals = [s[k] for s in stats if s[k] is not None]
        out[k] = float(np.mean(vals)) if vals else None
    out["episodes"] = int(sum(s["episodes"] for s in stats))
    out["contacts_max"] = max(s.get("contacts_max", 0) for s in stats)  # the most over the tiles, not a mean
    out["capped_rate"] = float(np.mean([s.get("capped_rate", 0.0) for s in stats]))
    return out


def _finite(values: Sequence[Any]) -> np.ndarray:
    arr = np.array([v if isinstance(v, (int, float)) and v is not None else np.nan for v in values], float)
    return arr


def training_summary(metrics_path: Path) -> dict[str, Any] | None:
    """Headline numbers of `metrics.jsonl` (None if there is no such file or it is empty)."""
    try:
        rows = M.read_metrics(metrics_path)
    except FileNotFoundError:
        return None
    if not rows:
        return None
    rows = sorted(rows, key=lambda r: r[M.ITERATION])
    it = np.array([r[M.ITERATION] for r in rows])

    def series(key):
        return _finite([r.get(key) for r in rows])

    def peak(key):
        y = series(key)
        return float(np.nanmax(y)) if np.isfinite(y).any() else None

    ret, vx = series(M.EPISODE_RETURN), series(M.TRACKING_VX_ERROR)[-100:]
    ok = np.flatnonzero(np.isfinite(ret))
    return {
        "iterations_trained": int(it[-1]) + 1,
        "last_iteration": int(it[-1]),
        "rows": len(rows),
        "peak_mean_level": M.peak_level(series(M.TERRAIN_MEAN_LEVEL)),
        "vx_error_last100": float(np.nanmean(vx)) if np.isfinite(vx).any() else None,
        "final_return": float(ret[ok[-1]]) if ok.size else None,
        "final_return_iteration": int(it[ok[-1]]) if ok.size else None,
        "peak_return": peak(M.EPISODE_RETURN),
    }


def actions_text(sample: float | None) -> str:
    """How the eval chose its actions (`sample`: rollout's), for the log line."""
    if sample is None:
        return "mean actions"
    bound = "the policy's own std" if math.isinf(sample) else f"std bounded by {sample:g}"
    return f"actions sampled as in training ({bound})"


def settings_sample(s: dict) -> float | None:
    """The rollout's `sample` back from eval.json's "settings" `s` (the inverse of `settings`)."""
    if s.get("actions", "mean") == "mean":
        return None
    return math.inf if s.get("max_action_std") is None else float(s["max_action_std"])


def settings(cfg: C.TrainConfig, env: Any, level_list: list[int], episodes_per_tile: int, command: float,
             max_seconds: float, randomization: bool, seed: int, num_envs: int, overrides: Sequence[str],
             sample: float | None = None, types: Sequence[str] = TERRAIN_TYPES,
             grid_types: Sequence[str] = TERRAIN_TYPES) -> dict:
    """eval.json's "settings": what was evaluated, and how (`env` the eval LocomotionEnv;
    `sample` the rollout's: "actions" is "mean", or "sampled" with the std bound, null for none)."""
    return {
        "actions": "mean" if sample is None else "sampled",
        "max_action_std": None if sample is None or math.isinf(sample) else float(sample),
        "levels": level_list,
        "types": list(types),  # evaluated
        "grid_types": list(grid_types),  # the run's grid has a column of
        "episodes_per_tile": int(episodes_per_tile),
        "command": [float(command), 0.0, 0.0],
        "hold_heading": bool(env.cfg.commands.heading_hold),  # the yaw rate steered to the spawn heading
        "max_seconds": float(max_seconds),
        "steps": max(int(round(max_seconds / env.dt)), 1),
        "ctrl_dt": env.dt,
        "randomization": bool(randomization),
        "noise_level": env.cfg.noise.level,
        "seed": int(seed),
        "tile_size": env.grid.tile_size,
        "success_distance": env.grid.tile_size / 2,
        "num_envs": int(num_envs),
        "overrides": list(overrides),
        "physics": {"solver_iterations": cfg.env.physics.solver_iterations,
                    "ls_iterations": cfg.env.physics.ls_iterations, "impl": env.impl,
                    "max_contacts": env.em.max_contacts, "contact_slots": env.em.capacity_bound.nconmax,
                    "hfield_sphere": env.em.hfield_sphere},
    }


def deployed_policy(actor_name: str, params: int, removed: int, leaked: int, complexity: dict,
                    deterministic: bool = True) -> dict:
    """eval.json's "deployed_policy": what ran (`params` counted in the evaluated variables)."""
    return {
        "actor": actor_name,
        "method": "policy",
        "deterministic": bool(deterministic),
        "params": params,
        "decoder_params_removed": removed,
        "decoder_leaves_in_evaluated_params": leaked,
        "matches_complexity": params == complexity["params_deploy"],
    }


def new_report(cfg: C.TrainConfig, run_dir: str | None, policy: str | None, checkpoint: int | None,
               settings: dict, deployed: dict, results: dict, summary: dict, training: dict | None,
               complexity: dict) -> dict:
    """The eval.json dict in schema order; "plots", "video" and "timing" are filled in later."""
    return {
        "schema": SCHEMA,
        "run_dir": run_dir,
        "policy": policy,
        "checkpoint": checkpoint,
        "robot": cfg.robot,
        "method": cfg.method,
        "device": f"{jax.local_devices()[0].device_kind} ({jax.default_backend()})",
        "settings": settings,
        "deployed_policy": deployed,
        "results": results,
        "summary": summary,
        "training": training,
        "complexity": complexity,
        "plots": [],
        "video": None,
        "timing": {},
    }


def write_eval_json(report: dict, out_dir: Path) -> Path:
    """`out_dir/eval.json` (strict JSON: `json_safe`), written through a temporary file."""
    path = out_dir / EVAL_FILE
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(json_safe(report), indent=2, allow_nan=False) + "\n")
    os.replace(tmp, path)
    return path


def json_safe(x: Any) -> Any:
    """Strict-JSON copy: non-finite floats become None, numpy scalars Python ones."""
    if isinstance(x, dict):
        return {str(k): json_safe(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [json_safe(v) for v in x]
    if isinstance(x, (np.bool_, bool)):
        return bool(x)
    if isinstance(x, (np.integer, int)):
        return int(x)
    if isinstance(x, (np.floating, float)):
        return float(x) if math.isfinite(x) else None
    return x

def contacts_lines(report: dict) -> list[str]:
    """The report's contacts line: the most contacts active at once (what env.physics.max_contacts
    must hold) and, under a cap, the share of episodes that filled it (under hfield_sphere =
    "nearest", one slot a foot sphere, none can fill). None for an eval.json
    written before these fields, or on MJX-Warp (which reports its own overflows)."""
    overall, phys = report["summary"]["overall"], report["settings"].get("physics", {})
    if not overall or "contacts_max" not in overall or phys.get("impl") == "warp":
        return []
    cap, slots = phys.get("max_contacts", 0), phys.get("contact_slots")
    text = f"contacts: at most {overall['contacts_max']} active at once in an episode"
    if phys.get("hfield_sphere") == "nearest":  # one slot a foot sphere: nothing to fill
        return [text + f" (env.physics.hfield_sphere = nearest: one a foot sphere, {slots} slots)"]
    text += f" (of {slots} slots)" if slots and not cap else ""
    if cap:
        text += (f"; env.physics.max_contacts = {cap} filled in {overall['capped_rate']:.1%} of the tiles' episodes"
                 + (" (the shallowest contacts may have been dropped: raise it)" if overall["capped_rate"] > 0 else ""))
    return [text]


def format_report(report: dict) -> str:
    """The per-type x level table, the training summary and the complexity numbers."""
    s = report["settings"]
    head = (f"{'terrain':<12} {'level':>5} {'success':>8} {'95% CI':>11} {'fall':>6} {'vx err':>7} {'dist [m]':>9} "
            f"{'time [s]':>9}")
    lines = [
        f"{report['robot']} / {report['method']}, checkpoint {report['checkpoint']} of {report.get('policy') or report['run_dir']} "
        f"({report['device']})",
        f"command v_x = {s['command'][0]:g} m/s{', the spawn heading held' if s.get('hold_heading') else ''}, "
        f"{s['episodes_per_tile']} episode(s) per tile, {s['max_seconds']:g} s, "
        f"randomization {'on' if s['randomization'] else 'off'}; success = {s['success_distance']:g} m from spawn "
        "before any fall",
    ]
    if s.get("overrides"):
        lines.append("env changed for this evaluation: " + " ".join(s["overrides"]))
    sample = settings_sample(s)
    if sample is not None:
        lines.append(actions_text(sample) + ", not the deployed mean")
    lines += ["", head, "-" * len(head)]

    def num(x, width, f):
        return f"{'n/a':>{width}}" if x is None else f"{x:>{width}{f}}"

    def row(name, lvl, st):
        ci = st.get("success_ci95")
        ci_text = f"{ci[0]:.2f}-{ci[1]:.2f}" if ci else ""
        return (f"{name:<12} {lvl:>5} {num(st['success_rate'], 8, '.2f')} {ci_text:>11} "
                f"{num(st['fall_rate'], 6, '.2f')} {num(st['vx_error'], 7, '.3f')} {num(st['distance'], 9, '.2f')} "
                f"{num(st['time_s'], 9, '.2f')}")

    for t, per_level in report["results"].items():
        if per_level is None:
            left_out = t in s.get("grid_types", ())
            why = "not evaluated: --types left it out" if left_out else "no column of this type in the grid"
            lines.append(f"{t:<12} {'-':>5}   ({why})")
            continue
        for lvl, st in per_level.items():
            lines.append(row(t, lvl, st))
    if report["summary"]["overall"]:
        lines.append("-" * len(head))
        lines.append(row("all", "", report["summary"]["overall"]))
    lines += contacts_lines(report)
    tr = report["training"]
    lines.append("")
    if tr is None:
        lines.append("training: no metrics.jsonl in the run dir")
    else:
        fmt = lambda x, f=".3f": "n/a" if x is None else format(x, f)  # noqa: E731
        lines.append(f"training: {tr['iterations_trained']} iterations; peak terrain/mean_level "
                     f"{fmt(tr['peak_mean_level'], '.2f')}, "
                     f"tracking/vx_error (last 100) {fmt(tr['vx_error_last100'])}, episode/return final "
                     f"{fmt(tr['final_return'], '.2f')} peak {fmt(tr['peak_return'], '.2f')}")
    c = report["complexity"]
    lines.append(f"complexity: train params {c['params_train']:,}, deploy params {c['params_deploy']:,}, "
                 f"deploy MACs {c['macs_deploy']:,} / step, critic params {c['params_critic']:,}")
    d = report["deployed_policy"]
    lines.append(f"evaluated: {d['actor']}.policy, {actions_text(sample)}, {d['params']:,} params "
                 f"({d['decoder_params_removed']:,} training-only params removed)")
    return "\n".join(lines)
