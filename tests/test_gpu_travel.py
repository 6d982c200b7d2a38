"""experiments/gpu/travel.sh: docs/, the shipped policies and the kept runs' policy files leave
git's index for device calls and come back as HEAD has them, the files untouched; no commit can
record them deleted meanwhile; the carry it reports drops by their size."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
from pathlib import Path

import pytest

GPU = Path(__file__).resolve().parents[1] / "experiments" / "gpu"
ENV = {**os.environ, "GIT_AUTHOR_NAME": "t", "GIT_AUTHOR_EMAIL": "t@t", "GIT_COMMITTER_NAME": "t",
       "GIT_COMMITTER_EMAIL": "t@t"}

pytestmark = pytest.mark.skipif(shutil.which("git") is None, reason="needs git")


def _git(repo: Path, *args: str, check: bool = True) -> subprocess.CompletedProcess:
    return subprocess.run(["git", *args], cwd=repo, env=ENV, capture_output=True, text=True, check=check)


def _travel(repo: Path, mode: str, check: bool = True) -> subprocess.CompletedProcess:
    return subprocess.run(["bash", "experiments/gpu/travel.sh", mode], cwd=repo, env=ENV,
                          capture_output=True, text=True, check=check)


@pytest.fixture()
def repo(tmp_path):
    """A repository with code, 200 kB of evidence under docs/, a kept run, a shipped policy and the
    two scripts, committed."""
    repo = tmp_path / "repo"
    (repo / "experiments" / "gpu").mkdir(parents=True)
    (repo / "docs" / "bench").mkdir(parents=True)
    for name in ("travel.sh", "common.sh"):
        shutil.copy(GPU / name, repo / "experiments" / "gpu" / name)
    (repo / "train.py").write_text("print('train')\n")
    (repo / "docs" / "RESULTS.md").write_text("# results\n")
    (repo / "docs" / "bench" / "metrics.jsonl.gz").write_bytes(os.urandom(200_000))
    kept = repo / "results" / "g1" / "g1_swaq_s0"
    kept.mkdir(parents=True)
    for name, size in (("kept.json", 100), ("config.json", 100), ("params.npz", 50_000), ("policy.onnx", 60_000)):
        (kept / name).write_bytes(os.urandom(size))
    (repo / "policies" / "g1_swaq").mkdir(parents=True)
    (repo / "policies" / "g1_swaq" / "params.npz").write_bytes(os.urandom(40_000))
    _git(repo, "init", "-q")
    _git(repo, "add", "-A")
    _git(repo, "commit", "-q", "-m", "first")
    return repo


def _travelling(repo: Path) -> set[str]:
    """What a device call sends: tracked and untracked-not-ignored files."""
    tracked = _git(repo, "ls-files").stdout.split()
    others = _git(repo, "ls-files", "--others", "--exclude-standard").stdout.split()
    return set(tracked) | set(others)


def _mode(out: str) -> str:
    return re.search(r"travel: (light|full)", out).group(1)


def test_light_leaves_docs_behind_and_full_brings_it_back_as_head_has_it(repo):
    exclude = (repo / ".git" / "info" / "exclude").read_text()
    head = _git(repo, "rev-parse", "HEAD").stdout
    out = _travel(repo, "light").stdout
    assert _mode(out) == "light"
    travelling = _travelling(repo)
    assert not any(p.startswith(("docs/", "policies/")) or p.endswith((".npz", ".onnx")) for p in travelling)
    assert {"train.py", "experiments/gpu/travel.sh", "results/g1/g1_swaq_s0/kept.json",
            "results/g1/g1_swaq_s0/config.json"} <= travelling  # what the grid reads still travels
    (repo / "results" / "g1" / "g1_swaq_s0" / "resume.tar.xz").write_bytes(b"pack")  # restore_kept.sh
    newly = repo / "results" / "g1" / "g1_dwaq_s0"  # a run a call brings back kept
    newly.mkdir()
    (newly / "params.npz").write_bytes(b"new")
    assert "results/g1/g1_swaq_s0/resume.tar.xz" in _travelling(repo)
    assert "results/g1/g1_dwaq_s0/params.npz" not in _travelling(repo)
    assert (repo / "docs" / "bench" / "metrics.jsonl.gz").stat().st_size == 200_000  # files stay
    assert _travel(repo, "light").returncode == 0  # twice is once

    (repo / "train.py").write_text("print('changed')\n")
    refused = _git(repo, "commit", "-q", "-am", "would delete docs", check=False)
    assert refused.returncode != 0 and "travel.sh full" in refused.stderr
    assert _git(repo, "rev-parse", "HEAD").stdout == head

    assert _mode(_travel(repo, "full").stdout) == "full"
    assert {"docs/RESULTS.md", "docs/bench/metrics.jsonl.gz", "results/g1/g1_swaq_s0/params.npz",
            "policies/g1_swaq/params.npz", "results/g1/g1_dwaq_s0/params.npz"} <= _travelling(repo)
    assert set(_git(repo, "status", "--porcelain").stdout.splitlines()) == {
        " M train.py", "?? results/g1/g1_dwaq_s0/", "?? results/g1/g1_swaq_s0/resume.tar.xz"}
    assert (repo / ".git" / "info" / "exclude").read_text() == exclude
    _git(repo, "commit", "-q", "-am", "a commit after full")  # allowed again, docs/ kept
    assert "docs/RESULTS.md" in _git(repo, "ls-files").stdout


def test_light_refuses_staged_changes_under_docs(repo):
    (repo / "docs" / "RESULTS.md").write_text("# results, edited\n")
    _git(repo, "add", "docs/RESULTS.md")
    refused = _travel(repo, "light", check=False)
    assert refused.returncode != 0 and "staged changes" in refused.stderr
    assert "docs/RESULTS.md" in _git(repo, "ls-files").stdout


def test_carry_bytes_drops_by_what_leaves(repo):
    def carried() -> int:
        out = subprocess.run(["bash", "-c", "source experiments/gpu/common.sh && carry_bytes"], cwd=repo,
                             env=ENV, capture_output=True, text=True, check=True).stdout
        total, whl = map(int, out.split())
        assert whl == 0  # no .whl in this repository
        return total

    full = carried()
    _travel(repo, "light")
    left = [*(repo / "docs").rglob("*"), *(repo / "policies").rglob("*"), *(repo / "results").rglob("*.npz"),
            *(repo / "results").rglob("*.onnx")]
    assert full - carried() == sum(p.stat().st_size for p in left if p.is_file())
