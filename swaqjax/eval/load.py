"""What an evaluation reads: a training run (its config.json, the checkpoint to evaluate, the
params restored as train.py resumes them) or a policy folder (swaqjax.deploy.jax_policy), and
the `--set` overrides of the run's env an evaluation may apply.

Every function checks its input before anything expensive is built and raises
FileNotFoundError / CheckpointError / ValueError with what was wrong and what to pass instead.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Sequence

from swaqjax import config as C
from swaqjax.checkpoint import CONFIG_FILE, Checkpointer, CheckpointError, read_config
from swaqjax.env.backend import BackendUnavailable

# the config fields `--set` may change: they leave the shapes of the checkpoint's parameters and
# env state alone, whereas the network, method, PPO or scan settings belong to the checkpoint
EVAL_OVERRIDABLE = ("env.physics.", "env.terrain.", "env.randomization.", "env.noise.", "env.fall_height_over")


def load_run(run_dir: Path) -> C.TrainConfig:
    """The run's TrainConfig from `run_dir/config.json`; clear errors for a wrong directory."""
    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise FileNotFoundError(f"run directory {run_dir} does not exist: pass --run DIR of a training run "
                                f"(runs/<name>, as printed by python -m swaqjax.train)")
    data = read_config(run_dir)
    try:
        cfg = C.from_dict(C.TrainConfig, data)
        return C.validate(cfg)
    except BackendUnavailable:  # a Warp run on a machine without warp: --set env.physics.impl=jax evaluates it
        return cfg
    except (TypeError, ValueError) as e:
        raise CheckpointError(f"run config {run_dir / CONFIG_FILE} does not describe a valid swaqjax run ({e}); "
                              f"it was written by another swaqjax version or edited by hand") from None


def find_checkpoint(run_dir: Path, cfg: C.TrainConfig, checkpoint: int | None) -> int:
    """The iteration to evaluate, checked before anything expensive is built."""
    with Checkpointer(run_dir, keep=max(cfg.keep_checkpoints, 1)) as ckpt:
        steps = ckpt.all_iterations()
        if not steps:
            raise CheckpointError(
                f"no checkpoint in {ckpt.directory}: the run has not saved one yet (a checkpoint is written every "
                f"checkpoint_every = {cfg.checkpoint_every} iterations and at the end, or on Ctrl-C); let the "
                f"training (python -m swaqjax.train --run {run_dir} ...) reach one, or pass another --run")
        if checkpoint is None:
            return steps[-1]
        if int(checkpoint) not in steps:
            raise CheckpointError(
                f"no checkpoint for iteration {checkpoint} in {ckpt.directory}; available: "
                f"{', '.join(map(str, steps))} (pass one of them to --checkpoint, or leave it out for the latest)")
        return int(checkpoint)


def with_eval_overrides(cfg: C.TrainConfig, overrides: Sequence[str]) -> C.TrainConfig:
    """`cfg` with `overrides` ("field.path=value") applied and validated. Only fields under
    EVAL_OVERRIDABLE may change: they leave the shapes of the checkpoint's parameters and env
    state alone, whereas the network, method, PPO or scan settings belong to the checkpoint.
    Raises ValueError naming the field (and the allowed prefixes)."""
    for item in overrides:
        field = item.partition("=")[0].strip()
        if not field.startswith(EVAL_OVERRIDABLE):
            raise ValueError(f"--set {item!r}: evaluation may change only {', '.join(p + '*' for p in EVAL_OVERRIDABLE)}; "
                             f"{field or 'this field'} is fixed by the checkpoint (train a new run to change it)")
    return C.validate(C.apply_overrides(cfg, list(overrides))) if overrides else cfg


def restore_params(tr: Any, run_dir: Path, iteration: int) -> dict:
    """`params` ({"actor", "critic"}) of checkpoint `iteration`, restored as train.py resumes."""
    from swaqjax.train import restore_view, restored_params

    with Checkpointer(run_dir, keep=max(tr.cfg.keep_checkpoints, 1)) as ckpt:
        return restored_params(restore_view(tr, ckpt, iteration))


def load_policy(folder: Path) -> tuple[C.TrainConfig, dict, dict]:
    """(run config, deployed actor variables, contract) of a policy folder (swaqjax.deploy.jax_policy)."""
    from swaqjax.deploy.jax_policy import load_policy_folder

    return load_policy_folder(folder)
