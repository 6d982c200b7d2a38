"""Every CLI's bad input: one `error: ...` line on stderr that names what was wrong, exit status 2,
no traceback (train's own cases are in tests/test_train.py, eval's in tests/test_eval.py).

Each case fails before anything is compiled, so the file takes seconds.
"""

from __future__ import annotations

import pytest

from swaqjax import bench, complexity
from swaqjax import eval as E
from swaqjax.analysis.__main__ import main as analysis_main


@pytest.mark.parametrize("main, argv, expected", [
    (complexity.main, ["--robot", "nope"], "unknown robot 'nope'"),
    (complexity.main, ["--robot", "go1", "--critic-dim", "-3"], "--critic-dim -3"),
    (complexity.main, ["--robot", "go1", "--json", "{tmp}/no/such/dir/x.json"], "--json {tmp}/no/such/dir/x.json"),
    (bench.main, ["env", "--robot", "nope", "--json", "{tmp}/b.json"], "unknown robot 'nope'"),
    (bench.main, ["env", "--set", "env.num_envs=x", "--json", "{tmp}/b.json"],
     "env.num_envs: cannot read 'x': it takes a whole number"),
    (bench.main, ["env", "--set", "env.randomization.friction=0.5", "--json", "{tmp}/b.json"],
     "two comma-separated values lo,hi"),
    (bench.main, ["train", "--devices", "64", "--json", "{tmp}/b.json"], "--devices [64]"),
    (E.main, ["--run", "{tmp}/nope"], "run directory {tmp}/nope does not exist"),
    (E.main, ["--run", "{tmp}"], "no run config"),
    (analysis_main, ["probes", "--run", "{tmp}/nope"], "run directory {tmp}/nope does not exist"),
    (analysis_main, ["terrain", "--run", "{tmp}"], "no run config"),
    (analysis_main, ["probes", "--run", "{tmp}", "--test-fraction", "1.5"], "--test-fraction 1.5: must be in (0, 1)"),
    (analysis_main, ["all", "--run", "{tmp}", "--seconds", "0"], "seconds = 0"),
    (analysis_main, ["contact", "--run", "{tmp}", "--force-fraction", "-1"], "--force-fraction -1: must be >= 0"),
    (analysis_main, ["compare", "--runs", "{tmp}"], "analysis/probes.json does not exist"),
])
def test_cli_error_exit_2(main, argv, expected, tmp_path, capsys):
    argv = [a.replace("{tmp}", str(tmp_path)) for a in argv]
    assert main(argv) == 2
    err = capsys.readouterr().err
    line = [s for s in err.splitlines() if s.startswith("error: ")]
    assert len(line) == 1 and expected.replace("{tmp}", str(tmp_path)) in line[0], err
    assert "Traceback" not in err


@pytest.mark.parametrize("main, argv", [
    (complexity.main, ["--robot", "go1", "--method", "nope"]),
    (bench.main, ["nope"]),
    (E.main, []),
    (analysis_main, ["probes"]),
    (analysis_main, ["nope", "--run", "x"]),
])
def test_argparse_errors_exit_2(main, argv, capsys):
    with pytest.raises(SystemExit) as e:
        main(argv)
    assert e.value.code == 2 and "error: " in capsys.readouterr().err


def test_config_errors_name_the_field_and_what_it_takes():
    import dataclasses

    from swaqjax import config as C

    cfg = C.preset("go1")
    cases = {
        "env.randomization.friction=0.5": "env.randomization.friction: cannot read '0.5': it takes two "
                                          "comma-separated values lo,hi (now 0.7,1.2)",
        "network.head_sizes=": "network.head_sizes: cannot read '': it takes one or more comma-separated values",
        "ppo.num_epochs=two": "ppo.num_epochs: cannot read 'two': it takes a whole number (now 5)",
        "ppo.learning_rate.x=1": "ppo.learning_rate is a value, not a group of settings",
        "env.physics=1": "env.physics is a group of settings, not a value: set one of its fields (sim_dt, ",
        "ppo.learning_rate": "is not of the form dotted.path=value",
    }
    for override, expected in cases.items():
        with pytest.raises(ValueError) as e:
            C.apply_overrides(cfg, [override])
        assert expected in str(e.value), (override, str(e.value))
    assert C.apply_overrides(cfg, ["env.randomization.friction=0.6,1.0"]).env.randomization.friction == (0.6, 1.0)
    # a config built in code or read from an edited config.json: validate names the field
    rand = dataclasses.replace(cfg.env.randomization, friction=(0.5,))
    with pytest.raises(ValueError, match=r"env\.randomization\.friction = \(0\.5,\) is invalid: must be two "):
        C.validate(dataclasses.replace(cfg, env=dataclasses.replace(cfg.env, randomization=rand)))
    clip = ["env.rewards.only_positive_total=true", "env.rewards.negative_sigma=0"]
    with pytest.raises(ValueError, match=r"negative_sigma = 0\.02 is invalid: .*only_positive_total=false\)"):
        C.validate(C.apply_overrides(cfg, clip + ["env.rewards.negative_sigma=0.02"]))  # the exp form replaces the clip
    for robot in ("go1", "g1"):  # asking for the clip alone: the message says to zero sigma
        with pytest.raises(ValueError, match=r"negative_sigma = 0\.5 is invalid: .*for the clip set env\.rewards\.negative_sigma=0"):
            C.validate(C.apply_overrides(C.preset(robot), ["env.rewards.only_positive_total=true"]))
    assert C.validate(C.apply_overrides(cfg, clip)).env.rewards.only_positive_total
    assert C.validate(C.apply_overrides(cfg, ["env.rewards.negative_sigma=0.02"])).env.rewards.negative_sigma == 0.02
    # a contact time constant MuJoCo would silently raise to 2 physics steps
    with pytest.raises(ValueError, match=r"env\.physics\.contact_timeconst = 0\.005 is invalid: must be >= 2 sim_dt = 0\.01 s"):
        C.validate(C.apply_overrides(cfg, ["env.physics.contact_timeconst=0.005"]))
    assert C.validate(C.apply_overrides(cfg, ["env.physics.contact_timeconst=0.01"])).env.physics.contact_timeconst == 0.01
    data = C.to_dict(cfg)
    data["env"]["num_envs"] = "4096"
    with pytest.raises(ValueError, match="env.num_envs = '4096' is invalid: must be a whole number"):
        C.validate(C.from_dict(C.TrainConfig, data))
