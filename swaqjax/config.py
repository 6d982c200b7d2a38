"""A run's configuration: the presets, dotted overrides and `validate`.

This is where the settings (`swaqjax.settings`, re-exported here) meet the method and robot
registries: a preset takes the robot's reward-weight overrides, and `validate` checks the
robot and method names as well as every field. It imports both registries, so the modules
below them (env, terrain, networks, methods, the no-JAX deployment side) import
`swaqjax.settings`, never this module.

    cfg = preset("go1", method="swaq")                      # the paper protocol
    cfg = preset("go1", name="smoke")                       # a few envs, a few iterations
    cfg = apply_overrides(cfg, ["ppo.learning_rate=3e-4", "env.num_envs=1024"])
    validate(cfg)                                           # ValueError naming the field
"""

from __future__ import annotations

import dataclasses
import math
import typing
from pathlib import Path
from typing import Any, Sequence

from swaqjax.env.backend import resolve_impl
from swaqjax.methods import get_method
from swaqjax.robots import get_robot
from swaqjax.settings import (
    ALL_REWARD_TERMS,
    EXTRA_REWARD_TERMS,
    FALL_HEIGHT_OVER,
    RECURRENCES,
    REWARD_TERMS,
    TERRAIN_TYPES,
    CommandConfig,
    EnvConfig,
    NetworkConfig,
    NoiseConfig,
    PhysicsConfig,
    PPOConfig,
    RandomizationConfig,
    RewardConfig,
    TerrainConfig,
    TrainConfig,
    from_dict,
    to_dict,
)

__all__ = [
    "ALL_REWARD_TERMS", "EXTRA_REWARD_TERMS", "PRESETS", "REWARD_TERMS", "TERRAIN_TYPES", "CommandConfig",
    "EnvConfig", "NetworkConfig", "NoiseConfig", "PPOConfig", "PhysicsConfig", "RandomizationConfig", "RewardConfig", "TerrainConfig", "TrainConfig",
    "apply_overrides", "from_dict", "preset", "read_override_file", "to_dict", "validate",
]

# --------------------------------------------------------------------------------------
# Presets
# --------------------------------------------------------------------------------------

PRESETS = ("paper", "smoke")


def preset(robot: str = "go1", method: str = "swaq", name: str = "paper") -> TrainConfig:
    """The paper protocol (`paper`) or a CPU-sized run (`smoke`) for `robot` and `method`.

    Robot-specific reward settings (weights, the form of the total) come from the robot's
    `RobotSpec.reward_overrides`, its command ranges from `RobotSpec.command_overrides`, its
    solver settings from `RobotSpec.physics_overrides`.
    """
    spec = get_robot(robot)
    get_method(method)
    if name not in PRESETS:
        raise ValueError(f"unknown preset {name!r}; known presets: {', '.join(PRESETS)}")
    rewards = dataclasses.replace(RewardConfig(), **dict(spec.reward_overrides))
    commands = dataclasses.replace(CommandConfig(), **dict(spec.command_overrides))
    physics = dataclasses.replace(PhysicsConfig(), **dict(spec.physics_overrides))
    cfg = TrainConfig(robot=robot, method=method, env=EnvConfig(rewards=rewards, commands=commands, physics=physics))
    if name == "smoke":
        cfg = apply_overrides(
            cfg,
            [
                "env.num_envs=8",
                "ppo.num_steps=8",
                "iterations=4",
                "chunk=2",
                "checkpoint_every=2",
                "env.terrain.num_levels=4",
                "env.terrain.tile_size=4.0",
                "env.terrain.resolution=0.1",
                "env.terrain.border=2.0",
                "env.terrain.max_init_level=1",
            ],
        )
    return cfg


# --------------------------------------------------------------------------------------
# Overrides and validation
# --------------------------------------------------------------------------------------


_EXPECTS = {bool: "true or false", int: "a whole number", float: "a number", str: "text"}


def _expects(typ: Any, value: Any = None) -> str:
    """What a field of type `typ` takes, in words (with its current `value` as an example)."""
    if dataclasses.is_dataclass(typ):
        return f"one of its fields ({', '.join(f.name for f in dataclasses.fields(typ))})"
    if typing.get_origin(typ) is not tuple:
        what = _EXPECTS.get(typ, getattr(typ, "__name__", str(typ)))
        return what if value is None else f"{what} (now {value})"
    args = typing.get_args(typ)
    if len(args) == 2 and args[1] is Ellipsis:
        what = f"one or more comma-separated values, each {_EXPECTS.get(args[0], args[0])}"
    elif len(args) == 2:
        what = "two comma-separated values lo,hi"
    else:
        what = f"{len(args)} comma-separated values"
    if isinstance(value, tuple) and value:
        what += f" (now {','.join(str(v) for v in value)})"
    return what


def _parse(text: str, typ: Any, field: str, current: Any = None) -> Any:
    """`text` read as a value of `typ`; ValueError naming `field` and what it takes."""
    origin = typing.get_origin(typ)
    if dataclasses.is_dataclass(typ):
        raise ValueError(f"{field} is a group of settings, not a value: set {_expects(typ)} as {field}.NAME=VALUE")
    try:
        if typ is bool:
            if text.lower() in ("1", "true", "yes", "on"):
                return True
            if text.lower() in ("0", "false", "no", "off"):
                return False
            raise ValueError(text)
        if typ in (int, float, str):
            return typ(text)
        if origin is tuple:
            args = typing.get_args(typ)
            parts = [p.strip() for p in text.strip("()[] ").split(",") if p.strip()]
            fixed = not (len(args) == 2 and args[1] is Ellipsis)
            if (fixed and len(parts) != len(args)) or not parts:
                raise ValueError(text)
            return tuple(_parse(p, args[i] if fixed else args[0], field) for i, p in enumerate(parts))
    except ValueError:
        raise ValueError(f"{field}: cannot read {text!r}: it takes {_expects(typ, current)}") from None
    raise ValueError(f"{field}: overriding fields of type {typ} is not supported")


def read_override_file(path: str | Path) -> list[str]:
    """The `dotted.path=value` lines of an override file (`--set @FILE`): one per line, blank lines
    and `#` comments skipped (experiments/rewards/ holds the known-good reward settings)."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as e:
        raise ValueError(f"override file {str(path)!r} cannot be read ({e.strerror}): --set @FILE takes a file "
                         "of dotted.path=value lines, e.g. @experiments/rewards/unitree_rl_gym_g1.set") from None
    lines = (line.split("#", 1)[0].strip() for line in text.splitlines())
    return [line for line in lines if line]


def apply_overrides(cfg: Any, overrides: Sequence[str]) -> Any:
    """Return `cfg` with each `dotted.path=value` applied in order; `@FILE` applies the lines of an
    override file at its place (`read_override_file`). Unknown paths raise ValueError."""
    overrides = [line for item in overrides
                 for line in (read_override_file(item[1:]) if item.startswith("@") else [item])]
    for item in overrides:
        if "=" not in item:
            raise ValueError(f"override {item!r} is not of the form dotted.path=value (e.g. ppo.learning_rate=3e-4)")
        path, text = item.split("=", 1)
        cfg = _replace_path(cfg, path.strip().split("."), text.strip(), path.strip())
    return cfg


def _replace_path(obj: Any, parts: list[str], text: str, full: str, prefix: str = "") -> Any:
    if not dataclasses.is_dataclass(obj):
        raise ValueError(f"unknown config field {full!r}: {prefix} is a value, not a group of settings")
    fields = {f.name: f for f in dataclasses.fields(obj)}
    head = parts[0]
    if head not in fields:
        known = ", ".join(sorted(fields))
        raise ValueError(f"unknown config field {full!r}: {type(obj).__name__} has {known}")
    here = f"{prefix}.{head}" if prefix else head
    if len(parts) == 1:
        hints = typing.get_type_hints(type(obj))
        value = _parse(text, hints[head], full, getattr(obj, head))
    else:
        value = _replace_path(getattr(obj, head), parts[1:], text, full, here)
    return dataclasses.replace(obj, **{head: value})


def _require(ok: bool, field: str, allowed: str, value: Any) -> None:
    if not ok:
        raise ValueError(f"config {field} = {value!r} is invalid: must be {allowed}")


def _is(value: Any, typ: Any) -> bool:
    """Whether `value` is of the scalar config type `typ` (an int is a float; a bool is no number)."""
    if typ is bool:
        return isinstance(value, bool)
    if typ is int:
        return isinstance(value, int) and not isinstance(value, bool)
    if typ is float:
        return isinstance(value, (int, float)) and not isinstance(value, bool)
    return isinstance(value, typ) if isinstance(typ, type) else True


def _check_types(obj: Any, prefix: str) -> None:
    """ValueError naming the first field whose value is not of its type: a word for a number, one
    value for a lo,hi range (e.g. from a config.json edited by hand, or a dataclass built in code)."""
    hints = typing.get_type_hints(type(obj))
    for f in dataclasses.fields(obj):
        path, value, typ = f"{prefix}{f.name}", getattr(obj, f.name), hints[f.name]
        if dataclasses.is_dataclass(typ):
            _require(dataclasses.is_dataclass(value), path, _expects(typ), value)
            _check_types(value, path + ".")
        elif typing.get_origin(typ) is tuple:
            args = typing.get_args(typ)
            variable = len(args) == 2 and args[1] is Ellipsis
            ok = isinstance(value, tuple) and (len(value) >= 1 if variable else len(value) == len(args))
            ok = ok and all(_is(v, args[0] if variable else args[i]) for i, v in enumerate(value))
            _require(ok, path, _expects(typ), value)
        else:
            _require(_is(value, typ), path, _expects(typ), value)


def _check_run(cfg: TrainConfig) -> None:
    _require(cfg.env.num_envs >= 1, "env.num_envs", "a positive integer", cfg.env.num_envs)
    _require(cfg.iterations >= 1, "iterations", "a positive integer", cfg.iterations)
    _require(cfg.chunk >= 0, "chunk", "a positive integer, or 0 to choose it for the device", cfg.chunk)
    _require(cfg.checkpoint_every >= 1, "checkpoint_every", "a positive integer", cfg.checkpoint_every)
    _require(cfg.keep_checkpoints >= 1, "keep_checkpoints", "a positive integer", cfg.keep_checkpoints)


def _check_terrain(t: TerrainConfig) -> None:
    _require(t.num_levels >= 1, "env.terrain.num_levels", "at least 1", t.num_levels)
    _require(t.num_cols >= 1, "env.terrain.num_cols", "at least 1", t.num_cols)
    _require(len(t.proportions) == len(TERRAIN_TYPES), "env.terrain.proportions",
             f"{len(TERRAIN_TYPES)} values for {TERRAIN_TYPES}", t.proportions)
    _require(all(x >= 0 for x in t.proportions) and math.isclose(sum(t.proportions), 1.0, abs_tol=1e-6),
             "env.terrain.proportions", "non-negative and summing to 1", t.proportions)
    _require(t.tile_size > 0, "env.terrain.tile_size", "> 0 m", t.tile_size)
    _require(0 < t.resolution <= t.tile_size / 4, "env.terrain.resolution", "in (0, tile_size/4] m", t.resolution)
    _require(t.border >= 0, "env.terrain.border", ">= 0 m", t.border)
    _require(0 <= t.platform_size < t.tile_size, "env.terrain.platform_size", "in [0, tile_size) m", t.platform_size)
    _require(0 < t.tread_range[0] <= t.tread_range[1], "env.terrain.tread_range",
             "0 < lo <= hi (m); a tread must be > 0", t.tread_range)
    _require(0 <= t.step_height_range[0] <= t.step_height_range[1], "env.terrain.step_height_range",
             "0 <= lo <= hi (m)", t.step_height_range)
    _require(t.slope_max >= 0, "env.terrain.slope_max", ">= 0", t.slope_max)
    _require(0 <= t.max_init_level < t.num_levels, "env.terrain.max_init_level",
             f"in [0, num_levels-1 = {t.num_levels - 1}]", t.max_init_level)


def _check_rewards(r: RewardConfig) -> None:
    _require(r.negative_sigma >= 0, "env.rewards.negative_sigma", ">= 0 (0: off)", r.negative_sigma)
    _require(not (r.negative_sigma > 0 and r.only_positive_total), "env.rewards.negative_sigma",
             "0 while env.rewards.only_positive_total is true (the exp form replaces the clip: for the "
             "clip set env.rewards.negative_sigma=0, the default being the exp form; for the exp form "
             "env.rewards.only_positive_total=false)", r.negative_sigma)
    _require(r.base_height_target >= 0, "env.rewards.base_height_target", ">= 0 m (0: the robot's standing height)",
             r.base_height_target)


def check_physics(p: PhysicsConfig) -> None:
    """ValueError naming the first invalid `env.physics` setting (`validate`; `env.model.build_env_model`
    runs it again once `impl` is resolved, since "auto" may become "warp")."""
    _require(p.sim_dt > 0, "env.physics.sim_dt", "> 0 s", p.sim_dt)
    _require(p.ctrl_dt >= p.sim_dt and math.isclose(p.ctrl_dt / p.sim_dt, p.substeps, rel_tol=1e-6),
             "env.physics.ctrl_dt", "a whole multiple of sim_dt", p.ctrl_dt)
    _require(p.episode_length_s >= p.ctrl_dt, "env.physics.episode_length_s", ">= ctrl_dt", p.episode_length_s)
    _require(p.impl in ("auto", "jax", "warp"), "env.physics.impl", "'auto', 'jax' or 'warp'", p.impl)
    _require(p.nconmax >= 0, "env.physics.nconmax", ">= 0 (0: the scene's maximum)", p.nconmax)
    _require(p.njmax >= 0, "env.physics.njmax", ">= 0 (0: the scene's maximum)", p.njmax)
    _require(p.max_contacts >= 0, "env.physics.max_contacts", ">= 0 (0: every contact slot MJX-JAX allocates)",
             p.max_contacts)
    _require(p.max_contacts == 0 or p.impl != "warp", "env.physics.max_contacts",
             "0 under env.physics.impl=warp (MJX-Warp sizes its contacts with env.physics.nconmax)", p.max_contacts)
    _require(p.hfield_sphere in ("prisms", "nearest"), "env.physics.hfield_sphere", "'prisms' or 'nearest'",
             p.hfield_sphere)
    _require(p.hfield_sphere == "prisms" or p.impl != "warp", "env.physics.hfield_sphere",
             "'prisms' under env.physics.impl=warp (MuJoCo Warp runs its own colliders)", p.hfield_sphere)
    _require(p.cone in ("pyramidal", "elliptic"), "env.physics.cone", "'pyramidal' or 'elliptic'", p.cone)
    _require(p.solver_iterations >= 1, "env.physics.solver_iterations", ">= 1", p.solver_iterations)
    _require(p.ls_iterations >= 1, "env.physics.ls_iterations", ">= 1", p.ls_iterations)
    _require(p.max_speed > 0, "env.physics.max_speed", "> 0 rad/s (m/s)", p.max_speed)
    # MuJoCo would raise a shorter one to 2 steps without saying so
    _require(p.contact_timeconst >= 2 * p.sim_dt - 1e-12, "env.physics.contact_timeconst",
             f">= 2 sim_dt = {2 * p.sim_dt:g} s", p.contact_timeconst)


def _check_commands_and_randomization(e: EnvConfig) -> None:
    _require(e.fall_height_over in FALL_HEIGHT_OVER, "env.fall_height_over", " or ".join(FALL_HEIGHT_OVER),
             e.fall_height_over)
    _require(e.commands.resample_s > 0, "env.commands.resample_s", "> 0 s", e.commands.resample_s)
    _require(e.commands.heading_stiffness > 0, "env.commands.heading_stiffness", "> 0 (1/s)",
             e.commands.heading_stiffness)
    _require(e.commands.heading or not e.commands.heading_hold, "env.commands.heading_hold",
             "false unless env.commands.heading is true (it holds the spawn heading of the heading commands)",
             e.commands.heading_hold)
    for name in ("lin_vel_x", "lin_vel_y", "ang_vel_yaw"):
        lo, hi = getattr(e.commands, name)
        _require(lo <= hi, f"env.commands.{name}", "lo <= hi", (lo, hi))
    r = e.randomization
    _require(r.push_interval_s[0] > 0 and r.push_interval_s[0] <= r.push_interval_s[1],
             "env.randomization.push_interval_s", "0 < lo <= hi (s)", r.push_interval_s)
    for name in ("joint_friction_factor", "armature_factor", "kp_factor", "kd_factor", "mass_factor", "friction"):
        lo, hi = getattr(r, name)
        _require(0 < lo <= hi, f"env.randomization.{name}", "0 < lo <= hi", (lo, hi))


def _check_ppo(o: PPOConfig, num_envs: int) -> None:
    _require(o.num_steps >= 1, "ppo.num_steps", "a positive integer", o.num_steps)
    _require(o.num_epochs >= 1, "ppo.num_epochs", "a positive integer", o.num_epochs)
    _require(o.num_minibatches >= 1 and num_envs % o.num_minibatches == 0, "ppo.num_minibatches",
             f"a positive divisor of env.num_envs = {num_envs}", o.num_minibatches)
    _require(0 < o.gamma <= 1, "ppo.gamma", "in (0, 1]", o.gamma)
    _require(0 <= o.gae_lambda <= 1, "ppo.gae_lambda", "in [0, 1]", o.gae_lambda)
    _require(o.clip_eps > 0, "ppo.clip_eps", "> 0", o.clip_eps)
    _require(o.learning_rate > 0, "ppo.learning_rate", "> 0", o.learning_rate)
    _require(o.schedule in ("adaptive", "fixed"), "ppo.schedule", "'adaptive' or 'fixed'", o.schedule)
    _require(o.max_grad_norm > 0, "ppo.max_grad_norm", "> 0", o.max_grad_norm)
    _require(o.entropy_coef >= 0, "ppo.entropy_coef", ">= 0", o.entropy_coef)
    _require(o.max_action_std >= 0, "ppo.max_action_std", ">= 0 (0: no bound)", o.max_action_std)
    _require(o.lambda_rec >= 0, "ppo.lambda_rec", ">= 0", o.lambda_rec)
    _require(o.vae_beta >= 0, "ppo.vae_beta", ">= 0", o.vae_beta)
    _require(o.recurrence in RECURRENCES, "ppo.recurrence", " or ".join(map(repr, RECURRENCES)), o.recurrence)
    _require(o.scan_unroll >= 1, "ppo.scan_unroll", "a positive integer (LSTM steps per loop trip)", o.scan_unroll)
    _require(o.cudnn_max_segments >= 1, "ppo.cudnn_max_segments", "a positive integer", o.cudnn_max_segments)


def _check_network(n: NetworkConfig) -> None:
    for name in ("dwaq_history", "dwaq_latent_dim", "transformer_context", "transformer_dim", "transformer_layers",
                 "transformer_heads", "transformer_mlp"):
        _require(getattr(n, name) >= 1, f"network.{name}", "a positive integer", getattr(n, name))
    for name in ("dwaq_encoder_sizes", "dwaq_actor_sizes"):
        _require(len(getattr(n, name)) >= 1 and min(getattr(n, name)) >= 1, f"network.{name}",
                 "one or more positive layer sizes", getattr(n, name))
    _require(n.transformer_dim % n.transformer_heads == 0, "network.transformer_dim",
             f"a multiple of network.transformer_heads = {n.transformer_heads}", n.transformer_dim)


def validate(cfg: TrainConfig) -> TrainConfig:
    """Check every value a run depends on; raise ValueError naming the field and allowed range.

    The robot and method must be in their registries (`ROBOTS`, `METHODS`); a run on the
    Warp impl needs warp-lang installed (checked last, so a config valid but for a missing warp
    is recognisable: BackendUnavailable). Returns `cfg`.
    """
    get_robot(cfg.robot)
    get_method(cfg.method)
    _check_types(cfg, "")
    _check_run(cfg)
    _check_terrain(cfg.env.terrain)
    _check_rewards(cfg.env.rewards)
    check_physics(cfg.env.physics)
    _check_commands_and_randomization(cfg.env)
    _check_ppo(cfg.ppo, cfg.env.num_envs)
    _check_network(cfg.network)
    o = cfg.ppo
    _require(o.matmul_precision in ("default", "high", "highest", "bfloat16", "tensorfloat32", "float32"),
             "ppo.matmul_precision", "default|high|highest|bfloat16|tensorfloat32|float32", o.matmul_precision)
    if cfg.env.physics.impl == "warp":
        resolve_impl("warp")  # says how to install warp-lang when it is missing
    return cfg
