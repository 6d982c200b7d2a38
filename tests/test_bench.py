"""`swaqjax.bench` on the CPU at toy sizes: every phase runs and the JSON has its fields.

Speed is never asserted (CPU numbers mean nothing); only that the numbers exist and are > 0.
"""

import json
import math

import jax
import pytest

from swaqjax import bench as B

SIZES = ["--robot", "go1", "--preset", "smoke", "--num-envs", "4", "--steps", "2", "--reps", "2"]
# the train phase: the suite's training program (conftest.py's TRAIN_OVERRIDES: 4 envs x 4 steps, one epoch
# of 2 minibatches, fixed schedule, a 2-iteration chunk), a persistent-cache hit after test_train.py
TRAIN_SET = ["ppo.num_steps=4", "ppo.num_epochs=1", "ppo.num_minibatches=2", "ppo.schedule=fixed"]
ARGS = [*SIZES, "--iterations", "2", "--no-split", "--set", *TRAIN_SET]


def _positive(x):
    return isinstance(x, (int, float)) and math.isfinite(x) and x > 0


def test_all_phases_write_json(tmp_path, monkeypatch, capsys):
    # `all` always adds N = 4096, which the CPU cap brings down to 4 here: one N, one compile per phase
    monkeypatch.setitem(B.CPU_CAPS, "num_envs", 4)
    warp_ok, _ = B.warp_available()
    impls = ["jax"] if warp_ok else ["jax", "warp"]  # without warp: the warp ceiling must report, not crash
    out = tmp_path / "bench.json"
    assert B.main(["all", *ARGS, "--impl", *impls, "--json", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "env/ceil" in printed and "ceiling[jax]" in printed

    rep = json.loads(out.read_text())
    for key in ("command", "robot", "system", "physics", "overrides", "num_envs", "steps", "iterations", "results",
                "table", "summary", "notes"):
        assert key in rep, key
    assert rep["complete"] is True and not (tmp_path / "bench.json.tmp").exists()
    sysinfo = rep["system"]
    for key in ("device_kind", "backend", "jax", "mujoco", "mujoco_mjx"):
        assert sysinfo[key], key
    assert rep["physics"]["impl"] == "jax"
    assert rep["physics"]["solver_iterations"] >= 1 and rep["physics"]["ls_iterations"] >= 1
    assert rep["overrides"] == TRAIN_SET
    assert rep["num_envs"] == [4] and any("capped" in n for n in rep["notes"])

    by = {(r["phase"], r["impl"]): r for r in rep["results"]}
    for phase in (("ceiling", "jax"), ("env", "jax")):
        r = by[phase]
        assert r["num_envs"] == 4 and r["steps"] == 2
        assert _positive(r["steps_per_s"]["median"]) and _positive(r["compile_s"])
        assert r["steps_per_s"]["min"] <= r["steps_per_s"]["median"] <= r["steps_per_s"]["max"]
        assert len(r["seconds"]["all"]) == 2 and r["finite_qpos"]
        assert r["physics"]["solver_iterations"] == rep["physics"]["solver_iterations"]
    if not warp_ok:
        assert "not installed" in by[("ceiling", "warp")]["error"]

    t = by[("train", "jax")]
    assert t["batch"] == 4 * 4 and t["iterations"] == 2 and t["devices"] == 1
    for key in ("compile_s", "iteration_s"):
        assert _positive(t[key]), key
    assert _positive(t["transitions_per_s"]["median"])
    proj = t["projected_6000"]
    assert proj["iterations"] == 6000 and proj["batch"] == 4096 * 24
    assert _positive(proj["at_paper_batch"]["hours"]) and "h" in proj["at_paper_batch"]["text"]
    assert "peak_bytes_in_use" in t  # null on the CPU backend
    assert t["finite_loss"]

    (row,) = rep["summary"]
    assert _positive(row["env_over_ceiling"]) and _positive(row["train_over_env"])


def test_scaling_efficiency_formula():
    # K0 = 1 at 100/s; K = 2 at 180/s is 90 % efficient, K = 4 at 400/s is perfect
    eff = B.scaling_efficiency([1, 2, 4], [100.0, 180.0, 400.0])
    assert [e for e, _ in eff] == pytest.approx([1.0, 0.9, 1.0])
    assert [s for _, s in eff] == pytest.approx([1.0, 1.8, 4.0])
    # the baseline is the smallest K, wherever it is listed
    eff = B.scaling_efficiency([4, 2], [300.0, 200.0])
    assert [e for e, _ in eff] == pytest.approx([0.75, 1.0]) and [s for _, s in eff] == pytest.approx([1.5, 1.0])


def test_cpu_caps_and_defaults():
    args = B.parse_args(["all", "--robot", "go1", "--num-envs", "1024"])
    ns, steps, iters, notes = B.resolve_sizes(args)
    if jax.default_backend() == "cpu":
        assert ns == [B.CPU_CAPS["num_envs"]] and steps == B.CPU_CAPS["steps"]
        assert iters == B.CPU_CAPS["iterations"] and notes
    else:
        assert ns == [1024, 4096] and steps == 100 and iters == 5
    args = B.parse_args(["train", "--robot", "go1", "--num-envs", "1024", "--no-cpu-cap"])
    assert B.resolve_sizes(args)[:3] == ([1024], 100, 5)


def test_several_seeds_against_the_single_run():
    # (bench_train of a group runs in tests/test_train.py, on the group program compiled there)
    single = {"seeds": 1, "transitions_per_s": {"median": 100.0}}
    group = {"seeds": 3, "transitions_per_s": {"median": 240.0}}
    B.seeds_over_single([single, group])
    assert group["over_single"] == pytest.approx(2.4) and "over_single" not in single
    alone = {"seeds": 3, "transitions_per_s": {"median": 240.0}}
    B.seeds_over_single([alone])
    assert "over_single" not in alone
    with pytest.raises(ValueError, match="--seeds must be positive"):
        B.resolve_sizes(B.parse_args(["train", "--seeds", "0"]))


def test_update_variants_are_timed_and_checked_against_the_first(tmp_path, capsys):
    """`bench update`: each variant times the update from the same state and batch; one that keeps
    the math (fused + hoisted LSTMs) ends within rounding of the first, one that changes it (no
    reconstruction loss: the decoder does not move) does not, and cuDNN off a GPU is an error entry, not a crash."""
    out = tmp_path / "update.json"
    variants = ["recurrence=scan", "recurrence=fused,hoist_input=true,scan_unroll=2", "lambda_rec=0"]
    if jax.default_backend() != "gpu":
        variants.append("recurrence=cudnn")
    tiny = ["network.lstm_size=8", "network.trunk_size=8", "network.head_sizes=(8,)", "network.decoder_sizes=(8,)",
            "network.critic_lstm_size=8", "network.critic_sizes=(8,)"]
    args = [*SIZES, "--iterations", "1", "--set", "ppo.num_steps=2", "ppo.num_epochs=1", "ppo.num_minibatches=1", *tiny]
    assert B.main(["update", *args, "--variants", *variants, "--json", str(out)]) == 0
    assert "params differ by" in capsys.readouterr().out
    results = json.loads(out.read_text())["results"]
    assert [r["variant"] for r in results] == variants
    same, fused, no_recon = results[:3]
    assert same["max_param_diff"] == 0.0 and _positive(same["max_param_step"]) and _positive(same["update_s"])
    # a variant is on top of the plain scan, not of the (fused, hoisted, unrolled) defaults
    assert (same["ppo"]["recurrence"], same["ppo"]["hoist_input"], same["ppo"]["scan_unroll"]) == ("scan", False, 1)
    assert fused["ppo"]["recurrence"] == "fused" and fused["ppo"]["hoist_input"] and fused["ppo"]["scan_unroll"] == 2
    assert fused["max_param_diff"] < 0.05 * fused["max_param_step"] and _positive(fused["over_first"])
    assert no_recon["max_param_diff"] > 0.5 * same["max_param_step"]
    if jax.default_backend() != "gpu":
        assert "CUDA GPU" in results[3]["error"]
    with pytest.raises(ValueError, match="NAME=VALUE"):
        B.variant_overrides("fused")


def test_stages_compose_into_mjx_step():
    """`bench stages` times MJX-JAX's step by its parts: all six stages in order are `mjx.step`
    (to float32 rounding); without the solver they are not, so `matches_step` can fail; a Warp
    impl is refused with what to run instead, and the row names every stage."""
    from swaqjax import config as C
    from swaqjax._mjx import mjx
    from swaqjax.bench import stages as S
    from swaqjax.bench.envs import make_env, reset_batch
    from swaqjax.bench.report import format_table

    cfg = C.preset("go1", "swaq", "smoke")
    env = make_env(cfg)
    model = env.em.mjx_model
    step_fn = jax.jit(jax.vmap(lambda d: mjx.step(model, d)))
    data = step_fn(reset_batch(env, 2, seed=0).data)  # the feet on the ground
    step = step_fn(data)
    assert S.stage_names() == ["position", "collision", "constraint", "velocity", "solver", "integrate"]
    assert S._same(jax.jit(S.prefix_program(model, 6))(data), step)
    assert not S._same(jax.jit(S.prefix_program(model, 5))(data), step)  # qacc before the solver: unconstrained
    with pytest.raises(ValueError, match="bench ceiling --impl warp"):
        S._check_supported(make_env(cfg).em.mj_model, "warp")
    entry = {"phase": "stages", "impl": "jax", "num_envs": 2, "steps": 1, "compile_s": 1.0, "step_ms": 2.0,
             "sum_ms": 2.1, "matches_step": False, "constraint_rows": 76, "contact_slots": 16,
             "active_contacts_max": 4, "stages": [{"name": n, "ms": 0.35, "share": 0.175} for n in S.stage_names()]}
    row = format_table([entry]).splitlines()[1]
    assert all(f"{n} 0.350 ms (18%)" in row for n in S.stage_names()) and "DIFFERS FROM mjx.step" in row
