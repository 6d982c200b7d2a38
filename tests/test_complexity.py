"""The paper's complexity table (`python -m swaqjax.complexity --all`): every cell checked against
the paper, the DWAQ and Transformer counts pinned, the quoted ratios, and the size search's
arithmetic (experiments/size_search.py) against the Flax parameter trees it is meant to model."""

import dataclasses

import pytest
from conftest import load_script

from swaqjax.complexity import main as complexity_main
from swaqjax.complexity import paper_comparison, robot_complexity
from swaqjax.config import NetworkConfig


@pytest.fixture(scope="module")
def g1():
    return robot_complexity(num_joints=13, num_scan=54)


@pytest.fixture(scope="module")
def size_search():
    return load_script("size_search")


def test_paper_table_cells(g1):
    rows = {r["method"]: r["cells"] for r in paper_comparison(g1)["rows"]}
    assert list(rows) == ["dwaq", "swaq", "mlp", "lstm_heightmap", "transformer",
                          "swaq_no_terrain", "swaq_no_state", "swaq_no_recon"]
    # SWAQ, the two PPO baselines and the ablations reproduce the paper to the digit
    for m in ("swaq", "mlp", "lstm_heightmap", "swaq_no_terrain", "swaq_no_state", "swaq_no_recon"):
        assert all(c["match"] in (True, None) for c in rows[m].values()), m
    assert rows["swaq_no_terrain"]["params_train"]["match"] is None  # the paper gives no train count
    # every input dimension in the paper's notation
    assert {m: c["input"]["ours"] for m, c in rows.items()} == {
        "dwaq": "50+10x50", "swaq": "50", "mlp": "50", "lstm_heightmap": "50+54", "transformer": "16x50",
        "swaq_no_terrain": "50", "swaq_no_state": "50", "swaq_no_recon": "50"}
    # DWAQ with DreamWaQ's published sizes; the Transformer at the nearest sensible sizes
    d, t = rows["dwaq"], rows["transformer"]
    assert (d["params_train"]["ours"], d["params_deploy"]["ours"], d["macs_m"]["ours"]) == (292_658, 275_373, 0.274)
    assert (t["params_train"]["ours"], t["params_deploy"]["ours"], t["macs_m"]["ours"]) == (424_474, 424_474, 6.609)
    assert not any(c["match"] for k, c in d.items() if k != "input")
    assert not any(c["match"] for k, c in t.items() if k != "input")


def test_ratios_from_our_counts(g1):
    r = paper_comparison(g1)["ratios"]
    m = g1["methods"]
    assert m["swaq"]["macs_deploy"] == 478_848 and m["transformer"]["macs_deploy"] == 6_608_512
    assert r["transformer_over_swaq_macs"]["ours"] == pytest.approx(6_608_512 / 478_848)
    assert round(r["transformer_over_swaq_macs"]["ours"], 1) == 13.8 and r["transformer_over_swaq_macs"]["paper"] == 13.7
    assert r["swaq_fewer_macs_than_dwaq"]["ours"] == pytest.approx(1 - 478_848 / 274_240)  # negative: SWAQ uses more
    # the paper's own numbers give its quoted ratios (so the formulas are the paper's)
    assert round(1 - 0.479 / 0.861, 3) == r["swaq_fewer_macs_than_dwaq"]["paper"]
    assert round(6.583 / 0.479, 1) == r["transformer_over_swaq_macs"]["paper"]


def test_size_search_arithmetic_equals_flax_counts(size_search):
    """The search's formulas count what the Flax modules build: for the defaults, and for other
    sizes so that no term is right only by accident."""
    s = size_search
    for net, dw, tf in (
        (NetworkConfig(), s.DWAQ_DREAMWAQ, s.TRANSFORMER_DEFAULT),
        (dataclasses.replace(NetworkConfig(), dwaq_encoder_sizes=(256, 32, 16), dwaq_latent_dim=7,
                             dwaq_decoder_sizes=(32,), dwaq_actor_sizes=(64, 64), transformer_dim=48,
                             transformer_layers=2, transformer_mlp=96, transformer_head_sizes=(64, 32)),
         s.DWAQ(500, (256, 32, 16), 7, (32,), 50, (64, 64)), s.Transformer(48, 2, 96, (64, 32))),
    ):
        r = robot_complexity(13, 54, ("dwaq", "transformer"), net)["methods"]
        counts = s.dwaq_counts(dw)
        assert r["dwaq"]["params_train"] == counts["params train, MACs train"].params
        assert r["dwaq"]["macs_train"] == counts["params train, MACs train"].macs
        assert r["dwaq"]["params_deploy"] == counts["params deploy, MACs deploy"].params
        assert r["dwaq"]["macs_deploy"] == counts["params deploy, MACs deploy"].macs
        assert (r["transformer"]["params_deploy"], r["transformer"]["macs_deploy"]) == tuple(s.transformer_counts(tf))


def test_size_search_finds_no_exact_match(size_search):
    """The documented result: nothing in the grids reproduces the paper's DWAQ or Transformer."""
    for search in (size_search.search_dwaq, size_search.search_transformer):
        total, hits, rows = search()
        assert total > 30_000 and hits == [] and rows[0][0] < 0.005


def test_cli_all(capsys, tmp_path):
    assert complexity_main(["--all", "--json", str(tmp_path / "c.json")]) == 0
    out = capsys.readouterr().out
    assert "the paper's table (g1)" in out and "\u2713" in out and "\u2717 (865,164)" in out
    assert "13.8 x SWAQ's MACs (paper: 13.7 x)" in out and "MORE inference MACs than our DWAQ" in out
    assert complexity_main(["--all", "--robot", "go1"]) == 0
    assert "the paper's values are for the g1" in capsys.readouterr().out
    assert complexity_main([]) == 2
    assert "--robot is required" in capsys.readouterr().err
    assert complexity_main(["--all", "--method", "swaq"]) == 2
