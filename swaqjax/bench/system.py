"""What the numbers were measured with: the device and library versions (`system` of the JSON),
the physics settings of a config (`physics`), and whether MJX-Warp can run here."""

from __future__ import annotations

import importlib.metadata
import os
import platform
import time
from typing import Any

import jax
import jaxlib
import mujoco

from swaqjax import config as C
from swaqjax.env.backend import warp_status

ENV_VARS = ("XLA_FLAGS", "XLA_PYTHON_CLIENT_PREALLOCATE", "XLA_PYTHON_CLIENT_MEM_FRACTION", "JAX_PLATFORMS",
            "CUDA_VISIBLE_DEVICES")  # recorded in system.env_vars where set


def _version(dist: str) -> str | None:
    try:
        return importlib.metadata.version(dist)
    except importlib.metadata.PackageNotFoundError:
        return None


def warp_available() -> tuple[bool, str | None]:
    """(MJX-Warp usable, why not): `swaqjax.env.backend.warp_status`."""
    return warp_status()


def system_info() -> dict[str, Any]:
    """Device kind, backend and library versions (what the numbers were measured with)."""
    dev = jax.devices()[0]
    ok, _ = warp_available()
    return {
        "device_kind": dev.device_kind,
        "backend": jax.default_backend(),
        "platform": dev.platform,
        "num_local_devices": jax.local_device_count(),
        "jax": jax.__version__,
        "jaxlib": getattr(jaxlib, "__version__", _version("jaxlib")),
        "mujoco": mujoco.__version__,
        "mujoco_mjx": _version("mujoco-mjx"),
        "warp": _version("warp-lang") if ok else None,
        "python": platform.python_version(),
        "host": platform.node(),
        "time": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        "env_vars": {k: os.environ[k] for k in ENV_VARS if k in os.environ},
    }


def physics_info(cfg: C.TrainConfig, impl: str | None = None) -> dict[str, Any]:
    """The physics settings of `cfg` a rate depends on (`impl` overrides the config's)."""
    p = cfg.env.physics
    return {"impl": impl or p.impl, "solver_iterations": p.solver_iterations, "ls_iterations": p.ls_iterations,
            "substeps": p.substeps, "sim_dt": p.sim_dt, "ctrl_dt": p.ctrl_dt, "cone": p.cone,
            "sphere_feet": p.sphere_feet, "leg_collisions": p.leg_collisions, "max_contacts": p.max_contacts,
            "hfield_sphere": p.hfield_sphere}
