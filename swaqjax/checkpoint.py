"""Checkpoints of a whole train state (Orbax) and the run's `config.json`.

Layout of a run directory::

    runs/<name>/config.json                      the run's config (`write_config`, sorted keys)
    runs/<name>/checkpoints/<iteration>/state/   the train state pytree (Orbax StandardSave)
    runs/<name>/checkpoints/<iteration>/meta/    {"schema_version", "iteration", "config_hash", "kind"} (JSON)

What is stored: every leaf of the state pytree passed to `Checkpointer.save` -- typically a
flax.struct dataclass holding network params, the optax optimiser state, normaliser statistics,
the env state (curriculum levels included), the PRNG key and the iteration counter -- with its
shape and dtype, plus the small JSON metadata item above. Its "kind" is "full" for those, and
"portable" for the smaller part that `keep --resumable` packs (swaqjax.train.portable_view).
The pytree *structure* itself is not stored in a usable form: `restore` needs a target with
the same structure (a freshly initialised state, or its `jax.ShapeDtypeStruct` abstraction)
and fills it in.

PRNG keys: both new-style typed keys (`jax.random.key`) and legacy raw keys
(`jax.random.PRNGKey`, a uint32 array) are supported. Orbax 0.12 stores a typed key as its raw
`jax.random.key_data` (uint32) and re-wraps it on restore when the target leaf is a typed key,
so nothing special is needed by the caller; the key implementation of the target is used.

Sharding: `restore` puts every array onto the sharding of the corresponding target leaf (a
concrete `jax.Array` or a `ShapeDtypeStruct` with `.sharding`). Abstract target leaves without a
sharding are placed on the default device, so a checkpoint written on a GPU host restores on CPU.

    with Checkpointer(run_dir, keep=3) as ckpt:
        ckpt.save(100, state)
        state = ckpt.restore(state)               # latest; or iteration=100
"""

from __future__ import annotations

import dataclasses
import gc
import hashlib
import json
import logging
import os
import shutil
import sys
import time
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Callable, Iterable, Sequence

import jax
import numpy as np

SCHEMA_VERSION = 1
# what a checkpoint holds (its metadata's "kind"): the whole train state, or its portable part
FULL, PORTABLE = "full", "portable"
KINDS = (FULL, PORTABLE)
CHECKPOINT_SUBDIR = "checkpoints"
CONFIG_FILE = "config.json"
_STATE = "state"
_META = "meta"

_log = logging.getLogger(__name__)


class CheckpointError(RuntimeError):
    """A checkpoint or run config cannot be read; the message names the path and what to do."""


# --------------------------------------------------------------------------------------
# Config files
# --------------------------------------------------------------------------------------


def _normalise(cfg: Any) -> dict:
    """A plain JSON-typed dict (tuples -> lists) of a config dict or config dataclass."""
    if dataclasses.is_dataclass(cfg) and not isinstance(cfg, type):
        cfg = dataclasses.asdict(cfg)
    if not isinstance(cfg, dict):
        raise TypeError(f"expected a config dict (swaqjax.config.to_dict(cfg)), got {type(cfg).__name__}")
    return json.loads(json.dumps(cfg))


def write_config(run_dir: Path, cfg_dict: dict) -> Path:
    """Write `run_dir/config.json` (sorted keys, indent 2; atomic replace) and return its path.

    `cfg_dict` is `swaqjax.config.to_dict(cfg)` (a config dataclass is also accepted).
    """
    run_dir = Path(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    path = run_dir / CONFIG_FILE
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(_normalise(cfg_dict), sort_keys=True, indent=2) + "\n")
    os.replace(tmp, path)
    return path


def read_config(run_dir: Path) -> dict:
    """The dict in `run_dir/config.json`; CheckpointError if it is missing or not a JSON object."""
    path = Path(run_dir) / CONFIG_FILE
    if not path.is_file():
        raise CheckpointError(
            f"no run config at {path}: this is not a run directory written by swaqjax "
            f"(check --run), or the run was never started"
        )
    try:
        data = json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
        raise CheckpointError(
            f"run config {path} is not valid JSON ({e}); restore it from the original settings "
            f"or start a new --run"
        ) from None
    if not isinstance(data, dict):
        raise CheckpointError(f"run config {path} holds a {type(data).__name__}, not a JSON object")
    return data


def _ignored(path: str, ignore: Iterable[str]) -> bool:
    return any(path == ig or path.startswith(ig + ".") for ig in ignore)


def _diff(a: Any, b: Any, prefix: str, ignore: Sequence[str], out: list[str]) -> None:
    if isinstance(a, dict) and isinstance(b, dict):
        for k in sorted(set(a) | set(b), key=str):
            path = f"{prefix}.{k}" if prefix else str(k)
            if _ignored(path, ignore):
                continue
            if k not in a or k not in b:
                out.append(path)
            else:
                _diff(a[k], b[k], path, ignore, out)
    elif a != b or type(a) is bool and type(b) is not bool or type(b) is bool and type(a) is not bool:
        out.append(prefix)


def config_diff(a: dict, b: dict, ignore: Sequence[str] = ("iterations",)) -> list[str]:
    """Dotted paths (e.g. `ppo.learning_rate`) whose values differ between two config dicts.

    Keys present on one side only count as differing. Tuples and lists compare equal (JSON has
    only lists). A path in `ignore` (or under it) is skipped.
    """
    out: list[str] = []
    _diff(_normalise(a), _normalise(b), "", tuple(ignore), out)
    return out


def _get(d: dict, path: str) -> Any:
    for part in path.split("."):
        if not isinstance(d, dict) or part not in d:
            return "<missing>"
        d = d[part]
    return d


def check_resume_config(run_dir: Path, cfg_dict: dict, ignore: Sequence[str] = ("iterations",),
                        complete: Callable[[dict], dict] | None = None) -> None:
    """Raise ValueError if `cfg_dict` differs from the run's saved `config.json` (outside `ignore`).

    `complete` fills the saved dict's missing fields (a run saved before a field existed), e.g.
    with their defaults, before comparing; without it a missing field counts as a difference.
    The message lists each differing field with its saved and current value, and the file.
    CheckpointError if `config.json` is missing or unreadable.
    """
    run_dir = Path(run_dir)
    saved = read_config(run_dir)
    if complete is not None:
        saved = _normalise(complete(saved))
    now = _normalise(cfg_dict)
    diffs = config_diff(saved, now, ignore)
    if diffs:
        lines = "\n".join(f"  {p}: saved {_get(saved, p)!r}, now {_get(now, p)!r}" for p in diffs)
        raise ValueError(
            f"cannot resume {run_dir}: {len(diffs)} setting(s) differ from {run_dir / CONFIG_FILE}:\n"
            f"{lines}\n"
            f"start a new --run, or pass the same settings as the original run"
        )


def config_hash(cfg_dict: dict, ignore: Sequence[str] = ("iterations",)) -> str:
    """16 hex digits of the SHA-256 of the canonical JSON of `cfg_dict`, `ignore` paths removed."""
    cfg = _normalise(cfg_dict)

    def strip(d: Any, prefix: str) -> Any:
        if not isinstance(d, dict):
            return d
        return {
            k: strip(v, f"{prefix}.{k}" if prefix else k)
            for k, v in d.items()
            if not _ignored(f"{prefix}.{k}" if prefix else k, ignore)
        }

    text = json.dumps(strip(cfg, ""), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:16]


# --------------------------------------------------------------------------------------
# Checkpointer
# --------------------------------------------------------------------------------------


def _abstract_leaf(x: Any) -> Any:
    """Restore target for one leaf: shape/dtype/sharding of arrays; other leaves unchanged."""
    import orbax.checkpoint as ocp

    if isinstance(x, jax.Array):
        return ocp.utils.to_shape_dtype_struct(x)  # keeps x.sharding
    if isinstance(x, jax.ShapeDtypeStruct):
        if x.sharding is None:
            return jax.ShapeDtypeStruct(
                x.shape, x.dtype, sharding=jax.sharding.SingleDeviceSharding(jax.devices()[0])
            )
        return x
    return x  # numpy arrays and Python scalars restore as such


class _DropOrphanedReadErrors(logging.Filter):
    """Drop asyncio's "exception was never retrieved" records of reads under `directory`.

    When a restore fails, the other reads of the same checkpoint that fail too are never awaited;
    asyncio logs each one (with a traceback) when it is garbage-collected, which may be long after
    the restore raised. The CheckpointError already says what is wrong, so these records are
    dropped; any other asyncio record, or one about another directory, passes.
    """

    def __init__(self, directory: Path):
        super().__init__()
        self.directory = str(directory)

    def filter(self, record: logging.LogRecord) -> bool:
        text = record.getMessage()
        if "exception was never retrieved" not in text:
            return True
        exc = record.exc_info[1] if record.exc_info else None
        return self.directory not in f"{text} {exc}"


def _silence_orphaned_reads(directory: Path) -> None:
    """Install `_DropOrphanedReadErrors(directory)` on the asyncio logger (once per directory)."""
    logger = logging.getLogger("asyncio")
    if not any(isinstance(f, _DropOrphanedReadErrors) and f.directory == str(directory) for f in logger.filters):
        logger.addFilter(_DropOrphanedReadErrors(directory))


@contextmanager
def _quiet_closed_event_loop():
    """Drop the 'Event loop is closed' tracebacks tensorstore threads report when a read fails.

    When one array of a restore fails, Orbax's asyncio loop closes while tensorstore still
    completes the other reads; their callbacks hit the closed loop and Python prints each as an
    unraisable exception. They carry no information (the real error is raised), so they are
    filtered out while a restore runs (on failure, for another 50 ms after it); every other
    unraisable exception goes to the usual hook.
    """
    previous = sys.unraisablehook

    def hook(unraisable):
        exc = unraisable.exc_value
        if isinstance(exc, RuntimeError) and str(exc) == "Event loop is closed":
            return
        previous(unraisable)

    sys.unraisablehook = hook
    try:
        yield
    except BaseException:
        # the failed reads' callbacks may still be on their way: let them land under the filter
        gc.collect()
        time.sleep(0.05)
        gc.collect()
        raise
    finally:
        sys.unraisablehook = previous


class Checkpointer:
    """Keep-last-N Orbax checkpoints of a train state under `run_dir/checkpoints/<iteration>/`.

    Each step holds the state pytree (`StandardSave`) and a JSON item
    `{"schema_version": SCHEMA_VERSION, "iteration": i, "config_hash": h}`, where `h` is
    `config_hash(config)` of the `config` dict given here, or else of `run_dir/config.json` if it
    exists when saving (None otherwise). `keep` is Orbax's `max_to_keep`.

    Nothing is created on disk until the first `save`; reading a run without checkpoints gives
    `latest_iteration() is None` and `restore` raises CheckpointError.
    """

    def __init__(self, run_dir: Path, keep: int, config: dict | None = None):
        if int(keep) < 1:
            raise ValueError(f"keep = {keep!r}: must keep at least 1 checkpoint")
        self.run_dir = Path(run_dir)
        self.directory = (self.run_dir / CHECKPOINT_SUBDIR).absolute()
        self.keep = int(keep)
        self._config = None if config is None else _normalise(config)
        self._mgr = None

    # -- manager -----------------------------------------------------------------------

    def _manager(self, create: bool = False):
        if self._mgr is None:
            if not create and not self.directory.is_dir():
                return None
            import orbax.checkpoint as ocp

            self.directory.mkdir(parents=True, exist_ok=True)
            self._mgr = ocp.CheckpointManager(
                self.directory,
                options=ocp.CheckpointManagerOptions(max_to_keep=self.keep, create=True),
                item_handlers={_STATE: ocp.StandardCheckpointHandler(), _META: ocp.JsonCheckpointHandler()},
            )
        return self._mgr

    def _step_dir(self, iteration: int) -> Path:
        return self.directory / str(iteration)

    def _hash(self) -> str | None:
        if self._config is not None:
            return config_hash(self._config)
        if (self.run_dir / CONFIG_FILE).is_file():
            try:
                return config_hash(read_config(self.run_dir))
            except CheckpointError:
                return None
        return None

    # -- queries -----------------------------------------------------------------------

    def all_iterations(self) -> list[int]:
        """Iterations with a complete checkpoint, ascending (unfinished temporary dirs excluded)."""
        mgr = self._manager()
        if mgr is None:
            return []
        mgr.reload()
        return sorted(int(s) for s in mgr.all_steps())

    def latest_iteration(self) -> int | None:
        """The newest checkpointed iteration, or None if there is none."""
        steps = self.all_iterations()
        return steps[-1] if steps else None

    def _resolve(self, iteration: int | None) -> int:
        steps = self.all_iterations()
        if not steps:
            raise CheckpointError(f"no checkpoint in {self.directory}: train first, or drop --resume")
        if iteration is None:
            return steps[-1]
        if int(iteration) not in steps:
            raise CheckpointError(
                f"no checkpoint for iteration {iteration} in {self.directory}; "
                f"available: {', '.join(map(str, steps))} (pass one of them to --checkpoint)"
            )
        return int(iteration)

    def _corrupt(self, iteration: int, what: str, err: BaseException) -> CheckpointError:
        older = [s for s in self.all_iterations() if s < iteration]
        hint = (
            f"older ones exist ({', '.join(map(str, older))}): evaluate one with --checkpoint {older[-1]}, "
            if older
            else "there is no older checkpoint to fall back on; "
        )
        msg = str(err).strip().splitlines()[0][:400] if str(err).strip() else type(err).__name__
        return CheckpointError(
            f"checkpoint {self._step_dir(iteration)} cannot be read ({what}: {type(err).__name__}: {msg}); "
            f"the files are corrupt or truncated (an interrupted copy or a full disk?): {hint}"
            f"or delete {self._step_dir(iteration)} to resume training from the previous one"
        )

    def metadata(self, iteration: int | None = None) -> dict:
        """The JSON metadata item of a checkpoint (latest if `iteration` is None)."""
        import orbax.checkpoint as ocp

        it = self._resolve(iteration)
        try:
            meta = self._manager().restore(it, args=ocp.args.Composite(**{_META: ocp.args.JsonRestore()}))[_META]
        except Exception as e:  # orbax / tensorstore / json errors
            raise self._corrupt(it, "metadata", e) from e
        if not isinstance(meta, dict) or "schema_version" not in meta:
            raise self._corrupt(it, "metadata", ValueError(f"unexpected metadata {meta!r}"))
        return meta

    def kind(self, iteration: int | None = None) -> str:
        """FULL or PORTABLE: what checkpoint `iteration` (latest if None) holds (one written
        before kinds were recorded is FULL)."""
        return self.metadata(iteration).get("kind", FULL)

    def stored_keys(self, path: Sequence[str], iteration: int | None = None) -> set[str] | None:
        """The keys of the dict at `path` (e.g. ("env_state", "metrics")) in the stored state of a
        checkpoint (latest if None), read from its metadata without loading arrays; None if the
        path is not a dict there."""
        it = self._resolve(iteration)
        try:
            tree = self._manager().item_metadata(it)[_STATE]
        except Exception as e:  # orbax / tensorstore errors
            raise self._corrupt(it, "state metadata", e) from e
        node = getattr(tree, "tree", tree)
        for part in path:
            if not isinstance(node, dict) or part not in node:
                return None
            node = node[part]
        return set(node) if isinstance(node, dict) else None

    # -- save / restore ----------------------------------------------------------------

    def save(self, iteration: int, state: Any, kind: str = FULL) -> None:
        """Write `state` as the checkpoint of `iteration`; returns once it is on disk. `kind`
        (FULL or PORTABLE, recorded in its metadata) says what the state holds: the trainer's
        whole state, or its portable part (swaqjax.train.portable_view).

        Checkpoints of iterations >= `iteration` already on disk (left by a run that was resumed
        from an older checkpoint) are deleted first, so the directory holds one consistent
        history; the oldest beyond `keep` are then removed by Orbax.
        """
        import orbax.checkpoint as ocp

        iteration = int(iteration)
        if iteration < 0:
            raise ValueError(f"iteration = {iteration}: must be >= 0")
        mgr = self._manager(create=True)
        stale = [s for s in self.all_iterations() if s >= iteration]
        for s in stale:
            _log.warning("deleting checkpoint %s: it is newer than the one being saved", self._step_dir(s))
            mgr.delete(s)
        if stale:
            mgr.reload()
        if kind not in KINDS:
            raise ValueError(f"kind = {kind!r}: one of {', '.join(KINDS)}")
        meta = {"schema_version": SCHEMA_VERSION, "iteration": iteration, "config_hash": self._hash(), "kind": kind}
        saved = mgr.save(
            iteration,
            args=ocp.args.Composite(**{_STATE: ocp.args.StandardSave(state), _META: ocp.args.JsonSave(meta)}),
            force=True,
        )
        mgr.wait_until_finished()
        if not saved:
            raise CheckpointError(f"orbax declined to save iteration {iteration} in {self.directory}")

    def restore(self, target_state: Any, iteration: int | None = None) -> Any:
        """The state of checkpoint `iteration` (latest if None), shaped like `target_state`.

        `target_state` is a state of the same pytree structure (concrete arrays or
        `jax.ShapeDtypeStruct`s); the result has its structure, dtypes and shardings. Raises
        CheckpointError if there is no such checkpoint, if it was written with another schema
        version, if it does not match the target's structure/shapes, or if its files are corrupt.
        """
        import orbax.checkpoint as ocp

        it = self._resolve(iteration)
        meta = self.metadata(it)
        if meta.get("schema_version") != SCHEMA_VERSION:
            raise CheckpointError(
                f"checkpoint {self._step_dir(it)} has schema version {meta.get('schema_version')!r}, "
                f"this swaqjax reads version {SCHEMA_VERSION}: use the swaqjax version that wrote it, "
                f"or start a new --run"
            )
        abstract = jax.tree.map(_abstract_leaf, target_state)
        try:
            with _quiet_closed_event_loop():
                restored = self._manager().restore(
                    it, args=ocp.args.Composite(**{_STATE: ocp.args.StandardRestore(abstract)})
                )[_STATE]
        except Exception as e:  # orbax, tensorstore (ValueError with DATA_LOSS/OUT_OF_RANGE...), OSError
            _silence_orphaned_reads(self.directory)
            text = str(e)
            if "do not match" in text or "not compatible with the stored shape" in text:
                raise CheckpointError(
                    f"checkpoint {self._step_dir(it)} does not match the current train state "
                    f"(the network, env or config changed since it was written):\n{text[:2000]}\n"
                    f"resume with the original settings (see {self.run_dir / CONFIG_FILE}), "
                    f"or start a new --run"
                ) from e
            raise self._corrupt(it, "state", e) from e
        self._check_like(restored, target_state, it)
        return restored

    def _check_like(self, restored: Any, target: Any, it: int) -> None:
        if jax.tree.structure(restored) != jax.tree.structure(target):
            raise CheckpointError(
                f"checkpoint {self._step_dir(it)} restored into a different pytree structure "
                f"than the target; resume with the original settings or start a new --run"
            )
        for path, (r, t) in zip(
            (jax.tree_util.keystr(p) for p, _ in jax.tree_util.tree_flatten_with_path(target)[0]),
            zip(jax.tree.leaves(restored), jax.tree.leaves(target)),
        ):
            rd, td = getattr(r, "dtype", None), getattr(t, "dtype", None)
            if td is not None and rd != td:
                raise CheckpointError(
                    f"checkpoint {self._step_dir(it)}: leaf {path} restored as {rd}, target is {td}"
                )
            if hasattr(t, "shape") and np.shape(r) != tuple(t.shape):
                raise CheckpointError(
                    f"checkpoint {self._step_dir(it)}: leaf {path} restored with shape {np.shape(r)}, "
                    f"target is {tuple(t.shape)}"
                )

    def delete(self, iteration: int) -> None:
        """Remove the checkpoint of `iteration` (e.g. a corrupt one)."""
        it = self._resolve(iteration)
        mgr = self._manager()
        try:
            mgr.delete(it)
        except Exception:  # a half-written dir orbax cannot parse: remove it by hand
            shutil.rmtree(self._step_dir(it), ignore_errors=True)
        mgr.reload()

    # -- lifetime ----------------------------------------------------------------------

    def close(self) -> None:
        """Wait for pending writes and release Orbax resources (idempotent)."""
        if self._mgr is not None:
            self._mgr.wait_until_finished()
            self._mgr.close()
            self._mgr = None

    def __enter__(self) -> "Checkpointer":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __repr__(self) -> str:
        return f"Checkpointer({str(self.directory)!r}, keep={self.keep})"
