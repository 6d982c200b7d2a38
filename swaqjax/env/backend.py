"""Physics backends: MJX's JAX implementation and MuJoCo Warp (`impl="warp"`), chosen in one place.

    impl = resolve_impl(cfg.env.physics.impl)      # "auto" -> "warp" on a CUDA GPU with warp-lang, else "jax"

The default is "jax": Warp's heightfield collider is not yet correct for capsule feet (the G1's),
docs/RESULTS.md (fourteenth session); "auto" and "warp" opt in.

* `jax`: MJX's own implementation; fixed-size contact and constraint arrays (every potential
  contact of every colliding geom pair is allocated, active or not); runs everywhere.
* `warp`: MuJoCo Warp (vendored by mujoco-mjx as `mujoco.mjx.third_party.mujoco_warp`, needs
  `warp-lang`); runs on a CUDA GPU (or, slowly, on the CPU: the tests use it there). Contacts of
  all envs share one array of `naconmax` = N x `nconmax` slots and each env has `njmax`
  constraint rows; what does not fit is dropped by Warp and flagged in `data._impl.overflow`,
  which `check_overflow` turns into an error that names the size to set.

Capacity (`capacity_bound`): only the feet collide, and only with the terrain heightfield, and
both implementations make at most 4 contacts per (heightfield, primitive) pair, so the JAX
implementation's static sizes (4 x foot geoms contacts; 4 pyramidal or 3 elliptic rows per
contact plus one per limited joint) bound what Warp can ever need. They are the default
(`env.physics.nconmax = njmax = 0`); `python -m swaqjax.bench capacity` measures how much of it
the hardest terrain level uses.
"""

from __future__ import annotations

import dataclasses
import os
from pathlib import Path
from typing import Any

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
from mujoco import mjx

from swaqjax.settings import PhysicsConfig

IMPLS = ("auto", "jax", "warp")
WARP_VERSION = "1.18.0"  # mujoco-mjx 3.17.0's own `warp` extra pins this version
WARP_CACHE_DIR = Path("runs") / "warp_cache"  # Warp's kernel cache (WARP_CACHE_PATH overrides it)
INSTALL_HINT = f"pip install -e '.[warp]' (warp-lang=={WARP_VERSION})"

# mujoco_warp.OverflowType bits that mean a buffer was too small (contacts or constraints were
# dropped). ITERATIONS (1 << 9) and LS_ITERATIONS (1 << 10) only say the solver used all its
# iterations, which a 4-iteration Newton solver does routinely: they are neither errors nor printed.
OVERFLOW_BITS = {
    "NEFC": 1 << 0,  # constraint rows > njmax
    "NJMAX_NNZ": 1 << 1,
    "BROADPHASE": 1 << 2,  # candidate pairs > naconmax
    "NARROWPHASE": 1 << 3,  # contacts > naconmax
    "CCD": 1 << 4,
    "HFIELD": 1 << 5,
    "CONTACT_MATCH": 1 << 6,  # contact-sensor matches > opt.contact_sensor_maxmatch
    "NVMAX": 1 << 7,
    "EPA_HORIZON": 1 << 8,
    "TACTILE": 1 << 11,
}
CAPACITY_MASK = sum(OVERFLOW_BITS.values())


class CapacityOverflow(RuntimeError):
    """MJX-Warp dropped contacts or constraint rows: its buffers are too small for the scene."""


class BackendUnavailable(ValueError):
    """`env.physics.impl = "warp"` on a machine where MuJoCo Warp cannot be loaded."""


# ----------------------------------------------------------------------------------- which impl


def warp_status() -> tuple[bool, str | None]:
    """(MJX-Warp usable, why not). `mujoco.mjx` imports warp itself; this reads the outcome."""
    from mujoco.mjx import warp as mjxw

    if not getattr(mjxw, "WARP_INSTALLED", False):
        return False, f"warp-lang is not installed or fails to import; {INSTALL_HINT}"
    try:
        from mujoco.mjx.third_party import mujoco_warp  # noqa: F401
    except Exception as err:  # noqa: BLE001 - ImportError or a runtime failure of warp
        return False, f"mujoco.mjx cannot load mujoco_warp ({type(err).__name__}: {err})"
    return True, None


def cuda_available() -> bool:
    """Whether JAX sees a CUDA GPU (MJX-Warp's fast path)."""
    try:
        return bool(jax.devices("cuda"))
    except RuntimeError:
        return False


def resolve_impl(impl: str) -> str:
    """"jax" or "warp" for `env.physics.impl`: "auto" is Warp on a CUDA GPU where warp-lang
    imports, JAX elsewhere (CPU, tests). ValueError for an unknown name; BackendUnavailable (a
    ValueError) for "warp" without warp."""
    if impl not in IMPLS:
        raise ValueError(f"config env.physics.impl = {impl!r} is invalid: must be one of {', '.join(IMPLS)}")
    if impl == "jax":
        return "jax"
    ok, why = warp_status()
    if impl == "warp":
        if not ok:
            raise BackendUnavailable(f"config env.physics.impl = 'warp' needs MuJoCo Warp: {why}; "
                                     "or use env.physics.impl=jax (or auto)")
        return "warp"
    return "warp" if ok and cuda_available() else "jax"


def with_impl(cfg: Any, impl: str) -> Any:
    """A TrainConfig (or EnvConfig) whose `physics.impl` is `impl`."""
    env = cfg.env if hasattr(cfg, "env") else cfg
    env = dataclasses.replace(env, physics=dataclasses.replace(env.physics, impl=impl))
    return dataclasses.replace(cfg, env=env) if hasattr(cfg, "env") else env


def with_resolved_impl(cfg: Any) -> Any:
    """A TrainConfig (or EnvConfig) whose `physics.impl` is the concrete impl `resolve_impl` picks."""
    env = cfg.env if hasattr(cfg, "env") else cfg
    return with_impl(cfg, resolve_impl(env.physics.impl))


def with_default_impl(cfg: Any) -> Any:
    """`cfg` with the default physics impl (`PhysicsConfig.impl`, "jax", which runs anywhere): what
    evaluation, export and sim-to-sim use, so that a run trained on Warp runs on a CPU (both
    impls simulate the same model). Training keeps its recorded impl (a resume on another one is
    refused); `--set env.physics.impl=...` picks another for an evaluation."""
    return with_impl(cfg, PhysicsConfig().impl)


def configure_warp(cache_dir: str | Path | None = None) -> str | None:
    """Keep Warp's compiled kernels in `cache_dir` (default `runs/warp_cache`; the environment's
    WARP_CACHE_PATH wins) and silence its start-up banner and per-module load lines (warnings
    stay). Call before the first Warp
    model is built (Warp reads the setting when it initialises). Returns the directory, or None
    without warp."""
    if not warp_status()[0]:
        return None
    import warp as wp

    path = os.environ.get("WARP_CACHE_PATH") or str(Path(cache_dir or WARP_CACHE_DIR).resolve())
    if getattr(wp._src.context, "runtime", None) is None:  # not initialised yet: the setting still counts
        wp.config.kernel_cache_dir = path
    if hasattr(wp, "LOG_WARNING"):  # warp-lang >= 1.11: a log level replaces `quiet`
        wp.config.log_level = wp.LOG_WARNING
    else:
        wp.config.quiet = True
    return wp.config.kernel_cache_dir or path


# ----------------------------------------------------------------------------------- model and data


@dataclasses.dataclass(frozen=True)
class Capacity:
    """Per-env contact slots and constraint rows (MJX-Warp allocates N x nconmax contacts in all)."""

    nconmax: int
    njmax: int


def capacity_bound(m: mujoco.MjModel) -> Capacity:
    """The most contacts and constraint rows one env of `m` can produce: the JAX implementation's
    static allocation (every potential contact of every colliding pair, a row block per contact
    and one row per limited joint), computed on the host CPU."""
    try:
        dev = jax.devices("cpu")[0]
    except RuntimeError:  # JAX_PLATFORMS without cpu: the default device will do (a few kB)
        dev = None
    d = mjx.make_data(mjx.put_model(m, device=dev, impl="jax"), device=dev, impl="jax")
    return Capacity(int(d._impl.contact.dist.shape[0]), int(d._impl.efc_force.shape[0]))


MAX_CONTACTS_NUMERIC = "max_contact_points"  # the MJCF numeric MJX-JAX reads (`env.physics.max_contacts`)


def capped_slots(m: mujoco.MjModel, max_contacts: int, potential: dict[int, int] | None = None) -> np.ndarray:
    """[G, ncon] bool: the contact slots of each condim group that `max_contacts` caps (MJX-JAX
    keeps the `max_contacts` deepest contacts of each group of contacts that share a condim):
    a group of exactly that many slots whose pairs can make more contacts active at once
    (`potential`: {condim: that many}, `terrain_contact.potential_contacts`; None: every group
    of that size counts as capped). [0, ncon] without a cap or contacts."""
    from mujoco.mjx._src.collision_driver import make_condim

    dims = make_condim(m)
    if max_contacts <= 0:
        return np.zeros((0, dims.size), bool)
    groups = [dims == c for c in np.unique(dims)
              if np.sum(dims == c) == max_contacts and (potential is None or potential.get(int(c), 0) > max_contacts)]
    return np.array(groups, bool).reshape(len(groups), dims.size)


def contact_usage(data: mjx.Data, capped: np.ndarray, max_contacts: int) -> tuple[jax.Array, jax.Array]:
    """([] int32 contacts active in one env's `data` (distance below the contact's margin: a row
    the solver uses), [] bool: every kept slot of a capped group is active, so its shallowest
    contacts may have been dropped (`capped`, `max_contacts`: `capped_slots`)). MJX-Warp data
    (whose contacts all envs share, and whose overflow `check_overflow` reports): zeros."""
    impl = data._impl
    if hasattr(impl, "contact__worldid"):
        return jnp.zeros((), jnp.int32), jnp.zeros((), bool)
    c = impl.contact
    active = c.dist < c.includemargin  # [ncon]
    full = jnp.zeros((), bool)
    for group in capped:
        full = full | (jnp.sum(active[np.flatnonzero(group)]) >= max_contacts)
    return jnp.sum(active).astype(jnp.int32), full


def put_model(m: mujoco.MjModel, impl: str) -> mjx.Model:
    """`mjx.put_model(m, impl=impl)`; a Warp model prints (and flags) capacity overflows only."""
    mx = mjx.put_model(m, impl=impl)
    if impl == "warp":
        opt = mx.opt.replace(_impl=mx.opt._impl.replace(warn_overflow=CAPACITY_MASK))
        mx = mx.replace(opt=opt)
    return mx


def make_data(m: mujoco.MjModel, mx: mjx.Model, impl: str, num_envs: int, cap: Capacity) -> mjx.Data:
    """One env's fresh mjx.Data. Warp: contact slots for `num_envs` envs (they share one array)."""
    if impl == "warp":
        return mjx.make_data(m, impl="warp", naconmax=max(num_envs, 1) * cap.nconmax, njmax=cap.njmax)
    return mjx.make_data(mx)


# ----------------------------------------------------------------------------------- overflow


def overflow_flags(data: mjx.Data) -> jax.Array | None:
    """[N] int capacity-overflow bits of each env since its data was made (Warp; None for JAX).
    Warp ORs them in and never clears them, so a check after a chunk sees every step of it."""
    flags = getattr(getattr(data, "_impl", None), "overflow", None)
    return None if flags is None else jnp.bitwise_and(flags, CAPACITY_MASK)


def overflow_names(bits: int) -> list[str]:
    return [name for name, bit in OVERFLOW_BITS.items() if bits & bit]


def check_overflow(data: mjx.Data, cap: Capacity, bound: Capacity, where: str) -> None:
    """Raise CapacityOverflow if any env of the batched `data` overflowed a Warp buffer (see
    `raise_on_overflow`); nothing for the JAX impl."""
    flags = overflow_flags(data)
    if flags is not None:
        raise_on_overflow(flags, cap, bound, where)


def raise_on_overflow(flags: Any, cap: Capacity, bound: Capacity, where: str) -> None:
    """Raise CapacityOverflow if any of the [N] `overflow_flags` is set.

    The message names the buffers and the sizes to set: `bound` (the scene's maximum), or twice
    the current size where the current size already is the bound (a scene this module does not
    know, e.g. a robot whose other links collide)."""
    flags = np.bitwise_and(np.asarray(jax.device_get(flags)).reshape(-1), CAPACITY_MASK)
    bad = np.flatnonzero(flags)
    if not bad.size:
        return
    bits = int(np.bitwise_or.reduce(flags[bad]))
    contacts = bits & (OVERFLOW_BITS["BROADPHASE"] | OVERFLOW_BITS["NARROWPHASE"] | OVERFLOW_BITS["CCD"]
                       | OVERFLOW_BITS["HFIELD"])
    rows = bits & (OVERFLOW_BITS["NEFC"] | OVERFLOW_BITS["NJMAX_NNZ"])
    advice = []
    if contacts:
        size = bound.nconmax if cap.nconmax < bound.nconmax else 2 * cap.nconmax
        advice.append(f"env.physics.nconmax={size} (now {cap.nconmax} contacts per env)")
    if rows:
        size = bound.njmax if cap.njmax < bound.njmax else 2 * cap.njmax
        advice.append(f"env.physics.njmax={size} (now {cap.njmax} rows per env)")
    if bits & OVERFLOW_BITS["CONTACT_MATCH"]:
        advice.append("fewer contacts per foot sensor (MuJoCo Warp's opt.contact_sensor_maxmatch is 64)")
    raise CapacityOverflow(
        f"{where}: MJX-Warp dropped contacts or constraint rows in {bad.size} of {flags.size} envs "
        f"(overflow {', '.join(overflow_names(bits))}): results with dropped contacts are wrong. Set "
        f"{' and '.join(advice) or 'larger buffers'} (--set), or measure what the scene needs with "
        "`python -m swaqjax.bench capacity`.")
