"""The report on synthetic runs (fake metrics files: no training): the Table's numbers against a
hand computation, the claims and the plain statements of where we differ from the paper, which
runs are used (finished, grid-named, kept copy first), the files and the CLI."""

from __future__ import annotations

import json
import math
from pathlib import Path
from types import SimpleNamespace

import pytest

from swaqjax import config as C
from swaqjax.checkpoint import write_config
from swaqjax.experiments import keep as K
from swaqjax.experiments import paper as P
from swaqjax.experiments import report as REP
from swaqjax.experiments import runs as R
from swaqjax.experiments import stats as S
from swaqjax.experiments.__main__ import main
from swaqjax.experiments.markdown import format_markdown
from swaqjax.metrics import MetricsWriter

ITERATIONS = 120
CARD = "NVIDIA H100 80GB HBM3"
# peak mean terrain level per method and seed (each run's level ramps linearly up to it)
PEAKS = {
    "swaq": [5.0, 5.4, 5.2],
    "dwaq": [5.5, 5.7, 5.6],  # above SWAQ: the paper's headline claim is reversed here
    "mlp": [4.0, 4.1],
    "lstm_heightmap": [6.0],  # one seed: no interval
    "swaq_no_recon": [4.0, 4.2, 4.1],
    "swaq_no_terrain": [4.9, 5.0, 5.1],
}
T975_DF2 = math.sqrt(2 * 0.95 ** 2 / (1 - 0.95 ** 2))  # Student t, 95 %, 2 df (closed form)


def synthetic_rows(peak: float, vx: float, ret: float, n: int = ITERATIONS) -> list[dict]:
    """Rows whose outcomes are known: peak level `peak` (at the last row), v_x error `vx`,
    return `ret` and tracking `ret / 20` throughout, 0.5 s per iteration."""
    return [{"iteration": i, "terrain/mean_level": peak * i / (n - 1), "tracking/vx_error": vx,
             "episode/return": None if i < 3 else ret, "reward/tracking_lin_vel": ret / 20,
             "time/iteration_s": 0.5, "loss/total": 1.0} for i in range(n)]


def _config(method: str, seed: int, **over) -> dict:
    cfg = C.apply_overrides(C.preset("g1", method), [f"seed={seed}", f"iterations={ITERATIONS}",
                                                     *[f"{k}={v}" for k, v in over.items()]])
    return C.to_dict(cfg)


def write_kept(results: Path, method: str, seed: int, rows: list[dict], done: int = ITERATIONS) -> Path:
    """A kept folder as keep.keep_run writes it, minus the actor (the report does not read it)."""
    d = R.results_dir_for(results, "g1") / R.run_name("g1", method, seed)
    write_config(d, _config(method, seed))
    K.write_gz_metrics(d / R.KEPT_METRICS_FILE, K.cut_rows(rows))
    R.append_session(d, {"event": "start", "session": "s", "device": CARD, "from_iteration": 0, "commit": "f00d",
                         "command": "python -m swaqjax.experiments run --robot g1 --ablations"})
    (d / R.KEPT_MANIFEST).write_text(json.dumps({"checkpoint": done, "finished": done >= ITERATIONS}))
    return d


def write_run(runs: Path, name: str, method: str, seed: int, rows: list[dict]) -> Path:
    """A run directory without checkpoints (so: unfinished)."""
    d = runs / name
    write_config(d, _config(method, seed))
    with MetricsWriter(d / R.METRICS_FILE, resume_from=0) as w:
        w.write(rows)
    return d


@pytest.fixture(scope="module")
def grid(tmp_path_factory):
    base = tmp_path_factory.mktemp("report")
    runs, results = base / "runs", base / "results"
    for method, peaks in PEAKS.items():
        for seed, peak in enumerate(peaks):
            write_kept(results, method, seed, synthetic_rows(peak, 0.5 + 0.01 * seed, 40 + 10 * peak))
    # an unfinished fourth DWAQ seed in runs/, a one-off run with another name, and a run dir
    # of a kept finished run (the kept copy wins)
    write_run(runs, "g1_dwaq_s3", "dwaq", 3, synthetic_rows(9.0, 0.5, 100.0, n=50))
    write_run(runs, "g1_swaq_gpu", "swaq", 0, synthetic_rows(9.0, 0.5, 100.0))
    write_run(runs, "g1_swaq_s0", "swaq", 0, synthetic_rows(9.0, 0.5, 100.0, n=40))
    records = R.load_runs("g1", runs, results)
    return SimpleNamespace(runs=runs, results=results, records=records, report=REP.build_report(records, "g1", iterations=ITERATIONS))


def test_runs_used_are_the_finished_grid_runs_kept_copies_first(grid):
    names = [r.name for r in grid.records]
    assert "g1_swaq_gpu" not in names  # not a grid name
    by_name = {e["name"]: e for e in grid.report["runs"]}
    assert by_name["g1_swaq_s0"]["source"] == "results" and by_name["g1_swaq_s0"]["finished"]
    assert by_name["g1_dwaq_s3"]["used"] is False and by_name["g1_dwaq_s3"]["source"] == "runs"
    assert grid.report["methods"]["dwaq"]["n"] == 3
    partial = REP.build_report(grid.records, "g1", include_partial=True, iterations=ITERATIONS)
    assert partial["methods"]["dwaq"]["n"] == 4
    assert "**Unfinished runs are included**" in format_markdown(partial)


def test_table_numbers_by_hand(grid):
    m = grid.report["methods"]
    peak = m["swaq"]["outcomes"]["peak_level"]
    assert peak["mean"] == pytest.approx(5.2) and peak["n"] == 3
    assert peak["ci_half"] == pytest.approx(T975_DF2 * 0.2 / math.sqrt(3))  # s = 0.2 -> 0.4968
    vx = m["swaq"]["outcomes"]["vx_error_last100"]
    assert vx["mean"] == pytest.approx(0.51) and vx["ci_half"] == pytest.approx(T975_DF2 * 0.01 / math.sqrt(3))
    assert m["swaq"]["train_time_s"]["mean"] == pytest.approx(60.0)  # 120 x 0.5 s
    assert m["lstm_heightmap"]["outcomes"]["peak_level"]["ci_half"] is None
    assert m["swaq"]["complexity"]["params_deploy"] == 481_562 and m["swaq"]["devices"] == [CARD]
    md = format_markdown(grid.report)
    swaq_row = next(line for line in md.splitlines() if line.startswith("| SWAQ |"))
    assert "| 3 |" in swaq_row and "5.200 ± 0.497" in swaq_row and "5.5410" in swaq_row and "H100" in swaq_row
    assert "| 6.000 |" in next(line for line in md.splitlines() if line.startswith("| PPO-LSTM (height map) |"))
    assert "| Causal Transformer | 0 |" in md  # no runs: an empty row beside the paper's


def test_claims_are_welch_tests_and_reversals_are_said_plainly(grid):
    claim = next(c for c in grid.report["claims"] if (c["a"], c["b"], c["outcome"]) == ("swaq", "dwaq", "peak_level"))
    w = S.welch(PEAKS["swaq"], PEAKS["dwaq"])
    assert claim["welch"]["diff"] == pytest.approx(-0.4) and claim["welch"]["p"] == pytest.approx(w.p)
    assert claim["verdict"].startswith("reversed")
    md = format_markdown(grid.report)
    assert "**Differs from the paper:** SWAQ is not above DWAQ on peak mean terrain level" in md
    assert "SWAQ's peak mean terrain level is 7.1% below DWAQ's (paper: 15.0% above)" in md
    assert "No finished runs yet of: Causal Transformer, w/o robot-state recons." in md
    # the ablation claims hold on these numbers: w/o both is the lowest
    ablation = [c for c in grid.report["claims"] if c["b"] == "swaq_no_recon" and c["outcome"] == "peak_level"]
    assert [c["verdict"].split()[0] for c in ablation] == ["holds", "holds", "not"]  # w/o robot-state: not run
    order = grid.report["orderings"]["peak_level"]
    assert order["paper"] == ["lstm_heightmap", "swaq", "dwaq", "mlp"]
    assert order["ours"] == ["lstm_heightmap", "dwaq", "swaq", "mlp"]
    assert [(d["paper_better"], d["ours_better"]) for d in order["differs"]] == [("swaq", "dwaq")]


def test_the_paper_ordering_kept_says_nothing_differs(grid):
    # raise SWAQ above DWAQ (and its return): the headline claim now holds
    records = [r._replace(rows=synthetic_rows(6.5 + 0.1 * r.seed, 0.5, 200.0)) if r.method == "swaq" else r
               for r in grid.records]
    report = REP.build_report(records, "g1", iterations=ITERATIONS)
    claim = next(c for c in report["claims"] if (c["a"], c["b"], c["outcome"]) == ("swaq", "dwaq", "peak_level"))
    assert claim["verdict"].startswith("holds")
    md = format_markdown(report)
    assert "SWAQ is not above DWAQ on peak mean terrain level" not in md
    assert "above DWAQ's (paper: 15.0% above)" in md


def test_runs_of_other_settings_are_flagged(grid):
    odd = grid.records[0]
    config = {**odd.config, "ppo": {**odd.config["ppo"], "learning_rate": 3e-4}}
    records = [odd._replace(config=config), *grid.records[1:]]
    md = format_markdown(REP.build_report(records, "g1", iterations=ITERATIONS))
    assert f"**Protocols differ:** {odd.name} differs from" not in md  # the first run is the reference
    records = [grid.records[0], odd._replace(config=config, name="g1_x")]
    md = format_markdown(REP.build_report(records, "g1", iterations=ITERATIONS))
    assert "**Protocols differ:** g1_x differs from" in md and "ppo.learning_rate" in md


def test_report_files_and_cli(grid, tmp_path, capsys):
    out = tmp_path / "out"
    code = main(["report", "--robot", "g1", "--out", str(out), "--runs-dir", str(grid.runs),
                 "--results", str(grid.results), "--smooth", "5", "--iterations", str(ITERATIONS)])
    assert code == 0
    printed = capsys.readouterr().out
    assert "report of 15 run(s) (16 found)" in printed
    for name in ("report.json", "report.md", "curves_systems.png", "curves_ablations.png"):
        assert (out / name).is_file(), name
        assert name in printed
    assert (out / "curves_systems.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    report = json.loads((out / "report.json").read_text())
    assert report["schema"] == REP.SCHEMA and report["smooth"] == 5
    md = (out / "report.md").read_text()
    assert "![the five systems](curves_systems.png)" in md
    assert "- `python -m swaqjax.experiments run --robot g1 --ablations`" in md
    assert main(["report", "--smooth", "0", "--out", str(out)]) == 2
    assert "error: --smooth 0" in capsys.readouterr().err


def test_paper_table_agrees_with_the_complexity_transcription():
    from swaqjax.complexity import PAPER_TABLE

    for row in PAPER_TABLE:
        ours = P.PAPER_TABLE[row.method]
        assert (ours.params_train, ours.params_infer, ours.macs_m, ours.input) == \
            (row.params_train, row.params_deploy, row.macs_m, row.input), row.method
    swaq, dwaq = P.PAPER_TABLE["swaq"], P.PAPER_TABLE["dwaq"]
    assert round(swaq.peak_level / dwaq.peak_level - 1, 3) == P.PAPER_SWAQ_OVER_DWAQ_PEAK
    assert P.train_time_ratio("transformer") == pytest.approx(506 / 171)
    assert set(P.PRIORITY) == set(P.SYSTEMS) | set(P.ABLATIONS)


def test_kept_runs_outside_the_grid_are_listed_apart_never_aggregated(tmp_path, capsys):
    results = tmp_path / "results"
    write_kept(results, "swaq", 0, synthetic_rows(5.0, 0.5, 90.0))
    fork = R.results_dir_for(results, "g1") / "g1_swaq_fork"  # not a grid name
    write_config(fork, _config("swaq", 0))
    K.write_gz_metrics(fork / R.KEPT_METRICS_FILE, K.cut_rows(synthetic_rows(7.0, 0.3, 120.0)))
    R.append_session(fork, {"event": "fork", "source": "runs/g1_swaq_s0", "iteration": 60,
                            "changed": {"env.fall_height_over": ["base", "feet"]}})
    (fork / R.KEPT_MANIFEST).write_text(json.dumps({"checkpoint": ITERATIONS, "finished": True}))
    others = R.load_other_kept("g1", results)
    assert [r.name for r in others] == ["g1_swaq_fork"]
    report = REP.build_report(R.load_runs("g1", tmp_path / "runs", results), "g1", others=others, iterations=ITERATIONS)
    assert [e["name"] for e in report["runs"]] == ["g1_swaq_s0"]
    assert report["methods"]["swaq"]["n"] == 1  # the fork's 7.0 is not averaged in
    assert report["methods"]["swaq"]["outcomes"]["peak_level"]["mean"] == pytest.approx(5.0)
    (other,) = report["other_runs"]
    assert other["used"] is False and other["outcomes"]["peak_level"] == pytest.approx(7.0)
    assert other["forks"] == [{"source": "runs/g1_swaq_s0", "iteration": 60,
                               "changed": {"env.fall_height_over": ["base", "feet"]}}]
    md = format_markdown(report)
    assert "## Kept runs outside the grid (not in the Table)" in md
    assert "| g1_swaq_fork | finished | 120 |" in md and "| 7.000 |" in md
    assert "forked from runs/g1_swaq_s0 at 60 (`env.fall_height_over` base → feet)" in md
    assert main(["report", "--robot", "g1", "--out", str(tmp_path / "out"), "--runs-dir", str(tmp_path / "runs"),
                 "--results", str(results), "--iterations", str(ITERATIONS)]) == 0
    assert "report of 1 run(s) (1 found) for g1, and 1 kept run(s) outside the grid listed apart" in capsys.readouterr().out
    written = (tmp_path / "out" / "report.md").read_text()
    assert "Dashed: runs not in the Table (below: kept runs outside the grid, grid runs short of the protocol's " \
        "iterations), each alone, never averaged in." in written
    # the figures draw it too, dashed and alone: SWAQ's band is the grid seed's, the fork its own curve
    from swaqjax.experiments.figures import panel_curves
    grid_rows = [r.rows for r in R.load_runs("g1", tmp_path / "runs", results)]
    curves = panel_curves({"swaq": grid_rows}, P.SYSTEMS, "terrain/mean_level", 1,
                          [(o.name, o.method, o.rows) for o in others])
    assert [(c["label"], c["dashed"]) for c in curves] == [("SWAQ (n=1)", False), ("g1_swaq_fork", True)]
    assert curves[0]["band"].mean.max() == pytest.approx(5.0) and curves[1]["band"].mean.max() == pytest.approx(7.0)
    assert panel_curves({}, P.ABLATIONS, "terrain/mean_level", 1, [(o.name, o.method, o.rows) for o in others]) == []


def test_a_run_stopped_at_its_own_shorter_iterations_is_listed_not_aggregated(tmp_path, capsys):
    """A 500-iteration baseline check (its config asked for 500: "finished" by its own count) is
    not a protocol run: the report of the protocol's iterations lists it and leaves it out of the
    Table, the claims and the curves; a report of its own count aggregates it."""
    results = tmp_path / "results"
    write_kept(results, "swaq", 0, synthetic_rows(5.0, 0.5, 90.0))
    short = write_kept(results, "dwaq", 0, synthetic_rows(3.0, 0.4, 30.0, n=60), done=60)
    config = json.loads((short / "config.json").read_text())
    write_config(short, {**config, "iterations": 60})
    records = R.load_runs("g1", tmp_path / "runs", results)
    report = REP.build_report(records, "g1", iterations=ITERATIONS)
    by_name = {e["name"]: e for e in report["runs"]}
    assert by_name["g1_dwaq_s0"]["finished"] and not by_name["g1_dwaq_s0"]["complete"]
    assert by_name["g1_dwaq_s0"]["used"] is False and by_name["g1_swaq_s0"]["used"] is True
    assert "dwaq" not in report["methods"] and report["iterations"] == ITERATIONS
    md = format_markdown(report)
    assert f"| g1_dwaq_s0 | stopped at its own 60 (of the protocol's {ITERATIONS}) | 60 |" in md
    assert f"Stopped short of the protocol's {ITERATIONS} iterations at their own count" in md
    assert f"from 1 run(s) trained to {ITERATIONS} iterations of 2 found" in md
    assert [(label, m) for label, m, _ in REP.dashed_runs(report, records)] == \
        [("g1_dwaq_s0 (60 it., not in the Table)", "dwaq")]  # drawn dashed beside the Table's bands
    assert REP.build_report(records, "g1", iterations=60)["methods"]["dwaq"]["n"] == 1
    # the default protocol is the paper's 6000: neither synthetic run is aggregated
    assert REP.build_report(records, "g1")["methods"] == {}
    with pytest.raises(ValueError, match="iterations 0"):
        REP.build_report(records, "g1", iterations=0)


def test_runs_trained_on_a_shared_card_are_named(tmp_path):
    """A run whose sessions trained beside another on one card (pair.sh) has a longer training
    time than alone: the Runs table and the note under the Table say so."""
    results = tmp_path / "results"
    d = write_kept(results, "swaq", 0, synthetic_rows(5.0, 0.5, 90.0))
    R.append_session(d, {"event": "start", "session": "t", "device": CARD, "from_iteration": 60,
                         "processes_on_device": 2})
    report = REP.build_report(R.load_runs("g1", tmp_path / "runs", results), "g1", iterations=ITERATIONS)
    assert report["runs"][0]["shared_card"] == 2
    md = format_markdown(report)
    assert "(part on a card shared by 2) | yes |" in md
    assert "Some runs trained part of their iterations beside other runs on one card" in md
