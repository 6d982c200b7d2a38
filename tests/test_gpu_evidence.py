"""experiments/gpu/evidence.py: pair.sh calls' files back into runs/ and into a docs/bench folder,
each call's log named by the iterations it trained, and the earlier metrics it makes a prefix of."""

from __future__ import annotations

import gzip
import importlib.util
import io
import json
import tarfile
from pathlib import Path

import pytest

from swaqjax import metrics as M

_spec = importlib.util.spec_from_file_location(
    "evidence", Path(__file__).resolve().parents[1] / "experiments" / "gpu" / "evidence.py")
EV = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(EV)


def _rows(n: int, scale: float = 1.0) -> list[dict]:
    return [{"iteration": i, "episode/return": 0.1 * i * scale, "terrain/mean_level": 0.5 + i} for i in range(n)]


def _jsonl(rows: list[dict]) -> bytes:
    return "".join(json.dumps(r) + "\n" for r in rows).encode()


def _tar(files: dict[str, bytes], gz: bool) -> bytes:
    buf = io.BytesIO()
    with tarfile.open(fileobj=buf, mode="w:gz" if gz else "w") as tar:
        for name, data in files.items():
            info = tarfile.TarInfo(name)
            info.size = len(data)
            tar.addfile(info, io.BytesIO(data))
    return buf.getvalue()


def _split(folder: Path, stem: str, data: bytes, parts: int) -> None:
    step = -(-len(data) // parts)
    for k in range(parts):
        (folder / f"{stem}.part{k:02d}").write_bytes(data[k * step:(k + 1) * step])


def _session(sid: str, a: int, b: int) -> list[dict]:
    return [{"event": "start", "session": sid, "from_iteration": a, "device": "GPU"},
            {"event": "end", "session": sid, "to_iteration": b, "status": "stopped"}]


@pytest.fixture()
def calls(tmp_path):
    """Two pair.sh calls that trained fork `r1` (of `r0` at 3) from 3 to 4 and from 4 to 6."""
    sessions = [{"event": "fork", "source": "runs/r0", "iteration": 3}, *_session("a", 3, 4), *_session("b", 4, 6)]
    run = {"r1/config.json": b'{"robot": "g1"}\n', "r1/metrics.jsonl": _jsonl(_rows(6)),
           "r1/sessions.jsonl": _jsonl(sessions), "r1/curves.png": b"png", "r1.train.log": b"both calls\n",
           "gpu.txt": b"NVIDIA H100 80GB HBM3\n"}
    one, two = tmp_path / "1", tmp_path / "2"
    for folder, log in ((one, b"call one\n"), (two, b"call two\n")):
        folder.mkdir()
        (folder / "r1.train.log").write_bytes(log)
    early = dict(run, **{"r1/metrics.jsonl": _jsonl(_rows(4))})
    _split(one, "results.tar.gz", _tar(early, gz=True), 1)
    _split(two, "results.tar.gz", _tar(run, gz=True), 3)  # the latest call's, in three parts
    _split(two, "r1.ckpt.tar", _tar({"r1/checkpoints/6/state": b"x" * 100}, gz=False), 2)
    return [one, two]


def test_evidence_restores_the_runs_and_writes_one_log_per_call(tmp_path, calls, capsys):
    bench, runs = tmp_path / "bench" / "h100_s99", tmp_path / "runs"
    old = tmp_path / "bench" / "h100_s98"
    old.mkdir(parents=True)
    K_rows = [json.loads(M.row_json(r)) for r in _rows(3)]
    with gzip.open(old / "r0.metrics.jsonl.gz", "wt") as f:  # the fork's source up to 3: a prefix
        f.write("".join(json.dumps(r) + "\n" for r in K_rows))
    with gzip.open(old / "r1.metrics.jsonl.gz", "wt") as f:  # other values: not a prefix
        f.write("".join(json.dumps(r) + "\n" for r in _rows(2, scale=2.0)[1:]))
    assert EV.main(["--calls", *map(str, calls), "--bench", str(bench), "--runs-dir", str(runs)]) == 0

    assert (runs / "r1" / "checkpoints" / "6" / "state").read_bytes() == b"x" * 100
    assert len(M.read_metrics(runs / "r1" / "metrics.jsonl")) == 6  # the latest call's files, not the first's
    assert (bench / "r1.train_3-4.log").read_text() == "call one\n"
    assert (bench / "r1.train_4-6.log").read_text() == "call two\n"
    assert (bench / "gpu.txt").read_text().startswith("NVIDIA H100")
    assert (bench / "r1_curves.png").read_bytes() == b"png" and not (bench / "r1_losses.png").exists()
    back = M.read_metrics(bench / "r1.metrics.jsonl.gz")
    assert [r["iteration"] for r in back] == list(range(6)) and back[5]["episode/return"] == pytest.approx(0.5)
    assert json.loads((bench / "r1.config.json").read_text()) == {"robot": "g1"}
    out = capsys.readouterr().out
    assert f"superseded: {old / 'r0.metrics.jsonl.gz'}" in out
    assert "r1.metrics.jsonl.gz holds" not in out


def test_evidence_writes_every_run_of_calls_that_trained_different_runs(tmp_path, calls):
    three = tmp_path / "3"  # a later call that trained another run only
    three.mkdir()
    (three / "r2.train.log").write_text("r2's call\n")
    other = {"r2/config.json": b'{"robot": "go1"}\n', "r2/metrics.jsonl": _jsonl(_rows(2)),
             "r2/sessions.jsonl": _jsonl(_session("c", 0, 2))}
    _split(three, "results.tar.gz", _tar(other, gz=True), 1)
    bench, runs = tmp_path / "bench" / "s99", tmp_path / "runs"
    assert EV.main(["--calls", *map(str, calls), str(three), "--bench", str(bench), "--runs-dir", str(runs)]) == 0
    assert len(M.read_metrics(bench / "r1.metrics.jsonl.gz")) == 6 and len(M.read_metrics(bench / "r2.metrics.jsonl.gz")) == 2
    assert (bench / "r1.train_4-6.log").read_text() == "call two\n" and (bench / "r2.train_0-2.log").is_file()


def test_evidence_refuses_logs_that_do_not_match_the_sessions(tmp_path, calls):
    extra = tmp_path / "0"  # a call of another session: three logs against two recorded sessions
    extra.mkdir()
    (extra / "r1.train.log").write_text("older\n")
    with pytest.raises(ValueError, match="3 call\\(s\\) brought a train log back but .* records 2"):
        EV.main(["--calls", str(extra), *map(str, calls), "--bench", str(tmp_path / "b"), "--runs-dir", str(tmp_path / "r")])


def test_evidence_needs_pair_sh_results(tmp_path):
    (tmp_path / "1").mkdir()
    with pytest.raises(SystemExit):
        EV.main(["--calls", str(tmp_path / "1"), "--bench", str(tmp_path / "b")])


def test_evidence_unpacks_grid_calls_kept_folders_and_logs(tmp_path, calls):
    """grid.sh calls bring kept folders (results/ROBOT/NAME) back: each call's in order, a later
    copy of a run replacing the earlier one whole; each call's grid.log is kept as grid_K.log."""
    root = tmp_path / "repo"
    stale = root / "results" / "g1" / "g1_swaq_s0"
    stale.mkdir(parents=True)
    (stale / "resume.tar.xz").write_bytes(b"old pack")  # an older kept copy: replaced, not merged
    three, four = tmp_path / "3", tmp_path / "4"
    for folder, ckpt in ((three, b"100"), (four, b"200")):
        folder.mkdir()
        kept = {"results/g1/g1_swaq_s0/kept.json": b'{"checkpoint": ' + ckpt + b"}",
                "results/g1/g1_swaq_s0/config.json": b'{"robot": "g1"}'}
        if folder is four:
            kept["results/g1/g1_mlp_s0/kept.json"] = b'{"checkpoint": 50}'
        _split(folder, "kept.tar", _tar(kept, gz=False), 2)
        (folder / "grid.log").write_text(f"grid call {folder.name}\n")
    bench = tmp_path / "bench" / "s99"
    assert EV.main(["--calls", *map(str, calls), str(three), str(four), "--bench", str(bench),
                    "--runs-dir", str(tmp_path / "runs"), "--root", str(root)]) == 0
    assert json.loads((stale / "kept.json").read_text()) == {"checkpoint": 200}  # the latest call's
    assert not (stale / "resume.tar.xz").exists()
    assert (root / "results" / "g1" / "g1_mlp_s0" / "kept.json").is_file()
    assert (bench / "grid_3.log").read_text() == "grid call 3\n" and (bench / "grid_4.log").is_file()
    assert not (bench / "grid_1.log").exists()


def test_evidence_refuses_a_kept_tar_outside_results(tmp_path):
    with pytest.raises(ValueError, match="only results/ROBOT/NAME"):
        EV.unpack_kept(_tar({"docs/x/y/z.json": b"{}"}, gz=False), tmp_path)
