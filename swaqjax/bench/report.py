"""What a bench run shows and writes, from its result entries alone: the per-result table
(`table`), `all`'s summary per N and impl with the env/ceiling, train/env and rollout/env ratios
(`summary`, `summary_table`), and the JSON file (written atomically, default path).

Imports none of the benchmarks: it reads the dicts they return."""

from __future__ import annotations

import json
import os
import time
from pathlib import Path
from typing import Any, Sequence

BENCH_DIR = Path("runs") / "bench"


def _fmt(x: Any, digits: int = 0) -> str:
    if x is None:
        return "-"
    if isinstance(x, str):
        return x
    return f"{x:,.{digits}f}"


def _train_notes(r: dict[str, Any]) -> list[str]:
    """The notes column of a train result: devices, s/iteration, seeds, split, projection, memory."""
    notes = [f"{r['devices']} dev, {r['iteration_s']:.3f} s/it"]
    if r.get("seeds", 1) > 1:
        notes.append(f"{r['seeds']} seeds in one program, {_fmt(r['transitions_per_s_per_seed'])}/s each"
                     + (f", x{r['over_single']:.2f} the 1-seed rate" if "over_single" in r else ""))
    if "rollout_s" in r:
        notes.append(f"rollout {r['rollout_s']:.3f} s ({100 * r['rollout_fraction']:.0f}%), "
                     f"update {r['update_s']:.3f} s (alone {r['update_alone_s']:.3f})")
    notes.append(f"6000 it @ paper batch {r['projected_6000']['at_paper_batch']['text']}")
    if r.get("peak_bytes_in_use"):
        notes.append(f"peak {r['peak_bytes_in_use'] / 2**30:.2f} GiB")
    if "scaling" in r:
        notes.append(f"{r['scaling']['mode']} eff {r['scaling']['efficiency']:.2f}")
    return notes


def _capacity_notes(r: dict[str, Any]) -> str:
    o, b, sug = r["overall"], r["bound"], r["suggested"]
    return (f"level {r['level']}: max {o['max_contacts']} contacts (bound {b['nconmax']}), {o.get('max_rows', '-')} "
            f"rows (bound {b['njmax']}) per env; suggested nconmax={sug['nconmax']} njmax={sug['njmax']}")


def _stages_notes(r: dict[str, Any]) -> str:
    parts = [f"{s['name']} {s['ms']:.3f} ms ({100 * s['share']:.0f}%)" for s in r["stages"]]
    nearest = r.get("physics", {}).get("hfield_sphere") == "nearest"
    step = "the step (hfield_sphere=nearest)" if nearest else "mjx.step"
    check = "" if r["matches_step"] else f"; THE STAGES' OUTPUT DIFFERS FROM {step}'S"
    return (f"{step} {r['step_ms']:.3f} ms = " + ", ".join(parts) + f" (sum {r['sum_ms']:.3f} ms); "
            f"{r['constraint_rows']} rows, {r['active_contacts_max']} of {r['contact_slots']} contacts active{check}")


def _row(r: dict[str, Any]) -> str:
    """One line of `format_table` for result `r`."""
    name = f"{r['phase']}[{r['impl']}]"
    head = f"{name:<14}{r['num_envs']:>7}{r.get('steps', r.get('iterations')):>6}"
    if r["phase"] == "capacity" and "error" not in r:
        return f"{head}{'-':>20}{'-':>24}{'-':>11}  {_capacity_notes(r)}"
    if r["phase"] == "stages" and "error" not in r:
        rate = 1e3 * r["num_envs"] / r["step_ms"]
        return f"{head}{_fmt(rate):>20}{'-':>24}{r['compile_s']:>11.1f}  {_stages_notes(r)}"
    if "error" in r or "steps_per_s" not in r and "transitions_per_s" not in r:
        return f"{head}{'-':>20}{'-':>24}{'-':>11}  {' '.join(filter(None, [r.get('variant'), r['error']]))}"
    rate = r["steps_per_s"] if "steps_per_s" in r else r["transitions_per_s"]
    notes = _train_notes(r) if r["phase"] == "train" else [f"spread {100 * r['seconds']['spread']:.0f}%"]
    if r["phase"] == "update":
        notes = [r["variant"], f"{r['update_s']:.4f} s"] + (
            [f"x{r['over_first']:.2f} the first"] if r.get("over_first") else []) + [
            f"params differ by {r['max_param_diff']:.1e} (step {r['max_param_step']:.1e})"] + notes
    if r.get("warp_kernels"):
        wk = r["warp_kernels"]
        notes.append(f"warp kernels: first call +{wk['first_call_extra_s']:.1f} s, "
                     f"{wk['modules_compiled']} modules compiled")
    rng = f"{_fmt(rate['min'])}-{_fmt(rate['max'])}"
    return f"{head}{_fmt(rate['median']):>20}{rng:>24}{r['compile_s']:>11.1f}  {'; '.join(notes)}"


def format_table(results: Sequence[dict[str, Any]]) -> str:
    """One row per result: phase, N, K, rate (median [min-max]), compile s."""
    head = f"{'phase':<14}{'N':>7}{'K':>6}{'rate /s (median)':>20}{'min-max':>24}{'compile s':>11}  notes"
    return "\n".join([head] + [_row(r) for r in results])


def _ratio(a: float | None, b: float | None) -> float | None:
    return a / b if a and b else None


def _summary_row(n: int, impl: str, by: dict[str, dict[str, Any]], warp_ceil: dict[str, Any] | None,
                 ) -> dict[str, Any]:
    """`all`'s summary of one N and impl from its first 1-seed result of each phase (`by`)."""
    ceil, env, train = by.get("ceiling"), by.get("env"), by.get("train")
    row = {"num_envs": n, "impl": impl,
           "ceiling_steps_per_s": ceil and ceil["steps_per_s"]["median"],
           "ceiling_warp_steps_per_s": warp_ceil and warp_ceil["steps_per_s"]["median"],
           "env_steps_per_s": env and env["steps_per_s"]["median"],
           "train_transitions_per_s": train and train["transitions_per_s"]["median"],
           "rollout_steps_per_s": train and train.get("rollout_steps_per_s"),
           "projected_6000": train and train["projected_6000"]["at_paper_batch"]["text"]}
    row["env_over_ceiling"] = _ratio(row["env_steps_per_s"], row["ceiling_steps_per_s"])
    row["train_over_env"] = _ratio(row["train_transitions_per_s"], row["env_steps_per_s"])
    row["rollout_over_env"] = _ratio(row["rollout_steps_per_s"], row["env_steps_per_s"])
    return row


def summary_rows(results: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """`all`'s `summary`: per N and impl the ceiling, env and train rates and their ratios (same
    process, same device); `ceiling_warp_steps_per_s` repeats the Warp ceiling at that N in every row."""
    rows = []
    ok = [r for r in results if "error" not in r]
    for n in sorted({r["num_envs"] for r in results}):
        warp_ceil = next((r for r in ok if r["num_envs"] == n and r["phase"] == "ceiling" and r["impl"] == "warp"), None)
        for impl in dict.fromkeys(r["impl"] for r in results if r["num_envs"] == n):
            by: dict[str, dict[str, Any]] = {}
            for r in ok:
                if r["num_envs"] == n and r["impl"] == impl and r.get("seeds", 1) == 1:
                    by.setdefault(r["phase"], r)
            if by:
                rows.append(_summary_row(n, impl, by, warp_ceil))
    return rows


def summary_table(results: Sequence[dict[str, Any]]) -> tuple[str, list[dict[str, Any]]]:
    """(`summary_table` text, `summary` rows) of `all` (`summary_rows`)."""
    rows = summary_rows(results)
    lines = [f"{'N':>7}{'impl':>6}{'ceiling/s':>14}{'env/s':>14}{'env/ceil':>10}{'train/s':>14}"
             f"{'train/env':>11}{'rollout/env':>13}{'6000 it':>11}"]
    for r in rows:
        lines.append(f"{r['num_envs']:>7}{r['impl']:>6}{_fmt(r['ceiling_steps_per_s']):>14}"
                     f"{_fmt(r['env_steps_per_s']):>14}{_fmt(r['env_over_ceiling'], 3):>10}"
                     f"{_fmt(r['train_transitions_per_s']):>14}{_fmt(r['train_over_env'], 3):>11}"
                     f"{_fmt(r['rollout_over_env'], 3):>13}{_fmt(r['projected_6000']):>11}")
    return "\n".join(lines), rows


def default_json_path(command: str, robot: str) -> Path:
    """runs/bench/<command>_<robot>_<timestamp>.json."""
    return BENCH_DIR / f"{command}_{robot}_{time.strftime('%Y%m%d-%H%M%S')}.json"


def write_json(report: dict[str, Any], path: str | Path) -> Path:
    """Write `report` to `path` atomically (a reader never sees half a file)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(report, indent=2, default=str) + "\n")
    os.replace(tmp, path)
    return path
