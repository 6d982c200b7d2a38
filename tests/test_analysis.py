"""swaqjax.analysis on a tiny run: the four CLIs from one recording, their JSON and figures, the
recording's invariants, the refusals, a planted first contact.

Cost: the run is not trained. Its checkpoint holds random actor parameters and a zero train state
of the right shapes (`_untrained_run`: nothing compiles), so the only compiled programs are the
recording's (one 50-step segment for 10 envs, ~20-40 s on a CPU) and the decoder-actor loop; the
module records once through the CLI and once more (the same program, cached) for the direct
checks.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import jax
import numpy as np
import pytest

from swaqjax import config as C
from swaqjax import train as T
from swaqjax.analysis import collect, contact, probes
from swaqjax.analysis.__main__ import main
from swaqjax.checkpoint import Checkpointer, write_config
from swaqjax.methods import get_method
from swaqjax.networks.swaq import deployed_params

ARGS = ["--levels", "1", "--episodes-per-tile", "2", "--seconds", "2"]
SPEC = collect.CollectSpec(levels="1", episodes_per_tile=2, seconds=2.0)
LAYERS = ["trunk", "hidden1", "hidden2"]


def _fill(a: jax.ShapeDtypeStruct, key: jax.Array) -> jax.Array | np.ndarray:
    if jax.dtypes.issubdtype(a.dtype, jax.dtypes.prng_key):
        return jax.random.split(key, a.shape) if a.shape else key
    return np.zeros(a.shape, a.dtype)


def _untrained_run(cfg: C.TrainConfig, path: Path) -> Path:
    """A run dir whose checkpoint 0 holds random (N(0, 0.1^2)) actor and critic parameters and a
    zero train state of the right shapes (NumPy: no JAX program runs)."""
    tr = T.build_trainer(cfg, devices=jax.devices()[:1])
    key = jax.random.key(cfg.seed)
    abstract = jax.eval_shape(lambda: T.checkpoint_view(T.init_state(tr, key)))
    state = jax.tree.map(lambda a: _fill(a, key), abstract)
    rng = np.random.default_rng(0)
    params = jax.tree.map(lambda a: (0.1 * rng.normal(size=a.shape)).astype(a.dtype), abstract.params)
    state = state.replace(params=params)
    cfg_dict = C.to_dict(cfg)
    write_config(path, cfg_dict)
    with Checkpointer(path, keep=2, config=cfg_dict) as ckpt:
        ckpt.save(0, state)
    return path


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory) -> Path:
    run = _untrained_run(C.preset("go1", name="smoke"), tmp_path_factory.mktemp("analysis") / "run")
    yield run
    collect.clear_cache()


@pytest.fixture(scope="module")
def cli(run_dir) -> dict:
    """The `all` CLI's reports, read back from disk."""
    assert main(["all", "--run", str(run_dir), *ARGS]) == 0
    out = run_dir / "analysis"
    return {name: json.loads((out / f"{name}.json").read_text()) for name in ("probes", "terrain", "rollout", "contact")}


@pytest.fixture(scope="module")
def recorded(run_dir, cli):
    session = collect.open_run(run_dir, spec=SPEC)
    return session, collect.record(session)


def test_every_analysis_writes_its_json_and_figures(cli, run_dir):
    for name, report in cli.items():
        assert report["schema"] == f"swaqjax.analysis.{name}/1"
        assert report["checkpoint"] == 0 and report["method"] == "swaq" and report["robot"] == "go1"
        assert report["settings"]["num_envs"] == 10 and report["settings"]["steps"] == 100
        assert report["plots"], name
        for png in report["plots"]:
            assert Path(png).parent == run_dir / "analysis" and Path(png).stat().st_size > 4_000, png  # palette PNGs (plots.save_figure)
    assert [Path(p).name for p in cli["terrain"]["plots"]] == ["terrain_stairs_up.png", "terrain_stairs_down.png"]


def test_probes_report(cli):
    p = cli["probes"]
    assert [layer["name"] for layer in p["layers"]] == LAYERS and p["action_layer"] == "hidden2"
    assert [layer["dim"] for layer in p["layers"]] == [256, 256, 128]
    train, test = set(p["split"]["train_envs"]), set(p["split"]["test_envs"])
    assert not train & test and train | test == set(range(10)) and len(test) == 5  # one of two per tile
    assert p["split"]["samples_train"] + p["split"]["samples_test"] <= 100 * 10
    for layer in LAYERS:
        got = p["results"][layer]
        assert set(got) == {"ground_truth", "reconstructed"}
        assert set(got["ground_truth"]) == set(p["targets"]["robot"] + p["targets"]["terrain"])
        prev = got["ground_truth"]["prev_action"]
        assert prev["dims"] == 12 and prev["r2"] <= 1.0 and prev["lambda"] > 0
    # the decoder is an ELU MLP of the trunk: its output is nearly linear in the trunk at a random init
    assert p["results"]["trunk"]["reconstructed"]["observation"]["r2"] > 0.9


def test_rollout_report(cli):
    r = cli["rollout"]
    assert r["starts"] == [50] and len(r["horizon_s"]) == 50
    assert sum(t["windows"] for t in r["per_type"].values()) > 0
    for per_type in (t for t in r["per_type"].values() if t["windows"]):
        for comp in per_type["components"].values():
            # the first open-loop prediction is the recorded reconstruction (same carry, same real o_t)
            assert comp["open_loop_rmse"][0] == pytest.approx(comp["teacher_forced_rmse"][0], rel=1e-5)


def test_terrain_and_contact_reports(cli):
    for traj in cli["terrain"]["trajectories"].values():
        assert traj["level"] == 1 and traj["step_height"] > 0
        assert len(traj["rmse"]) == traj["steps"] and traj["mean_rmse"] > 0
    c = cli["contact"]
    assert c["searched"] == [0, 1] and c["weight_N"] > 50  # the stairs-up envs of level 1; a ~12 kg Go1
    assert c["thresholds"]["force_N"] == pytest.approx(0.3 * c["weight_N"])


def test_recording_matches_the_deployed_policy(recorded):
    session, rec = recorded
    assert list(rec.features) == LAYERS and rec.target.shape == (100, 10, 237) and rec.recon.shape == (100, 10, 237)
    assert rec.first[0].all() and rec.foot_force.shape == (100, 10, 4, 3)
    # the deployed path (no decoder params) gives the recorded activations at the first step
    a_carry, obs, first = rec.snapshots[0]
    _, out = session.actor.apply(deployed_params(session.params), a_carry, obs[None], first[None], method="policy")
    for k in LAYERS:
        np.testing.assert_allclose(np.asarray(out.features[k][0]), rec.features[k][0], rtol=1e-5, atol=1e-6)


def test_planted_contact_is_found(recorded, tmp_path):
    session, rec = recorded
    force, edge = rec.foot_force.copy(), rec.foot_edge.copy()
    env, step, foot = 1, 30, 2
    edge[:, env] = 0.0
    force[step, env, foot] = [300.0, 0.0, 50.0]
    edge[step, env, foot] = 0.8 * session.tiles.step_height[env]
    planted = dataclasses.replace(rec, foot_force=force, foot_edge=edge, done=np.zeros_like(rec.done))
    report = contact.run_contact(session, planted, tmp_path)
    assert [(e["env"], e["t_c_s"], e["foot"]) for e in report["events"]] == [(env, step * rec.dt, "RR_foot")]
    ex = report["example"]
    assert ex["env"] == env and ex["force_xy"][25][foot] == pytest.approx(300.0)  # t_c at index before_s / dt
    assert (tmp_path / "contact.png").stat().st_size > 10_000


def test_methods_without_a_decoder(recorded, run_dir, tmp_path, capsys):
    session, rec = recorded
    mlp_like = dataclasses.replace(session, method=get_method("swaq_no_recon"))
    report = probes.run_probes(mlp_like, dataclasses.replace(rec, recon=rec.recon[..., :0]), folds=2)
    assert set(report["results"]["hidden2"]) == {"ground_truth"}
    probes.plot_probes(report, tmp_path / "probes.png")  # "no decoder" panels
    cfg = json.loads((run_dir / "config.json").read_text())
    other = tmp_path / "mlp_run"
    write_config(other, {**cfg, "method": "mlp"})
    for name in ("terrain", "rollout", "contact"):
        assert main([name, "--run", str(other)]) == 2
        err = capsys.readouterr().err
        assert err.startswith("error: the ") and "method 'mlp' has no decoder" in err and "Traceback" not in err


def test_compare_and_cli_errors(cli, run_dir, tmp_path, capsys):
    out = tmp_path / "cmp.png"
    assert main(["compare", "--runs", str(run_dir), str(run_dir), "--out", str(out)]) == 0
    assert out.stat().st_size > 4_000
    assert main(["compare", "--runs", str(tmp_path)]) == 2
    assert "run python -m swaqjax.analysis probes" in capsys.readouterr().err
    assert main(["probes", "--run", str(tmp_path / "nope")]) == 2
    assert "does not exist" in capsys.readouterr().err
    assert main(["probes", "--run", str(run_dir), "--levels", "9"]) == 2
    assert "levels 0..3" in capsys.readouterr().err
    assert main(["terrain", "--run", str(run_dir), "--levels", "1", "--level", "2"]) == 2
    assert "--level 2: not among the recorded levels [1]" in capsys.readouterr().err
