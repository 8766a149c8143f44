"""`objdis ablate sweep=...`: sweeps are Hydra multiruns of evals of the agents' shipped policies; finished
jobs are skipped on a rerun; results.csv and pictures gathered; bad names and overrides -> one line, exit 2."""

from __future__ import annotations

import pandas as pd
import pytest

from objdis.cli.ablate import names, read_sweep
from objdis.cli.main import main
from objdis.config import load_config


def test_every_sweep_config_composes_with_both_agent_profiles():
    assert {"mask_dropout", "partial_masks", "confusion", "motion_noise", "trajectory_divergence"} <= set(names("sweep"))
    for name in names("sweep"):
        s, grid = read_sweep(name)
        assert s.name == name and grid
        for agents in ("cpu", "tiny"):
            cfg = load_config([f"agents={agents}", f"+sweep={name}"])
            assert cfg.sweep.name == name
            for row in grid.get("eval.agent", "").split(","):  # every agent swept exists in both profiles
                assert not row or row in cfg.agents.rows, (name, agents, row)
            assert s.x is None or s.x in grid


def test_a_sweep_runs_skips_finished_jobs_and_gathers(tiny_agents, tmp_path, capfd):
    _, args = tiny_agents
    args = [*args, f"out_dir={tmp_path}"]  # the sweep's folders here (the agents' stay where they are)
    sweep = ["ablate", "sweep=mask_dropout", *args, "eval.agent=mvole-gt", "perception.corruption.p=0.0,1.0"]
    assert main(sweep) == 0
    out = tmp_path
    table = pd.read_csv(out / "mask_dropout" / "results.csv")
    assert sorted(table["perception.corruption.p"]) == [0.0, 1.0] and (table["n"] == 2).all()
    assert (out / "mask_dropout" / "SR.png").is_file()
    # a job cut off before it finished has no done.json: the rerun runs it and skips the other
    jobs = sorted((out / "mask_dropout" / "runs").glob("*corruption.p=1.0*"))
    assert len(jobs) == 1
    (jobs[0] / "done.json").unlink()
    capfd.readouterr()
    assert main(sweep) == 0
    said = capfd.readouterr().out
    assert said.count("done already, skipped") == 1 and said.count("objdis eval") == 1
    assert len(pd.read_csv(out / "mask_dropout" / "results.csv")) == 2


@pytest.mark.parametrize("argv,message", [
    (["ablate", "sweep=nope"], "sweep=nope: no such sweep"),
    (["ablate"], "name the sweep"),
    (["ablate", "sweep=mask_dropout", "launcher=pbs"], "launcher=pbs: use one of"),
    (["ablate", "sweep=mask_dropout", "eval.nope=1"], "eval.nope"),
])
def test_bad_sweeps_and_overrides_are_one_line_exit_2(argv, message, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err and err.count("\n") == 1
