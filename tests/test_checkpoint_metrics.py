"""Checkpoints (Orbax round trip, keep-N, errors), run config checks, metrics files and plots."""

from __future__ import annotations

import io
import json
import math
import os
import struct
import subprocess
import sys
import textwrap
import warnings
from pathlib import Path

import flax.struct
import jax
import jax.numpy as jnp
import numpy as np
import optax
import pytest

from swaqjax import checkpoint as C
from swaqjax import metrics as M
from swaqjax import plots as P


@flax.struct.dataclass
class Norm:
    mean: jax.Array
    var: jax.Array
    count: jax.Array


@flax.struct.dataclass
class EnvState:
    levels: jax.Array  # int32 curriculum levels per env
    obs: jax.Array


@flax.struct.dataclass
class TrainState:
    params: dict
    opt_state: optax.OptState
    norm: Norm
    env: EnvState
    key: jax.Array  # typed key
    legacy_key: jax.Array  # raw uint32 PRNGKey
    iteration: jax.Array


def make_state(seed: int = 0) -> TrainState:
    k = jax.random.key(seed)
    k1, k2, k3 = jax.random.split(k, 3)
    params = {
        "actor": {"kernel": jax.random.normal(k1, (6, 8)), "bias": jnp.zeros(8)},
        "critic": {"kernel": jax.random.normal(k2, (6, 1)), "bias": jnp.zeros(1, jnp.bfloat16)},
        "log_std": jnp.full((4,), -0.5),
    }
    tx = optax.chain(optax.clip_by_global_norm(1.0), optax.adam(1e-3))
    opt_state = tx.init(params)
    grads = jax.tree.map(jnp.ones_like, params)
    _, opt_state = tx.update(grads, opt_state, params)  # non-trivial mu/nu/count
    return TrainState(
        params=params,
        opt_state=opt_state,
        norm=Norm(jax.random.uniform(k3, (5,)), jnp.ones(5), jnp.asarray(17.0, jnp.float32)),
        env=EnvState(jnp.arange(16, dtype=jnp.int32) % 4, jnp.linspace(-1, 1, 12).reshape(4, 3)),
        key=jax.random.fold_in(k, 7),
        legacy_key=jax.random.PRNGKey(seed + 3),
        iteration=jnp.asarray(seed * 10, jnp.int32),
    )


def assert_bitwise_equal(a, b):
    assert jax.tree.structure(a) == jax.tree.structure(b)
    for x, y in zip(jax.tree.leaves(a), jax.tree.leaves(b)):
        assert x.dtype == y.dtype and x.shape == y.shape
        if jnp.issubdtype(x.dtype, jax.dtypes.prng_key):
            assert jax.random.key_impl(x) == jax.random.key_impl(y)
            x, y = jax.random.key_data(x), jax.random.key_data(y)
        np.testing.assert_array_equal(np.asarray(x).reshape(-1).view(np.uint8), np.asarray(y).reshape(-1).view(np.uint8))


# --------------------------------------------------------------------------------------
# Checkpointer
# --------------------------------------------------------------------------------------


def test_round_trip_bitwise_and_keep_last_n(tmp_path):
    states = {i: make_state(i) for i in (1, 2, 3)}
    with C.Checkpointer(tmp_path / "run", keep=2) as ck:
        assert ck.latest_iteration() is None and ck.all_iterations() == []
        for i, s in states.items():
            ck.save(i * 10, s)
        assert ck.all_iterations() == [20, 30]
        assert ck.latest_iteration() == 30
        assert not (tmp_path / "run" / "checkpoints" / "10").exists()
    with C.Checkpointer(tmp_path / "run", keep=2) as ck:  # a fresh process would do this
        target = make_state(0)
        assert_bitwise_equal(ck.restore(target), states[3])
        assert_bitwise_equal(ck.restore(target, iteration=20), states[2])
        abstract = jax.tree.map(lambda x: jax.ShapeDtypeStruct(x.shape, x.dtype), target)  # no sharding
        restored = ck.restore(abstract)
        assert_bitwise_equal(restored, states[3])
        assert isinstance(restored, TrainState) and jnp.issubdtype(restored.key.dtype, jax.dtypes.prng_key)
        # the restored key is usable and continues the same stream
        np.testing.assert_array_equal(jax.random.uniform(restored.key, (3,)), jax.random.uniform(states[3].key, (3,)))
        meta = ck.metadata()
        assert meta["schema_version"] == C.SCHEMA_VERSION and meta["iteration"] == 30


def test_resave_older_iteration_drops_newer(tmp_path):
    with C.Checkpointer(tmp_path, keep=5) as ck:
        for i in (2, 4, 6):
            ck.save(i, make_state(i))
        ck.save(4, make_state(9))  # resumed from 2: 4 and 6 are from an abandoned history
        assert ck.all_iterations() == [2, 4]
        assert_bitwise_equal(ck.restore(make_state(0), 4), make_state(9))


def test_replicated_sharding_restores_onto_target(tmp_path):
    mesh = jax.sharding.Mesh(np.array(jax.devices()[:1]), ("d",))
    rep = jax.sharding.NamedSharding(mesh, jax.sharding.PartitionSpec())
    state = jax.device_put(make_state(1), rep)
    with C.Checkpointer(tmp_path, keep=1) as ck:
        ck.save(5, state)
        restored = ck.restore(jax.device_put(make_state(0), rep))
    assert_bitwise_equal(restored, state)
    assert restored.params["actor"]["kernel"].sharding == rep


def test_sharded_state_two_cpu_devices(tmp_path):
    """Sharded and replicated arrays over a 2-device CPU mesh (own process: device count flag)."""
    code = textwrap.dedent(
        f"""
        import jax, jax.numpy as jnp, numpy as np
        from jax.sharding import Mesh, NamedSharding, PartitionSpec as PS
        from swaqjax.checkpoint import Checkpointer
        mesh = Mesh(np.array(jax.devices()), ("env",))
        sh, rep = NamedSharding(mesh, PS("env")), NamedSharding(mesh, PS())
        state = {{"obs": jax.device_put(jnp.arange(8.0).reshape(4, 2), sh),
                  "levels": jax.device_put(jnp.arange(4, dtype=jnp.int32), sh),
                  "w": jax.device_put(jnp.ones((3, 3)), rep), "key": jax.device_put(jax.random.key(1), rep),
                  "env_keys": jax.device_put(jax.random.split(jax.random.key(2), 4), sh)}}
        with Checkpointer({str(tmp_path)!r}, keep=1) as ck:
            ck.save(1, state)
            target = jax.tree.map(jnp.zeros_like, state)
            target = {{k: jax.device_put(v, state[k].sharding) for k, v in target.items()}}
            abstract = {{k: jax.ShapeDtypeStruct(v.shape, v.dtype, sharding=v.sharding) for k, v in state.items()}}
            for out in (ck.restore(target), ck.restore(abstract)):
                for k in state:
                    assert out[k].sharding == state[k].sharding, k
                assert (out["obs"] == state["obs"]).all() and (out["levels"] == state["levels"]).all()
                for k in ("key", "env_keys"):
                    assert (jax.random.key_data(out[k]) == jax.random.key_data(state[k])).all()
        print("OK", len(jax.devices()))
        """
    )
    # the suite's own XLA flags (conftest.py) too: the single-device reference is compiled with them
    flags = (os.environ.get("XLA_FLAGS", "") + " --xla_force_host_platform_device_count=2").strip()
    env = dict(os.environ, JAX_PLATFORMS="cpu", XLA_FLAGS=flags)
    res = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr[-3000:]
    assert "OK 2" in res.stdout


def test_missing_checkpoints_and_iteration(tmp_path):
    run = tmp_path / "runs" / "x"
    ck = C.Checkpointer(run, keep=2)
    with pytest.raises(C.CheckpointError, match=r"no checkpoint in .*runs/x/checkpoints: train first, or drop --resume"):
        ck.restore(make_state())
    assert not run.exists()  # reading creates nothing
    ck.save(3, make_state())
    ck.save(6, make_state())
    with pytest.raises(C.CheckpointError, match=r"iteration 4 .*available: 3, 6"):
        ck.restore(make_state(), iteration=4)
    ck.close()


def _largest_data_file(step_dir: Path) -> Path:
    # state/d/ holds the merged OCDBT data that restore reads (ocdbt.process_0/ is the per-process copy)
    files = [p for p in (step_dir / "state" / "d").iterdir() if p.is_file()]
    return max(files, key=lambda p: p.stat().st_size)


@pytest.mark.parametrize("damage", ["truncate", "overwrite"])
def test_corrupt_checkpoint(tmp_path, damage):
    with C.Checkpointer(tmp_path, keep=3) as ck:
        ck.save(1, make_state(1))
        ck.save(2, make_state(2))
    step = tmp_path / "checkpoints" / "2"
    victim = _largest_data_file(step) if damage == "truncate" else step / "state" / "manifest.ocdbt"
    if damage == "truncate":
        with open(victim, "r+b") as f:
            f.truncate(victim.stat().st_size // 2)
    else:
        victim.write_bytes(b"not an ocdbt manifest" * 4)
    with C.Checkpointer(tmp_path, keep=3) as ck:
        with pytest.raises(C.CheckpointError) as e:
            ck.restore(make_state())
        msg = str(e.value)
        assert str(step) in msg and "--checkpoint 1" in msg and "delete" in msg
        assert_bitwise_equal(ck.restore(make_state(), iteration=1), make_state(1))  # the older one is fine


def test_corrupt_metadata_and_schema_mismatch(tmp_path):
    with C.Checkpointer(tmp_path, keep=3) as ck:
        ck.save(1, make_state(1))
        ck.save(2, make_state(2))
    meta_file = tmp_path / "checkpoints" / "2" / "meta" / "metadata"
    assert meta_file.is_file()
    meta_file.write_text(json.dumps({"schema_version": 99, "iteration": 2, "config_hash": None}))
    with C.Checkpointer(tmp_path, keep=3) as ck:
        with pytest.raises(C.CheckpointError, match="schema version 99"):
            ck.restore(make_state())
    meta_file.write_text("{trunc")
    with C.Checkpointer(tmp_path, keep=3) as ck:
        with pytest.raises(C.CheckpointError, match="--checkpoint 1"):
            ck.restore(make_state())


def test_structure_mismatch(tmp_path):
    with C.Checkpointer(tmp_path, keep=1) as ck:
        ck.save(1, {"w": jnp.ones((3, 4)), "b": jnp.zeros(4)})
        with pytest.raises(C.CheckpointError, match="does not match the current train state"):
            ck.restore({"w": jnp.ones((3, 5)), "b": jnp.zeros(5)})
        with pytest.raises(C.CheckpointError, match="does not match the current train state"):
            ck.restore({"w": jnp.ones((3, 4)), "b": jnp.zeros(4), "c": jnp.zeros(1)})


# --------------------------------------------------------------------------------------
# Run config
# --------------------------------------------------------------------------------------


def test_config_files_and_resume_check(tmp_path):
    from swaqjax.config import TrainConfig, apply_overrides, to_dict

    cfg = TrainConfig()
    path = C.write_config(tmp_path, to_dict(cfg))
    text = path.read_text()
    assert text.startswith("{\n  ") and json.loads(text) == C.read_config(tmp_path)
    assert C.config_diff(to_dict(cfg), C.read_config(tmp_path)) == []  # tuples == JSON lists
    longer = apply_overrides(cfg, ["iterations=9000"])
    other = apply_overrides(cfg, ["ppo.learning_rate=3e-4", "env.terrain.num_levels=5", "iterations=7"])
    assert C.config_diff(to_dict(cfg), to_dict(longer)) == []
    assert C.config_diff(to_dict(cfg), to_dict(other)) == ["env.terrain.num_levels", "ppo.learning_rate"]
    assert C.config_diff({"a": 1}, {"a": 1, "b": {"c": 2}}, ignore=()) == ["b"]
    assert C.config_hash(to_dict(cfg)) == C.config_hash(to_dict(longer)) != C.config_hash(to_dict(other))
    C.check_resume_config(tmp_path, to_dict(longer))  # iterations may change
    with pytest.raises(ValueError) as e:
        C.check_resume_config(tmp_path, to_dict(other))
    msg = str(e.value)
    assert "ppo.learning_rate: saved 0.001, now 0.0003" in msg and "env.terrain.num_levels" in msg
    assert "config.json" in msg and "--run" in msg
    # a run saved before a field existed (its key missing from config.json): refused as it is,
    # resumable once the saved dict is completed with the defaults (what train does)
    old = to_dict(cfg)
    del old["ppo"]["lambda_rec"]
    C.write_config(tmp_path, old)
    with pytest.raises(ValueError, match="ppo.lambda_rec"):
        C.check_resume_config(tmp_path, to_dict(cfg))
    from swaqjax.config import from_dict
    complete = lambda saved: to_dict(from_dict(TrainConfig, saved))  # noqa: E731
    C.check_resume_config(tmp_path, to_dict(cfg), complete=complete)
    with pytest.raises(ValueError, match="ppo.learning_rate"):
        C.check_resume_config(tmp_path, to_dict(other), complete=complete)
    with pytest.raises(C.CheckpointError, match="no run config"):
        C.read_config(tmp_path / "nope")
    (tmp_path / "config.json").write_text("{oops")
    with pytest.raises(C.CheckpointError, match="not valid JSON"):
        C.read_config(tmp_path)


def test_config_hash_in_checkpoint_metadata(tmp_path):
    C.write_config(tmp_path, {"seed": 1, "iterations": 5})
    with C.Checkpointer(tmp_path, keep=1) as ck:
        ck.save(0, {"x": jnp.zeros(2)})
        assert ck.metadata(0)["config_hash"] == C.config_hash({"seed": 1, "iterations": 99})


# --------------------------------------------------------------------------------------
# Metrics
# --------------------------------------------------------------------------------------


def test_chunk_to_rows_nan_and_nesting():
    def body(c, x):
        return c, {"episode/return": x, "ppo/kl": x / 0.0, "reward": {"tracking_lin_vel": x * 2}}

    _, ms = jax.lax.scan(body, 0, jnp.array([0.0, 1.5, -2.0]))
    ms["terrain/max_level"] = jnp.array([1, 2, 3], jnp.int32)
    rows = M.chunk_to_rows(ms, first_iteration=10)
    assert [r["iteration"] for r in rows] == [10, 11, 12]
    assert rows[1]["episode/return"] == 1.5 and type(rows[1]["episode/return"]) is float
    assert rows[0]["ppo/kl"] is None and rows[1]["ppo/kl"] is None and rows[2]["ppo/kl"] is None  # nan, +inf, -inf
    assert rows[2]["reward/tracking_lin_vel"] == -4.0 and rows[2]["terrain/max_level"] == 3
    json.dumps(rows, allow_nan=False)
    with pytest.raises(ValueError, match="expected \\(K,\\)"):
        M.chunk_to_rows({"x": jnp.zeros((2, 2))}, 0)


def test_float32_metrics_are_written_as_their_shortest_decimal_and_read_back_exactly(tmp_path):
    rng = np.random.default_rng(0)
    values = np.concatenate([rng.standard_normal(2000) * 10.0 ** rng.integers(-30, 30, 2000),
                             [0.1, 1 / 3, 1e-40, 3.4e38, -0.0, 113.0]]).astype(np.float32)
    rows = M.chunk_to_rows({"x": jnp.asarray(values)}, first_iteration=0)
    path = tmp_path / "metrics.jsonl"
    with M.MetricsWriter(path, resume_from=0) as w:
        w.write(rows)
    back = np.array([r["x"] for r in M.read_metrics(path)], np.float32)
    np.testing.assert_array_equal(back, values)  # every float32 comes back bit for bit
    assert json.dumps(rows[-6]) == '{"iteration": 2000, "x": 0.1}'  # not 0.10000000149011612
    long = path.stat().st_size
    assert long < len("".join(json.dumps({"iteration": i, "x": float(v)}) + "\n" for i, v in enumerate(values)))
    host = 1 / 3  # a float64 value (a host timing) is not a float32: kept to the digit, as one too large for it
    assert M.shortest_float(host) == host and M._json_scalar(np.float64(host)) == host
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no overflow in a float32 cast
        assert M.shortest_float(1e300) == 1e300
    row = M.read_metrics(path)[7]  # a row read back and written again is the same line
    assert M.row_json(json.loads(M.row_json(row))) == M.row_json(row)


def test_metrics_writer_resume_truncation(tmp_path):
    path = tmp_path / "metrics.jsonl"
    rows = [{"iteration": i, "episode/return": float(i), "ppo/kl": math.nan if i == 3 else 0.01} for i in range(8)]
    with M.MetricsWriter(path, resume_from=0) as w:
        w.write(rows[:4])
        w.write(rows[4:])
    with open(path, "a") as f:
        f.write('{"iteration": 8, "episode/ret')  # crash mid-write
    assert [r["iteration"] for r in M.read_metrics(path)] == list(range(8))
    assert M.read_metrics(path)[3]["ppo/kl"] is None
    with M.MetricsWriter(path, resume_from=5) as w:  # resumed from the checkpoint of iteration 5
        assert [r["iteration"] for r in M.read_metrics(path)] == [0, 1, 2, 3, 4]
        w.write(rows[5:])
    uninterrupted = tmp_path / "ref.jsonl"
    with M.MetricsWriter(uninterrupted, resume_from=0) as w:
        w.write(rows)
    assert path.read_text() == uninterrupted.read_text()
    with M.MetricsWriter(path) as w:  # resume_from=None appends
        w.write([{"iteration": 8}])
    assert len(M.read_metrics(path)) == 9
    with pytest.raises(FileNotFoundError):
        M.read_metrics(tmp_path / "missing.jsonl")


def test_progress_line():
    out = io.StringIO()
    p = M.Progress(total=100, start=10, stream=out)
    p.update(19, [{"episode/return": 1.0, "terrain/mean_level": 2.0, "time/transitions_per_s": 2.5e6},
                  {"episode/return": 3.0, "terrain/mean_level": None}])
    p.update(99, {"episode/return": 5.0})
    p.close()
    lines = out.getvalue().splitlines()
    assert len(lines) == 2 and "\r" not in out.getvalue()
    assert "it  20/100" in lines[0] and "return     2.00" in lines[0] and "level  2.00" in lines[0]
    assert "2.50M trans/s" in lines[0] and "elapsed 0:00:00" in lines[0] and "ETA " in lines[0]
    assert "it 100/100" in lines[1] and "ETA 0:00:00" in lines[1]
    class Tty(io.StringIO):
        def isatty(self):
            return True

    tty = Tty()
    p = M.Progress(total=10, stream=tty)
    p.update(0, {"episode/return": 123456.0})
    p.update(1, {"episode/return": 1.0})
    p.close()
    assert tty.getvalue().count("\r") == 2 and tty.getvalue().endswith("\n") and tty.getvalue().count("\n") == 1
    assert M.format_hms(3725) == "1:02:05" and M.format_hms(float("nan")) == "-:--:--"


def test_progress_line_of_several_runs_gives_each_run_and_the_summed_rate():
    per_run = [[{"episode/return": 1.0, "terrain/mean_level": 2.0, "time/transitions_per_s": 1e6},
                {"episode/return": 3.0, "terrain/mean_level": 2.5, "time/transitions_per_s": 1e6}],
               [{"episode/return": -0.5, "terrain/mean_level": 0.25, "time/transitions_per_s": 1.5e6}],
               [{"episode/return": None, "time/transitions_per_s": 0.5e6}]]  # no episode ended, no level
    line = M.Progress(total=10, stream=io.StringIO()).line(1, per_run[0], seconds=1.0, per_run=per_run)
    assert "return 2.00/-0.50/- | level 2.25/0.25/- | 3.00M trans/s" in line and line.startswith("it  2/10")


def test_progress_eta_excludes_the_first_chunk(monkeypatch):
    clock = iter([0.0, 100.0, 110.0])  # created; first chunk (10 it.) took 100 s with compiling; then 10 s
    monkeypatch.setattr(M.time, "monotonic", lambda: next(clock))
    p = M.Progress(total=100, stream=io.StringIO())
    first = p.line(9, {})
    second = p.line(19, {})
    assert "ETA 0:15:00" in first  # 90 left at the only rate known yet, 0.1 it/s
    assert "ETA 0:01:20" in second and "elapsed 0:01:50" in second  # 80 left at the steady 1 it/s


def test_progress_eta_from_the_first_measured_iteration(monkeypatch):
    clock = iter([0.0, 200.0, 300.0])  # created; compile + iteration 1 done at 200 s; iteration 2 at 300 s
    monkeypatch.setattr(M.time, "monotonic", lambda: next(clock))
    p = M.Progress(total=6000, stream=io.StringIO())
    first = p.line(0, {}, seconds=98.0)  # the measured run time of iteration 1, compilation excluded
    assert "it    1/6000" in first and f"ETA {M.format_hms(5999 * 98.0)}" in first
    second = p.line(1, {}, seconds=102.0)
    assert f"ETA {M.format_hms(5998 * 100.0)}" in second and "elapsed 0:05:00" in second
    assert p.seconds_per_iteration() == pytest.approx(100.0)


def test_tensorboard_writer_round_trip(tmp_path):
    from tensorboardX.proto import event_pb2

    board = M.TensorBoardWriter.create(tmp_path)
    board.write([{"iteration": 0, "loss/total": 1.5, "episode/return": None, "note": "x"},
                 {"iteration": 1, "loss/total": 0.5, "episode/return": 3.0}])
    board.close()
    (path,) = tmp_path.glob("events.out.tfevents.*")
    data, pos, got = path.read_bytes(), 0, []
    while pos < len(data):
        (n,) = struct.unpack("<Q", data[pos:pos + 8])
        event = event_pb2.Event.FromString(data[pos + 12:pos + 12 + n])
        got += [(v.tag, event.step, v.simple_value) for v in event.summary.value]
        pos += n + 16
    assert got == [("loss/total", 0, 1.5), ("loss/total", 1, 0.5), ("episode/return", 1, 3.0)]


def test_orphaned_read_errors_of_a_failed_restore_are_dropped(tmp_path):
    import logging

    directory = tmp_path / "run" / "checkpoints"
    C._silence_orphaned_reads(directory)
    C._silence_orphaned_reads(directory)  # once per directory
    logger = logging.getLogger("asyncio")
    assert sum(isinstance(f, C._DropOrphanedReadErrors) for f in logger.filters) >= 1
    seen = []
    handler = logging.Handler()
    handler.emit = lambda record: seen.append(record.getMessage())
    logger.addHandler(handler)
    try:
        err = ValueError(f'DATA_LOSS: Error reading "{directory}/4/state/d/abc"')
        logger.error("Future exception was never retrieved\nfuture: <Future>", exc_info=(ValueError, err, None))
        other = ValueError("Error reading /somewhere/else")
        logger.error("Future exception was never retrieved\nfuture: <Future>", exc_info=(ValueError, other, None))
        logger.error("Task was destroyed but it is pending!")
    finally:
        logger.removeHandler(handler)
        for f in [f for f in logger.filters if isinstance(f, C._DropOrphanedReadErrors)]:
            logger.removeFilter(f)
    assert len(seen) == 2 and "Task was destroyed" in seen[1]  # only the read of this checkpoint is dropped


# --------------------------------------------------------------------------------------
# Plots
# --------------------------------------------------------------------------------------


def _synthetic_metrics(path: Path, n: int = 150, seed: int = 0, drop=()) -> Path:
    rng = np.random.default_rng(seed)
    rows = []
    for i in range(n):
        r = {
            "iteration": i,
            "episode/return": 20 * (1 - math.exp(-i / 40)) + rng.normal(),
            "episode/length": min(1000.0, 50 + 8 * i),
            "terrain/mean_level": 4 * i / n + 0.2 * rng.normal(),
            "terrain/max_level": float(min(9, i // 15)),
            "tracking/vx_error": 0.5 * math.exp(-i / 50),
            "loss/total": 1 / (1 + i) + 0.05 * rng.random(),
            "loss/policy": -0.01 * rng.random(),
            "loss/value": 2 / (1 + 0.1 * i),
            "loss/entropy": 5.0 - i / n,
            "loss/recon": 0.3 * math.exp(-i / 30),
            "recon/velocity": 0.1 * math.exp(-i / 30),
            "recon/observation": 0.1 * math.exp(-i / 40),
            "recon/height_scan": 0.1 * math.exp(-i / 20),
            "ppo/kl": 0.01 * (1 + rng.random()),
            "ppo/learning_rate": 1e-3 * (1 + 0.5 * math.sin(i / 10)),
            "time/transitions_per_s": 1e6 + 1e4 * rng.normal(),
            "time/iteration_s": 0.1,
        }
        for j, term in enumerate(("tracking_lin_vel", "tracking_ang_vel", "torques", "feet_height", "action_rate")):
            r[f"reward/{term}"] = (j + 1) * 0.01 * i / n + 0.005 * rng.normal()
        r["ppo/kl"] = None if i == 7 else r["ppo/kl"]
        for k in drop:
            r.pop(k, None)
        rows.append(r)
    with M.MetricsWriter(path, resume_from=0) as w:
        w.write(rows)
    return path


def test_a_saved_figure_is_a_palette_png_that_looks_like_the_plain_one(tmp_path):
    """save_figure stores a PNG with a 256-colour palette (a third of the bytes of a committed
    figure): every pixel within a few levels of matplotlib's own RGB render, lines, text and a
    colour map alike; another format is written by matplotlib as it is."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from PIL import Image

    fig, (a, b) = plt.subplots(1, 2, figsize=(6, 3))
    x = np.linspace(0, 10, 400)
    for k in range(6):
        a.plot(x, np.sin(x + k), label=f"run {k}")
    a.legend(fontsize=6)
    b.imshow(np.outer(np.linspace(0, 1, 50), np.linspace(1, 0, 80)), cmap="viridis")
    saved = P.save_figure(fig, tmp_path / "sub" / "fig.png", dpi=80)
    fig.savefig(tmp_path / "plain.png", dpi=80)
    assert P.save_figure(fig, tmp_path / "fig.pdf").read_bytes()[:4] == b"%PDF"
    plt.close(fig)
    img = Image.open(saved)
    assert img.mode == "P" and saved.stat().st_size < (tmp_path / "plain.png").stat().st_size
    ours = np.asarray(img.convert("RGB"), np.float64)
    plain = np.asarray(Image.open(tmp_path / "plain.png").convert("RGB"), np.float64)
    assert ours.shape == plain.shape
    err = np.abs(ours - plain)
    assert err.mean() < 1.0 and np.percentile(err, 99.9) < 24, (err.mean(), np.percentile(err, 99.9))


def test_plot_training_curves(tmp_path):
    mpath = _synthetic_metrics(tmp_path / "metrics.jsonl")
    paths = P.plot_training_curves(mpath, tmp_path / "plots", title="go1 swaq", smooth=10)
    assert [p.name for p in paths] == ["curves.png", "losses.png", "rewards.png"]
    for p in paths:
        assert p.is_file() and p.stat().st_size > 5000, p
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # missing keys: panels carry a note instead of failing
    sparse = _synthetic_metrics(tmp_path / "sparse.jsonl", n=30, drop=("terrain/mean_level", "loss/recon",
                                                                        "reward/tracking_lin_vel"))
    assert all(p.stat().st_size > 5000 for p in P.plot_training_curves(sparse, tmp_path / "sparse"))
    cmp = P.plot_comparison({"swaq": mpath, "mlp": sparse}, tmp_path / "cmp.png")
    assert cmp.stat().st_size > 5000
    empty = tmp_path / "empty.jsonl"
    empty.write_text("")
    with pytest.raises(ValueError, match="no rows"):
        P.plot_training_curves(empty, tmp_path / "x")
    # no episode ended yet: episode/return is there, all null; the panel says so (not "no such key")
    early = _synthetic_metrics(tmp_path / "early.jsonl", n=7)
    rows = M.read_metrics(early)
    with M.MetricsWriter(early, resume_from=0) as w:
        w.write([{**r, "episode/return": None} for r in rows])
    figs = P.training_figures(early)
    ret, level, track = figs["curves.png"].axes[:3]
    notes = [t.get_text() for t in ret.texts]
    assert any("no episode has ended yet" in t for t in notes) and not any("no 'episode" in t for t in notes)
    assert all(float(x).is_integer() for x in level.get_xticks())  # 7 iterations: whole-number ticks
    assert "/ s" in track.get_ylabel()
    assert all(ax.get_ylabel() == P.REWARD_UNIT for ax in figs["rewards.png"].axes if ax.lines)
    # an extra reward term at weight 0 (all zeros) gets no panel; one in use does, after the paper's
    extra = tmp_path / "extra.jsonl"
    with M.MetricsWriter(extra) as w:
        w.write([{**r, "reward/alive": 0.0, "reward/hip_pos": -0.1 * (1 + i)} for i, r in enumerate(rows)])
    titles = [ax.get_title() for ax in P.training_figures(extra)["rewards.png"].axes if ax.lines]
    assert "hip_pos" in titles and "alive" not in titles and titles[-1] == "hip_pos"
    s = P.smooth_curve(np.array([1.0, np.nan, 3.0, 5.0, 7.0]), 3)
    np.testing.assert_allclose(s, [1.0, 2.0, 4.0, 5.0, 7.0])
    np.testing.assert_allclose(P.smooth_curve(np.arange(10.0), 6), np.arange(10.0))  # no edge bias on a trend
