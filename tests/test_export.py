"""swaqjax.export and the ONNX graphs: the policy folder of a run, the contract, parity with JAX.

The deployed path only is exported; every actor kind's graph is run by onnxruntime against the
flax module on the same observation streams (with per-env episode resets); the 500-step parity
of the exported tiny SWAQ policy is measured closed-loop, on the observations of a plain-MuJoCo
rollout that onnxruntime drives (tests/conftest.py: `tiny_policy`).
"""

from __future__ import annotations

import json

import jax
import jax.numpy as jnp
import numpy as np
import onnx
import pytest

from swaqjax import config as C
from swaqjax.deploy import bundle
from swaqjax.deploy.contract import ContractError, read_contract, term_slices, validate_contract
from swaqjax.deploy.jax_policy import actor_module, load_policy_folder
from swaqjax.deploy.onnx_graph import build_onnx, carry_to_onnx
from swaqjax.export import PARITY_TOL, main, reference_program, run_jax
from swaqjax.networks import DWAQActor, MLPActor, RecurrentActor, TransformerActor, deployed_params
from swaqjax.robots import get_robot
from conftest import random_like

D, A = 47, 12
ACTORS = {
    "lstm": RecurrentActor(num_actions=A, target_dim=20, lstm_size=16, trunk_size=16, head_sizes=(16, 8),
                           decoder_sizes=(8,)),
    "mlp": MLPActor(num_actions=A, sizes=(16, 8)),
    "dwaq": DWAQActor(num_actions=A, input_dim=D, obs_dim=D, history=4, latent_dim=3, encoder_sizes=(16, 8),
                      decoder_sizes=(8,), actor_sizes=(16, 8)),
    "transformer": TransformerActor(num_actions=A, input_dim=D, context=5, dim=8, layers=2, heads=2, mlp=16,
                                    head_sizes=(8,)),
}


def _variables(actor, batch: int, seed: int = 1) -> dict:
    """Random variables of the actor's shapes (every leaf, so no bias or norm stays at 0 / 1)."""
    abstract = jax.eval_shape(lambda: actor.init({"params": jax.random.key(0), "latent": jax.random.key(1)},
                                                 actor.initialize_carry(batch), jnp.zeros((1, batch, D)),
                                                 jnp.ones((1, batch), bool)))
    return jax.tree.map(jnp.asarray, random_like(abstract, np.random.default_rng(seed)))


@pytest.mark.parametrize("kind", list(ACTORS))
def test_graph_matches_flax_module(kind):
    """onnxruntime on the graph == the JAX deployed path, step by step with the carry fed back,
    for 3 envs of which one restarts its episode midway (its carry is zeroed there); the carry
    outputs after the last step are the module's own carry."""
    actor, T, B = ACTORS[kind], 30, 3
    variables = deployed_params(_variables(actor, B))
    model, carry = build_onnx(kind, actor, variables, D)
    onnx.checker.check_model(model, full_check=True)
    rng = np.random.default_rng(0)
    obs = rng.normal(size=(T, B, D)).astype(np.float32)
    resets = np.zeros((T, B), bool)
    resets[0], resets[11, 1] = True, True

    session = bundle.onnx_session(model.SerializeToString())
    feeds = {c["input"]: np.zeros((B, *c["shape"]), np.float32) for c in carry}
    got = []
    for x, r in zip(obs, resets):
        for v in feeds.values():
            v[r] = 0.0
        out = dict(zip([o.name for o in session.get_outputs()], session.run(None, {"obs": x, **feeds})))
        got.append(out["action"])
        feeds = {c["input"]: out[c["output"]].copy() for c in carry}
    jax_carry, want = jax.jit(lambda v, o, r: actor.apply(v, actor.initialize_carry(B), o, r, method="policy"))(
        variables, jnp.asarray(obs), jnp.asarray(resets))
    want = np.asarray(want.mean)
    assert np.abs(want).max() > 0.1  # the comparison is not between zeros
    np.testing.assert_allclose(np.stack(got), want, atol=1e-5, rtol=0)
    for name, value in carry_to_onnx(kind, jax_carry).items():
        np.testing.assert_allclose(feeds[name], value, atol=1e-5, rtol=0)
    if kind == "transformer":  # the real-observation count saturates at the context (5)
        np.testing.assert_array_equal(feeds["length_in"], [5, 5, 5])


def test_training_only_parameters_refused():
    actor = ACTORS["lstm"]
    with pytest.raises(ValueError, match="training-only"):
        build_onnx("lstm", actor, _variables(actor, 1), D)


def test_policy_folder_of_a_run(tiny_run, tiny_policy):
    folder = bundle.check_folder(tiny_policy)
    contract = read_contract(folder)
    cfg = C.from_dict(C.TrainConfig, json.loads((tiny_run / "config.json").read_text()))
    robot = get_robot("go1")
    assert contract["robot"] == "go1" and contract["method"] == "swaq" and contract["actor"] == "lstm"
    assert contract["source"]["checkpoint"] == 0 and contract["source"]["run"] == str(tiny_run)
    assert contract["source"]["parity"]["steps"] == 500
    assert contract["source"]["parity"]["max_abs_action_diff"] <= PARITY_TOL

    # the controller's facts are the robot's and the run's
    act, pd, timing, gait = contract["action"], contract["pd"], contract["timing"], contract["gait"]
    assert act["joint_names"] == list(robot.joint_names) and act["default_pose"] == list(robot.default_pose)
    assert act["scale"] == robot.action_scale and act["clip"] == 10.0
    assert (pd["kp"], pd["kd"], pd["torque_limit"]) == (list(robot.kp), list(robot.kd), list(robot.effort_limit))
    assert timing == {"control_dt": 0.02, "physics_dt": 0.005, "substeps": 4}
    assert gait["period"] == robot.gait_period and gait["offsets"] == list(robot.gait_offsets)
    assert contract["commands"]["scale"] == list(cfg.env.noise.scale_command)
    assert contract["carry"] == [
        {"input": "h_in", "output": "h_out", "shape": [16], "dtype": "float32",
         "description": contract["carry"][0]["description"]},
        {"input": "c_in", "output": "c_out", "shape": [16], "dtype": "float32",
         "description": contract["carry"][1]["description"]}]
    # the observation layout is the env's: 9 + 3 nj + 2 entries, in its order
    sl = term_slices(contract)
    assert contract["observation"]["size"] == 9 + 3 * 12 + 2
    assert list(sl) == ["base_ang_vel", "projected_gravity", "command", "joint_pos", "joint_vel", "last_action",
                        "gait_phase"]
    assert sl["joint_pos"] == slice(9, 21) and sl["gait_phase"] == slice(45, 47)

    # only the deployed parameters are shipped, and the ONNX holds exactly them
    params = bundle.load_params(folder)["params"]
    assert "lstm" in params and not any(k.startswith(("decoder_", "logvar_")) for k in params)
    model = onnx.load(str(folder / bundle.ONNX_FILE))
    weights = sum(int(np.prod(t.dims)) for t in model.graph.initializer if t.data_type == onnx.TensorProto.FLOAT)
    assert weights == contract["source"]["params_deploy"] - 12  # every deployed weight but log_std (the mean is the action)
    meta = {p.key: p.value for p in model.metadata_props}
    assert meta["robot"] == "go1" and meta["checkpoint"] == "0"

    # eval --policy reads the same weights back, shape-checked against the run config
    cfg2, variables, contract2 = load_policy_folder(folder)
    assert cfg2 == cfg and contract2 == contract
    assert jax.tree.structure(variables) == jax.tree.structure(jax.tree.map(jnp.asarray, {"params": params}))


def test_closed_loop_parity_500_steps(tiny_policy):
    """500 control steps of plain MuJoCo driven by onnxruntime (two episodes: the carry restarts
    at step 250); the JAX deployed path on the same observations gives the same actions."""
    from swaqjax.sim2sim import Sim2SimConfig, Trace, simulate

    trace = Trace()
    simulate(tiny_policy, cfg=Sim2SimConfig(seconds=5.0, episodes=2), trace=trace)
    t = trace.arrays()
    assert t["obs"].shape == (500, 47) and np.flatnonzero(t["first"]).tolist() == [0, 250]
    cfg, variables, _ = load_policy_folder(tiny_policy)
    _, actor, _ = actor_module(cfg)
    want = run_jax(actor, variables, t["obs"][:, None], t["first"][:, None])[:, 0]
    diff = float(np.max(np.abs(t["actions"] - want)))
    assert diff <= PARITY_TOL, diff
    assert np.abs(want).max() > 0.05 and np.ptp(t["obs"][:, 45]) > 1.0  # real actions, a moving gait clock


def test_reexport_from_a_policy_folder(tiny_policy, tmp_path, capsys):
    assert main(["--policy", str(tiny_policy), "--out", str(tmp_path / "again"), "--parity-steps", "20"]) == 0
    assert "max abs action difference" in capsys.readouterr().out
    a, b = onnx.load(str(tiny_policy / bundle.ONNX_FILE)), onnx.load(str(tmp_path / "again" / bundle.ONNX_FILE))
    assert [t.raw_data for t in a.graph.initializer] == [t.raw_data for t in b.graph.initializer]
    assert read_contract(tmp_path / "again")["source"]["reexported_from"] == str(tiny_policy)


def test_errors(tmp_path, tiny_policy, capsys):
    assert main(["--run", str(tmp_path / "nope"), "--out", str(tmp_path / "x")]) == 2
    assert capsys.readouterr().err.startswith("error: run directory")
    assert main(["--policy", str(tmp_path), "--out", str(tmp_path / "x")]) == 2
    assert "lacks policy.onnx" in capsys.readouterr().err
    contract = read_contract(tiny_policy)
    with pytest.raises(ContractError, match="pd.kp has 11 entries"):
        validate_contract({**contract, "pd": {**contract["pd"], "kp": contract["pd"]["kp"][:11]}})
    with pytest.raises(ContractError, match="schema"):
        validate_contract({**contract, "schema": "swaqjax.policy/0"})
    (tmp_path / "policy.json").write_text("{not json")
    with pytest.raises(ContractError, match="not valid JSON"):
        read_contract(tmp_path)


def test_onnx_policy_batch_and_reset(tiny_policy):
    """OnnxPolicy keeps one carry per batch row; reset(which) zeroes only those rows."""
    one, two = bundle.OnnxPolicy(tiny_policy), bundle.OnnxPolicy(tiny_policy, batch=2)
    rng = np.random.default_rng(0)
    xs = rng.normal(size=(3, 47)).astype(np.float32)
    for x in xs:
        a1, a2 = one.step(x), two.step(np.stack([x, x]))
    np.testing.assert_allclose(a2, np.stack([a1, a1]), atol=1e-6)
    two.reset(np.array([True, False]))
    fresh = bundle.OnnxPolicy(tiny_policy).step(xs[0])
    a2 = two.step(np.stack([xs[0], xs[0]]))
    np.testing.assert_allclose(a2[0], fresh, atol=1e-6)  # row 0 starts over
    assert np.abs(a2[1] - fresh).max() > 1e-4  # row 1 remembers


@pytest.mark.parametrize("kind", ["lstm", "dwaq"])
def test_jax_reference_asks_for_float32_products(kind):
    """The JAX side of the parity is lowered with every product at HIGHEST precision, so that on
    a GPU (whose default float32 product is TF32) it is not 1e-2 away from onnxruntime's float32:
    a DWAQ and a Transformer kept on an H100 failed the parity at 1.3e-2 / 3.4e-3 before."""
    actor, T, B = ACTORS[kind], 4, 2
    variables = deployed_params(_variables(actor, B))
    obs, resets = np.zeros((T, B, D), np.float32), np.zeros((T, B), bool)
    text = reference_program(actor, variables, obs, resets).as_text()
    dots = [line for line in text.splitlines() if "dot_general" in line]
    assert dots and all("HIGHEST" in line for line in dots), dots[:2]
