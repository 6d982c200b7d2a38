"""swaqjax.eval end to end on a tiny trained run: report structure, plots, video, determinism, errors.

One tiny run is trained for the whole module (module-scoped fixture; conftest.py's training run,
2 iterations of 4 envs x 4 steps) and evaluated on level 0 with one 0.5 s episode per terrain type. The
compiled rollout is reused by `evaluate` between calls on the same run, so only the first
evaluation compiles.
"""

from __future__ import annotations

import dataclasses
import io
import json
import math
import os
import shutil
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import flax.struct
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from swaqjax import config as C
from swaqjax import eval as E
from swaqjax.eval import report as ER
from swaqjax.eval import rollout as ERoll
from swaqjax.checkpoint import CheckpointError, write_config
from swaqjax.train import train
from conftest import train_config

EVAL = dict(levels=[0], episodes_per_tile=1, max_seconds=0.5)


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory) -> Path:
    cfg = train_config("iterations=2")  # the suite's training program (conftest.py): a cache hit after test_train
    path = tmp_path_factory.mktemp("eval") / "run"
    train(cfg, path, log=lambda *a, **k: None, progress_stream=io.StringIO())
    yield path
    E.clear_cache()


@pytest.fixture(scope="module")
def report(run_dir) -> dict:
    return E.evaluate(run_dir, video=run_dir / "episode.mp4", frames_png=run_dir / "episode_frames.png", **EVAL)


def test_report_structure(report, run_dir):
    on_disk = json.loads((run_dir / "eval.json").read_text())
    assert on_disk["schema"] == E.SCHEMA and on_disk["checkpoint"] == 2
    assert on_disk["robot"] == "go1" and on_disk["method"] == "swaq"
    s = on_disk["settings"]
    assert s["levels"] == [0] and s["episodes_per_tile"] == 1 and s["steps"] == 25
    assert s["command"] == [0.5, 0.0, 0.0] and s["randomization"] is True and s["hold_heading"] is False
    assert s["num_envs"] == len(C.TERRAIN_TYPES)

    assert set(on_disk["results"]) == set(C.TERRAIN_TYPES)
    for t in C.TERRAIN_TYPES:
        tile = on_disk["results"][t]["0"]
        assert tile["episodes"] == 1
        assert 0.0 <= tile["success_rate"] <= 1.0 and 0.0 <= tile["fall_rate"] <= 1.0
        assert tile["success_rate"] + tile["fall_rate"] <= 1.0
        assert math.isfinite(tile["vx_error"]) and tile["vx_error"] >= 0.0
        assert math.isfinite(tile["distance"]) and tile["distance"] >= 0.0
        assert 0.0 < tile["time_s"] <= 0.5 + 1e-6
        assert on_disk["summary"]["per_type"][t]["episodes"] == 1
    assert on_disk["summary"]["overall"]["episodes"] == len(C.TERRAIN_TYPES)

    tr = on_disk["training"]
    assert tr["iterations_trained"] == 2 and tr["rows"] == 2
    assert math.isfinite(tr["peak_mean_level"]) and math.isfinite(tr["vx_error_last100"])
    assert "final_return" in tr and "peak_return" in tr  # None when no episode finished in 2 x 4 steps

    c = on_disk["complexity"]
    assert c["params_train"] > c["params_deploy"] > 0 and c["macs_deploy"] > 0 and c["params_critic"] > 0
    d = on_disk["deployed_policy"]  # the deployed path ran on params without any decoder leaf
    assert d["method"] == "policy" and d["deterministic"] is True
    assert d["decoder_leaves_in_evaluated_params"] == 0 and d["decoder_params_removed"] > 0
    assert d["params"] == c["params_deploy"] and d["matches_complexity"] is True

    text = E.format_report(report)
    assert all(t in text for t in C.TERRAIN_TYPES) and "deploy params" in text


def test_plots_written(report, run_dir):
    for name in ("curves.png", "losses.png", "rewards.png", "eval_success.png"):
        assert (run_dir / name).stat().st_size > 0, name
    assert str(run_dir / "eval_success.png") in report["plots"]


def test_video_rendered_or_clear_error(report):
    video = report["video"]
    assert video["tile"] == "stairs_up:0" and video["frames"] >= 1
    rows, cols = video["terrain_samples"]  # drawn: the ground around the episode, not the whole grid
    assert 2 <= rows * cols < 401 * 201  # the smoke preset's grid: 20 m x 40 m at 0.05 m
    if "error" in video:  # no OpenGL here (e.g. MUJOCO_GL unset on a headless box): a message, not a crash
        assert "MUJOCO_GL" in video["error"]
    else:
        path = Path(video["path"])
        assert path.exists()
        if video["writer"] == "png":
            assert len(list(path.glob("frame_*.png"))) == video["frames"]
        assert Path(video["sheet"]).is_file()  # the same episode as one contact sheet


def test_deterministic(report, run_dir):
    again = E.evaluate(run_dir, write=False, **EVAL)
    assert again["results"] == report["results"]
    assert again["summary"] == report["summary"]
    other = E.evaluate(run_dir, write=False, seed=1, **EVAL)  # the check above is not vacuous
    assert other["results"] != report["results"]


def test_missing_run_dir(tmp_path):
    with pytest.raises(FileNotFoundError, match="does not exist"):
        E.evaluate(tmp_path / "nope", **EVAL)


def test_run_without_checkpoints(tmp_path, run_dir):
    empty = tmp_path / "fresh"
    write_config(empty, json.loads((run_dir / "config.json").read_text()))
    with pytest.raises(CheckpointError, match="no checkpoint in"):
        E.evaluate(empty, **EVAL)
    with pytest.raises(CheckpointError, match="no run config"):
        E.evaluate(tmp_path, **EVAL)


def test_missing_iteration_and_bad_levels(run_dir):
    with pytest.raises(CheckpointError, match="available: 2"):
        E.evaluate(run_dir, checkpoint=7, **EVAL)
    with pytest.raises(ValueError, match="levels 0..3"):
        E.evaluate(run_dir, levels=[9], episodes_per_tile=1, max_seconds=0.5)
    with pytest.raises(ValueError, match="stair_up: unknown terrain type"):  # before anything is built
        E.evaluate(run_dir, types="stairs_down,stair_up", **EVAL)


def test_corrupt_checkpoint(tmp_path, run_dir):
    copy = tmp_path / "run"
    shutil.copytree(run_dir, copy)
    (copy / "checkpoints" / "2" / "state" / "manifest.ocdbt").write_bytes(b"not an ocdbt manifest" * 4)
    with pytest.raises(CheckpointError, match="cannot be read"):
        E.evaluate(copy, **EVAL)


def test_env_overrides(run_dir, capsys):
    cfg = E.load_run(run_dir)
    changed = E.with_eval_overrides(cfg, ["env.physics.solver_iterations=2", "env.randomization.enabled=false"])
    assert changed.env.physics.solver_iterations == 2 and changed.env.randomization.enabled is False
    assert (changed.network, changed.ppo, changed.method) == (cfg.network, cfg.ppo, cfg.method)
    assert E.with_eval_overrides(cfg, []) is cfg
    with pytest.raises(ValueError, match="env.physics.solver_iterations"):  # validated: >= 1
        E.with_eval_overrides(cfg, ["env.physics.solver_iterations=0"])
    with pytest.raises(ValueError, match="fixed by the checkpoint"):  # before anything is built
        E.evaluate(run_dir, overrides=["ppo.learning_rate=1e-4"], **EVAL)
    assert E.main(["--run", str(run_dir), "--set", "network.lstm_size=8"]) == 2
    assert "fixed by the checkpoint" in capsys.readouterr().err


def test_cli_errors_exit_2(tmp_path, capsys):
    assert E.main(["--run", str(tmp_path / "nope")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: run directory") and "Traceback" not in err
    assert E.main(["--run", str(tmp_path)]) == 2
    assert "no run config" in capsys.readouterr().err


# ------------------------------------------------------------------ first-episode bookkeeping
# A fake env on a line (no physics): env (level, col) walks `0.15 * (col + 1)` m per step and
# terminates at step `5 * level` (level 0: never); its tracking/vx_error metric is the step
# number, NaN on the terminal step. After the auto-reset it walks 5 m per step, so anything
# counted after the first episode would show.


@flax.struct.dataclass
class _Info:
    origin: jax.Array
    step: jax.Array
    speed: jax.Array
    fall_at: jax.Array


@flax.struct.dataclass
class _Data:
    qpos: jax.Array


@flax.struct.dataclass
class _State:
    data: _Data
    obs: dict
    info: _Info
    terminated: jax.Array
    truncated: jax.Array
    metrics: dict


class _LineEnv:
    dt = 0.02
    grid = SimpleNamespace(tile_size=2.0)  # success beyond 1 m

    def reset_on(self, key, level, col):
        origin = jnp.array([10.0 * col, 0.0, 0.0])
        info = _Info(origin, jnp.int32(0), 0.15 * (col + 1.0), jnp.where(level > 0, 5 * level, 10**6))
        return _State(_Data(origin), {"policy": jnp.zeros(2)}, info, jnp.bool_(False), jnp.bool_(False),
                      {"tracking/vx_error": jnp.float32(0.0), "physics/contacts": jnp.float32(0.0),
                       "physics/contacts_capped": jnp.float32(0.0)})

    def step(self, s, action):
        step = s.info.step + 1
        qpos = s.data.qpos + jnp.array([1.0, 0.0, 0.0]) * s.info.speed
        term = step >= s.info.fall_at
        vx = jnp.where(term, jnp.nan, step.astype(jnp.float32))
        info = s.info.replace(step=jnp.where(term, 0, step), speed=jnp.where(term, 5.0, s.info.speed),
                              fall_at=jnp.where(term, 10**6, s.info.fall_at))
        # contacts: the step count (0 on the step that resets); every slot of a cap filled at step 7
        return _State(_Data(jnp.where(term, s.info.origin, qpos)), s.obs, info, term, jnp.bool_(False),
                      {"tracking/vx_error": vx, "physics/contacts": info.step.astype(jnp.float32),
                       "physics/contacts_capped": (step == 7).astype(jnp.float32)})


class _Actor:
    def apply(self, params, carry, obs, first, method=None):
        assert method == "policy"
        return carry, SimpleNamespace(mean=jnp.zeros(obs.shape[:2] + (1,)))

    def initialize_carry(self, n):
        return ()


def test_first_episode_bookkeeping():
    run = jax.jit(ERoll._make_rollout(_LineEnv(), _Actor(), SimpleNamespace(actor_inputs=("policy",)), 20))
    levels = jnp.array([0, 1, 2, 1], jnp.int32)
    cols = jnp.array([0, 0, 0, 5], jnp.int32)
    stats, frames, alive, overflow = run({}, jax.random.split(jax.random.key(0), 4), levels, cols, jnp.int32(1))
    np.testing.assert_array_equal(overflow, 0)  # no MJX-Warp data: nothing overflows
    st = {k: np.asarray(v) for k, v in stats._asdict().items()}
    # never falls, crosses at step 7 | falls at 5 before crossing | crosses at 7, falls at 10 | crosses at 2, falls at 5
    np.testing.assert_array_equal(st["success"], [True, False, True, True])
    np.testing.assert_array_equal(st["fell"], [False, True, False, False])
    np.testing.assert_array_equal(st["steps"], [20, 5, 10, 5])
    np.testing.assert_array_equal(st["vx_steps"], [20, 4, 9, 4])  # the NaN terminal step left out
    np.testing.assert_allclose(st["vx_error"] / st["vx_steps"], [10.5, 2.5, 5.0, 2.5])
    np.testing.assert_allclose(st["distance"], [3.0, 0.6, 1.35, 3.6], rtol=1e-5)  # last step before the end
    np.testing.assert_array_equal(st["alive"], [True, False, False, False])
    # the first episode's most contacts and capped steps only (a later episode counts up to 15)
    np.testing.assert_array_equal(st["contacts"], [20, 4, 9, 4])
    np.testing.assert_array_equal(st["capped"], [True, False, True, False])
    assert frames.shape == (21, 3) and alive.shape == (21,)
    np.testing.assert_array_equal(np.asarray(alive), [True] * 5 + [False] * 16)  # env 1 ends at step 5
    tile = ER._tile_stats(st, np.array([1, 2]), _LineEnv.dt)
    assert tile["success_rate"] == 0.5 and tile["fall_rate"] == 0.5 and tile["vx_error"] == pytest.approx(3.75)
    assert tile["contacts_max"] == 9 and tile["capped_rate"] == 0.5


def test_segmented_rollout_equals_one_scan_and_reports_progress():
    env, actor, method = _LineEnv(), _Actor(), SimpleNamespace(actor_inputs=("policy",))
    levels = jnp.array([0, 1, 2, 1], jnp.int32)
    cols = jnp.array([0, 0, 0, 5], jnp.int32)
    keys = jax.random.split(jax.random.key(0), 4)
    whole = jax.jit(ERoll._make_rollout(env, actor, method, 20))({}, keys, levels, cols, jnp.int32(1))
    lines = []
    tiles = np.array([0, 1, 2, 1])  # envs 1 and 3 share a tile; both end at step 5
    parts = ERoll._Segmented(env, actor, method, 20, segment=5)({}, keys, levels, cols, jnp.int32(1), tiles,
                                                             lines.append)
    for a, b in zip(jax.tree.leaves(whole), jax.tree.leaves(parts)):
        np.testing.assert_array_equal(np.asarray(a), np.asarray(b))
    progress = [s for s in lines if s.startswith("eval: ")]
    assert progress[0].startswith("eval: 0.1/0.4 s simulated (5/20 steps)") and "ETA " in progress[0]
    assert "tiles done 1/3" in progress[0] and "episodes ended 2/4" in progress[0]
    assert "(20/20 steps)" in progress[-1] and "tiles done 2/3" in progress[-1]  # level 0 walks on
    assert "episodes ended 3/4" in progress[-1]
    assert [E.segment_length(n) for n in (1000, 25, 97, 60)] == [50, 25, 97, 30]


class _NoisyActor(_Actor):
    """Mean action 0 and std 2 on its one joint."""

    def apply(self, params, carry, obs, first, method=None):
        assert method == "policy"
        return carry, SimpleNamespace(mean=jnp.zeros(obs.shape[:2] + (1,)), log_std=jnp.log(jnp.full((1,), 2.0)))


class _ActionEnv(_LineEnv):
    """Moves by |action| m per step and never falls: the distance walked measures the action noise."""

    def step(self, s, action):
        qpos = s.data.qpos + jnp.array([1.0, 0.0, 0.0]) * jnp.abs(action[0])
        return _State(_Data(qpos), s.obs, s.info, jnp.bool_(False), jnp.bool_(False),
                      {"tracking/vx_error": 0.0, "physics/contacts": 0.0, "physics/contacts_capped": 0.0})


def test_stochastic_eval_draws_the_training_noise_and_bounds_its_std():
    """eval --stochastic: the deployed mean (0 here) walks nowhere; actions drawn with the policy's
    own std 2 walk ~1.6 m per step; with --max-action-std 0.5 exactly a quarter of that (the same
    normal draws, scaled), and the same seed gives the same draws."""
    env, actor, method = _ActionEnv(), _NoisyActor(), SimpleNamespace(actor_inputs=("policy",))
    levels, cols = jnp.zeros(4, jnp.int32), jnp.arange(4, dtype=jnp.int32)
    keys = jax.random.split(jax.random.key(0), 4)

    def distance(sample):
        stats = jax.jit(ERoll._make_rollout(env, actor, method, 20, sample))({}, keys, levels, cols, jnp.int32(0))[0]
        return np.asarray(stats.distance)

    free, bounded = distance(E.action_sample(True, 0.0)), distance(E.action_sample(True, 0.5))
    np.testing.assert_array_equal(distance(None), 0.0)
    assert np.all((free > 20 * 1.0) & (free < 20 * 2.3)), free  # E|2 N(0, 1)| = 1.6 per step
    assert len(np.unique(free)) == 4  # each env its own draws
    np.testing.assert_allclose(bounded, free / 4, rtol=1e-5)
    np.testing.assert_array_equal(distance(math.inf), free)
    assert E.action_sample(False, 0.0) is None
    with pytest.raises(ValueError, match="bounds the noise of --stochastic"):
        E.action_sample(False, 1.0)
    with pytest.raises(ValueError, match=">= 0"):
        E.action_sample(True, -1.0)


def test_the_text_report_says_how_its_actions_were_chosen(report):
    """Its first lines and its last line name the deployed mean, or the draws and their bound: an
    eval --stochastic must not read as an eval of the deployed policy."""
    def sampled(bound):
        return {**report, "settings": {**report["settings"], "actions": "sampled", "max_action_std": bound}}

    assert ER.settings_sample(report["settings"]) is None
    mean = ER.format_report(report).splitlines()
    assert "mean actions" in mean[-1] and not any("sampled" in line for line in mean)
    for bound, words in ((None, "the policy's own std"), (0.5, "std bounded by 0.5")):
        lines = ER.format_report(sampled(bound)).splitlines()
        assert ER.settings_sample(sampled(bound)["settings"]) == (math.inf if bound is None else bound)
        assert lines[2] == f"actions sampled as in training ({words}), not the deployed mean"
        assert f"actions sampled as in training ({words})" in lines[-1] and "mean actions" not in lines[-1]


def test_policy_folder_evaluates_like_its_run(run_dir, report, tmp_path, capsys):
    """eval --policy: the exported folder (config.json + params.npz, no checkpoint) gives the
    run's own evaluation, number for number."""
    from swaqjax.export import export_run

    folder = tmp_path / "go1_swaq"
    export_run(run_dir, folder, parity_steps=20)
    shipped = E.evaluate(policy=folder, write=False, **EVAL)
    assert shipped["results"] == report["results"] and shipped["summary"] == report["summary"]
    assert shipped["checkpoint"] == 2 and shipped["policy"] == str(folder) and shipped["run_dir"] == str(run_dir)
    assert shipped["deployed_policy"] == report["deployed_policy"]
    assert shipped["training"]["iterations_trained"] == 2
    assert E.main(["--policy", str(folder), "--checkpoint", "2"]) == 2
    assert "--checkpoint goes with --run" in capsys.readouterr().err
    assert E.main(["--policy", str(tmp_path / "nope")]) == 2
    assert "does not exist" in capsys.readouterr().err


def test_the_cli_chooses_the_gl_backend_before_mujoco_is_imported():
    """`import swaqjax.eval` imports nothing that imports mujoco (its names load on first use), so
    `python -m swaqjax.eval` (its __main__.py) picks MUJOCO_GL before mujoco reads it."""
    code = "\n".join([
        "import runpy, sys",
        "import swaqjax.eval as E",
        "assert 'mujoco' not in sys.modules, 'importing swaqjax.eval imported mujoco'",
        "from swaqjax import render",
        "seen = []",
        "render.choose_gl_backend = lambda gpu=False: seen.append('mujoco' in sys.modules)",
        "sys.argv = ['swaqjax.eval', '--run', 'no/such/run']",
        "try:",
        "    runpy.run_module('swaqjax.eval', run_name='__main__', alter_sys=True)",
        "except SystemExit as e:",
        "    print('exit', e.code, 'gl chosen with mujoco imported:', seen)",
        "print('names', all(hasattr(E, n) for n in E.__all__), 'mujoco' in sys.modules)",
    ])
    env = {k: v for k, v in os.environ.items() if k != "MUJOCO_GL"}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300,
                         env={**env, "JAX_PLATFORMS": "cpu"})
    assert out.returncode == 0, out.stderr
    assert "exit 2 gl chosen with mujoco imported: [False]" in out.stdout, out.stdout + out.stderr
    assert "does not exist" in out.stderr
    assert "names True True" in out.stdout


# ------------------------------------------------------------------ --types and the success interval
def test_types_are_parsed_checked_against_the_grid_and_laid_out():
    from swaqjax.eval import tiles as ET

    assert ET.parse_types(None) is None
    assert ET.parse_types("stairs_down, stairs_up") == ["stairs_up", "stairs_down"]  # the grid's order
    with pytest.raises(ValueError, match="stair_up: unknown terrain type"):
        ET.parse_types("stair_up")
    with pytest.raises(ValueError, match="no terrain types"):
        ET.parse_types(" , ")
    cols = {t: i for i, t in enumerate(C.TERRAIN_TYPES)}
    cols["rough"] = None
    assert ET.resolve_types(None, cols) == [t for t in C.TERRAIN_TYPES if t != "rough"]
    with pytest.raises(ValueError, match="no column of that type"):
        ET.resolve_types(["rough"], cols)
    layout = ET.env_layout(cols, [3, 6], 4, None, ["stairs_up"])
    assert layout.present == ["stairs_up"] and layout.n_stat == len(layout.rows) == 2 * 4
    assert {r[0] for r in layout.rows} == {C.TERRAIN_TYPES.index("stairs_up")}
    # a video tile of a type left out is one extra env, not counted
    with_video = ET.env_layout(cols, [6], 2, ("slope_up", 6), ["stairs_up"])
    assert with_video.n_stat == 2 and len(with_video.rows) == 3 and with_video.video_index == 2



def test_the_eval_command_is_a_fixed_forward_walk_or_holds_the_spawn_heading():
    """`eval_env_config`: v_x fixed, v_y and the yaw rate 0, no heading steering; with
    `hold_heading` the yaw rate steers to the spawn heading (held, never redrawn) within the
    training's yaw-rate range, at its stiffness. Either way the config validates."""
    from swaqjax.eval.tiles import eval_env_config

    env = C.preset("g1").env
    plain = eval_env_config(env, 0.5, 20.0).commands
    assert (plain.lin_vel_x, plain.lin_vel_y, plain.ang_vel_yaw) == ((0.5, 0.5), (0.0, 0.0), (0.0, 0.0))
    assert not plain.heading and not plain.heading_hold and plain.zero_below == 0.0
    held = eval_env_config(env, 0.5, 20.0, hold_heading=True).commands
    assert held.heading and held.heading_hold and held.ang_vel_yaw == env.commands.ang_vel_yaw != (0.0, 0.0)
    assert held.heading_stiffness == env.commands.heading_stiffness and held.lin_vel_x == (0.5, 0.5)
    for commands in (plain, held):
        C.validate(dataclasses.replace(C.preset("g1"), env=dataclasses.replace(env, commands=commands)))

def test_wilson_interval_against_hand_computed_values():
    # 5 of 10: centre 0.5, half-width 1.96 * sqrt(0.025 + 0.0096) / 1.384 = 0.2634
    lo, hi = ER.wilson_interval(5, 10)
    assert lo == pytest.approx(0.2366, abs=1e-4) and hi == pytest.approx(0.7634, abs=1e-4)
    lo, hi = ER.wilson_interval(0, 10)  # never zero-width at the ends, unlike the normal interval
    assert lo == 0.0 and hi == pytest.approx(0.2775, abs=1e-4)
    lo, hi = ER.wilson_interval(48, 50)
    assert lo == pytest.approx(0.8654, abs=1e-4) and hi == pytest.approx(0.9890, abs=1e-4)
    assert ER.wilson_interval(0, 0) == [0.0, 1.0]


def test_tile_results_of_evaluated_types_only(report):
    from swaqjax.eval import tiles as ET

    cols = {t: i for i, t in enumerate(C.TERRAIN_TYPES)}
    layout = ET.env_layout(cols, [6], 3, None, ["stairs_down"])
    n = len(layout.rows)
    stats = {"success": np.array([True, False, True]), "fell": np.array([False, True, False]),
             "vx_steps": np.full(n, 10), "vx_error": np.full(n, 2.0), "distance": np.full(n, 3.0),
             "steps": np.full(n, 50)}
    stats.update(contacts=np.array([12, 17, 9]), capped=np.zeros(n, bool))
    results, summary = ER.tile_results(stats, layout, cols, [6], 0.02)
    assert [t for t, r in results.items() if r is not None] == ["stairs_down"]
    assert summary["overall"]["contacts_max"] == 17  # the most over the tiles' episodes, not a mean
    tile = results["stairs_down"]["6"]
    assert tile["success_rate"] == pytest.approx(2 / 3) and tile["success_ci95"] == ER.wilson_interval(2, 3)
    assert summary["overall"]["episodes"] == 3 and summary["per_type"]["stairs_up"] is None
    # the text report says which types were left out and shows each tile's interval
    text = E.format_report({**report, "results": results, "summary": summary,
                            "settings": {**report["settings"], "types": ["stairs_down"],
                                         "grid_types": list(C.TERRAIN_TYPES)}})
    assert "not evaluated: --types left it out" in text and "95% CI" in text
    lo, hi = tile["success_ci95"]
    assert f"{lo:.2f}-{hi:.2f}" in text


def test_contacts_line_says_what_a_cap_must_hold_and_when_it_was_filled():
    def report(cap, capped_rate, impl="jax"):
        return {"summary": {"overall": {"contacts_max": 17, "capped_rate": capped_rate}},
                "settings": {"physics": {"impl": impl, "max_contacts": cap, "contact_slots": 32 if not cap else cap}}}

    assert ER.contacts_lines(report(0, 0.0)) == ["contacts: at most 17 active at once in an episode (of 32 slots)"]
    (line,) = ER.contacts_lines(report(24, 0.0))
    assert "max_contacts = 24 filled in 0.0%" in line and "raise it" not in line
    (line,) = ER.contacts_lines(report(16, 0.25))
    assert "filled in 25.0%" in line and "raise it" in line
    assert ER.contacts_lines(report(0, 0.0, impl="warp")) == []  # Warp reports its own overflows
    assert ER.contacts_lines({"summary": {"overall": {"success_rate": 1.0}}, "settings": {}}) == []  # an old eval.json
    nearest = report(8, 0.0)
    nearest["settings"]["physics"]["hfield_sphere"] = "nearest"
    (line,) = ER.contacts_lines(nearest)  # one slot a foot sphere: no cap to fill or raise
    assert "hfield_sphere = nearest: one a foot sphere, 8 slots" in line and "filled" not in line
