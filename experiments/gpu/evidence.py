"""After `pair.sh` / `grid.sh` device calls: restore their runs here and write their evidence to docs/bench.

    python3 experiments/gpu/evidence.py --calls /work/.device/1 /work/.device/2 --bench docs/bench/h100_2026-12-25_s27

`--calls` are the folders the calls' files came back to, in the order the calls ran; they may
train different runs. Every call's `results.tar.gz.partNN` (its runs' config, metrics, sessions,
plots, logs) is unpacked into `--runs-dir` (default runs) in that order, so a run's latest call
wins; from the latest call that holds each, `NAME.ckpt.tar.partNN` (the run's latest checkpoint)
too, and `jax_cache.tar` (XLA's programs: carry "runs/jax_cache" to the next machine
of that GPU kind). Every call's `kept.tar.partNN` (grid.sh: results/ROBOT/NAME kept resumable) is
unpacked into `--root` (default the repository) in call order, replacing an older kept copy of the
same run. Then, per run, `--bench` gets what docs/bench/README.md asks of a training run:

    NAME.config.json  NAME.metrics.jsonl.gz (every row, `metrics.row_json`, a fixed gzip header)
    NAME.sessions.jsonl  NAME_curves.png  NAME_losses.png  NAME_rewards.png
    NAME.train_A-B.log   one per call that trained it (A, B: the iterations it went from and to)
    gpu.txt              grid_K.log (grid.sh's log of the K-th call, 1-based, where it ran)

Last it names every other committed metrics file of the run (or of the run it was forked from)
whose rows are the first rows of the new file: prefixes that docs/bench keeps once (remove them
and update docs/bench/README.md's table). Nothing else is deleted.
"""

from __future__ import annotations

import argparse
import glob
import io
import json
import shutil
import sys
import tarfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO))

from swaqjax import metrics as M  # noqa: E402
from swaqjax.experiments import keep as K  # noqa: E402
from swaqjax.experiments import runs as R  # noqa: E402

PLOTS = ("curves", "losses", "rewards")


def joined_parts(folder: Path, stem: str) -> bytes | None:
    """The bytes of `stem.partNN` files in `folder` joined in order, or None if there are none."""
    parts = sorted(folder.glob(f"{stem}.part*"))
    return b"".join(p.read_bytes() for p in parts) if parts else None


def latest_with(calls: list[Path], stem: str) -> bytes | None:
    """`joined_parts` of the last call folder that holds `stem`'s parts."""
    for folder in reversed(calls):
        data = joined_parts(folder, stem)
        if data is not None:
            return data
    return None


def unpack(data: bytes, dest: Path, gz: bool) -> list[str]:
    """Extract a tar (gzipped if `gz`) into `dest`; its member names."""
    dest.mkdir(parents=True, exist_ok=True)
    with tarfile.open(fileobj=io.BytesIO(data), mode="r:gz" if gz else "r:") as tar:
        names = tar.getnames()
        tar.extractall(dest, filter="data")
    return names


def unpack_kept(data: bytes, root: Path) -> list[Path]:
    """Unpack a kept.tar (results/ROBOT/NAME/... members) under `root`, each kept folder replacing
    the one there (an older copy's files must not outlive it); the folders, relative to `root`."""
    with tarfile.open(fileobj=io.BytesIO(data), mode="r:") as tar:
        folders = sorted({Path(*Path(n).parts[:3]) for n in tar.getnames() if len(Path(n).parts) > 3})
        bad = [str(f) for f in folders if f.parts[0] != "results"]
        if bad:
            raise ValueError(f"kept.tar holds {', '.join(bad)}: only results/ROBOT/NAME folders belong in it")
        for f in folders:
            shutil.rmtree(root / f, ignore_errors=True)
        tar.extractall(root, filter="data")
    return folders


def ckpt_names(calls: list[Path]) -> list[str]:
    """Every run with a `NAME.ckpt.tar.partNN` in some call folder."""
    return sorted({Path(p).name.split(".ckpt.tar.part")[0] for c in calls for p in glob.glob(str(c / "*.ckpt.tar.part*"))})


def call_spans(sessions: list[dict], n_calls: int) -> list[tuple[int, int]]:
    """(from, to) iterations of the run's last `n_calls` sessions (sessions.jsonl start/end pairs)."""
    starts = {s["session"]: s for s in sessions if s.get("event") == "start"}
    ends = [s for s in sessions if s.get("event") == "end" and s.get("session") in starts]
    spans = [(int(starts[e["session"]]["from_iteration"]), int(e["to_iteration"])) for e in ends]
    return spans[-n_calls:] if n_calls else []


def write_run_evidence(name: str, run_dir: Path, rows: list[dict], calls: list[Path], bench: Path) -> list[Path]:
    """Write run `name`'s evidence (module docstring; `rows` its metrics) into `bench`; the files written."""
    bench.mkdir(parents=True, exist_ok=True)
    out = [bench / f"{name}.config.json"]
    shutil.copyfile(run_dir / "config.json", out[0])
    out.append(K.write_gz_metrics(bench / f"{name}.metrics.jsonl.gz", rows))
    sessions = run_dir / "sessions.jsonl"
    if sessions.is_file():
        out.append(bench / f"{name}.sessions.jsonl")
        shutil.copyfile(sessions, out[-1])
    for plot in PLOTS:
        if (run_dir / f"{plot}.png").is_file():
            out.append(bench / f"{name}_{plot}.png")
            shutil.copyfile(run_dir / f"{plot}.png", out[-1])
    logs = [c / f"{name}.train.log" for c in calls if (c / f"{name}.train.log").is_file()]
    spans = call_spans(R.read_sessions(sessions), len(logs))
    if len(spans) != len(logs):
        raise ValueError(f"{name}: {len(logs)} call(s) brought a train log back but {run_dir / 'sessions.jsonl'} "
                         f"records {len(spans)} finished session(s): name the --calls of this run only")
    for log, (a, b) in zip(logs, spans):
        out.append(bench / f"{name}.train_{a}-{b}.log")
        shutil.copyfile(log, out[-1])
    return out


def superseded(name: str, run_dir: Path, rows: list[dict], bench: Path, root: Path) -> list[Path]:
    """Committed metrics files of run `name`, or of the run it was forked from, outside `bench`,
    whose rows are the first rows of the run's metrics `rows`: prefixes docs/bench keeps once."""
    rows = [json.loads(M.row_json(r)) for r in rows]  # as the files hold them, whatever their encoding
    names = {name} | {Path(s["source"]).name for s in R.read_sessions(run_dir / "sessions.jsonl")
                      if s.get("event") == "fork"}
    found = []
    for n in sorted(names):
        for path in sorted(root.glob(f"*/{n}.metrics.jsonl.gz")):
            if path.parent.resolve() == bench.resolve():
                continue
            old = [json.loads(M.row_json(r)) for r in M.read_metrics(path)]
            if old and len(old) <= len(rows) and old == rows[:len(old)]:
                found.append(path)
    return found


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--calls", nargs="+", type=Path, required=True, help="the calls' folders, in the order they ran")
    p.add_argument("--bench", type=Path, required=True, help="docs/bench/<card>_<date>_s<session>")
    p.add_argument("--runs-dir", type=Path, default=Path("runs"))
    p.add_argument("--root", type=Path, default=REPO, help="where kept.tar's results/ROBOT/NAME go (default the repository)")
    args = p.parse_args(argv)
    missing = [str(c) for c in args.calls if not c.is_dir()]
    if missing:
        p.error(f"no such call folder: {', '.join(missing)}")
    results = [data for c in args.calls if (data := joined_parts(c, "results.tar.gz")) is not None]
    if not results:
        p.error("no results.tar.gz.partNN in any of --calls: were they pair.sh or grid.sh calls?")
    members = [m for data in results for m in unpack(data, args.runs_dir, gz=True)]  # in call order: the latest wins
    for name in ckpt_names(args.calls):
        unpack(latest_with(args.calls, f"{name}.ckpt.tar"), args.runs_dir, gz=False)
        latest = max(int(c.name) for c in (args.runs_dir / name / "checkpoints").iterdir() if c.name.isdigit())
        print(f"restored {args.runs_dir / name}/checkpoints/{latest}")
    for folder in reversed(args.calls):
        if (folder / "jax_cache.tar").is_file():
            unpack((folder / "jax_cache.tar").read_bytes(), args.runs_dir, gz=False)
            print(f"XLA's cache in {args.runs_dir / 'jax_cache'}: carry \"runs/jax_cache\" to a fresh machine of this GPU kind")
            break
    for folder in args.calls:
        data = joined_parts(folder, "kept.tar")
        if data is not None:
            for kept in unpack_kept(data, args.root):
                print(f"kept {kept} (resume: python -m swaqjax.experiments restore --kept {kept})")
    runs = sorted({m.split("/")[0] for m in members if m.endswith("/config.json")})
    if "gpu.txt" in members:
        args.bench.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(args.runs_dir / "gpu.txt", args.bench / "gpu.txt")
    for k, folder in enumerate(args.calls, 1):
        if (folder / "grid.log").is_file():
            args.bench.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(folder / "grid.log", args.bench / f"grid_{k}.log")
    for name in runs:
        run_dir = args.runs_dir / name
        rows = M.read_metrics(run_dir / "metrics.jsonl")
        written = write_run_evidence(name, run_dir, rows, args.calls, args.bench)
        print(f"{name}: wrote {len(written)} files to {args.bench} ({', '.join(w.name for w in written)})")
        for path in superseded(name, run_dir, rows, args.bench, args.bench.parent):
            print(f"  superseded: {path} holds a prefix of its rows (remove it; docs/bench/README.md's table)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
