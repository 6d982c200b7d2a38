"""`swaqjax.compare`: block means by hand, labels, gzipped metrics, the files it writes, its errors."""

import gzip
import json

import pytest

from swaqjax import compare as CMP
from swaqjax import metrics as M


def _write(path, rows, gz=False):
    text = "".join(json.dumps(r) + "\n" for r in rows)
    if gz:
        with gzip.open(path, "wt") as f:
            f.write(text)
    else:
        path.write_text(text)
    return path


def test_block_means_by_hand():
    rows = [{"iteration": 0, "a": 1.0}, {"iteration": 1, "a": 3.0, "b": None}, {"iteration": 2, "a": None, "b": 4.0},
            {"iteration": 5, "a": 10.0, "b": 2.0}]
    got = CMP.block_means(rows, ["a", "b"], every=3)
    assert got == [{"iterations": [0, 2], "a": 2.0, "b": 4.0}, {"iterations": [3, 5], "a": 10.0, "b": 2.0}]
    with pytest.raises(ValueError, match="--every"):
        CMP.block_means(rows, ["a"], every=0)


def test_runs_from_files_gzips_and_run_dirs(tmp_path, capsys):
    rows = [{"iteration": i, M.EPISODE_LENGTH: 10.0 * i, M.ACTION_STD: 1.0} for i in range(6)]
    run = tmp_path / "g1_noclip"
    run.mkdir()
    _write(run / "metrics.jsonl", rows)
    packed = _write(tmp_path / "clip.jsonl.gz", rows[:4], gz=True)
    runs = CMP.parse_runs([str(run), f"clip={packed}"])
    assert list(runs) == ["g1_noclip", "clip"]
    out = tmp_path / "cmp"
    assert CMP.main([str(run), f"clip={packed}", "--every", "3", "--out", str(out)]) == 0
    printed = capsys.readouterr()
    assert "| 0–2 | g1_noclip | 10 | 1 |" in printed.out and "| 3–3 | clip | 30 | 1 |" in printed.out
    assert "note: no run has" in printed.err  # the default keys these rows lack are left out
    data = json.loads((out / "compare.json").read_text())
    assert data["blocks"]["g1_noclip"][1] == {"iterations": [3, 5], M.EPISODE_LENGTH: 40.0, M.ACTION_STD: 1.0}
    assert (out / "compare.png").stat().st_size > 10_000 and (out / "compare.md").read_text().startswith("|")


def test_bad_input_says_what_is_wrong(tmp_path, capsys):
    assert CMP.main([str(tmp_path / "nowhere.jsonl")]) == 2
    assert "no metrics file" in capsys.readouterr().err
    assert CMP.main([str(tmp_path)]) == 2
    assert "run directory" in capsys.readouterr().err
    f = _write(tmp_path / "m.jsonl", [{"iteration": 0, "x": 1.0}])
    assert CMP.main([f"a={f}", f"a={f}"]) == 2
    assert "two runs are labelled 'a'" in capsys.readouterr().err
    assert CMP.main([str(f), "--keys", "episode/length"]) == 2
    assert "no run has any of the metrics" in capsys.readouterr().err
