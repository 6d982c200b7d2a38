"""Export a trained policy for deployment: `python -m swaqjax.export --run DIR [--checkpoint N] --out DIR`.

Writes a policy folder (swaqjax/deploy/bundle.py): the DEPLOYED path only -- the actor's
`policy` on `deployed_params(params)`, so no decoder or other training-only part -- as ONNX
(one control step per call, the carry as explicit inputs and outputs: the LSTM's (h, c), or the
history window of `dwaq` / `transformer`), its parameters (params.npz), the run's config and the
controller contract policy.json (observation layout and scales, joint order, default pose,
action scale, PD gains, torque limits, time steps, gait clock, commands, carry shapes).

Every method is exported: the four actor kinds (lstm, mlp, dwaq, transformer) are pure
functions of (observation, carry). `lstm_heightmap` reads the privileged height scan, which its
contract describes; a robot has no such sensor, so it is for simulation only.

Before writing, the ONNX graph is run with onnxruntime against the JAX policy on a synthetic
observation stream (`--parity-steps`, default 500, with an episode reset half way); a max abs
action difference above PARITY_TOL (1e-4) is an error. The numbers go into policy.json
(`source.parity`).

    python -m swaqjax.export --run runs/go1_swaq --out policies/go1_swaq            # latest checkpoint
    python -m swaqjax.export --run runs/go1_swaq --checkpoint 3000 --out /tmp/go1_3000
    python -m swaqjax.export --policy policies/go1_swaq --out /tmp/again             # rebuild from params.npz
"""

from __future__ import annotations

import argparse
import datetime
import sys
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

import jax
import jax.numpy as jnp
import numpy as np

from swaqjax import __version__
from swaqjax import config as C
from swaqjax.checkpoint import CheckpointError, config_hash
from swaqjax.deploy import bundle
from swaqjax.deploy.contract import ContractError, build_contract
from swaqjax.deploy.jax_policy import actor_module, check_variables, load_policy_folder
from swaqjax.deploy.onnx_graph import OPSET, build_onnx, io_spec
from swaqjax.env.backend import with_default_impl
from swaqjax.networks.swaq import deployed_params, is_training_only_name
from swaqjax.robots import get_robot

PARITY_TOL = 1e-4  # max abs action difference onnxruntime vs JAX
REFERENCE_PRECISION = "highest"  # the JAX side of the parity: float32 products on a GPU too (not TF32)
DEFAULT_PARITY_STEPS = 500


def synthetic_stream(steps: int, dim: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """(obs [T, 1, D], resets [T, 1]): N(0, 1) observations around slow sinusoids, resets at 0 and T/2."""
    rng = np.random.default_rng(seed)
    t = np.arange(steps)[:, None]
    phase = rng.uniform(0, 2 * np.pi, dim)
    obs = np.sin(2 * np.pi * t / 50.0 + phase) + rng.normal(size=(steps, dim))
    resets = np.zeros((steps, 1), bool)
    resets[0] = resets[steps // 2] = True
    return obs[:, None].astype(np.float32), resets


def run_onnx(session: Any, carry: Sequence[dict], obs: np.ndarray, resets: np.ndarray) -> np.ndarray:
    """Actions [T, B, A] of an onnxruntime session stepped through obs [T, B, D], zeroing the
    carry of the envs where resets [T, B] holds before their step."""
    n = obs.shape[1]
    feeds = {c["input"]: np.zeros((n, *c["shape"]), np.float32) for c in carry}
    names = ["action"] + [c["output"] for c in carry]
    actions = []
    for x, r in zip(obs, resets):
        for v in feeds.values():
            v[r] = 0.0
        out = session.run(names, {"obs": x, **feeds})
        actions.append(out[0])
        feeds = {c["input"]: o.copy() for c, o in zip(carry, out[1:])}
    return np.stack(actions)


def reference_program(actor: Any, variables: Any, obs: np.ndarray, resets: np.ndarray) -> Any:
    """The JAX deployed path over obs [T, B, D] as one lowered program (`.compile()` runs it),
    its products at REFERENCE_PRECISION whatever the backend's default: on a GPU, XLA's default
    float32 product is TF32 (10-bit mantissa), which moved a DWAQ's actions 1.3e-2 from
    onnxruntime's float32 (twenty-ninth session), 100 x PARITY_TOL."""
    def policy(v, o, r):
        return actor.apply(v, actor.initialize_carry(o.shape[1]), o, r, method="policy")[1].mean

    with jax.default_matmul_precision(REFERENCE_PRECISION):
        return jax.jit(policy).lower(variables, jnp.asarray(obs), jnp.asarray(resets))


def run_jax(actor: Any, variables: Any, obs: np.ndarray, resets: np.ndarray) -> np.ndarray:
    """Actions [T, B, A] of the JAX deployed path on the same stream (one `policy` call over T),
    at float32 precision on every backend (`reference_program`)."""
    lowered = reference_program(actor, variables, obs, resets)
    return np.asarray(lowered.compile()(variables, jnp.asarray(obs), jnp.asarray(resets)))


def parity(actor: Any, variables: Any, onnx_bytes: bytes, carry: Sequence[dict], in_dim: int,
           steps: int = DEFAULT_PARITY_STEPS, seed: int = 0) -> dict:
    """onnxruntime vs JAX on `synthetic_stream(steps)`: {steps, max_abs_action_diff, max_abs_action, stream}."""
    session = bundle.onnx_session(onnx_bytes)
    obs, resets = synthetic_stream(steps, in_dim, seed)
    a_onnx, a_jax = run_onnx(session, carry, obs, resets), run_jax(actor, variables, obs, resets)
    return {"steps": int(steps), "max_abs_action_diff": float(np.max(np.abs(a_onnx - a_jax))),
            "max_abs_action": float(np.max(np.abs(a_jax))),
            "stream": f"synthetic: N(0, 1) around sinusoids, seed {seed}, episode resets at steps 0 and {steps // 2}"}


def _param_count(tree: Any) -> int:
    return int(sum(np.size(x) for x in jax.tree.leaves(tree)))


def readme(contract: dict, folder: Path) -> str:
    """The policy folder's README.md text: where it came from and the commands that run `folder`."""
    s, p = contract["source"], contract["source"]["parity"]
    return "\n".join([
        f"# {contract['robot']} / {contract['method']} policy",
        "",
        f"Exported by `python -m swaqjax.export` (swaqjax {s['swaqjax']}) from `{s.get('run')}` checkpoint "
        f"{s.get('checkpoint')}: the deployed {contract['actor']} actor only ({s['params_deploy']:,} parameters; "
        f"{s['params_removed']:,} training-only parameters dropped).",
        "",
        f"- `policy.onnx`: one control step per call (opset {contract['model']['opset']}); inputs "
        + ", ".join(f"`{i['name']}` {i['shape']}" for i in contract["model"]["inputs"])
        + "; outputs " + ", ".join(f"`{o['name']}`" for o in contract["model"]["outputs"]) + ".",
        "- `policy.json`: the controller contract (observation layout, joints, PD, time steps, gait clock, "
        "commands, carry); docs/TRAINING.md, \"Deploying a policy\".",
        "- `params.npz`, `config.json`: the same weights for JAX and the training config (`swaqjax.eval --policy`).",
        "",
        f"Parity onnxruntime vs JAX over {p['steps']} steps: max abs action difference {p['max_abs_action_diff']:.2e}.",
        "",
        "```bash",
        f"python -m swaqjax.sim2sim --policy {folder} --scene flat --command 0.5 0 0 --seconds 10",
        f"python -m swaqjax.sim2sim --policy {folder} --robustness --out runs/{folder.name}_robustness",
        f"python -m swaqjax.eval --policy {folder}",
        "```",
        "",
    ])


def export(cfg: C.TrainConfig, actor_vars: Mapping[str, Any], out: Path | str, source: dict,
           parity_steps: int = DEFAULT_PARITY_STEPS, log: Callable[[str], Any] = lambda s: None) -> dict:
    """Write the policy folder `out` of `actor_vars` (the actor variables of a run of `cfg`, with
    or without training-only parts); returns its contract. Raises RuntimeError if onnxruntime and
    JAX disagree by more than PARITY_TOL."""
    out = Path(out)
    method, actor, in_dim = actor_module(cfg)
    full = _param_count(actor_vars)
    deployed = deployed_params(dict(actor_vars))
    inner = deployed.get("params", deployed)
    if any(is_training_only_name(k) for k in inner):
        raise RuntimeError("training-only parameters survived deployed_params: refusing to export them")
    deployed = check_variables(actor, deployed, in_dim, "export")
    meta = {"swaqjax.schema": "swaqjax.policy/1", "robot": cfg.robot, "method": cfg.method,
            "checkpoint": str(source.get("checkpoint"))}
    model, carry = build_onnx(method.actor, actor, deployed, in_dim, meta)
    data = model.SerializeToString()
    log(f"ONNX graph: {len(model.graph.node)} nodes, {len(data) / 1e6:.2f} MB; checking it against JAX "
        f"over {parity_steps} steps")
    check = parity(actor, deployed, data, carry, in_dim, parity_steps)
    if not check["max_abs_action_diff"] <= PARITY_TOL:
        raise RuntimeError(f"onnxruntime and JAX disagree: max abs action difference {check['max_abs_action_diff']:.3g} "
                           f"> {PARITY_TOL:g} over {parity_steps} steps; nothing was written")
    source = {**source, "swaqjax": __version__, "exported": datetime.datetime.now(datetime.timezone.utc).isoformat(
        timespec="seconds"), "params_deploy": _param_count(deployed), "params_removed": full - _param_count(deployed),
        "parity": check}
    model_info = {"file": bundle.ONNX_FILE, "opset": OPSET, **io_spec(model)}
    contract = build_contract(cfg, get_robot(cfg.robot), method.actor, method.actor_inputs, model_info, carry, source)
    if contract["observation"]["size"] != in_dim:
        raise RuntimeError(f"contract observation size {contract['observation']['size']} != actor input {in_dim}")
    numpy_vars = jax.tree.map(np.asarray, deployed)
    bundle.write_policy_folder(out, data, contract, numpy_vars, C.to_dict(cfg), readme(contract, out))
    return contract


def export_run(run_dir: Path | str, out: Path | str, checkpoint: int | None = None,
               parity_steps: int = DEFAULT_PARITY_STEPS, log: Callable[[str], Any] = lambda s: None) -> dict:
    """Export checkpoint `checkpoint` (latest if None) of the training run `run_dir` into `out`."""
    from swaqjax.eval import find_checkpoint, load_run, restore_params, training_summary
    from swaqjax.train import build_trainer

    run_dir = Path(run_dir)
    cfg = load_run(run_dir)  # as trained: the policy folder's config.json is the training record
    iteration = find_checkpoint(run_dir, cfg, checkpoint)
    log(f"restoring {run_dir} checkpoint {iteration}")
    tr = build_trainer(C.validate(with_default_impl(cfg)), devices=[jax.local_devices()[0]])  # Warp runs export on a CPU
    params = restore_params(tr, run_dir, iteration)
    source = {"run": str(run_dir), "checkpoint": iteration, "config_hash": config_hash(C.to_dict(cfg)),
              "training": training_summary(run_dir / "metrics.jsonl")}
    return export(cfg, jax.device_get(params["actor"]), out, source, parity_steps, log)


def export_policy_folder(folder: Path | str, out: Path | str, parity_steps: int = DEFAULT_PARITY_STEPS,
                         log: Callable[[str], Any] = lambda s: None) -> dict:
    """Rebuild a policy folder from another one's params.npz and config.json (e.g. after a swaqjax update)."""
    cfg, variables, contract = load_policy_folder(folder)
    source = {k: contract["source"].get(k) for k in ("run", "checkpoint", "config_hash", "training")}
    source["reexported_from"] = str(folder)
    return export(cfg, variables, out, source, parity_steps, log)


def format_summary(contract: dict, out: Path) -> str:
    s, p = contract["source"], contract["source"]["parity"]
    return (f"wrote {out}: {contract['robot']} / {contract['method']} ({contract['actor']} actor) from checkpoint "
            f"{s.get('checkpoint')}; {s['params_deploy']:,} deployed parameters ({s['params_removed']:,} training-only "
            f"dropped); observation {contract['observation']['size']}, action {contract['action']['size']}, carry "
            + (", ".join(f"{c['input']} {c['shape']}" for c in contract["carry"]) or "none")
            + f"; parity over {p['steps']} steps: max abs action difference {p['max_abs_action_diff']:.2e}")


def parse_args(argv: Sequence[str] | None = None) -> argparse.Namespace:
    p = argparse.ArgumentParser(prog="python -m swaqjax.export", description=__doc__.split("\n")[0])
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--run", help="training run directory (runs/<name>) with config.json and checkpoints/")
    src.add_argument("--policy", help="re-export an existing policy folder from its params.npz")
    p.add_argument("--checkpoint", type=int, help="iteration to export (default: the latest; with --run)")
    p.add_argument("--out", required=True, help="policy folder to write (e.g. policies/go1_swaq)")
    p.add_argument("--parity-steps", type=int, default=DEFAULT_PARITY_STEPS,
                   help=f"steps of the onnxruntime-vs-JAX check (default {DEFAULT_PARITY_STEPS})")
    return p.parse_args(argv)


def main(argv: Sequence[str] | None = None) -> int:
    args = parse_args(argv)
    log = lambda s: print(s, file=sys.stderr)  # noqa: E731
    try:
        if args.parity_steps < 2:
            raise ValueError(f"--parity-steps {args.parity_steps}: must be at least 2")
        if args.policy is not None:
            if args.checkpoint is not None:
                raise ValueError("--checkpoint goes with --run (a policy folder holds one checkpoint)")
            contract = export_policy_folder(args.policy, args.out, args.parity_steps, log)
        else:
            contract = export_run(args.run, args.out, args.checkpoint, args.parity_steps, log)
    except (FileNotFoundError, CheckpointError, ContractError, ValueError, RuntimeError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    print(format_summary(contract, Path(args.out)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
