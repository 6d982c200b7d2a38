"""The report: `python -m swaqjax.experiments report --robot g1 [--out DIR]`.

`build_report` aggregates the grid's runs of one robot (runs/ and results/<robot>/, see
swaqjax.experiments.runs) into one JSON-ready dict; `write_report` writes it to `--out`
(default docs/results/<robot>/):

    report.json            the dict below
    report.md              the same for a reader (swaqjax.experiments.markdown), linking the PNGs
    curves_systems.png     the five systems (the paper's Fig. "simulation_training_curves")
    curves_ablations.png   SWAQ and its three ablations (Fig. "auxiliary_objective_ablations")

What is aggregated: the runs trained to the protocol's `iterations` (default the paper's 6000;
a run that stopped at its own, shorter `iterations`, e.g. a 500-iteration baseline check, is
listed, not aggregated; all runs with `include_partial`), per method, each
outcome (`outcomes.run_outcomes`) as mean +- 95 % Student t interval over seeds (n shown; no
interval for n = 1); the actor's size and MACs from swaqjax.complexity for the run's config;
the paper's Table beside it (`paper.PAPER_TABLE`); the paper's claims (`paper.CLAIMS`) as Welch
tests of the difference between two methods; and, per Table column, the pairs of methods whose
order differs from the paper's.

report.json (schema "swaqjax.experiments.report/1"): robot, generated, include_partial, iterations
(the protocol's), sources, paper {source, card, table}, runs [{name, method, seed, source, path, done,
iterations, finished (its own iterations), complete (the protocol's), devices, commits, outcomes, used}], other_runs [the same, plus forks [{source, iteration,
changed}]: kept runs the grid does not name, listed, never aggregated], methods {method: {label, n, seeds, runs, devices,
iterations, outcomes {key: interval}, train_time_s, complexity, paper}}, claims [...],
orderings {outcome: {paper, ours, differs}}, protocol {name, differences}, figures {...}.
"""

from __future__ import annotations

import functools
import json
import os
import time
from pathlib import Path
from typing import Any, Sequence

from swaqjax.experiments import outcomes as O
from swaqjax.experiments import paper as P
from swaqjax.experiments import runs as R
from swaqjax.experiments import stats as S

SCHEMA = "swaqjax.experiments.report/1"
REPORT_JSON, REPORT_MD = "report.json", "report.md"
FIGURES = {"systems": "curves_systems.png", "ablations": "curves_ablations.png"}
DOCS_RESULTS = Path("docs") / "results"
P_SIGNIFICANT = 0.05
# config fields that may differ between the runs of one report (how a run is carried out)
_HOW = ("seed", "method", "chunk", "checkpoint_every", "keep_checkpoints")


def default_out(robot: str) -> Path:
    return DOCS_RESULTS / robot


def _commits(rec: R.RunRecord) -> list[str]:
    return sorted({s["commit"] for s in rec.sessions if s.get("event") == "start" and s.get("commit")})


def _complete(rec: R.RunRecord, iterations: int) -> bool:
    """Trained (checkpointed) to the protocol's `iterations`, whatever its own config asked."""
    return rec.done is not None and rec.done >= iterations


def _run_entry(rec: R.RunRecord, used: bool, iterations: int) -> dict:
    return {"name": rec.name, "method": rec.method, "seed": rec.seed, "source": rec.source, "path": str(rec.path),
            "done": rec.done, "iterations": rec.iterations, "rows": len(rec.rows), "finished": rec.finished,
            "complete": _complete(rec, iterations),
            "devices": rec.devices, "commits": _commits(rec), "outcomes": O.run_outcomes(rec.rows), "used": used,
            "commands": sorted({s["command"] for s in rec.sessions if s.get("event") == "start" and s.get("command")}),
            "group_size": max([len(s.get("group") or [rec.name]) for s in rec.sessions if s.get("event") == "start"],
                              default=1),
            "shared_card": R.alone_rows(rec.rows, rec.sessions)[2]}


def _complexity(robot: str, method: str, config: dict) -> dict:
    """The actor's counts (swaqjax.complexity) for the network config of `config`."""
    return dict(_complexity_of(robot, method, json.dumps(config.get("network", {}), sort_keys=True)))


@functools.lru_cache(maxsize=64)
def _complexity_of(robot: str, method: str, network_json: str) -> tuple:
    from swaqjax import config as C
    from swaqjax.complexity import network_complexity, robot_dims
    from swaqjax.robots import get_robot

    spec = get_robot(robot)
    dims = robot_dims(spec.num_joints, spec.num_scan)
    net = C.from_dict(C.NetworkConfig, json.loads(network_json))
    c = network_complexity(method, net, dims["num_actions"], dims["obs_dims"], dims["target_dims"])
    return tuple((k, c[k]) for k in ("params_train", "params_deploy", "macs_deploy", "input", "actor_input_dim"))


def _method_entry(robot: str, method: str, entries: Sequence[dict], records: Sequence[R.RunRecord]) -> dict:
    used = [e for e in entries if e["used"] and e["method"] == method]
    recs = {r.name: r for r in records}
    paper = P.PAPER_TABLE.get(method)
    return {
        "label": P.label(method),
        "n": len(used),
        "seeds": [e["seed"] for e in used],
        "runs": [e["name"] for e in used],
        "devices": sorted({d for e in used for d in e["devices"]}),
        "iterations": sorted({e["rows"] for e in used}),
        "outcomes": {k: S.t_interval([e["outcomes"][k] for e in used]).to_json() for k in P.OUTCOMES},
        "train_time_s": S.t_interval([e["outcomes"]["train_time_s"] for e in used]).to_json(),
        "complexity": _complexity(robot, method, recs[used[0]["name"]].config) if used else None,
        "paper": paper._asdict() if paper else None,
    }


def _verdict(diff: float | None, p: float | None, why: str | None) -> str:
    if diff is None:
        return "not run"
    if diff == 0:
        return "tie"
    side = "holds" if diff > 0 else "reversed"
    if p is None:
        return f"{side} in direction; no test ({why})"
    return f"{side} (p = {p:.2g})" if p < P_SIGNIFICANT else f"{side} in direction, not significant (p = {p:.2g})"


def _claims(entries: Sequence[dict]) -> list[dict]:
    """Each paper claim "a above b on outcome" as a Welch test on the used runs (a - b in the
    'better' sense: the sign is flipped where lower is better)."""
    out = []
    for c in P.CLAIMS:
        _, higher = P.OUTCOMES[c.outcome]
        vals = {m: [e["outcomes"][c.outcome] for e in entries if e["used"] and e["method"] == m] for m in (c.a, c.b)}
        w = S.welch(vals[c.a], vals[c.b])
        better = None if w.diff is None else (w.diff if higher else -w.diff)
        entry = {**c._asdict(), "welch": w.to_json(), "mean_a": S.t_interval(vals[c.a]).mean,
                 "mean_b": S.t_interval(vals[c.b]).mean, "verdict": _verdict(better, w.p, w.why)}
        pa, pb = P.PAPER_TABLE.get(c.a), P.PAPER_TABLE.get(c.b)
        if c.outcome == "peak_level" and pa and pb:
            entry["paper_a"], entry["paper_b"] = pa.peak_level, pb.peak_level
        out.append(entry)
    return out


_PAPER_COLUMN = {"peak_level": "peak_level", "vx_error_last100": "vx_error"}


def _orderings(methods: dict, entries: Sequence[dict]) -> dict:
    """Per Table column: the paper's order of the methods we ran, ours, and the pairs that differ."""
    out = {}
    for outcome, column in _PAPER_COLUMN.items():
        _, higher = P.OUTCOMES[outcome]
        both = [m for m in P.SYSTEMS if m in methods and methods[m]["n"] and methods[m]["outcomes"][outcome]["mean"] is not None]
        paper = sorted(both, key=lambda m: getattr(P.PAPER_TABLE[m], column), reverse=higher)
        ours = sorted(both, key=lambda m: methods[m]["outcomes"][outcome]["mean"], reverse=higher)
        differs = []
        for i, a in enumerate(paper):
            for b in paper[i + 1:]:  # the paper has a better than b
                if ours.index(a) > ours.index(b):
                    vals = {m: [e["outcomes"][outcome] for e in entries if e["used"] and e["method"] == m] for m in (a, b)}
                    w = S.welch(vals[a], vals[b])
                    differs.append({"paper_better": a, "ours_better": b, "welch": w.to_json()})
        out[outcome] = {"paper": paper, "ours": ours, "differs": differs}
    return out


def _protocol(records: Sequence[R.RunRecord]) -> dict:
    """The protocol of the used runs: the nearest preset's name, and the config fields (beyond
    `_HOW`) in which some run differs from the first."""
    from swaqjax import config as C
    from swaqjax.checkpoint import config_diff
    from swaqjax.console import protocol

    if not records:
        return {"name": None, "differences": []}
    first = records[0]
    diffs = []
    for r in records[1:]:
        fields = config_diff(first.config, r.config, ignore=_HOW)
        if fields:
            diffs.append({"run": r.name, "reference": first.name, "fields": fields})
    return {"name": protocol(C.from_dict(C.TrainConfig, first.config)), "differences": diffs}


def _other_entry(rec: R.RunRecord, iterations: int) -> dict:
    """A kept run outside the grid: its entry as a run's, never used, with its forks (the
    sessions that started it from another run's checkpoint, and what they changed)."""
    forks = [{"source": s.get("source"), "iteration": s.get("iteration"), "changed": s.get("changed", {})}
             for s in rec.sessions if s.get("event") == "fork"]
    return {**_run_entry(rec, False, iterations), "forks": forks}


def build_report(records: Sequence[R.RunRecord], robot: str, tag: str = "", include_partial: bool = False,
                 sources: dict | None = None, others: Sequence[R.RunRecord] = (), iterations: int | None = None) -> dict:
    """The report dict of the module docstring from `records` (`runs.load_runs`); `others`
    (`runs.load_other_kept`) are listed apart as "other_runs", not aggregated. `iterations`: the
    protocol's (None: the paper's); only runs trained that far are aggregated, unless `include_partial`."""
    iterations = P.PAPER_ITERATIONS if iterations is None else int(iterations)
    if iterations < 1:
        raise ValueError(f"iterations {iterations}: the protocol's iteration count is at least 1")
    records = [r for r in records if r.rows]
    entries = [_run_entry(r, include_partial or _complete(r, iterations), iterations) for r in records]
    present = sorted({e["method"] for e in entries if e["used"]},
                     key=lambda m: (P.PRIORITY.index(m) if m in P.PRIORITY else len(P.PRIORITY), m))
    methods = {m: _method_entry(robot, m, entries, records) for m in present}
    return {
        "schema": SCHEMA,
        "robot": robot,
        "generated": time.strftime("%Y-%m-%d %H:%M"),
        "tag": tag,
        "include_partial": include_partial,
        "iterations": iterations,
        "sources": sources or {"runs_dir": str(R.RUNS_DIR), "results": str(R.results_dir_for(R.RESULTS_DIR, robot))},
        "paper": {"source": P.PAPER_SOURCE, "card": P.PAPER_CARD, "iterations": P.PAPER_ITERATIONS,
                  "table": {m: row._asdict() for m, row in P.PAPER_TABLE.items()}},
        "runs": entries,
        "other_runs": [_other_entry(r, iterations) for r in others if r.rows],
        "methods": methods,
        "claims": _claims(entries),
        "orderings": _orderings(methods, entries),
        "protocol": _protocol([r for r, e in zip(records, entries) if e["used"]]),
        "figures": {},
        "smooth": None,
    }


def dashed_runs(report: dict, records: Sequence[R.RunRecord], others: Sequence[R.RunRecord] = ()) -> list[tuple]:
    """The runs the figures draw dashed, each alone: (label, method, rows) of the kept runs outside
    the grid and of the grid runs `report` does not aggregate (short of the protocol's iterations)."""
    used = {e["name"] for e in report["runs"] if e["used"]}
    return [(f"{r.name} (not in the grid)", r.method, r.rows) for r in others if r.rows] + [
        (f"{r.name} ({len(r.rows)} it., not in the Table)", r.method, r.rows)
        for r in records if r.rows and r.name not in used]


def write_report(report: dict, records: Sequence[R.RunRecord], out_dir: Path, smooth: int | None = None,
                 others: Sequence[R.RunRecord] = ()) -> list[Path]:
    """Write the two figures (from the used runs of `records`; the kept runs outside the grid,
    `others`, drawn apart and dashed), report.json and report.md into `out_dir`; return their
    paths. Fills the report's "figures" and "smooth"."""
    from swaqjax.experiments.figures import SMOOTH, plot_methods
    from swaqjax.experiments.markdown import format_markdown

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    used = {e["name"] for e in report["runs"] if e["used"]}
    groups: dict[str, list] = {}
    for r in records:
        if r.name in used:
            groups.setdefault(r.method, []).append(r.rows)
    robot = report["robot"].upper()
    report["smooth"] = SMOOTH if smooth is None else int(smooth)
    apart = dashed_runs(report, records, others)
    paths = [plot_methods(groups, P.SYSTEMS, out_dir / FIGURES["systems"], f"{robot}: the five systems",
                          report["smooth"], apart),
             plot_methods(groups, P.ABLATION_FIGURE, out_dir / FIGURES["ablations"],
                          f"{robot}: SWAQ and its ablations", report["smooth"], apart)]
    report["figures"] = dict(FIGURES)
    for name, text in ((REPORT_JSON, json.dumps(report, indent=2, allow_nan=False) + "\n"),
                       (REPORT_MD, format_markdown(report))):
        tmp = out_dir / (name + ".tmp")
        tmp.write_text(text)
        os.replace(tmp, out_dir / name)
        paths.append(out_dir / name)
    return paths


def make_report(robot: str, out_dir: Path | None = None, runs_dir: Path = R.RUNS_DIR,
                results_root: Path = R.RESULTS_DIR, tag: str = "", include_partial: bool = False,
                smooth: int | None = None, log: Any = None, iterations: int | None = None) -> tuple[dict, list[Path]]:
    """Load the runs of `robot`, build the report (`iterations`: the protocol's, None: the paper's)
    and write it to `out_dir` (default docs/results/<robot>/): (report, paths written)."""
    records = R.load_runs(robot, runs_dir, results_root, tag, log=log)
    sources = {"runs_dir": str(runs_dir), "results": str(R.results_dir_for(results_root, robot))}
    others = R.load_other_kept(robot, results_root, tag)
    report = build_report(records, robot, tag, include_partial, sources, others, iterations)
    paths = write_report(report, records, default_out(robot) if out_dir is None else out_dir, smooth, others)
    return report, paths
