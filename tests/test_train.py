"""The trainer end to end: train/resume/NaN/bad input, several seeds in one program, and env sharding
over two (fake) CPU devices. (Rollout replay, reset alignment and gradient isolation through the real
loss, which train nothing: tests/test_train_rollout.py.)

Cost control (the file has to run in a few minutes on 2 CPU cores). One training iteration takes
~50 s to compile on CPU and every `train()` call builds a new Trainer, so:

* all runs share ONE config (`_CFG`: conftest.py's `train_config`, the smoke preset shrunk further).
  Configs that differ only in `iterations` or `ppo.learning_rate` trace to the same XLA program (with `ppo.schedule=fixed` the
  learning rate is state, not a constant: that is why the base config uses the fixed schedule), and
  a module-wide persistent compilation cache (a fresh temporary directory) turns every later
  `train()` into a cache hit: only run A pays the compile.
* the two-device run is a subprocess (the device count is a process-wide flag) started when the
  module starts, so it compiles on the second core while this process works; it is compared
  with run A afterwards. It also trains a group of two seeds on the two devices.
* several seeds in one program (`train_seeds`): one group of seeds 0 and 1 (`run_group`, one
  vmapped program to compile) is compared with run A (seed 0) and with `run_s1` (seed 1, run
  A's program); its resume and refusal tests work on copies of its run dirs.
"""

from __future__ import annotations

import dataclasses
import io
import json
import math
import os
import re
import shutil
import signal
import struct
import subprocess
import sys
import textwrap
from pathlib import Path
from types import SimpleNamespace

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from swaqjax import config as C
from swaqjax import loop as L
from swaqjax import seeds as S
from swaqjax import train as T
from swaqjax.algo import update as U
from swaqjax.checkpoint import Checkpointer, CheckpointError
from swaqjax.metrics import read_metrics
from swaqjax.robots import get_robot
from conftest import TRAIN_OVERRIDES, np_leaves, quiet, train_config

OVERRIDES = TRAIN_OVERRIDES  # the suite's training run (conftest.py)
_CFG = train_config()
_RESOLVED = C.apply_overrides(_CFG, ["env.physics.impl=jax"])  # the default impl, as config.json records it
LOSSES = ("loss/policy", "loss/value", "loss/entropy", "loss/recon", "loss/total")
REQUIRED = (
    [f"reward/{t}" for t in C.REWARD_TERMS]
    + ["terrain/mean_level", "terrain/max_level", "tracking/vx_error", *LOSSES, "ppo/kl", "ppo/learning_rate",
       "recon/velocity", "recon/observation", "recon/height_scan", "time/transitions_per_s",
       "ppo/zero_reward_frac", "policy/action_std"]
)

# The two-device runs, in their own process. It trains 2 iterations with `train()` (which shards the
# envs over all local devices), then a group of seeds 0 and 1 with `train_seeds()` (envs on axis 1),
# and reports the shardings of the states they return.
_SHARDED_CODE = textwrap.dedent(
    """
    import json, math, sys
    import jax
    from swaqjax import config as C
    from swaqjax import seeds as S
    from swaqjax import train as T
    run_dir, overrides = sys.argv[1], json.loads(sys.argv[2])
    cfg = C.apply_overrides(C.preset("go1", name="smoke"), overrides + ["iterations=2"])
    assert len(jax.devices()) == 2, jax.devices()
    tr = T.build_trainer(cfg)

    def report(ts, env_axis):
        env = [x for x in jax.tree.leaves((ts.env_state, ts.actor_carry, ts.critic_carry, ts.is_first))
               if math.prod(x.shape)]
        want = jax.tree_util.tree_flatten_with_path(T.shardings(tr, ts))[0]
        return {
            "mesh": list(ts.env_state.data.qpos.sharding.mesh.devices.shape),
            "env_specs": sorted({tuple(x.sharding.spec) for x in env}),
            "env_devices": sorted({len(x.sharding.device_set) for x in env}),
            "env_shard_rows": sorted({s.data.shape[env_axis] for x in env for s in x.addressable_shards}),
            "param_specs": sorted({tuple(x.sharding.spec) for x in jax.tree.leaves(ts.params)}),
            "param_devices": sorted({len(x.sharding.device_set) for x in jax.tree.leaves(ts.params)}),
            # a chunk's output must come back with the shardings it went in with, or the next chunk recompiles
            "not_as_placed": [jax.tree_util.keystr(p) for (p, s), x in zip(want, jax.tree.leaves(ts))
                              if x.sharding != s],
        }

    quiet = dict(log=lambda *a: None, progress_stream=sys.stderr)
    single = report(T.train(cfg, run_dir, **quiet), 0)
    group = report(T.train_seeds(cfg, [0, 1], S.run_dirs(run_dir + "_group", [0, 1]), **quiet), 1)
    print("REPORT " + json.dumps({"single": single, "group": group}))
    """
)


def _assert_bitwise(a, b) -> None:
    assert jax.tree.structure(a) == jax.tree.structure(b)
    for i, (x, y) in enumerate(zip(np_leaves(a), np_leaves(b))):
        assert x.dtype == y.dtype and x.shape == y.shape, i
        np.testing.assert_array_equal(x, y, err_msg=f"leaf {i}")


def _restore(run_dir: Path, target, iteration: int | None = None):
    with Checkpointer(run_dir, keep=_CFG.keep_checkpoints) as ck:
        return ck.restore(target, iteration=iteration)


def _untimed(row: dict) -> dict:
    return {k: v for k, v in row.items() if not k.startswith("time/")}


# ----------------------------------------------------------------------------------- fixtures




@pytest.fixture(scope="module", autouse=True)
def sharded_proc(request, tmp_path_factory):
    """Start the two-device training subprocess at module start (only if its test is selected)."""
    if not any(item.name == "test_sharded_envs_match_unsharded_update" for item in request.session.items):
        yield None
        return
    run_dir = tmp_path_factory.mktemp("sharded") / "run"
    # the suite's own XLA flags (conftest.py) too: the single-device reference is compiled with them
    flags = (os.environ.get("XLA_FLAGS", "") + " --xla_force_host_platform_device_count=2").strip()
    env = dict(os.environ, JAX_PLATFORMS="cpu", XLA_FLAGS=flags)
    log = open(run_dir.parent / "stderr.txt", "w+")
    proc = subprocess.Popen([sys.executable, "-c", _SHARDED_CODE, str(run_dir), json.dumps(OVERRIDES)],
                            env=env, stdout=subprocess.PIPE, stderr=log, text=True)
    yield SimpleNamespace(proc=proc, run_dir=run_dir, log=log)
    if proc.poll() is None:
        proc.kill()
        proc.wait()
    log.close()


@pytest.fixture(scope="module")
def run_a(tmp_path_factory):
    """The reference run: 4 uninterrupted iterations (its log and progress lines kept)."""
    run_dir = tmp_path_factory.mktemp("a") / "run"
    logs, progress = [], io.StringIO()
    ts = T.train(_CFG, run_dir, log=logs.append, progress_stream=progress)
    return SimpleNamespace(dir=run_dir, ts=ts, rows=read_metrics(run_dir / "metrics.jsonl"), logs=logs,
                           progress=progress.getvalue().splitlines())


@pytest.fixture(scope="module")
def run_b(tmp_path_factory):
    """The same run interrupted after 2 iterations (its own config says 2) and resumed to 4."""
    run_dir = tmp_path_factory.mktemp("b") / "run"
    T.train(dataclasses.replace(_CFG, iterations=2), run_dir, **quiet())
    rows_at_2 = read_metrics(run_dir / "metrics.jsonl")
    ts = T.train(_CFG, run_dir, resume=True, **quiet())
    return SimpleNamespace(dir=run_dir, ts=ts, rows_at_2=rows_at_2, rows=read_metrics(run_dir / "metrics.jsonl"))


@pytest.fixture(scope="module")
def run_group(tmp_path_factory):
    """Run A's config for seeds 0 and 1 in one program (`train_seeds`), 4 iterations."""
    base = tmp_path_factory.mktemp("group") / "grp"
    logs, progress = [], io.StringIO()
    dirs = S.run_dirs(base, [0, 1])
    ts = T.train_seeds(_CFG, [0, 1], dirs, log=logs.append, progress_stream=progress)
    return SimpleNamespace(base=base, dirs=dirs, ts=ts, rows=[read_metrics(d / "metrics.jsonl") for d in dirs],
                           logs=logs, progress=progress.getvalue().splitlines())


@pytest.fixture(scope="module")
def run_s1(tmp_path_factory):
    """Run A's config with seed 1, on its own (run A's program)."""
    run_dir = tmp_path_factory.mktemp("s1") / "run"
    ts = T.train(dataclasses.replace(_CFG, seed=1), run_dir, **quiet())
    return SimpleNamespace(dir=run_dir, ts=ts, rows=read_metrics(run_dir / "metrics.jsonl"))


@pytest.fixture(scope="module")
def trainer():
    return T.build_trainer(_CFG)


# ----------------------------------------------------------------------------------- 1-2 train / resume


def test_end_to_end_run_writes_config_metrics_checkpoints(run_a):
    cfg = _RESOLVED  # config.json records the impl used
    assert _CFG.env.physics.impl == "jax"  # the default
    assert json.loads((run_a.dir / "config.json").read_text()) == json.loads(json.dumps(C.to_dict(cfg)))
    assert C.from_dict(C.TrainConfig, json.loads((run_a.dir / "config.json").read_text())) == cfg

    rows = run_a.rows
    assert [r["iteration"] for r in rows] == [0, 1, 2, 3]
    for r in rows:
        missing = [k for k in REQUIRED if k not in r]
        assert not missing, (r["iteration"], missing)
        not_finite = [k for k in REQUIRED if not (isinstance(r[k], (int, float)) and math.isfinite(r[k]))]
        assert not not_finite, (r["iteration"], not_finite)  # JSON null = NaN/inf on device
        assert r["ppo/learning_rate"] == pytest.approx(cfg.ppo.learning_rate)  # fixed schedule
        assert r["time/transitions_per_s"] > 0
        assert 0 <= r["terrain/mean_level"] <= r["terrain/max_level"] < cfg.env.terrain.num_levels
        by_type = [v for k, v in r.items() if k.startswith("terrain/level_")]
        assert by_type and min(by_type) - 1e-6 <= r["terrain/mean_level"] <= max(by_type) + 1e-6
        assert r["loss/recon"] > 0 and r["loss/entropy"] > 0
        assert 0 <= r["ppo/zero_reward_frac"] <= 1 and r["policy/action_std"] > 0
        per_joint = {k: v for k, v in r.items() if k.startswith("policy/action_std/")}
        assert set(per_joint) == {"policy/action_std/" + j for j in get_robot(cfg.robot).joint_names}  # one per joint
        assert np.mean(list(per_joint.values())) == pytest.approx(r["policy/action_std"], rel=1e-5)
        assert r["policy/mean_beyond_clip"] == 0.0  # a fresh policy's means are near 0, the clip at 10
    assert len({r["loss/total"] for r in rows}) > 1  # the numbers move between iterations

    with Checkpointer(run_a.dir, keep=cfg.keep_checkpoints) as ck:
        assert ck.all_iterations() == [2, 4]
    assert sorted(p.name for p in (run_a.dir / "checkpoints").iterdir() if p.is_dir()) == ["2", "4"]
    assert int(run_a.ts.iteration) == 4
    # the last checkpoint is the returned state
    _assert_bitwise(_restore(run_a.dir, T.checkpoint_view(run_a.ts)), T.checkpoint_view(run_a.ts))


def _tensorboard_scalars(run_dir: Path) -> list[tuple[str, int, float, str]]:
    """(tag, step, value, file) of every scalar in the run's event files, read record by record
    (TFRecord framing: u64 length, u32 crc, data, u32 crc) with TensorBoard's Event proto."""
    from tensorboardX.proto import event_pb2

    out = []
    for path in sorted(run_dir.glob("events.out.tfevents.*")):
        data = path.read_bytes()
        pos = 0
        while pos < len(data):
            (n,) = struct.unpack("<Q", data[pos:pos + 8])
            event = event_pb2.Event.FromString(data[pos + 12:pos + 12 + n])
            pos += 12 + n + 4
            for v in event.summary.value:
                out.append((v.tag, int(event.step), float(v.simple_value), path.name))
            if event.HasField("session_log") and event.session_log.status == event.session_log.START:
                out.append(("<session start>", int(event.step), math.nan, path.name))
    return out


def test_run_writes_tensorboard_events_of_the_metrics(run_a, run_b):
    scalars = _tensorboard_scalars(run_a.dir)
    assert scalars, "no scalar in the TensorBoard event files"
    got = {(tag, step): value for tag, step, value, _ in scalars}
    for row in run_a.rows:
        for key in ("loss/total", "terrain/mean_level", "reward/tracking_lin_vel", "policy/action_std"):
            assert got[(key, row["iteration"])] == pytest.approx(row[key], rel=1e-6), (key, row["iteration"])
    assert {step for _, step, _, _ in scalars} == {0, 1, 2, 3}
    # the resumed run: a second file, starting with a purge of the iterations >= its checkpoint
    files = sorted({f for *_, f in _tensorboard_scalars(run_b.dir)})
    assert len(files) == 2
    second = [(tag, step) for tag, step, _, f in _tensorboard_scalars(run_b.dir) if f == files[1]]
    assert second[0] == ("<session start>", 2) and {step for _, step in second[1:]} == {2, 3}


def test_plan_and_eta_from_the_first_chunk(run_a):
    log = "\n".join(run_a.logs)
    assert "plan: go1 / swaq, smoke preset with" in log and "4 envs x 4 steps = 16 transitions" in log
    assert "2 iteration(s) per jitted call" in log
    timing = [line for line in run_a.logs if line.startswith("timing:")]
    assert len(timing) == 1 and "the 2 iterations left need ~" in timing[0]
    # the first progress line already has an ETA measured from that chunk (compilation excluded)
    assert run_a.progress[0].startswith("it 2/4") and "ETA -:--:--" not in run_a.progress[0]
    assert run_a.progress[-1].startswith("it 4/4")


def test_chunk_adapts_to_the_device():
    auto = C.apply_overrides(_CFG, ["chunk=0"])
    assert T.resolve_chunk(auto, "cpu") == 1 and T.resolve_chunk(auto, "gpu") == 10
    assert T.resolve_chunk(_CFG, "cpu") == 2  # given: kept
    assert C.TrainConfig().chunk == 0


def test_resumed_run_equals_uninterrupted_run(run_a, run_b):
    assert [r["iteration"] for r in run_b.rows_at_2] == [0, 1]
    assert [r["iteration"] for r in run_b.rows] == [0, 1, 2, 3]
    for ra, rb in zip(run_a.rows, run_b.rows):
        assert _untimed(rb) == _untimed(ra), ra["iteration"]  # exact: floats compare ==
    # the whole final state (params, optimiser, statistics, envs, carries, key), from disk and in memory
    view = T.checkpoint_view(run_a.ts)
    _assert_bitwise(_restore(run_b.dir, view, 4), _restore(run_a.dir, view, 4))
    _assert_bitwise(T.checkpoint_view(run_b.ts), view)
    assert json.loads((run_b.dir / "config.json").read_text())["iterations"] == 4


def test_a_checkpoint_from_before_a_new_env_metric_resumes_to_the_same_run(run_a, tmp_path):
    """Iteration 2 of run A saved as an older swaqjax saved it, without the env's `physics/failed`
    metric: the resume fills that metric with 0 and trains on to run A's iterations 2-3 exactly.
    A stored state missing anything else (here: a parameter) is still refused."""
    view = T.checkpoint_view(run_a.ts)
    old = _restore(run_a.dir, view, 2)
    metrics = dict(old.env_state.metrics)
    assert float(np.abs(np.asarray(metrics.pop("physics/failed"))).max()) == 0.0
    run_dir = tmp_path / "old"
    shutil.copytree(run_a.dir, run_dir, ignore=shutil.ignore_patterns("checkpoints"))
    with Checkpointer(run_dir, keep=_CFG.keep_checkpoints) as ck:
        ck.save(2, old.replace(env_state=old.env_state.replace(metrics=metrics)))
        assert ck.stored_keys(("env_state", "metrics")) == set(metrics)
    T.train(_CFG, run_dir, resume=True, **quiet())
    rows = read_metrics(run_dir / "metrics.jsonl")
    assert [_untimed(r) for r in rows] == [_untimed(r) for r in run_a.rows]

    broken = tmp_path / "broken"
    shutil.copytree(run_a.dir, broken, ignore=shutil.ignore_patterns("checkpoints"))
    params = dict(old.params)
    params.pop(sorted(params)[0])
    with Checkpointer(broken, keep=_CFG.keep_checkpoints) as ck:
        ck.save(2, old.replace(params=params))
    with pytest.raises(CheckpointError, match="does not match the current train state"):
        T.train(_CFG, broken, resume=True, **quiet())


def test_a_checkpoint_from_before_the_heading_field_restores_with_the_robots_own_heading(run_a, trainer, tmp_path):
    """Iteration 2 of run A saved without the env's `info.heading` and `info.judged` (a checkpoint
    of an older swaqjax): it restores with each env's heading set to the yaw its robot faces and
    every episode judged, everything else as stored, and the run trains on from it."""
    view = T.checkpoint_view(run_a.ts)
    old = _restore(run_a.dir, view, 2)
    info = {f.name: getattr(old.env_state.info, f.name) for f in dataclasses.fields(old.env_state.info)}
    stored_heading = info.pop("heading")
    stored_judged = info.pop("judged")
    run_dir = tmp_path / "old"
    shutil.copytree(run_a.dir, run_dir, ignore=shutil.ignore_patterns("checkpoints"))
    with Checkpointer(run_dir, keep=_CFG.keep_checkpoints) as ck:
        ck.save(2, old.replace(env_state=old.env_state.replace(info=info)))
        assert "heading" not in ck.stored_keys(("env_state", "info"))
        got = T.restore_view(trainer, ck, 2)
    q = np.asarray(old.env_state.data["qpos"])[:, 3:7]
    yaw = np.arctan2(2 * (q[:, 0] * q[:, 3] + q[:, 1] * q[:, 2]), 1 - 2 * (q[:, 2] ** 2 + q[:, 3] ** 2))
    np.testing.assert_allclose(np.asarray(got.env_state.info.heading), yaw, atol=1e-6)
    assert not np.allclose(np.asarray(stored_heading), yaw)  # filled from the robot, not restored
    assert np.asarray(got.env_state.info.judged).all()
    _assert_bitwise(got.env_state.info.replace(heading=stored_heading, judged=stored_judged), old.env_state.info)
    _assert_bitwise(got.params, old.params)
    T.train(_CFG, run_dir, resume=True, **quiet())
    assert [r["iteration"] for r in read_metrics(run_dir / "metrics.jsonl")] == [0, 1, 2, 3]


# ----------------------------------------------------------------------------------- several seeds


def _copy_group(run_group, tmp_path: Path) -> tuple[Path, list[Path]]:
    base = tmp_path / "grp"
    dirs = S.run_dirs(base, [0, 1])
    for src, dst in zip(run_group.dirs, dirs):
        shutil.copytree(src, dst)
    return base, dirs


def test_seed_k_of_a_group_equals_the_single_run_of_seed_k(run_a, run_s1, run_group):
    # Not bitwise: XLA compiles the vmapped program to batched kernels (a dot with a batch dimension,
    # reductions over one more axis) that sum float32 in another order. Iteration 0's rollout is
    # still bit for bit the single run's; the first differences (~1 ulp) come from the update's
    # gradient sums, and after 4 iterations they are < 5e-5 relative in the metrics and < 5e-6 in
    # the weights (measured), with every integer (curriculum levels, step counters, PRNG keys)
    # equal. A seed that shared another's key, parameters or optimiser state would be off by
    # ~learning_rate = 1e-3 in most weights, and a different run altogether in the metrics.
    view = T.checkpoint_view(run_a.ts)
    for k, single in ((0, run_a), (1, run_s1)):
        rows = run_group.rows[k]
        assert [r["iteration"] for r in rows] == [0, 1, 2, 3]
        for rg, rs in zip(rows, single.rows):
            for key in REQUIRED:
                if not key.startswith("time/"):
                    assert rg[key] == pytest.approx(rs[key], rel=1e-4, abs=1e-5), (k, rg["iteration"], key)
        group, alone = _restore(run_group.dirs[k], view, 4), _restore(single.dir, view, 4)
        for i, (x, y) in enumerate(zip(np_leaves(group.params), np_leaves(alone.params))):
            np.testing.assert_allclose(x, y, rtol=0, atol=2e-5, err_msg=f"seed {k}: param leaf {i}")
        ints = [(x, y) for x, y in zip(np_leaves(group), np_leaves(alone)) if x.dtype.kind in "biu"]
        assert len(ints) > 5
        for x, y in ints:
            np.testing.assert_array_equal(x, y)
        # the state returned is the stacked one; its slice k is what seed k's last checkpoint holds
        _assert_bitwise(T.checkpoint_view(S.select(run_group.ts, k)), group)
    assert run_group.rows[0][0]["loss/total"] != run_group.rows[1][0]["loss/total"]  # two runs, not one twice


def test_group_writes_a_normal_run_dir_per_seed(run_group):
    assert [d.name for d in run_group.dirs] == ["grp_s0", "grp_s1"]
    assert np.asarray(run_group.ts.iteration).tolist() == [4, 4]
    for k, d in enumerate(run_group.dirs):
        assert C.from_dict(C.TrainConfig, json.loads((d / "config.json").read_text())) == \
            dataclasses.replace(_RESOLVED, seed=k)  # its own seed, and the impl used
        with Checkpointer(d, keep=3) as ck:
            assert ck.all_iterations() == [2, 4]
        assert {step for _, step, _, _ in _tensorboard_scalars(d)} == {0, 1, 2, 3}
        assert all(r["time/transitions_per_s"] > 0 for r in run_group.rows[k])
    log = "\n".join(run_group.logs)
    assert "seeds 0, 1: 2 independent runs in one program (vmapped), 32 transitions per iteration" in log
    assert "compiling the 2-iteration training step of 2 seeds" in log
    assert "one iteration of the 2 seeds takes" in log and "transitions/s in all" in log
    # one progress line for the group: return and level of each seed
    first = run_group.progress[0]
    assert first.startswith("it 2/4") and "ETA -:--:--" not in first
    assert re.search(r"return \S+/\S+ \| level \S+/\S+ \|", first), first


def test_resumed_group_equals_the_uninterrupted_group_and_stops_at_the_time_limit(run_group, tmp_path):
    # the group's run dirs as they were at iteration 2, resumed to 8 under a time limit that the
    # first chunk already passes: every seed stops at 4, checkpoint saved, as run_group was there
    base, dirs = _copy_group(run_group, tmp_path)
    for d in dirs:
        with Checkpointer(d, keep=3) as ck:
            ck.delete(4)
    logs = []
    ts = T.train_seeds(dataclasses.replace(_CFG, iterations=8), [0, 1], dirs, resume=True, log=logs.append,
                       progress_stream=io.StringIO(), time_limit_s=0.0)
    assert np.asarray(ts.iteration).tolist() == [4, 4]
    assert any(s.startswith("\ntime limit of 0 s reached: saved the checkpoints of the 2 seeds at iteration 4; "
                            "continue with: ") and s.endswith(f"--resume --run {base} --seeds 0 1") for s in logs), logs
    assert f"resumed {dirs[0]}, {dirs[1]} at iteration 2" in logs
    for k, d in enumerate(dirs):
        rows = read_metrics(d / "metrics.jsonl")
        assert [_untimed(r) for r in rows] == [_untimed(r) for r in run_group.rows[k]], k  # exact
        with Checkpointer(d, keep=3) as ck:
            assert ck.all_iterations() == [2, 4]
    _assert_bitwise(T.checkpoint_view(ts), T.checkpoint_view(run_group.ts))


def test_bench_times_a_group_of_seeds(run_group):
    # swaqjax.bench's train phase on run_group's program (the same chunk: loaded from the cache)
    from swaqjax import bench as B

    t = B.bench_train(_CFG, iterations=_CFG.chunk, reps=2, split=True, seeds=2)
    assert t["phase"] == "train" and t["seeds"] == 2 and t["batch"] == _CFG.batch_size and t["finite_loss"]
    # the aggregate: both runs' transitions of a timed call, and half of it each
    assert t["transitions_per_s"]["median"] == pytest.approx(2 * t["iterations"] * t["batch"] / t["seconds"]["median"])
    assert t["transitions_per_s_per_seed"] == pytest.approx(t["transitions_per_s"]["median"] / 2)
    assert t["projected_6000"]["seeds"] == 2 and "rollout_s" not in t  # no rollout/update split for a group
    assert "2 seeds in one program" in B.format_table([t])


def test_nan_in_one_seed_stops_the_group_and_names_it(run_group, tmp_path):
    # seed 1's learning rate (its own, in its own checkpoint) became 1e30 at iteration 2: seed 0's did not
    _, dirs = _copy_group(run_group, tmp_path)
    view = S.select(T.checkpoint_view(run_group.ts), 0)
    state = _restore(dirs[1], view, 2)
    with Checkpointer(dirs[1], keep=3, config=C.to_dict(dataclasses.replace(_CFG, seed=1))) as ck:
        ck.save(2, state.replace(learning_rate=jnp.full_like(state.learning_rate, 1e30)))  # drops checkpoint 4
    with Checkpointer(dirs[0], keep=3) as ck:
        ck.delete(4)
    with pytest.raises(T.TrainingDiverged) as e:
        T.train_seeds(_CFG, [0, 1], dirs, resume=True, **quiet())
    msg = str(e.value)
    assert f"NaN/inf in the loss of seed 1 ({dirs[1]}) at iteration 2" in msg and "seed 0" not in msg
    assert "training stopped for all 2 seeds at iteration 2" in msg and "checkpoint of every seed is iteration 2" in msg
    for d in dirs:
        assert [r["iteration"] for r in read_metrics(d / "metrics.jsonl")] == [0, 1]
        with Checkpointer(d, keep=3) as ck:
            assert ck.all_iterations() == [2]


def test_a_warp_overflow_in_one_seed_stops_the_group_and_names_it(run_group, tmp_path, monkeypatch, capsys):
    # MJX-Warp's sticky overflow flags [S, N] (a stand-in here: the JAX impl has none) say that
    # seed 1's env 2 lost contacts in iterations 2-3: nothing of that chunk is kept, for any seed
    from swaqjax.env.backend import OVERFLOW_BITS

    base, dirs = _copy_group(run_group, tmp_path)
    for d in dirs:
        with Checkpointer(d, keep=3) as ck:
            ck.delete(4)
    flags = np.zeros((2, _CFG.env.num_envs), np.int32)
    flags[1, 2] = OVERFLOW_BITS["NARROWPHASE"]
    monkeypatch.setattr(T, "overflow_flags", lambda data: jnp.asarray(flags) if data.qpos.ndim == 3 else None)
    assert T.main(["--resume", "--run", str(base), "--seeds", "0", "1"]) == 2  # CapacityOverflow: an error
    err = capsys.readouterr().err
    assert err.startswith(f"error: iterations 2-3, seed 1 ({dirs[1]}): MJX-Warp dropped contacts") and "seed 0" not in err
    assert "in 1 of 4 envs (overflow NARROWPHASE)" in err and "env.physics.nconmax=" in err and "Traceback" not in err
    for d in dirs:
        assert [r["iteration"] for r in read_metrics(d / "metrics.jsonl")] == [0, 1]
        with Checkpointer(d, keep=3) as ck:
            assert ck.all_iterations() == [2]


def test_group_refusals_say_what_to_do(run_group, tmp_path, capsys):
    base, dirs = _copy_group(run_group, tmp_path)
    cli = ["--resume", "--run", str(base), "--seeds", "0", "1"]
    assert T.main(cli) == 0  # finished: nothing to resume, and how to go on
    out = capsys.readouterr().out
    assert "the 2 seeds of" in out and "have finished" in out and f"--run {base} --iterations 8 --seeds 0 1" in out

    # a seed list that is not the group's; the group resumed without --seeds
    assert T.main(["--resume", "--run", str(base), "--seeds", "0", "2", "--iterations", "8"]) == 2
    err = capsys.readouterr().err
    assert f"{base}_s2 (seed 2) does not exist, so the seeds cannot go on together" in err and "(--seeds 0)" in err
    assert T.main(["--resume", "--run", str(base), "--iterations", "8"]) == 2
    err = capsys.readouterr().err
    assert f"error: --resume: run directory {base} does not exist, but the runs of a group of seeds do" in err
    assert err.rstrip().endswith("resume them with --seeds 0 1")

    # one seed's checkpoint behind the other's
    with Checkpointer(dirs[1], keep=3) as ck:
        ck.delete(4)
    with pytest.raises(ValueError) as e:
        T.train_seeds(_CFG, [0, 1], dirs, resume=True, **quiet())
    msg = str(e.value)
    assert "at different iterations" in msg and f"{dirs[0]}: iteration 4" in msg and f"{dirs[1]}: iteration 2" in msg
    assert f"--resume --run {dirs[1]} --iterations 4" in msg and str(dirs[0] / "checkpoints" / "4") in msg
    assert T.main(cli) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: cannot resume the seeds together") and "Traceback" not in err

    # a seed's run dir missing
    shutil.rmtree(dirs[1])
    with pytest.raises(FileNotFoundError, match=re.escape(f"{dirs[1]} (seed 1) does not exist")) as e:
        T.train_seeds(_CFG, [0, 1], dirs, resume=True, **quiet())
    assert "(--seeds 0)" in str(e.value)
    assert T.main(cli) == 2
    assert capsys.readouterr().err.startswith(f"error: --resume: run directory {dirs[1]} (seed 1) does not exist")

    # a fresh start over a group's checkpoints; a config that is not the group's
    with pytest.raises(FileExistsError, match="already holds checkpoints"):
        T.train_seeds(_CFG, [0, 1], dirs, **quiet())
    with pytest.raises(ValueError, match=r"ppo\.learning_rate: saved 0\.001, now 0\.002"):
        T.train_seeds(C.apply_overrides(_CFG, ["ppo.learning_rate=2e-3"]), [0], dirs[:1], resume=True, **quiet())
    with pytest.raises(ValueError, match="one run directory per seed"):
        T.train_seeds(_CFG, [0, 1], dirs[:1], **quiet())
    assert [r["iteration"] for r in read_metrics(dirs[0] / "metrics.jsonl")] == [0, 1, 2, 3]  # nothing touched


# ----------------------------------------------------------------------------------- 5 sharding


def test_sharded_envs_match_unsharded_update(run_a, sharded_proc):
    p = sharded_proc
    try:
        out, _ = p.proc.communicate(timeout=600)
    except subprocess.TimeoutExpired:
        p.proc.kill()
        raise
    p.log.seek(0)
    assert p.proc.returncode == 0, p.log.read()[-4000:]
    reports = json.loads(next(line for line in out.splitlines() if line.startswith("REPORT "))[7:])
    for name, env_spec in (("single", ["envs"]), ("group", [None, "envs"])):  # a group: seeds on axis 0, whole
        report = reports[name]
        assert report["mesh"] == [2], name
        assert report["env_specs"] == [env_spec] and report["env_devices"] == [2], name  # split, not copied
        assert report["env_shard_rows"] == [_CFG.env.num_envs // 2], name
        assert report["param_specs"] == [[]] and report["param_devices"] == [2], name  # replicated
        assert report["not_as_placed"] == [], name

    # The same two iterations as run A (one device): same metrics and parameters up to reduction order.
    # Parameters after the 2 iterations (run A's checkpoint 2): the gradient sums run in another
    # order; Adam's normalised step turns that into ~1e-5 differences in a few weights after two
    # updates, while a wrong reduction (e.g. each device stepping on its own half) moves most
    # weights by ~learning_rate = 1e-3. Seed 0 of the two-device group: the same, in a third order.
    view = T.checkpoint_view(run_a.ts)  # single-device target: the 2-device checkpoint restores here too
    single = _restore(run_a.dir, view, 2)
    for run_dir in (p.run_dir, S.run_dirs(Path(f"{p.run_dir}_group"), [0])[0]):
        rows = read_metrics(run_dir / "metrics.jsonl")
        assert [r["iteration"] for r in rows] == [0, 1]
        for rs, ra in zip(rows, run_a.rows):
            for k in REQUIRED:
                if not k.startswith("time/"):
                    assert rs[k] == pytest.approx(ra[k], rel=1e-4, abs=1e-5), (run_dir, k)
        sharded = _restore(run_dir, view, 2)
        # the share of weights that differ by > 1e-6, over all weights (a 12-weight leaf such as the
        # log-std may hold one such weight, 8 % of the leaf)
        moved = []
        for i, (x, y) in enumerate(zip(np_leaves(sharded.params), np_leaves(single.params))):
            np.testing.assert_allclose(x, y, rtol=0, atol=1e-4, err_msg=f"{run_dir}: param leaf {i}")
            moved.append((np.abs(x - y) > 1e-6).ravel())
        assert np.mean(np.concatenate(moved)) < 0.01, f"{run_dir}: {np.mean(np.concatenate(moved)):.3%} of the weights moved"
        np.testing.assert_array_equal(np.asarray(sharded.env_state.info.level),
                                      np.asarray(single.env_state.info.level))


def test_adaptive_learning_rate_rule():
    # the runs above use the fixed schedule (see the module docstring); the adaptive rule itself:
    cfg = C.PPOConfig(desired_kl=0.01, lr_min=1e-5, lr_max=1e-2)
    lr = lambda x, kl, c=cfg: float(U.adapt_learning_rate(jnp.float32(x), jnp.float32(kl), c))  # noqa: E731
    assert lr(1e-3, 0.03) == pytest.approx(1e-3 / 1.5)  # KL > 2 x desired
    assert lr(1e-3, 0.004) == pytest.approx(1.5e-3)  # KL < desired / 2
    assert lr(1e-3, 0.01) == pytest.approx(1e-3) and lr(1e-3, 0.0) == pytest.approx(1e-3)
    assert lr(9e-3, 0.001) == pytest.approx(1e-2) and lr(1.2e-5, 1.0) == pytest.approx(1e-5)  # clipped
    assert lr(1e-3, 1.0, dataclasses.replace(cfg, schedule="fixed")) == pytest.approx(1e-3)


def test_zero_reward_frac_counts_clipped_steps_but_not_falls():
    reward = jnp.array([[0.0, 0.3, -4.0], [0.0, 0.0, 0.1]])  # [T=2, N=3]; -4 is a fall's penalty
    terminated = jnp.array([[False, False, True], [False, True, False]])
    # non-terminal steps: 0.0, 0.3, 0.0, 0.1 -> two of four are exactly 0 (a terminal 0.0 is not counted)
    assert float(T.zero_reward_frac(reward, terminated)) == pytest.approx(0.5)
    assert float(T.zero_reward_frac(jnp.zeros((2, 2)), jnp.ones((2, 2), bool))) == 0.0  # no step alive


def test_clipped_reward_warning_only_when_nearly_all_steps_are_clipped():
    rows = lambda first, frac, std=4.2: [{"iteration": first + i, "ppo/zero_reward_frac": frac,  # noqa: E731
                                          "policy/action_std": std} for i in range(10)]
    w = T.clipped_reward_warning(rows(200, 0.99))
    assert w and "99%" in w and "200-209" in w and "only_positive_total" in w and "4.20" in w
    assert T.clipped_reward_warning(rows(200, 0.80)) is None  # enough signal left
    assert T.clipped_reward_warning(rows(10, 1.0)) is None  # too early: a fresh policy falls first
    assert T.clipped_reward_warning([{"iteration": 300, "ppo/zero_reward_frac": None}]) is None  # NaN row


def test_physics_failure_warning_above_one_failed_env_step_in_ten_thousand():
    rows = lambda frac: [{"iteration": 40 + i, "physics/failed": frac} for i in range(10)]  # noqa: E731
    w = L.physics_failure_warning(rows(2e-3))
    assert w and "0.20% of the env-steps of iterations 40-49" in w and "env.physics.impl=jax" in w
    assert L.physics_failure_warning(rows(5e-5)) is None  # rarer than the threshold
    assert L.physics_failure_warning(rows(0.0)) is None
    assert L.physics_failure_warning([{"iteration": 3}]) is None  # a run from before the metric existed


def test_contacts_capped_warning_names_the_share_and_a_larger_cap():
    rows = lambda frac: [{"iteration": 40 + i, "physics/contacts_capped": frac} for i in range(10)]  # noqa: E731
    w = L.contacts_capped_warning(rows(3e-3), 16)
    assert w and "0.30% of the env-steps of iterations 40-49" in w and "all 16 contact slots" in w
    assert "env.physics.max_contacts=32" in w
    assert L.contacts_capped_warning(rows(5e-5), 16) is None  # rarer than the threshold
    assert L.contacts_capped_warning(rows(0.5), 0) is None  # no cap: nothing is dropped
    assert L.contacts_capped_warning([{"iteration": 3}], 16) is None  # a run from before the metric existed


def test_env_metrics_reduce_the_contacts_by_mean_and_by_max():
    """physics/contacts is the mean over env-steps, physics/contacts_max the largest over the
    iteration's steps (the rollout's per-step max over envs), physics/contacts_capped a share."""
    n, t = 4, 3  # envs, steps: the rollout's per-step sums [T] over the envs
    sums = {"episode/done": jnp.zeros(t), "episode/return": jnp.zeros(t), "episode/length": jnp.zeros(t),
            "episode/terminated": jnp.zeros(t), "tracking/vx_error": jnp.zeros(t), "physics/failed": jnp.zeros(t),
            "physics/contacts": jnp.array([20.0, 24.0, 28.0]), "physics/contacts@max": jnp.array([6.0, 9.0, 8.0]),
            "physics/contacts_capped": jnp.array([0.0, 1.0, 2.0])}
    out = T.env_metrics(sums, n, 0.02)
    assert float(out["physics/contacts"]) == pytest.approx(6.0)
    assert float(out["physics/contacts_max"]) == 9.0
    assert float(out["physics/contacts_capped"]) == pytest.approx(0.25)


def test_mean_beyond_clip_is_the_worst_joints_share_and_warned_of_above_half():
    """policy/mean_beyond_clip: per joint the share of the rollout's (step, env) entries whose mean
    action lies beyond the clip, the largest over joints; the warning fires above half, once."""
    mean = np.zeros((4, 5, 3), np.float32)  # [T, N, A]
    mean[:, :, 1] = -30.0  # joint 1 always past the clip
    mean[:3, :, 2] = 12.0  # joint 2 at 3 of the 4 steps
    mean[0, 0, 0] = 10.0  # exactly at the clip is inside
    assert float(T.mean_beyond_clip(jnp.asarray(mean), 10.0)) == 1.0
    mean[:, :, 1] = 0.0
    assert float(T.mean_beyond_clip(jnp.asarray(mean), 10.0)) == pytest.approx(0.75)
    rows = lambda frac: [{"iteration": 500 + i, "policy/mean_beyond_clip": frac} for i in range(10)]  # noqa: E731
    w = L.mean_beyond_clip_warning(rows(0.75))
    assert w and "iteration 509" in w and "75%" in w and "ppo.max_action_std" in w and "sim2sim" in w
    assert L.mean_beyond_clip_warning(rows(0.5)) is None and L.mean_beyond_clip_warning(rows(float("nan"))) is None
    assert L.mean_beyond_clip_warning([{"iteration": 3}]) is None  # a run from before the metric existed
    runs, logged = [L.Run(Path("runs/x"), ckpt=None)], []
    for _ in range(2):
        L._warn(_CFG, runs, [rows(1.0)], logged.append)
    assert len(logged) == 1 and runs[0].warned == {"mean_clip"}


def test_action_std_warning_when_the_std_has_doubled_once_per_run_and_named_in_a_group():
    rows = lambda std, first=300: [{"iteration": first + i, "policy/action_std": std,  # noqa: E731
                                    "ppo/zero_reward_frac": 0.2} for i in range(10)]
    w = L.action_std_warning(rows(2.6), initial_std=1.0, entropy_coef=0.01)
    assert w and "2.60 at iteration 309" in w and "2.6 x" in w and "ppo.entropy_coef=0.01" in w
    assert L.action_std_warning(rows(1.3), 1.0, 0.01) is None  # the Go1 that learned peaked at 1.3
    assert L.action_std_warning(rows(1.3), 0.6, 0.01)  # measured against the configured initial std
    assert L.action_std_warning(rows(float("nan")), 1.0, 0.01) is None  # a NaN row is the NaN stop's
    assert L.action_std_warning([{"iteration": 0}], 1.0, 0.01) is None
    ankles = [dict(r, **{"policy/action_std/left_ankle_roll_joint": 13.0, "policy/action_std/knee_joint": 1.1,
                         "policy/action_std/right_ankle_roll_joint": 5.0}) for r in rows(2.6)]
    w = L.action_std_warning(ankles, 1.0, 0.01)  # the joints that climb, named, the steepest first
    assert "it climbs in left_ankle_roll_joint 13.00, right_ankle_roll_joint 5.00:" in w and "knee" not in w
    # through the loop: each warning once per run, a group's naming its run
    assert math.exp(_CFG.network.init_log_std) == 1.0
    runs = [L.Run(Path("runs/g_s0"), ckpt=None, label="seed 0"), L.Run(Path("runs/g_s1"), ckpt=None, label="seed 1")]
    logged = []
    for _ in range(3):
        L._warn(_CFG, runs, [rows(3.0), rows(1.1)], logged.append)
    assert len(logged) == 1 and "warning (seed 0, runs/g_s0): the policy's action std is 3.00" in logged[0]
    L._warn(_CFG, runs, [[{**r, "ppo/zero_reward_frac": 0.99} for r in rows(3.0)], rows(1.1)], logged.append)
    assert len(logged) == 2 and "clipped to 0" in logged[1] and runs[0].warned == {"std", "clipped"} and not runs[1].warned


# ----------------------------------------------------------------------------------- 6 NaN stop


def test_nan_loss_stops_fresh_run(tmp_path):
    run_dir = tmp_path / "nan"
    with pytest.raises(T.TrainingDiverged) as e:
        T.train(C.apply_overrides(_CFG, ["ppo.learning_rate=1e30"]), run_dir, **quiet())
    msg = str(e.value)
    assert "iteration 0" in msg and "checkpoint is none" in msg and "learning_rate" in msg
    assert read_metrics(run_dir / "metrics.jsonl") == []
    assert not (run_dir / "checkpoints").exists() or not any((run_dir / "checkpoints").iterdir())


def test_nan_loss_after_checkpoint_names_it_and_keeps_good_rows(run_a, tmp_path):
    # a copy of run A whose learning rate became 1e30 at iteration 2 (with the fixed schedule it is
    # the state's learning_rate that the update uses): iteration 2 blows the parameters up
    run_dir = tmp_path / "run"
    shutil.copytree(run_a.dir, run_dir)
    view = T.checkpoint_view(run_a.ts)
    state = _restore(run_dir, view, 2)
    state = state.replace(learning_rate=jnp.full_like(state.learning_rate, 1e30))
    with Checkpointer(run_dir, keep=_CFG.keep_checkpoints, config=C.to_dict(_CFG)) as ck:
        ck.save(2, state)  # also drops checkpoint 4
    with pytest.raises(T.TrainingDiverged) as e:
        T.train(_CFG, run_dir, resume=True, **quiet())
    msg = str(e.value)
    assert "iteration 2" in msg and f"checkpoint is iteration 2 in {run_dir / 'checkpoints'}" in msg
    rows = read_metrics(run_dir / "metrics.jsonl")
    assert [r["iteration"] for r in rows] == [0, 1]
    assert rows == run_a.rows[:2]
    with Checkpointer(run_dir, keep=3) as ck:
        assert ck.all_iterations() == [2]  # nothing written after the NaN


# ----------------------------------------------------------------------------------- 7 bad input


def test_resume_errors(run_a, tmp_path):
    missing = tmp_path / "no_such_run"
    with pytest.raises(FileNotFoundError, match=re.escape(str(missing))):
        T.train(_CFG, missing, resume=True, **quiet())
    assert not missing.exists()

    run_dir = tmp_path / "copy"
    shutil.copytree(run_a.dir, run_dir)
    before = (run_dir / "config.json").read_text()
    with pytest.raises(ValueError, match=r"ppo\.learning_rate: saved 0\.001, now 0\.002") as e:
        T.train(C.apply_overrides(_CFG, ["ppo.learning_rate=2e-3"]), run_dir, resume=True, **quiet())
    assert "1 setting(s) differ" in str(e.value)
    with pytest.raises(FileExistsError, match="--resume"):
        T.train(_CFG, run_dir, **quiet())
    assert (run_dir / "config.json").read_text() == before  # neither touched the run
    assert read_metrics(run_dir / "metrics.jsonl") == run_a.rows


def test_corrupt_checkpoint_on_resume(run_a, tmp_path):
    run_dir = tmp_path / "copy"
    shutil.copytree(run_a.dir, run_dir)
    step = run_dir / "checkpoints" / "4"
    victim = max((p for p in (step / "state" / "d").iterdir() if p.is_file()), key=lambda p: p.stat().st_size)
    with open(victim, "r+b") as f:
        f.truncate(victim.stat().st_size // 2)
    with pytest.raises(CheckpointError) as e:
        T.train(_CFG, run_dir, resume=True, **quiet())
    msg = str(e.value)
    assert f"checkpoint {step.absolute()} cannot be read" in msg and "--checkpoint 2" in msg


@pytest.mark.parametrize("argv, expected", [
    (["--robot", "no_such_robot"], "unknown robot 'no_such_robot'"),
    (["--preset", "smoke", "--set", "ppo.no_such_field=1"], "unknown config field 'ppo.no_such_field'"),
    (["--preset", "smoke", "--set", "ppo.learning_rate=fast"], "ppo.learning_rate: cannot read 'fast'"),
    (["--preset", "smoke", "--set", "ppo.learning_rate=-1"], "ppo.learning_rate = -1.0 is invalid"),
    (["--resume", "--run", "{tmp}/gone"], "run directory {tmp}/gone does not exist"),
    (["--preset", "smoke", "--resume", "--run", "{tmp}"], "--preset cannot be combined with --resume"),
    (["--resume"], "--resume needs --run NAME"),
    (["--preset", "smoke", "--set", "env.randomization.friction=0.5"],
     "env.randomization.friction: cannot read '0.5': it takes two comma-separated values lo,hi (now 0.7,1.2)"),
    (["--preset", "smoke", "--set", "iterations=1e4"], "iterations: cannot read '1e4': it takes a whole number"),
    (["--preset", "smoke", "--set", "env=1"], "env is a group of settings, not a value"),
    (["--preset", "smoke", "--set", "env.rewards.only_positive_total=maybe"], "it takes true or false"),
    (["--seed", "1", "--seeds", "0", "1"], "--seed and --seeds cannot be combined"),
    (["--seeds", "0", "1", "0"], "--seeds 0 1 0: seed(s) 0 given twice"),
    (["--resume", "--run", "{tmp}/gone", "--seeds", "0", "1"], "none of the run directories of the seeds exists"),
])
def test_cli_errors_exit_2_without_traceback(argv, expected, tmp_path, capsys):
    argv = [a.replace("{tmp}", str(tmp_path)) for a in argv]
    assert T.main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and expected.replace("{tmp}", str(tmp_path)) in err, err
    assert "Traceback" not in err
    assert not (tmp_path / "gone").exists()


def test_time_limit_stops_after_a_chunk_with_a_checkpoint(run_a, tmp_path):
    logs = []
    ts = T.train(_CFG, tmp_path / "boxed", log=logs.append, progress_stream=io.StringIO(), time_limit_s=0.0)
    assert int(ts.iteration) == _CFG.chunk  # the first chunk ends past the limit
    assert any(s.startswith("\ntime limit of 0 s reached: saved checkpoint at iteration 2; continue with: ")
               for s in logs), logs
    with Checkpointer(tmp_path / "boxed", keep=3) as ck:
        assert ck.all_iterations() == [2]
    rows = read_metrics(tmp_path / "boxed" / "metrics.jsonl")
    assert [_untimed(r) for r in rows] == [_untimed(r) for r in run_a.rows[:2]]  # the same first 2 iterations


def test_resume_of_a_finished_run_says_how_to_extend_it(run_a, tmp_path, capsys, monkeypatch):
    run_dir = tmp_path / "done"
    shutil.copytree(run_a.dir, run_dir)
    assert T.main(["--resume", "--run", str(run_dir)]) == 0
    out = capsys.readouterr().out
    assert "has finished" in out and "iteration 4 of iterations = 4" in out
    assert f"--resume --run {run_dir} --iterations 8" in out and "eval" in out
    assert T.main(["--resume", "--run", str(run_dir), "--iterations", "2"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: --iterations 2 is below the latest checkpoint") and "Traceback" not in err


# ----------------------------------------------------------------------------------- a fork (--init-from)


def test_a_fork_carries_the_source_checkpoint_and_rows_under_the_new_settings(run_a, tmp_path):
    """`branch_run` (no training): run A at iteration 2 with a new reward weight and learning rate,
    from its full checkpoint and from a portable copy of it: the checkpoint's params, optimiser,
    statistics, envs and key as they were (the carried learning rate the new one), run A's rows
    before 2, the new config."""
    cfg = C.apply_overrides(_RESOLVED, ["env.rewards.feet_height=-800", "ppo.learning_rate=2e-3", "iterations=6"])
    assert T.check_fork_config(_RESOLVED, cfg) == {
        "env.rewards.feet_height": (-200.0, -800.0), "iterations": (4, 6), "ppo.learning_rate": (1e-3, 2e-3)}
    fork = T.branch_run(run_a.dir, 2, tmp_path / "fork", cfg)
    assert C.from_dict(C.TrainConfig, json.loads((fork / "config.json").read_text())) == cfg
    assert read_metrics(fork / "metrics.jsonl") == run_a.rows[:2]
    view = T.checkpoint_view(run_a.ts)
    got, want = _restore(fork, view, 2), _restore(run_a.dir, view, 2)
    assert float(got.learning_rate) == np.float32(2e-3)
    _assert_bitwise(got.replace(learning_rate=want.learning_rate), want)
    # from a portable checkpoint (experiments keep --resumable): a portable fork of the same state
    portable = T.branch_run(run_a.dir, 2, tmp_path / "portable", _RESOLVED, portable=True)
    fork = T.branch_run(portable, 2, tmp_path / "fork_of_portable", cfg)
    with Checkpointer(fork, keep=1) as ck:
        assert ck.all_iterations() == [2] and ck.kind() == "portable"
        got = T.restore_view(T.build_trainer(cfg), ck)
    _assert_bitwise(got["params"], want.params)
    _assert_bitwise((got["level"], got["col"]), (want.env_state.info.level, want.env_state.info.col))
    assert float(got["learning_rate"]) == np.float32(2e-3)


def test_a_fork_trains_on_from_its_iteration_and_resumes(run_a, tmp_path, capsys, monkeypatch):
    """The CLI fork of run A at 2 with another learning rate (run A's program: a cache hit) rolls
    out iteration 2 from run A's state, updates with the new rate, and is a run --resume goes on with.
    (The end-of-run plots are left out: 3 s a call.)"""
    from swaqjax import train_cli
    from swaqjax.experiments import runs as R

    monkeypatch.setattr(train_cli, "_summary", lambda *a: None)

    fork = tmp_path / "fork"
    argv = ["--run", str(fork), "--init-from", f"{run_a.dir}@2", "--set", "ppo.learning_rate=2e-3"]
    assert T.main(argv) == 0
    out = capsys.readouterr().out
    assert f"forked {fork} from {run_a.dir} at iteration 2: ppo.learning_rate 0.001 -> 0.002" in out
    assert f"resumed {fork} at iteration 2" in out
    rows = read_metrics(fork / "metrics.jsonl")
    assert [r["iteration"] for r in rows] == [0, 1, 2, 3] and rows[:2] == run_a.rows[:2]
    rollout_keys = [k for k in rows[2] if k.startswith(("episode/", "reward/", "terrain/", "value/"))]
    assert {k: rows[2][k] for k in rollout_keys} == {k: run_a.rows[2][k] for k in rollout_keys}
    assert rows[2]["ppo/learning_rate"] == np.float32(2e-3) and _untimed(rows[3]) != _untimed(run_a.rows[3])
    record, start, end = R.read_sessions(fork / R.SESSIONS_FILE)
    assert {k: record[k] for k in ("event", "source", "iteration", "changed")} == {
        "event": "fork", "source": str(run_a.dir), "iteration": 2, "changed": {"ppo.learning_rate": [1e-3, 2e-3]}}
    assert record["command"].startswith("python -m swaqjax.train --run ")
    # every train call is a session, as the grid's are: where it started and ended, on which card
    assert (start["event"], start["from_iteration"], start["command"], start["device"]) == (
        "start", 2, record["command"], jax.devices()[0].device_kind)
    assert (end["event"], end["session"], end["to_iteration"], end["status"]) == ("end", start["session"], 4, "finished")
    assert T.main(argv) == 2  # the same command again: it is started
    assert f"{fork} is a fork of {run_a.dir} at iteration 2 already started: continue it with --resume --run {fork}" \
        in capsys.readouterr().err
    assert T.main(["--resume", "--run", str(fork), "--iterations", "6"]) == 0
    assert [r["iteration"] for r in read_metrics(fork / "metrics.jsonl")] == list(range(6))
    assert R.checkpoint_iterations(fork) == [2, 4, 6]
    spans = R.session_spans(R.read_sessions(fork / R.SESSIONS_FILE))
    assert [(s["from_iteration"], s["to_iteration"], s["status"]) for s in spans] == [(2, 4, "finished"), (4, 6, "finished")]
    assert R.read_run_dir(fork).devices == [jax.devices()[0].device_kind]  # the report's card column


def test_a_fork_may_change_every_ppo_setting_but_num_steps():
    """A PPO setting added later (e.g. ppo.max_action_std, the std bound a fork of a long run is
    made to try) is forkable without editing a list; ppo.num_steps, what an iteration is, is not."""
    src = C.preset("go1", name="smoke")
    for f in dataclasses.fields(C.PPOConfig):
        if f.name not in ("num_steps", "num_minibatches", "matmul_precision", "schedule", "recurrence"):
            value = getattr(src.ppo, f.name)
            new = (not value) if isinstance(value, bool) else value + 1
            fork = dataclasses.replace(src, ppo=dataclasses.replace(src.ppo, **{f.name: new}))
            assert T.check_fork_config(src, fork) == {f"ppo.{f.name}": (value, new)}
    with pytest.raises(ValueError, match="ppo.num_steps cannot change in a fork"):
        T.check_fork_config(src, dataclasses.replace(src, ppo=dataclasses.replace(src.ppo, num_steps=12)))


def test_a_fork_may_change_the_solvers_iterations_but_not_the_physics_step():
    """The G1 at solver 2 / 4 forked from a 4 / 8 run (g1_s24_f670 from g1_swaq_f0), and with
    stiffer foot contacts; the rest of env.physics stays refused."""
    g1 = C.apply_overrides(C.preset("g1", name="smoke"), ["env.physics.solver_iterations=4", "env.physics.ls_iterations=8"])
    faster = C.apply_overrides(g1, ["env.physics.solver_iterations=2", "env.physics.ls_iterations=4"])
    assert T.check_fork_config(g1, faster) == {"env.physics.solver_iterations": (4, 2), "env.physics.ls_iterations": (8, 4)}
    stiffer = C.apply_overrides(g1, ["env.physics.contact_timeconst=0.01"])
    assert T.check_fork_config(g1, stiffer) == {"env.physics.contact_timeconst": (0.02, 0.01)}
    with pytest.raises(ValueError, match="env.physics.sim_dt cannot change in a fork"):
        T.check_fork_config(g1, C.apply_overrides(g1, ["env.physics.sim_dt=0.004"]))
    with pytest.raises(ValueError, match="env.physics.leg_collisions cannot change in a fork"):  # the data's shapes
        T.check_fork_config(g1, C.apply_overrides(g1, ["env.physics.leg_collisions=true"]))
    old = C.apply_overrides(g1, ["env.fall_height_over=base"])  # a run saved before the feet fall test
    assert T.check_fork_config(old, g1) == {"env.fall_height_over": ("base", "feet")}


def test_fork_refusals_name_what_is_wrong(run_a, tmp_path, capsys):
    bare = tmp_path / "bare"
    shutil.copytree(run_a.dir, bare, ignore=shutil.ignore_patterns("checkpoints"))
    new = tmp_path / "new"
    cases = [
        (["--set", "network.lstm_size=32"], "network.lstm_size cannot change in a fork"),
        (["--num-envs", "8", "--robot", "g1"], "env.num_envs, robot cannot change in a fork"),
        (["--set", "ppo.num_steps=8", "env.terrain.num_levels=5"], "env.terrain.num_levels: 4 in the source run, 5 asked"),
        (["--resume"], "--init-from starts a new run (a fork) and --resume continues one"),
        (["--preset", "smoke"], "--preset cannot be combined with --init-from"),
        (["--seeds", "0", "1"], "--init-from forks one run, not --seeds"),
    ]
    for extra, expected in cases:
        assert T.main(["--run", str(new), "--init-from", f"{run_a.dir}@2", *extra]) == 2
        err = capsys.readouterr().err
        assert err.startswith("error: ") and expected in err and "Traceback" not in err, (extra, err)
    for src, expected in [(f"{run_a.dir}@3", f"{run_a.dir} has no checkpoint of iteration 3; its checkpoints: 2, 4"),
                          (f"{run_a.dir}@x", "ITER after '@' is a checkpoint's iteration"),
                          (str(tmp_path / "gone"), f"run directory {tmp_path / 'gone'} does not exist"),
                          (str(bare), f"{bare} has no checkpoint to fork from yet"),
                          (str(run_a.dir), "the fork starts at iteration 4 and iterations = 4: pass --iterations N")]:
        assert T.main(["--run", str(new), "--init-from", src]) == 2
        err = capsys.readouterr().err
        assert err.startswith("error: ") and expected in err, (src, err)
    assert not new.exists()
    assert T.main(["--run", str(bare), "--init-from", f"{run_a.dir}@2"]) == 2
    assert f"{bare} exists already: name the fork with another --run" in capsys.readouterr().err


# ----------------------------------------------------------------------------------- Ctrl-C, for real
# A training subprocess of run A's config (so its program comes from this module's compilation
# cache), interrupted with SIGINT as a terminal's Ctrl-C would.


def _cli(run_dir: Path, cache, *extra: str) -> subprocess.Popen:
    env = dict(os.environ, JAX_PLATFORMS="cpu", PYTHONUNBUFFERED="1")
    if cache is not None:
        env.update(JAX_COMPILATION_CACHE_DIR=str(cache), JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS="2",
                   JAX_PERSISTENT_CACHE_MIN_ENTRY_SIZE_BYTES="0")
    cmd = [sys.executable, "-m", "swaqjax.train", "--run", str(run_dir), *extra]
    # SIGINT as in a terminal, even where this process was started with it ignored (a background job)
    return subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, bufsize=1,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))


def _read_until(proc: subprocess.Popen, pattern: str, lines: list[str]) -> re.Match:
    """Read the subprocess's lines into `lines` until one matches `pattern` (fails if it exits first)."""
    for line in proc.stdout:
        lines.append(line)
        m = re.search(pattern, line)
        if m:
            return m
    raise AssertionError(f"exited ({proc.wait()}) before {pattern!r}:\n" + "".join(lines))


def test_ctrl_c_stops_after_the_running_chunk_then_a_second_run_aborts_at_once(run_a, compilation_cache, tmp_path):
    # run A continued to 1000 iterations (a resume: no env initialisation to pay for), Ctrl-C'd
    run_dir = tmp_path / "sigint"
    shutil.copytree(run_a.dir, run_dir)
    lines: list[str] = []
    proc = _cli(run_dir, compilation_cache, "--resume", "--iterations", "1000", "--set", "checkpoint_every=1000")
    try:
        seen = int(_read_until(proc, r"^it\s+(\d+)/1000", lines).group(1))
        proc.send_signal(signal.SIGINT)
        rest, _ = proc.communicate(timeout=600)
    finally:
        proc.kill()
    out = "".join(lines) + rest
    assert proc.returncode == 130, out
    assert "interrupt: stopping after the running iteration" in out and "Traceback" not in out
    m = re.search(r"interrupted: saved checkpoint at iteration (\d+); continue with: (.*)", out)
    assert m, out
    stopped = int(m.group(1))
    assert seen <= stopped <= seen + 2 * _CFG.chunk  # the chunk in flight, and at most the next one
    assert m.group(2).endswith(f"-m swaqjax.train --resume --run {run_dir}")
    with Checkpointer(run_dir, keep=3) as ck:
        assert ck.all_iterations() == [2, 4, stopped]  # checkpoint_every=1000: the last is the interrupt's
    assert [r["iteration"] for r in read_metrics(run_dir / "metrics.jsonl")] == list(range(stopped))
    assert f"interrupted: {stopped} of 1000 iterations done" in out and "evaluate: " in out

    # resumed with another chunk length: a new program to compile; Ctrl-C then has nothing to save and
    # ends the process at once, keeping the checkpoint
    lines = []
    proc = _cli(run_dir, None, "--resume", "--set", "chunk=3")
    try:
        _read_until(proc, r"^compiling the 3-iteration training step", lines)
        proc.send_signal(signal.SIGINT)
        rest, _ = proc.communicate(timeout=120)
    finally:
        proc.kill()
    out = "".join(lines) + rest
    assert proc.returncode == 130, out
    assert "Traceback" not in out and not re.search(r"^it\s+\d+/", rest, re.M)  # no iteration ran
    assert f"aborted: the checkpoint of iteration {stopped} in {run_dir / 'checkpoints'} is kept" in out
    assert "continue with: " in out
    with Checkpointer(run_dir, keep=3) as ck:
        assert ck.all_iterations() == [2, 4, stopped]


def test_levels_by_type_by_hand():
    from swaqjax.train import levels_by_type

    got = levels_by_type(jnp.array([0, 3, 5, 2]), jnp.array([0, 1, 2, 0]), np.array([0, 0, 3]))
    assert sorted(got) == ["terrain/level_slope_up", "terrain/level_stairs_up"]  # types without columns: no key
    assert float(got["terrain/level_stairs_up"]) == pytest.approx(5 / 3)
    assert float(got["terrain/level_slope_up"]) == pytest.approx(5.0)
