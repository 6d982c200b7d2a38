"""The policies shipped in policies/: each still loads, is what today's code would write, and walks.

A change to the observation layout or scales, the joint order, the PD gains, the time steps or
the actor would silently break a shipped policy for everyone who runs it from a fresh clone;
these tests fail instead, and the fix is to re-export it (`python -m swaqjax.export --policy
policies/NAME --out policies/NAME` rebuilds the folder from its params.npz and config.json).
Per folder: its contract equals the one today's code builds from its config; its ONNX graph
equals its JAX params over 100 steps; in plain MuJoCo it walks 4 s on flat ground without a fall.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from swaqjax.deploy import bundle
from swaqjax.deploy.contract import build_contract
from swaqjax.deploy.jax_policy import actor_module, load_policy_folder
from swaqjax.robots import get_robot

POLICIES = Path(__file__).resolve().parents[1] / "policies"
SHIPPED = sorted(p for p in POLICIES.iterdir() if (p / bundle.POLICY_JSON).is_file()) if POLICIES.is_dir() else []


def test_the_repository_ships_a_policy():
    assert SHIPPED, f"no policy folder under {POLICIES}: the README's first sim2sim command would fail"


@pytest.mark.parametrize("folder", SHIPPED, ids=[p.name for p in SHIPPED])
def test_a_shipped_policy_is_what_todays_export_writes(folder):
    cfg, _, contract = load_policy_folder(folder)
    method, _, in_dim = actor_module(cfg)
    today = build_contract(cfg, get_robot(cfg.robot), method.actor, method.actor_inputs, contract["model"],
                           contract["carry"], contract["source"])
    today = json.loads(json.dumps(today))  # tuples -> lists, as policy.json holds them
    for key in today:
        assert contract[key] == today[key], f"{folder.name}: policy.json '{key}' differs from today's; re-export it"
    assert contract["observation"]["size"] == in_dim
    readme = (folder / bundle.README_FILE).read_text()  # its commands run this folder, not where it was exported
    assert f"--policy policies/{folder.name} " in readme and "/tmp/" not in readme


@pytest.mark.parametrize("folder", SHIPPED, ids=[p.name for p in SHIPPED])
def test_a_shipped_policys_onnx_equals_its_params(folder):
    from swaqjax.export import parity

    cfg, variables, contract = load_policy_folder(folder)
    _, actor, in_dim = actor_module(cfg)
    check = parity(actor, variables, (folder / bundle.ONNX_FILE).read_bytes(), contract["carry"], in_dim, steps=100)
    assert check["max_abs_action_diff"] <= 1e-4 and check["max_abs_action"] > 0.05, check


@pytest.mark.parametrize("folder", SHIPPED, ids=[p.name for p in SHIPPED])
def test_a_shipped_policy_walks_on_flat_ground_in_plain_mujoco(folder):
    from swaqjax.sim2sim import Sim2SimConfig, simulate

    report = simulate(folder, cfg=Sim2SimConfig(scene="flat", seconds=4.0, command=(0.5, 0.0, 0.0)))
    (episode,) = report["episodes"]
    assert not episode["fell"], episode
    assert episode["forward"] > 1.0, episode  # 0.5 m/s commanded: a policy that stands goes ~0.1 m
