"""The suite's JAX compilation cache, and the shared fixtures of the deployment tests
(test_export.py, test_sim2sim.py).

Compilation: most of the suite's time is XLA compiling the same few programs (a smoke
run's training chunk, the eval rollout) for different Trainer instances and in the CLI tests'
child processes. JAX's in-memory cache is keyed by the Python function, so each new Trainer
compiles again; its persistent cache is keyed by the program, so the second compile of the same
program anywhere in the session (child processes inherit the variable) is a file read. A fresh
directory per session, unless JAX_COMPILATION_CACHE_DIR is set: nothing is reused across runs.
Under pytest-xdist (`make test`: two workers, a test file per worker) the controller sets it before
the workers start, so they share it.

`tiny_run`: a run directory of a tiny Go1 SWAQ config (LSTM 16) whose checkpoint 0 holds
random parameters of the run's shapes and zeros for the rest of the train state: what the export
reads, without compiling a training iteration. `tiny_policy`: that run exported (a policy folder).
`load_script`: a script of experiments/ imported as a module, for the tests of its functions.
`quiet`, `np_leaves`: a silent `train` and a tree's leaves as NumPy arrays, for the training tests.
"""

from __future__ import annotations

import importlib.util
import io
import math
import os
import tempfile
from pathlib import Path

# XLA's CPU backend without its expensive LLVM passes and without its MLIR fusion emitters (the
# classic elemental emitters instead): the suite's programs are small and run briefly, and compiling
# them is most of its time (the smoke train chunk: 37 s -> 23 s on the 2-core dev machine without the
# passes, then 29 s -> 17 s without the fusion emitters, with the same loss to the bit). Results stay
# within every test's tolerance; bitwise tests compare two programs compiled alike. An XLA_FLAGS
# already set is left alone.
os.environ.setdefault("XLA_FLAGS", "--xla_backend_optimization_level=0 --xla_llvm_disable_expensive_passes=true "
                                   "--xla_cpu_use_fusion_emitters=false")
if "JAX_COMPILATION_CACHE_DIR" not in os.environ:  # before jax is imported (here or in a child process)
    os.environ["JAX_COMPILATION_CACHE_DIR"] = tempfile.mkdtemp(prefix="swaqjax_test_jax_cache_")
    os.environ.setdefault("JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS", "0.5")

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from swaqjax import config as C

# The suite's Go1 SWAQ training run: the smoke preset shrunk further (4 envs x 4 steps, one epoch of 2
# minibatches, 2-iteration chunks). The files that train it (test_train*.py, test_eval.py, test_bench.py)
# take it from here, so its training chunk is one program: compiled once, a persistent-cache hit in every
# other file, worker and CLI child process. Configs that differ only in `iterations`, `checkpoint_every`
# or `ppo.learning_rate` trace to the same program (with `ppo.schedule=fixed` the learning rate is state,
# not a constant: that is why it uses the fixed schedule).
TRAIN_OVERRIDES = ["env.num_envs=4", "ppo.num_steps=4", "ppo.num_epochs=1", "ppo.num_minibatches=2",
                   "iterations=4", "chunk=2", "checkpoint_every=2", "ppo.schedule=fixed"]

TINY = ["env.num_envs=2", "ppo.num_minibatches=1", "network.lstm_size=16", "network.trunk_size=16",
        "network.head_sizes=16,8", "network.decoder_sizes=8", "network.critic_lstm_size=8", "network.critic_sizes=8"]


def load_script(name: str):
    """experiments/NAME.py imported as a module (the experiments are scripts, not a package)."""
    path = Path(__file__).resolve().parents[1] / "experiments" / f"{name}.py"
    spec = importlib.util.spec_from_file_location(name, path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def train_config(*overrides: str) -> C.TrainConfig:
    """The suite's training run (`TRAIN_OVERRIDES`), then `overrides`."""
    return C.apply_overrides(C.preset("go1", name="smoke"), [*TRAIN_OVERRIDES, *overrides])


def tiny_config(robot: str = "go1", method: str = "swaq") -> C.TrainConfig:
    return C.validate(C.apply_overrides(C.preset(robot, method, "smoke"), TINY))


def quiet() -> dict:
    """`train`'s keyword arguments that silence it (no log lines, progress bar into a buffer)."""
    return {"log": lambda *a, **k: None, "progress_stream": io.StringIO()}


def np_leaves(tree) -> list[np.ndarray]:
    """Leaves as NumPy arrays (typed PRNG keys as their raw key data), for bitwise comparisons."""
    out = []
    for x in jax.tree.leaves(tree):
        if jnp.issubdtype(x.dtype, jax.dtypes.prng_key):
            x = jax.random.key_data(x)
        out.append(np.asarray(jax.device_get(x)))
    return out


def random_like(abstract, rng: np.random.Generator):
    """NumPy values of the abstract parameter tree: kernels U(+-1/sqrt(fan in)), the rest U(+-0.1)."""
    def fill(s):
        bound = 1.0 / math.sqrt(s.shape[0]) if len(s.shape) == 2 else 0.1
        return rng.uniform(-bound, bound, s.shape).astype(np.float32)
    return jax.tree.map(fill, abstract)


def fresh_run(path: Path, cfg: C.TrainConfig, seed: int = 0) -> Path:
    """Write `path`/config.json and checkpoint 0 (random params, zero train state) of `cfg`."""
    from swaqjax.checkpoint import Checkpointer, write_config
    from swaqjax.train import build_trainer, checkpoint_view, init_state

    tr = build_trainer(cfg, devices=jax.devices()[:1])
    abstract = jax.eval_shape(lambda: checkpoint_view(init_state(tr, jax.random.key(cfg.seed))))

    def zeros(s):
        if jax.dtypes.issubdtype(s.dtype, jax.dtypes.prng_key):
            return jax.random.split(jax.random.key(0), max(1, math.prod(s.shape))).reshape(s.shape)
        return np.zeros(s.shape, s.dtype)

    state = jax.tree.map(zeros, abstract)
    state = state.replace(params=random_like(abstract.params, np.random.default_rng(seed)))
    write_config(path, C.to_dict(cfg))
    with Checkpointer(path, keep=1) as ckpt:
        ckpt.save(0, state)
    return path


@pytest.fixture(scope="session")
def compilation_cache() -> Path:
    """The session's persistent compilation cache (set above; a CLI child process inherits it)."""
    return Path(os.environ["JAX_COMPILATION_CACHE_DIR"])


@pytest.fixture(scope="session")
def tiny_run(tmp_path_factory) -> Path:
    return fresh_run(tmp_path_factory.mktemp("deploy") / "run", tiny_config())


@pytest.fixture(scope="session")
def tiny_policy(tiny_run, tmp_path_factory) -> Path:
    from swaqjax.export import export_run

    out = tmp_path_factory.mktemp("deploy") / "go1_swaq"
    export_run(tiny_run, out)
    return out
