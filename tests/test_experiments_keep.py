"""Kept runs without training: the params file and the gzipped metrics round-trip (and the same
content gives the same bytes), the cut keys cover what the report reads, unfinished runs are
refused. (A real run kept and reported from both places: tests/test_experiments_grid.py.)"""

from __future__ import annotations

import shutil

import numpy as np
import pytest

from swaqjax import config as C
from swaqjax.checkpoint import Checkpointer, CheckpointError, write_config
from swaqjax.deploy import bundle
from swaqjax.experiments import keep as K
from swaqjax.experiments import outcomes as O
from swaqjax.experiments import runs as R
from swaqjax.metrics import MetricsWriter, keep_rows_before, read_metrics

VARIABLES = {"params": {"lstm": {"w_ih": np.arange(6, dtype=np.float32).reshape(2, 3),
                                 "b": np.array([1.5], np.float32)},
                        "log_std": np.full(3, -0.5, np.float32)}}


def test_params_file_round_trips_with_reproducible_bytes(tmp_path):
    a, b = bundle.params_bytes(VARIABLES), bundle.params_bytes(VARIABLES)
    assert a == b
    (tmp_path / bundle.PARAMS_FILE).write_bytes(a)
    with np.load(tmp_path / bundle.PARAMS_FILE) as z:
        assert sorted(z.files) == ["params/log_std", "params/lstm/b", "params/lstm/w_ih"]
        back = bundle.unflatten_params({k: z[k] for k in z.files})
    for key, arr in bundle.flatten_params(VARIABLES).items():
        got = bundle.flatten_params(back)[key]
        assert got.dtype == np.float32 and got.shape == arr.shape
        np.testing.assert_array_equal(got, arr)
    with pytest.raises(ValueError, match="contains '/'"):
        bundle.flatten_params({"a/b": np.zeros(1)})


def test_gz_metrics_round_trip_keep_only_the_listed_keys(tmp_path):
    rows = [{"iteration": i, "terrain/mean_level": 0.1 * i, "episode/return": None if i == 0 else 1.0 / 3,
             "reward/feet_slide": -0.2, "time/iteration_s": 0.5, "policy/action_std/knee_joint": 1.5}
            for i in range(5)]
    cut = K.cut_rows(rows)
    assert all("reward/feet_slide" not in r for r in cut) and cut[0]["episode/return"] is None
    assert list(cut[1]) == [k for k in K.KEPT_KEYS if k in rows[1]] + ["policy/action_std/knee_joint"]
    a, b = K.write_gz_metrics(tmp_path / "a.gz", cut), K.write_gz_metrics(tmp_path / "b.gz", cut)
    assert a.read_bytes() == b.read_bytes()
    assert R.read_gz_metrics(a) == cut
    assert set(O.OUTCOME_KEYS) <= set(K.KEPT_KEYS)  # the report reads nothing that is cut


def test_keep_refuses_a_run_that_has_not_finished(tmp_path):
    with pytest.raises(FileNotFoundError, match="does not exist"):
        K.keep_run(tmp_path / "nope", tmp_path / "results")
    run = tmp_path / "go1_swaq_s0"
    write_config(run, C.to_dict(C.preset("go1", name="smoke")))  # 4 iterations
    with MetricsWriter(run / R.METRICS_FILE, resume_from=0) as w:
        w.write([{"iteration": 0}, {"iteration": 1}])
    with pytest.raises(ValueError, match="no checkpoint yet"):
        K.keep_run(run, tmp_path / "results")
    with Checkpointer(run, keep=2) as ck:
        ck.save(2, {"x": np.zeros(1, np.float32)})
    with pytest.raises(ValueError, match=r"has not finished \(latest checkpoint 2 of 4 iterations\).*--allow-unfinished"):
        K.keep_run(run, tmp_path / "results")
    assert not (tmp_path / "results").exists()


def test_restore_needs_a_resume_pack_and_checks_what_it_unpacks(tmp_path):
    run = tmp_path / "runs" / "go1_swaq_s0"
    write_config(run, C.to_dict(C.preset("go1", name="smoke")))
    with MetricsWriter(run / R.METRICS_FILE, resume_from=0) as w:
        w.write([{"iteration": i} for i in range(4)])
    with Checkpointer(run, keep=2) as ck:
        ck.save(2, {"x": np.arange(3, dtype=np.float32)})
        ck.save(3, {"x": np.ones(3, np.float32)})
    kept = tmp_path / "results" / "go1" / run.name
    kept.mkdir(parents=True)
    (kept / R.KEPT_MANIFEST).write_text('{"run": "go1_swaq_s0", "checkpoint": 2, "resume": null}')
    with pytest.raises(FileNotFoundError, match="kept without its checkpoint.*keep --resumable"):
        K.restore_run(kept, tmp_path / "elsewhere")
    # a pack of checkpoint 2 (the fake run's own, as `portable_copy` writes a real run's), and the rows before it
    fake = tmp_path / "pack" / run.name
    shutil.copytree(run, fake)
    keep_rows_before(fake / R.METRICS_FILE, 2)
    with Checkpointer(fake, keep=2) as ck:
        ck.delete(3)
    a, b = K.tar_dir(fake, kept / R.RESUME_FILE), K.tar_dir(fake, tmp_path / "b.tar.xz")
    assert a.read_bytes() == b.read_bytes()  # no owners or times in it
    (kept / R.KEPT_MANIFEST).write_text('{"run": "go1_swaq_s0", "checkpoint": 2, "resume": {"checkpoint": 2}}')
    moved = kept / R.RESUME_FILE
    moved.rename(tmp_path / "moved.tar.xz")  # a pack moved out of the tree says where it is
    with pytest.raises(FileNotFoundError, match=r"kept resumable at 2.*restore_kept.sh COMMIT .*git log"):
        K.restore_run(kept, tmp_path / "elsewhere")
    (tmp_path / "moved.tar.xz").rename(moved)
    dest = K.restore_run(kept, tmp_path / "elsewhere", log=lambda s: None)
    assert [r["iteration"] for r in read_metrics(dest / R.METRICS_FILE)] == [0, 1]
    assert R.checkpoint_iterations(dest) == [2]
    with Checkpointer(dest, keep=2) as ck:
        np.testing.assert_array_equal(ck.restore({"x": np.zeros(3, np.float32)})["x"], np.arange(3))
    # the source run is at 3 already; a copy behind the pack is replaced only with force
    with pytest.raises(FileExistsError, match="already has checkpoint 3 .*nothing to restore"):
        K.restore_run(kept, tmp_path / "runs")
    behind = tmp_path / "behind" / run.name
    behind.mkdir(parents=True)
    with pytest.raises(FileExistsError, match="exists \\(no checkpoint, the kept one is 2\\).*--force"):
        K.restore_run(kept, tmp_path / "behind")
    assert R.checkpoint_iterations(K.restore_run(kept, tmp_path / "behind", force=True, log=lambda s: None)) == [2]
    # a pack whose checkpoint is not the manifest's is refused, and nothing is left behind
    (kept / R.KEPT_MANIFEST).write_text('{"run": "go1_swaq_s0", "checkpoint": 3, "resume": {"checkpoint": 3}}')
    with pytest.raises(CheckpointError, match="should hold checkpoint 3 but holds \\[2\\]"):
        K.restore_run(kept, tmp_path / "third")
    assert sorted(p.name for p in (tmp_path / "third").iterdir()) == []
