"""Keep a run in the repository in compact form: `python -m swaqjax.experiments keep --run runs/X`.

A kept folder `results/<robot>/<run>/` is a policy folder (swaqjax/deploy/bundle.py, written by
`swaqjax.export` from the latest checkpoint) plus what the report reads, a few MB:

    config.json         the run's config, as trained
    params.npz          the deployed actor's variables (`deployed_params`: the decoders and DWAQ's
                        variance heads are training-only and dropped), as eval runs them;
                        byte-reproducible (bundle.params_bytes)
    policy.onnx, policy.json, README.md
                        the same actor as ONNX with its controller contract: `eval --policy`,
                        `sim2sim --policy` and `export --policy` take the kept folder as it is
    metrics.jsonl.gz    every iteration's row, cut to `KEPT_KEYS` and the `KEPT_PREFIXES` families
                        (gzip, fixed header: the same rows give the same bytes)
    sessions.jsonl      the grid's training sessions (card, commit, command), if any
    eval.json           the run's evaluation, if it has one
    kept.json           {"schema", "run", "checkpoint", "finished", "kept_keys", "kept_prefixes",
                         "actor_params", "source", "resume"}
    resume.tar.xz       with `resumable` (`keep --resumable`) only: what `train --resume` needs to go on
                        on another machine -- the run's config.json, its whole metrics.jsonl (every key,
                        the rows before the checkpoint), sessions.jsonl and the latest checkpoint as a
                        portable one (params, optimiser state, target statistics, PRNG key, each env's
                        curriculum tile: swaqjax.train.portable_view; about 15 MB for the G1's SWAQ, a
                        third of the full checkpoint at 4096 envs). `restore_run` (`experiments restore
                        --kept DIR`) unpacks it into runs/<run>/; the grid does so itself for a kept run
                        it is to train further. The resumed run's envs begin new episodes on their
                        tiles, so it is not bit-equal to an uninterrupted one (a same-machine resume is).

Keeping needs the deploy extra (onnx, onnxruntime: `pip install -e ".[deploy]"`).
`read_actor(folder)` gives the variables back as nested dicts of NumPy arrays: `actor.apply(
read_actor(folder), carry, obs, first, method="policy")` runs the kept policy.
"""

from __future__ import annotations

import gzip
import json
import os
import shutil
import tarfile
from pathlib import Path
from typing import Any, Iterable, Mapping

from swaqjax import metrics as M
from swaqjax.checkpoint import CheckpointError
from swaqjax.experiments import outcomes as O
from swaqjax.experiments import runs as R
from swaqjax.settings import TERRAIN_TYPES

SCHEMA = "swaqjax.kept/2"  # /2: the kept folder is a policy folder (params.npz, policy.onnx, policy.json)
KEEP_PARITY_STEPS = 200  # onnxruntime vs JAX steps of the kept ONNX (export's default is 500)
# the metrics keys a kept run keeps: what the report and its figures read (outcomes.OUTCOME_KEYS),
# then what a reader checks a run's health with (docs/TRAINING.md, "What a healthy run looks like")
KEPT_KEYS = O.OUTCOME_KEYS + (
    M.EPISODE_LENGTH, "episode/terminated_frac", M.TERRAIN_MAX_LEVEL, "reward/tracking_ang_vel",
    M.LOSS_TOTAL, M.LOSS_RECON, M.PPO_KL, M.PPO_LEARNING_RATE, M.ACTION_STD, M.ZERO_REWARD_FRAC,
    M.TRANSITIONS_PER_S,
) + tuple(M.TERRAIN_LEVEL_PREFIX + t for t in TERRAIN_TYPES)


# and every key of these families (their members depend on the robot: each joint's action std)
KEPT_PREFIXES = (M.ACTION_STD_PREFIX,)


def cut_rows(rows: Iterable[Mapping[str, Any]], keys: tuple[str, ...] = KEPT_KEYS,
             prefixes: tuple[str, ...] = KEPT_PREFIXES) -> list[dict]:
    """`rows` with only `keys` (those a row has), in `keys` order, then the keys starting with
    one of `prefixes` in the row's order."""
    return [{**{k: r[k] for k in keys if k in r}, **{k: v for k, v in r.items() if k.startswith(prefixes)}}
            for r in rows]


def write_gz_metrics(path: Path, rows: Iterable[Mapping[str, Any]]) -> Path:
    """Write rows as gzipped JSON lines (`metrics.row_json`) with a fixed gzip header (no name, mtime 0)."""
    text = "".join(M.row_json(r) + "\n" for r in rows)
    with open(path, "wb") as raw, gzip.GzipFile(filename="", mode="wb", fileobj=raw, mtime=0, compresslevel=9) as f:
        f.write(text.encode())
    return path


def read_actor(folder: Path) -> dict:
    """The deployed actor variables of a kept folder (its params.npz), as nested NumPy dicts."""
    from swaqjax.deploy.bundle import load_params

    return load_params(folder)


def export_policy(run_dir: Path, folder: Path, iteration: int, log: Any = print) -> dict:
    """Write the policy folder of checkpoint `iteration` of `run_dir` into `folder` (swaqjax.export,
    its ONNX checked against JAX over KEEP_PARITY_STEPS steps); returns its contract."""
    try:
        from swaqjax.export import export_run
    except ImportError as e:
        raise RuntimeError(f"keeping a run writes its policy folder, which needs the deploy extra ({e}): "
                           "pip install -e \".[deploy]\", then python -m swaqjax.experiments keep "
                           f"--run {run_dir}") from None
    return export_run(run_dir, folder, checkpoint=iteration, parity_steps=KEEP_PARITY_STEPS, log=log)


def _tar_info(member: tarfile.TarInfo) -> tarfile.TarInfo:
    """A member with no owner and no time: the same run gives the same archive bytes."""
    member.uid = member.gid = 0
    member.uname = member.gname = ""
    member.mtime = 0
    member.mode = 0o755 if member.isdir() else 0o644
    return member


def portable_copy(run_dir: Path, iteration: int, dest: Path) -> Path:
    """Write `dest/<run name>/`: the run's config.json, metrics.jsonl (rows before `iteration`),
    sessions.jsonl (if any) and checkpoint `iteration` as a portable one (swaqjax.train.
    portable_view; the run's config builds the trainer that reads it, on this machine's CPU or
    GPU: swaqjax.train.branch_run); returns that folder."""
    from swaqjax.eval import load_run
    from swaqjax.train import branch_run

    run_dir, out = Path(run_dir), Path(dest) / Path(run_dir).name
    branch_run(run_dir, iteration, out, load_run(run_dir), portable=True)
    if (run_dir / R.SESSIONS_FILE).is_file():
        shutil.copy2(run_dir / R.SESSIONS_FILE, out / R.SESSIONS_FILE)
    return out


def tar_dir(src: Path, path: Path) -> Path:
    """Write `path` (tar.xz) with the tree of `src` under its name, members sorted, no owners or times."""
    src = Path(src)
    with tarfile.open(path, "w:xz", preset=6) as tar:
        for p in [src, *sorted(src.rglob("*"))]:
            tar.add(p, (Path(src.name) / p.relative_to(src)).as_posix(), recursive=False, filter=_tar_info)
    return Path(path)


def pack_resume(run_dir: Path, iteration: int, path: Path) -> Path:
    """Write the resume pack `path` of `run_dir` at checkpoint `iteration`: `portable_copy`, tarred (xz)."""
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        return tar_dir(portable_copy(run_dir, iteration, Path(tmp)), path)


def restore_run(kept_dir: Path, runs_dir: Path = R.RUNS_DIR, force: bool = False, log: Any = print) -> Path:
    """Unpack the resume pack of a kept folder (`keep_run(..., resumable=True)`) into
    `runs_dir/<run>/` and return that run directory: `train --resume` (or the grid) goes on from
    the kept checkpoint. FileNotFoundError if the folder was kept without its pack;
    FileExistsError if the run directory exists already at that checkpoint or further (nothing to
    do), or behind it without `force` (which replaces it); CheckpointError if the unpacked
    checkpoint cannot be read."""
    kept_dir = Path(kept_dir)
    manifest = R.read_kept_manifest(kept_dir)
    pack = kept_dir / R.RESUME_FILE
    if not manifest.get("resume"):
        raise FileNotFoundError(f"{kept_dir} was kept without its checkpoint ({R.RESUME_FILE}): keep it again where "
                                f"runs/{manifest.get('run', kept_dir.name)} is, with python -m swaqjax.experiments "
                                "keep --resumable --run DIR")
    if not pack.is_file():  # kept resumable, the pack moved out of the tree into git history
        raise FileNotFoundError(f"{pack} is missing (kept resumable at {manifest['resume'].get('checkpoint')}; packs "
                                f"leave the tree to keep it inside a device call's carry): bring it back with bash "
                                f"experiments/gpu/restore_kept.sh COMMIT {kept_dir}, COMMIT from git log --oneline "
                                f"-- {pack}")
    name, iteration = manifest["run"], int(manifest["resume"]["checkpoint"])
    dest = Path(runs_dir) / name
    have = R.checkpoint_iterations(dest) if dest.is_dir() else []
    if have and have[-1] >= iteration:
        raise FileExistsError(f"{dest} already has checkpoint {have[-1]} (the kept one is {iteration}): nothing to restore")
    if dest.exists() and not force:
        raise FileExistsError(f"{dest} exists ({f'checkpoint {have[-1]}' if have else 'no checkpoint'}, the kept one is "
                              f"{iteration}): pass --force to replace it with the kept run")
    tmp = Path(runs_dir) / f".{name}.restore"
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir(parents=True)
    with tarfile.open(pack, "r:xz") as tar:
        if any(not (m.name == name or m.name.startswith(name + "/")) for m in tar.getmembers()):
            raise CheckpointError(f"{pack} holds files outside {name}/: not a resume pack of this run")
        tar.extractall(tmp, filter="data")
    got = R.checkpoint_iterations(tmp / name)
    if got != [iteration]:
        shutil.rmtree(tmp)
        raise CheckpointError(f"{pack} should hold checkpoint {iteration} but holds {got}: keep the run again")
    if dest.exists():
        shutil.rmtree(dest)
    os.replace(tmp / name, dest)
    tmp.rmdir()
    log(f"restored {dest} at checkpoint {iteration} from {kept_dir}: "
        f"python -m swaqjax.train --run {dest} --resume goes on from there")
    return dest


def keep_run(run_dir: Path, results_root: Path = R.RESULTS_DIR, allow_unfinished: bool = False,
             log: Any = print, resumable: bool = False) -> Path:
    """Write the kept folder of `run_dir` (module docstring) under `results_root/<robot>/` and
    return it. Replaces an older kept copy. ValueError for a run that has not finished (unless
    `allow_unfinished`) or has no checkpoint. `resumable`: also pack its latest checkpoint
    (resume.tar.xz), so another machine can train it further (`restore_run`)."""
    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise FileNotFoundError(f"run directory {run_dir} does not exist: pass --run runs/NAME")
    rec = R.read_run_dir(run_dir)
    if rec.done is None:
        raise ValueError(f"{run_dir} has no checkpoint yet: nothing to keep (train it first)")
    if not rec.finished and not allow_unfinished:
        raise ValueError(f"{run_dir} has not finished (latest checkpoint {rec.done} of {rec.iterations} iterations): "
                         "resume it first, or pass --allow-unfinished to keep it as it is")
    rows = [r for r in rec.rows if r[M.ITERATION] < rec.done]  # what a resume would keep
    dest = R.results_dir_for(results_root, rec.robot) / rec.name
    tmp = dest.with_name(dest.name + ".tmp")
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir(parents=True)
    contract = export_policy(run_dir, tmp, rec.done, log=lambda s: None)
    write_gz_metrics(tmp / R.KEPT_METRICS_FILE, cut_rows(rows))
    for name in (R.SESSIONS_FILE, R.EVAL_FILE):
        if (run_dir / name).is_file():
            shutil.copy2(run_dir / name, tmp / name)
    resume = None
    if resumable:
        pack = pack_resume(run_dir, rec.done, tmp / R.RESUME_FILE)
        resume = {"file": R.RESUME_FILE, "checkpoint": rec.done, "bytes": pack.stat().st_size}
    manifest = {
        "schema": SCHEMA, "run": rec.name, "checkpoint": rec.done, "finished": rec.finished,
        "iterations": rec.iterations, "rows": len(rows), "kept_keys": list(KEPT_KEYS),
        "kept_prefixes": list(KEPT_PREFIXES),
        "actor_params": int(contract["source"]["params_deploy"]), "source": str(run_dir), "resume": resume,
    }
    (tmp / R.KEPT_MANIFEST).write_text(json.dumps(manifest, indent=2) + "\n")
    if dest.exists():
        shutil.rmtree(dest)
    os.replace(tmp, dest)
    from swaqjax.deploy.bundle import README_FILE
    from swaqjax.export import readme

    (dest / README_FILE).write_text(readme(contract, dest))  # its commands name the kept folder, not the staging one
    size = sum(p.stat().st_size for p in dest.iterdir())
    log(f"kept {run_dir} (checkpoint {rec.done}, {len(rows)} rows{', resumable' if resumable else ''}) in {dest} "
        f"({size / 1e6:.1f} MB)")
    return dest
