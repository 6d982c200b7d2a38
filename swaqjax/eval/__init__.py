"""Evaluation of a trained run: `python -m swaqjax.eval --run DIR [--checkpoint N] ...`,
or of a shipped policy folder: `python -m swaqjax.eval --policy policies/go1_swaq ...`
(its config.json + params.npz, written by `python -m swaqjax.export`; no run needed).

What it measures: the DEPLOYED policy only -- the actor's `policy` method run on
`deployed_params(params)` (no training-only params -- decoders, DWAQ's variance heads -- exist
in what is evaluated), deterministic actions
(the Gaussian mean) -- under a fixed forward command (v_x = `--command`, v_y = 0, yaw rate 0),
on every terrain type of the run's curriculum grid at the chosen difficulty levels.

One env per (terrain type, level, episode), spawned with `env.reset_on(key, level, col)` at
the centre of the tile (level, first column of that type); all of them are rolled out in
parallel in ONE jitted `jax.lax.scan` of `max_seconds / ctrl_dt` control steps. Only each
env's FIRST episode counts: its statistics freeze once it ends (the env auto-resets; what
follows is ignored). Per episode:

  success   the base got farther than tile_size / 2 (xy) from its spawn point before any
            termination (i.e. it walked off its tile's platform onto the next tile);
  fall      it terminated (tilt, base too low, NaN) before succeeding;
  vx error  mean over the episode's steps of |v_x - command| (base frame), from the env's
            `tracking/vx_error` metric (measured after each physics step, before any reset);
  distance  the largest xy distance from the spawn point reached during the episode;
  time      how long the episode lasted (max_seconds if it did not end).

The command is v_x = `--command`, v_y = 0 and a yaw rate of 0, so a policy that drifts in yaw
walks a curve (and on a slope may turn and come back); `--hold-heading` steers the yaw rate back
to each robot's spawn heading every step instead, as training's heading commands do, which
measures climbing apart from the drift.

Rates and means are over the episodes of a (type, level) tile, each episode weighted equally.
Observation noise and domain randomisation (with pushes) are those of training unless
`--no-randomization` (which disables randomisation and pushes; noise stays as trained).

Outputs (in `--out`, default the run dir): `eval.json` (schema in swaqjax/eval/report.py),
`eval_success.png` (success rate per type x level); the training curves
(`plots.plot_training_curves`: curves.png, losses.png, rewards.png) go into the run dir.
`--video out.mp4` renders one episode with `mujoco.Renderer` through swaqjax.render (PNG frames
when no video writer is installed). The CLI sets MUJOCO_GL=egl, if unset, on a GPU host or a
Linux box without a display (before mujoco is imported); a library caller of
`evaluate(video=...)` sets MUJOCO_GL itself. A rendering failure is reported (in eval.json's
"video" and on stderr), never fatal.

The package, in the order an evaluation uses it:

    load.py      a run (config.json, its checkpoints, restored params) or a policy folder;
                 `--set` overrides of the run's env
    tiles.py     what is rolled out: the eval env config (fixed command), the levels, one env
                 per (type, level, episode) on each type's first column, the video env
    rollout.py   the jitted rollout of the deployed policy (first-episode statistics), run in
                 segments with progress lines; one key per env
    report.py    statistics per tile / type / overall, the training summary, eval.json
                 (assembled, strict JSON, written) and the text table
    plots.py     eval_success.png, the training curves, the episode video (swaqjax.render)
    pipeline.py  `evaluate()`: the steps above in order, and the built program kept between calls
    __main__.py  the CLI (chooses MuJoCo's GL backend before anything imports mujoco)

This file imports none of them: each name below is loaded from its module when first asked
for (`from swaqjax.eval import evaluate`, `E.evaluate`), so `python -m swaqjax.eval` can set
MUJOCO_GL in __main__.py before the modules that import mujoco are imported.
"""

from __future__ import annotations

from importlib import import_module
from typing import Any

# name -> the module of this package that defines it (the names code outside the package uses)
_EXPORTS = {
    "find_checkpoint": "load",
    "load_run": "load",
    "restore_params": "load",
    "with_eval_overrides": "load",
    "DEFAULT_COMMAND": "tiles",
    "eval_env_config": "tiles",
    "resolve_levels": "tiles",
    "type_columns": "tiles",
    "episode_keys": "rollout",
    "segment_length": "rollout",
    "SCHEMA": "report",
    "format_report": "report",
    "json_safe": "report",
    "training_summary": "report",
    "action_sample": "pipeline",
    "clear_cache": "pipeline",
    "evaluate": "pipeline",
    "main": "__main__",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    """`swaqjax.eval.<name>` from the module that defines it (imported on first use)."""
    if name not in _EXPORTS:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(import_module(f"{__name__}.{_EXPORTS[name]}"), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_EXPORTS))
