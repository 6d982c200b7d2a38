"""swaqjax.console: the plan, the first-iteration estimate, the commands to go on, the summary."""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

from swaqjax import config as C
from swaqjax import console


def test_protocol_names_the_preset_and_what_differs():
    assert console.protocol(C.preset("go1")) == "paper protocol"
    assert console.protocol(C.preset("g1", name="smoke")) == "smoke preset"
    cfg = C.apply_overrides(C.preset("go1"), ["env.num_envs=2048", "ppo.learning_rate=3e-4", "iterations=10"])
    text = console.protocol(cfg)
    assert text.startswith("paper protocol with 2 change(s)") and "env.num_envs=2048" in text
    assert "ppo.learning_rate=0.0003" in text and "iterations" not in text  # how long is not what


def test_plan_on_cpu_suggests_the_smoke_preset():
    cfg = C.preset("go1")
    cpu = [SimpleNamespace(device_kind="cpu")]
    lines = console.plan(cfg, cpu, "cpu", chunk=1)
    text = "\n".join(lines)
    assert "4096 envs x 24 steps = 98,304 transitions" in text and "6000 iterations" in text
    assert "1 x cpu (cpu); physics MJX-jax; 1 iteration(s) per jitted call" in text
    assert "make train PRESET=smoke" in text
    auto_run = "\n".join(console.plan(C.apply_overrides(cfg, ["env.physics.impl=auto"]), cpu, "cpu", chunk=1))
    assert "paper protocol\n" in auto_run and "physics MJX-auto" in auto_run  # the backend is no protocol change
    assert "PRESET=smoke" not in "\n".join(console.plan(C.preset("go1", name="smoke"), cpu, "cpu", chunk=2))
    gpu = "\n".join(console.plan(cfg, [SimpleNamespace(device_kind="NVIDIA H100")] * 2, "gpu", chunk=10))
    assert "2 x NVIDIA H100 (gpu)" in gpu and "PRESET=smoke" not in gpu


def test_policies_hint_only_when_the_folder_exists(tmp_path, monkeypatch):
    monkeypatch.setattr(console, "POLICIES_DIR", tmp_path / "policies")
    assert console.policies_hint() == ""
    (tmp_path / "policies" / "go1_swaq").mkdir(parents=True)
    assert "policies/ holds go1_swaq" in console.policies_hint()
    assert "go1_swaq" in console.plan(C.preset("go1"), [SimpleNamespace(device_kind="cpu")], "cpu", 1)[-1]


def test_first_timing_is_measured_from_the_first_iterations():
    cfg = C.preset("go1")
    text = console.first_timing(cfg, seconds_per_iteration=98.304, compile_s=70.0, iterations_left=5999,
                                backend="cpu")
    assert "one iteration takes 98.30 s (1,000 transitions/s)" in text
    assert "5999 iterations left need ~163:48:46" in text and "compiled in 70 s" in text
    assert "H100" in text and "~290k transitions/s in 34 min" in text and "Ctrl-C" in text
    g1 = console.first_timing(C.preset("g1"), 98.304, 70.0, 5999, "cpu")
    assert "g1's paper protocol at ~160k transitions/s in 61 min" in g1  # each robot its own measured rate
    small = console.first_timing(C.preset("go1", name="smoke"), 0.5, 60.0, 2, "cpu")
    assert "would need" not in small  # no extrapolation from a batch of 64
    assert "H100" not in console.first_timing(cfg, 0.46, 40.0, 10, "gpu")


def test_commands_use_make_for_runs_under_runs(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "Makefile").write_text("")
    assert console.resume_command(Path("runs/a")) == "make resume RUN=a"
    assert console.resume_command(Path("runs/a"), 8000) == "make resume RUN=a ITERS=8000"
    assert console.eval_command(Path("runs/a")) == "make eval RUN=a"
    other = tmp_path / "elsewhere" / "b"
    assert console.resume_command(other).endswith(f"-m swaqjax.train --resume --run {other}")
    assert console.eval_command(other).endswith(f"-m swaqjax.eval --run {other}")
    (tmp_path / "Makefile").unlink()
    assert console.resume_command(Path("runs/a")).endswith("-m swaqjax.train --resume --run runs/a")


def test_summary_lists_everything_and_the_eval_command(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    run = Path("runs/x")
    lines = console.summary(run, 4, 4, None, [2, 4], [run / "curves.png"], [run / "events.out.tfevents.1"], 4)
    text = "\n".join(lines)
    assert lines[0] == "finished: 4 iterations"
    for part in ("runs/x/config.json", "runs/x/metrics.jsonl (4 rows)", "iterations 2, 4", "runs/x/curves.png",
                 "tensorboard --logdir runs", "evaluate: "):
        assert part in text, part
    stopped = console.summary(run, 2, 10, "interrupted", [], [], [], 2)
    assert stopped[0] == "interrupted: 2 of 10 iterations done" and not any("evaluate" in s for s in stopped)


def test_several_seeds_in_the_plan_the_timing_and_the_commands(tmp_path, monkeypatch):
    cfg = C.preset("go1")
    gpu = [SimpleNamespace(device_kind="NVIDIA H100")]
    text = "\n".join(console.plan(cfg, gpu, "gpu", chunk=10, seeds=[0, 1, 2]))
    assert "seeds 0, 1, 2: 3 independent runs in one program (vmapped), 294,912 transitions per iteration" in text
    assert "seeds" not in "\n".join(console.plan(cfg, gpu, "gpu", chunk=10))
    # an iteration of 3 seeds in 0.9 s: 3 x 98,304 transitions
    timing = console.first_timing(cfg, 0.9, 30.0, 100, "gpu", runs=3)
    assert "one iteration of the 3 seeds takes 0.90 s (327,680 transitions/s in all)" in timing
    monkeypatch.chdir(tmp_path)
    (tmp_path / "Makefile").write_text("")
    assert console.resume_command(Path("runs/g"), seeds=[0, 1]) == 'make resume RUN=g SEEDS="0 1"'
    other = tmp_path / "b"
    assert console.resume_command(other, 8, [2, 5]).endswith(f"--resume --run {other} --iterations 8 --seeds 2 5")
    dirs = [Path("runs/g_s0"), Path("runs/g_s1")]
    assert console.group_resume_command(dirs, [0, 1]) == 'make resume RUN=g SEEDS="0 1"'
    assert "train_seeds(" in console.group_resume_command([Path("runs/p"), Path("runs/q")], [0, 1])
