"""The run grid: plan, order, skip / resume, time limit, start guard, ETA; then one real tiny grid
(smoke preset, 2 iterations, two seeds) through the trainer, kept, and reported from both places.

Cost control: the grid's logic is tested with a fake trainer (tiny Orbax checkpoints of a
one-leaf pytree, no env); the real grid compiles ONE training program (go1, mlp, 4 envs) and
every later `train()` is a hit of this module's persistent compilation cache.
"""

from __future__ import annotations

import contextlib
import io
import json
import shutil
from pathlib import Path
from types import SimpleNamespace

import jax
import numpy as np
import pytest

from swaqjax import config as C
from swaqjax.checkpoint import Checkpointer, write_config
from swaqjax.experiments import grid as G
from swaqjax.experiments import keep as K
from swaqjax.experiments import report as REP
from swaqjax.experiments import runs as R
from swaqjax.experiments.__main__ import main
from swaqjax.experiments.markdown import format_markdown
from swaqjax.metrics import MetricsWriter, read_metrics

FAKE = ["iterations=3"]


def plan_grid(*args, results_root=None, **kw):
    """G.plan_grid without looking at the repository's results/ (unless a test passes one)."""
    return G.plan_grid(*args, results_root=results_root, **kw)


def fake_trainer(calls: list, per_call: int | None = None):
    """A stand-in for `train_group`: writes config, metrics rows (0.25 s each) and a checkpoint
    of a one-leaf state, up to `iterations`, or `per_call` iterations when a time limit is given
    (as a run does that crosses it)."""

    def trainer(group, left, log):
        for run in group:
            calls.append((run.name, run.state, run.done, left))
            start = run.done or 0
            stop = run.cfg.iterations if left is None or per_call is None else min(start + per_call, run.cfg.iterations)
            write_config(run.run_dir, C.to_dict(run.cfg))
            with MetricsWriter(run.run_dir / R.METRICS_FILE, resume_from=start) as w:
                w.write([{"iteration": i, "time/iteration_s": 0.25} for i in range(start, stop)])
            with Checkpointer(run.run_dir, keep=3) as ck:
                ck.save(stop, {"x": np.zeros(1, np.float32)})

    return trainer


def pretrain(runs: Path, method: str, seed: int, done: int, extra: tuple = ()) -> G.PlannedRun:
    """A run of the grid trained (by the fake) to `done` iterations (its config says `done`)."""
    run = plan_grid("go1", [method], [seed], "smoke", [f"iterations={done}", *extra], runs)[0]
    fake_trainer([])([run], None, print)
    return run


def test_plan_orders_by_priority_and_reads_each_runs_state(tmp_path):
    plan = plan_grid("go1", ["transformer", "mlp", "swaq_no_recon", "swaq", "dwaq"], [1, 0], "smoke", FAKE, tmp_path)
    assert [r.name for r in plan][:4] == ["go1_swaq_s1", "go1_swaq_s0", "go1_dwaq_s1", "go1_dwaq_s0"]
    assert [r.method for r in plan[::2]] == ["swaq", "dwaq", "mlp", "transformer", "swaq_no_recon"]
    assert {r.state for r in plan} == {"new"} and plan[0].cfg.seed == 1 and plan[0].cfg.iterations == 3
    pretrain(tmp_path, "swaq", 0, 3)
    pretrain(tmp_path, "swaq", 1, 1)
    plan = plan_grid("go1", ["swaq"], [0, 1, 2], "smoke", FAKE, tmp_path)
    assert [(r.state, r.done, r.left) for r in plan] == [("finished", 3, 0), ("resume", 1, 2), ("new", None, 3)]
    assert G.summary_text(plan) == "1 finished, 1 to resume (go1_swaq_s1 at 1/3), 1 to start"
    assert G.order_methods(["mlp", "swaq", "mlp"]) == ["swaq", "mlp"]
    with pytest.raises(ValueError, match="unknown method"):
        plan_grid("go1", ["nope"], [0], runs_dir=tmp_path)
    with pytest.raises(ValueError, match="a seed is repeated"):
        plan_grid("go1", ["swaq"], [0, 0], runs_dir=tmp_path)


def test_grid_skips_finished_resumes_unfinished_and_records_sessions(tmp_path):
    pretrain(tmp_path, "swaq", 0, 3)
    pretrain(tmp_path, "swaq", 1, 1)
    plan = plan_grid("go1", ["mlp", "swaq"], [0, 1], "smoke", FAKE, tmp_path)
    calls, logs = [], []
    result = G.run_grid(plan, log=logs.append, results_root=None, command="CMD", trainer=fake_trainer(calls))
    assert [(c[0], c[1], c[2]) for c in calls] == [("go1_swaq_s1", "resume", 1), ("go1_mlp_s0", "new", None),
                                                   ("go1_mlp_s1", "new", None)]
    assert result.stopped is None and not result.failed and {r.state for r in result.plan} == {"finished"}
    assert "grid: 4 runs on 1 x cpu: 1 finished, 1 to resume (go1_swaq_s1 at 1/3), 2 to start" in logs[0]
    assert any(line.startswith("\ngrid [2/4] go1_swaq_s1 (resume from 1, 3 it.)") for line in logs)
    spans = R.session_spans(R.read_sessions(tmp_path / "go1_swaq_s1" / R.SESSIONS_FILE))
    assert len(spans) == 1
    s = spans[0]
    assert (s["device"], s["from_iteration"], s["to_iteration"], s["status"], s["command"]) == ("cpu", 1, 3, "finished", "CMD")
    assert s["group"] == ["go1_swaq_s1"] and "commit" in s and s["wall_s"] >= 0
    assert not (tmp_path / "go1_swaq_s0" / R.SESSIONS_FILE).exists()  # finished before: not trained again
    calls.clear()
    G.run_grid(plan_grid("go1", ["mlp", "swaq"], [0, 1], "smoke", FAKE, tmp_path), log=logs.append,
               results_root=None, trainer=fake_trainer(calls))
    assert calls == []


def test_time_limit_stops_the_grid_with_every_run_resumable(tmp_path):
    plan = plan_grid("go1", ["swaq", "mlp"], [0], "smoke", FAKE, tmp_path)
    calls, logs = [], []
    result = G.run_grid(plan, time_limit_s=600, log=logs.append, results_root=None, command="CMD",
                        trainer=fake_trainer(calls, per_call=1))
    assert [(c[0], c[2]) for c in calls] == [("go1_swaq_s0", None)] and 0 < calls[0][3] <= 600
    assert result.stopped == "time limit of 0:10:00 reached"
    assert [(r.state, r.done) for r in result.plan] == [("resume", 1), ("new", None)]
    assert logs[-1] == "grid: time limit of 0:10:00 reached; every run is resumable: continue with: CMD"
    ends = [s for s in R.read_sessions(tmp_path / "go1_swaq_s0" / R.SESSIONS_FILE) if s["event"] == "end"]
    assert [(e["to_iteration"], e["status"]) for e in ends] == [(1, "stopped")]
    result = G.run_grid(result.plan, log=logs.append, results_root=None, trainer=fake_trainer(calls))
    assert [(c[0], c[2]) for c in calls[1:]] == [("go1_swaq_s0", 1), ("go1_mlp_s0", None)]
    assert {r.state for r in result.plan} == {"finished"}


def test_no_run_starts_when_its_measured_start_up_does_not_fit(tmp_path):
    run = pretrain(tmp_path, "swaq", 0, 1)
    # a session on this card that took 100 s for one 0.25 s iteration: 99.75 s of start-up
    R.append_session(run.run_dir, {"event": "start", "session": "a", "device": "cpu", "from_iteration": 0})
    R.append_session(run.run_dir, {"event": "end", "session": "a", "to_iteration": 1, "wall_s": 100.0})
    plan = plan_grid("go1", ["swaq"], [0], "smoke", FAKE, tmp_path)
    rates = G.measure_rates(plan, "cpu")
    assert rates["swaq"] == G.Rate(0.25, pytest.approx(99.75), "measured")
    calls, logs = [], []
    result = G.run_grid(plan, time_limit_s=50, log=logs.append, results_root=None, trainer=fake_trainer(calls))
    assert calls == [] and "less than a swaq start-up (0:01:40 measured)" in result.stopped
    G.run_grid(plan, time_limit_s=50, log=logs.append, results_root=None, trainer=fake_trainer(calls), start_guard=False)
    assert len(calls) == 1


def test_rates_and_eta_by_hand(tmp_path):
    pretrain(tmp_path, "swaq", 0, 2)  # 0.25 s per iteration, measured on an unknown card
    plan = plan_grid("go1", ["swaq", "transformer", "swaq_no_recon"], [0], "smoke", ["iterations=10"], tmp_path)
    rates = G.measure_rates(plan, "cpu")
    assert rates["swaq"].how == "measured on unknown" and rates["swaq"].seconds_per_iteration == 0.25
    assert rates["transformer"].seconds_per_iteration == pytest.approx(0.25 * 506 / 171)  # the paper's time ratio
    assert rates["swaq_no_recon"] == G.Rate(0.25, None, "guessed")
    seconds, guessed = G.estimate(plan, rates)
    assert seconds == pytest.approx(8 * 0.25 + 10 * 0.25 * 506 / 171 + 10 * 0.25)
    assert guessed == ["swaq_no_recon", "transformer"]
    assert G.eta_text(plan, rates).startswith("grid ETA 0:00:12 (swaq 0.25 s/it measured on unknown; transformer 0.74")
    assert G.eta_text(plan, {}) == "grid ETA after the first run has trained (no rate measured yet)"


def test_a_nan_fails_that_run_and_the_grid_goes_on(tmp_path):
    from swaqjax.train import TrainingDiverged

    plan = plan_grid("go1", ["swaq", "mlp"], [0], "smoke", FAKE, tmp_path)
    calls, good = [], fake_trainer([])

    def trainer(group, left, log):
        calls.append(group[0].name)
        if group[0].method == "swaq":
            raise TrainingDiverged("NaN/inf in the loss at iteration 1")
        good(group, left, log)

    logs = []
    result = G.run_grid(plan, log=logs.append, results_root=None, trainer=trainer)
    assert calls == ["go1_swaq_s0", "go1_mlp_s0"] and list(result.failed) == ["go1_swaq_s0"]
    assert "\ngrid: 1 finished, 0 to resume, 1 to start; 1 failed: go1_swaq_s0" in logs
    # a later grid does not train it again (it would stop at the same NaN)
    result = G.run_grid(plan_grid("go1", ["swaq", "mlp"], [0], "smoke", FAKE, tmp_path), log=logs.append,
                        results_root=None, trainer=trainer)
    assert calls == ["go1_swaq_s0", "go1_mlp_s0"] and "diverged in an earlier session" in result.failed["go1_swaq_s0"]


def test_a_run_kept_on_another_machine_counts_as_finished(tmp_path):
    runs, results = tmp_path / "runs", tmp_path / "results"
    run = pretrain(runs, "swaq", 0, 3)
    R.append_session(run.run_dir, {"event": "start", "session": "a", "device": "H100", "from_iteration": 0})
    K.write_gz_metrics(run.run_dir / R.KEPT_METRICS_FILE, read_metrics(run.run_dir / R.METRICS_FILE))
    kept = R.results_dir_for(results, "go1") / run.name
    kept.mkdir(parents=True)
    for name in (R.CONFIG_FILE, R.KEPT_METRICS_FILE, R.SESSIONS_FILE):
        (kept / name).write_bytes((run.run_dir / name).read_bytes())
    (kept / R.KEPT_MANIFEST).write_text(json.dumps({"checkpoint": 3, "finished": True}))
    shutil.rmtree(run.run_dir)  # this machine has only the kept folder
    plan = plan_grid("go1", ["swaq"], [0, 1], "smoke", FAKE, runs, results_root=results)
    assert [(r.state, r.done, r.kept) for r in plan] == [("finished", None, 3), ("new", None, None)]
    assert G.measure_rates(plan, "cpu")["swaq"] == G.Rate(0.25, None, "measured on H100")
    calls = []
    G.run_grid(plan, log=lambda *a: None, results_root=None, trainer=fake_trainer(calls))
    assert [c[0] for c in calls] == ["go1_swaq_s1"]
    # to train it further here its checkpoint must be here: without it the run waits, named with how
    # to bring it, and the grid trains the others
    logs = []
    plan = plan_grid("go1", ["swaq"], [0, 1], "smoke", ["iterations=5"], runs, results_root=results, log=logs.append)
    assert [r.state for r in plan] == ["waiting", "resume"] and not plan[0].trainable and plan[0].left == 0
    assert "is kept at iteration 3" in plan[0].waiting and "bring its latest checkpoint back" in plan[0].waiting
    assert any(line.startswith("grid: go1_swaq_s0 waits (not trained here)") for line in logs)
    assert "1 waiting (go1_swaq_s0 kept at 3, its checkpoint not here)" in G.summary_text(plan)
    calls = []
    G.run_grid(plan, log=logs.append, results_root=None, trainer=fake_trainer(calls))
    assert [c[0] for c in calls] == ["go1_swaq_s1"]
    assert logs[-1].startswith("grid: go1_swaq_s0 waits: ")


def test_groups_for_several_seeds_in_one_program(tmp_path):
    pretrain(tmp_path, "swaq", 2, 1)
    plan = plan_grid("go1", ["swaq", "mlp"], [0, 1, 2], "smoke", FAKE, tmp_path)
    assert [[r.name for r in g] for g in G.group_runs(plan)] == [[r.name] for r in plan]
    assert [[r.name for r in g] for g in G.group_runs(plan, seeds_in_one_program=True)] == [
        ["go1_swaq_s0", "go1_swaq_s1"], ["go1_swaq_s2"], ["go1_mlp_s0", "go1_mlp_s1", "go1_mlp_s2"]]
    # the ETA counts a group once (its rows record the group's iteration time), else every run
    rates = {m: G.Rate(1.0, 10.0, "measured") for m in ("swaq", "mlp")}
    left = {r.name: r.left for r in plan}
    assert (left["go1_swaq_s0"], left["go1_swaq_s2"], left["go1_mlp_s0"]) == (3, 2, 3)  # s2 pretrained to 1 of 3
    assert G.estimate(plan, rates)[0] == sum(left.values()) + 10.0 * len(plan)
    assert G.estimate(plan, rates, seeds_in_one_program=True)[0] == (3 + 10) + (2 + 10) + (3 + 10)


def test_a_run_trained_with_other_settings_is_refused(tmp_path):
    pretrain(tmp_path, "swaq", 0, 1, extra=("ppo.learning_rate=0.0003",))
    with pytest.raises(ValueError, match=r"ppo.learning_rate(.|\n)*--tag NAME"):
        plan_grid("go1", ["swaq"], [0], "smoke", FAKE, tmp_path)
    plan_grid("go1", ["swaq"], [0], "smoke", FAKE, tmp_path, tag="lr")  # another grid: fine


def test_a_run_renamed_out_of_the_grid_lets_the_grid_start_its_name_afresh(tmp_path, capsys):
    """The G1's feet changed under two kept 500-iteration runs (thirty-first session): a run of
    another protocol under a grid name is renamed to a tagged name, with why in its sessions, and
    the grid then plans its old name as a new run; taken names and non-runs are refused."""
    old = pretrain(tmp_path, "swaq", 0, 1, extra=("ppo.learning_rate=0.0003",))
    assert main(["rename", "--run", str(old.run_dir), "--to", "go1_swaq_s0_lr", "--why", "another learning rate",
                 "--results", str(tmp_path / "results")]) == 0
    assert "renamed" in capsys.readouterr().out and not old.run_dir.exists()
    moved = tmp_path / "go1_swaq_s0_lr"
    assert R.checkpoint_iterations(moved) == [1]
    assert R.read_sessions(moved / R.SESSIONS_FILE)[-1] | {"time": None} == {
        "event": "rename", "from": "go1_swaq_s0", "to": "go1_swaq_s0_lr", "why": "another learning rate", "time": None}
    assert [(r.name, r.state) for r in plan_grid("go1", ["swaq"], [0], "smoke", FAKE, tmp_path)] == [("go1_swaq_s0", "new")]
    assert plan_grid("go1", ["swaq"], [0], "smoke", FAKE + ["ppo.learning_rate=0.0003"], tmp_path, tag="lr")[0].done == 1
    pretrain(tmp_path, "swaq", 0, 1)
    with pytest.raises(ValueError, match="exists"):
        R.rename_run(tmp_path / "go1_swaq_s0", "go1_swaq_s0_lr", "again")
    with pytest.raises(ValueError, match="without '/'"):
        R.rename_run(tmp_path / "go1_swaq_s0", "a/b", "why")
    with pytest.raises(ValueError, match="not a run directory"):
        R.rename_run(tmp_path, "x", "why")
    with pytest.raises(ValueError, match="--why"):
        R.rename_run(tmp_path / "go1_swaq_s0", "y", " ")


@pytest.mark.parametrize("argv, expected", [
    (["run", "--methods", "nope"], "unknown method"),
    (["run", "--seeds", "0", "0"], "a seed is repeated"),
    (["run", "--time-limit-min", "0"], "--time-limit-min 0"),
    (["run", "--set", "ppo.nope=1"], "nope"),
    (["keep", "--run", "does/not/exist"], "does not exist"),
])
def test_cli_errors_exit_2(argv, expected, capsys, tmp_path):
    assert main([*argv, "--runs-dir" if argv[0] == "run" else "--results", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and expected in err


# ----------------------------------------------------------------------------------- a real tiny grid

OVERRIDES = ["env.num_envs=4", "ppo.num_steps=4", "ppo.num_epochs=1", "ppo.num_minibatches=2", "iterations=2",
             "chunk=1", "checkpoint_every=1", "ppo.schedule=fixed"]




@pytest.fixture(scope="module")
def real(compilation_cache, tmp_path_factory):
    """Grid call 1 (API, 5 s limit): seed 0 stops after its first iteration, seed 1 does not
    start. Call 2 (CLI): seed 0 resumes, seed 1 starts, both finish and are kept. Call 3 (CLI):
    nothing is left to train."""
    base = tmp_path_factory.mktemp("grid")
    runs, results = base / "runs", base / "results"
    logs: list[str] = []
    plan = plan_grid("go1", ["mlp"], [0, 1], "smoke", OVERRIDES, runs, results_root=results)
    first = G.run_grid(plan, time_limit_s=5.0, log=logs.append, results_root=results, command="CMD")
    after_first = [(r.state, r.done) for r in first.plan]
    s1_after_first = (runs / "go1_mlp_s1").exists()
    argv = ["run", "--robot", "go1", "--methods", "mlp", "--seeds", "0", "1", "--preset", "smoke",
            "--set", *OVERRIDES, "--runs-dir", str(runs), "--results", str(results)]
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        codes = [main(argv)]
        second = out.getvalue()
        codes.append(main(argv))
    return SimpleNamespace(runs=runs, results=results, logs=logs, first=first, after_first=after_first,
                           s1_after_first=s1_after_first, codes=codes,
                           second=second, third=out.getvalue()[len(second):], argv=argv)


def test_real_grid_resumes_the_stopped_run_and_starts_the_next(real):
    assert real.after_first == [("resume", 1), ("new", None)]
    assert real.first.stopped.startswith("time limit of 0:00:05 reached")
    assert "continue with: CMD" in real.logs[-1]
    assert not real.s1_after_first
    assert real.codes == [0, 0]
    for seed in (0, 1):
        run = real.runs / f"go1_mlp_s{seed}"
        assert [r["iteration"] for r in read_metrics(run / R.METRICS_FILE)] == [0, 1]
        assert R.checkpoint_iterations(run)[-1] == 2
    spans = R.session_spans(R.read_sessions(real.runs / "go1_mlp_s0" / R.SESSIONS_FILE))
    assert [(s["from_iteration"], s["to_iteration"], s["status"]) for s in spans] == [(0, 1, "stopped"), (1, 2, "finished")]
    assert spans[1]["command"].startswith("python -m swaqjax.experiments run --robot go1 --methods mlp")
    assert "grid [1/2] go1_mlp_s0 (resume from 1, 2 it.)" in real.second
    assert "grid [2/2] go1_mlp_s1 (new, 2 it.)" in real.second
    assert "grid: 2 runs on 1 x cpu: 2 finished, 0 to resume, 0 to start" in real.third
    assert "grid [" not in real.third  # nothing trained the third time


def test_real_grid_keeps_each_finished_run_compactly(real):
    from swaqjax.eval import load_run, restore_params
    from swaqjax.train import build_trainer

    kept = R.results_dir_for(real.results, "go1") / "go1_mlp_s0"
    from swaqjax.deploy import bundle
    from swaqjax.deploy.jax_policy import load_policy_folder

    files = sorted(p.name for p in kept.iterdir())
    assert files == sorted([*bundle.FILES, bundle.README_FILE, R.KEPT_METRICS_FILE, R.SESSIONS_FILE, R.KEPT_MANIFEST])
    readme = (kept / bundle.README_FILE).read_text()
    assert f"--policy {kept} " in readme and ".tmp" not in readme  # its commands run the kept folder
    cfg_kept, _, contract = load_policy_folder(kept)  # a policy folder: eval / sim2sim / export --policy take it
    assert (cfg_kept.method, contract["source"]["checkpoint"]) == ("mlp", 2)
    manifest = json.loads((kept / R.KEPT_MANIFEST).read_text())
    assert (manifest["checkpoint"], manifest["finished"], manifest["rows"]) == (2, True, 2)
    rows = R.read_gz_metrics(kept / R.KEPT_METRICS_FILE)
    full = read_metrics(real.runs / "go1_mlp_s0" / R.METRICS_FILE)
    assert rows == K.cut_rows(full)  # every iteration, the listed keys and each joint's action std
    assert any(k.startswith("policy/action_std/") for k in rows[0]) and "reward/feet_slide" not in rows[0]
    assert len(rows[0]) < len(full[0])
    # the kept actor is the checkpoint's deployed actor, and runs the policy as it does
    cfg = load_run(real.runs / "go1_mlp_s0")
    tr = build_trainer(cfg)
    params = restore_params(tr, real.runs / "go1_mlp_s0", 2)
    actor = K.read_actor(kept)
    assert jax.tree.structure(actor) == jax.tree.structure(jax.device_get(params["actor"]))
    for a, b in zip(jax.tree.leaves(actor), jax.tree.leaves(params["actor"])):
        np.testing.assert_array_equal(a, np.asarray(b))
    assert manifest["actor_params"] == sum(a.size for a in jax.tree.leaves(actor))
    obs = np.random.default_rng(0).normal(size=(1, 2, tr.env.observation_size["policy"])).astype(np.float32)
    first = np.ones((1, 2), bool)
    run = lambda v: tr.policy.actor.apply(v, tr.policy.actor.initialize_carry(2), obs, first, method="policy")[1].mean  # noqa: E731
    np.testing.assert_array_equal(np.asarray(run(actor)), np.asarray(run(params["actor"])))


def test_real_report_from_the_kept_folders_equals_the_report_from_the_runs(real, tmp_path):
    from_runs = REP.build_report(R.load_runs("go1", real.runs, tmp_path / "no_results"), "go1", iterations=2)
    from_kept = REP.build_report(R.load_runs("go1", tmp_path / "no_runs", real.results), "go1", iterations=2)
    assert [e["source"] for e in from_runs["runs"]] == ["runs", "runs"]
    assert [e["source"] for e in from_kept["runs"]] == ["results", "results"]
    strip = lambda rep: {k: rep[k] for k in ("methods", "claims", "orderings", "protocol")}  # noqa: E731
    assert strip(from_kept) == strip(from_runs)
    assert [e["outcomes"] for e in from_kept["runs"]] == [e["outcomes"] for e in from_runs["runs"]]
    assert from_runs["methods"]["mlp"]["n"] == 2 and from_runs["methods"]["mlp"]["devices"] == ["cpu"]
    assert "| PPO-MLP (blind) | 2 |" in format_markdown(from_kept)


def test_real_run_kept_resumable_trains_further_on_another_machine(real, tmp_path):
    """A run kept with its checkpoint (keep --resumable) is restored by the grid on a machine that
    has only the kept folder, and goes on from the kept iteration with every earlier row."""
    shutil.copytree(real.runs / "go1_mlp_s0", tmp_path / "a" / "go1_mlp_s0")
    results = tmp_path / "results"
    assert main(["keep", "--resumable", "--run", str(tmp_path / "a" / "go1_mlp_s0"), "--results", str(results)]) == 0
    kept = R.results_dir_for(results, "go1") / "go1_mlp_s0"
    manifest = json.loads((kept / R.KEPT_MANIFEST).read_text())
    assert manifest["resume"]["checkpoint"] == 2 and (kept / R.RESUME_FILE).stat().st_size == manifest["resume"]["bytes"]
    logs = []
    more = [o for o in OVERRIDES if not o.startswith("iterations=")] + ["iterations=3"]
    plan = plan_grid("go1", ["mlp"], [0], "smoke", more, tmp_path / "b", results_root=results, log=logs.append)
    assert [(r.state, r.done) for r in plan] == [("resume", 2)] and logs[0].startswith(f"restored {tmp_path / 'b'}")
    from swaqjax.eval import load_run, restore_params
    from swaqjax.train import build_trainer

    with Checkpointer(tmp_path / "b" / "go1_mlp_s0", keep=1) as ck:
        assert ck.kind() == "portable"
    tr = build_trainer(load_run(real.runs / "go1_mlp_s0"))
    for a, b in zip(jax.tree.leaves(restore_params(tr, real.runs / "go1_mlp_s0", 2)),
                    jax.tree.leaves(restore_params(tr, tmp_path / "b" / "go1_mlp_s0", 2))):
        np.testing.assert_array_equal(np.asarray(a), np.asarray(b))
    G.run_grid(plan, log=lambda *a: None, results_root=None)
    rows = read_metrics(tmp_path / "b" / "go1_mlp_s0" / R.METRICS_FILE)
    before = read_metrics(real.runs / "go1_mlp_s0" / R.METRICS_FILE)
    assert [r["iteration"] for r in rows] == [0, 1, 2] and rows[:2] == before
    assert R.checkpoint_iterations(tmp_path / "b" / "go1_mlp_s0")[-1] == 3


def test_a_run_trained_beside_another_on_one_card_counts_its_share(tmp_path, monkeypatch):
    """pair.sh trains two runs on one card: their iteration times are twice a run's alone, so the
    grid's rate divides them by the processes the sessions recorded, and rows trained alone win."""
    run = pretrain(tmp_path, "swaq", 0, 4)  # 0.25 s an iteration, as the fake writes it
    R.append_session(run.run_dir, {"event": "start", "session": "a", "device": "cpu", "from_iteration": 0,
                                   "processes_on_device": 2})
    R.append_session(run.run_dir, {"event": "end", "session": "a", "to_iteration": 4, "wall_s": 1.0})
    plan = plan_grid("go1", ["swaq"], [0], "smoke", ["iterations=10"], tmp_path)
    assert G.measure_rates(plan, "cpu")["swaq"] == G.Rate(0.125, 0.0, "measured on a card shared by 2, / 2")
    rows = read_metrics(run.run_dir / R.METRICS_FILE)
    sessions = R.read_sessions(run.run_dir / R.SESSIONS_FILE)
    alone, shared, n = R.alone_rows(rows, sessions)
    assert (len(alone), len(shared), n) == (0, 4, 2)
    # two more iterations alone (a session without the record: alone), which then set the rate
    with MetricsWriter(run.run_dir / R.METRICS_FILE, resume_from=4) as w:
        w.write([{"iteration": i, "time/iteration_s": 0.3} for i in (4, 5)])
    R.append_session(run.run_dir, {"event": "start", "session": "b", "device": "cpu", "from_iteration": 4})
    alone, shared, n = R.alone_rows(read_metrics(run.run_dir / R.METRICS_FILE), R.read_sessions(run.run_dir / R.SESSIONS_FILE))
    assert [r["iteration"] for r in alone] == [4, 5] and len(shared) == 4
    assert G.measure_rates(plan, "cpu")["swaq"].seconds_per_iteration == pytest.approx(0.3)
    # the variable pair.sh sets, read and checked where train records a session
    assert R.processes_on_device({}) == 1 and R.processes_on_device({R.SHARED_ENV: "2"}) == 2
    for bad in ("0", "two"):
        with pytest.raises(ValueError, match=f"{R.SHARED_ENV}='{bad}'"):
            R.processes_on_device({R.SHARED_ENV: bad})
