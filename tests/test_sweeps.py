"""`objdis ablate sweep=...`: sweeps are Hydra multiruns of evals of the agents' shipped policies; finished
jobs are skipped on a rerun; the point of no corruption takes the agent's shipped evaluation, which evaluating
it gives number for number; results.csv and pictures gathered; bad names and overrides -> one line, exit 2."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pandas as pd
import pytest

from objdis.cli.ablate import names, read_sweep
from objdis.cli.main import main
from objdis.config import load_config


def test_every_sweep_config_composes_with_both_agent_profiles():
    assert {"mask_dropout", "partial_masks", "confusion", "motion_noise", "trajectory_divergence"} <= \
        set(names("sweep"))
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
    # every mask kept is the agent's own test evaluation: its shipped record, not evaluated again
    kept = table[table["perception.corruption.p"] == 1.0].iloc[0]
    assert kept["evaluation"].startswith("reused") and "mvole-gt.eval.json" in kept["evaluation"]
    assert table[table["perception.corruption.p"] == 0.0].iloc[0]["evaluation"] == "run"
    record = json.loads(Path(kept["evaluation"].split(" ", 1)[1]).read_text())["summary"]
    assert same_summary(kept, record)
    assert not same_summary(table[table["perception.corruption.p"] == 0.0].iloc[0], record)  # (it can tell)
    # each job's done.json keeps how long its eval took (a reused record: 0); run.json sums them
    jobs = sorted((out / "mask_dropout" / "runs").glob("*corruption.p=0.0*"))
    assert len(jobs) == 1
    ran = json.loads((jobs[0] / "done.json").read_text())["seconds"]
    assert ran > 0 and sorted(table["job_seconds"]) == [0.0, ran]
    run = json.loads((out / "mask_dropout" / "run.json").read_text())
    assert run["job_seconds"] == ran and run["jobs_untimed"] == 0 and run["seconds"] > ran
    # a job cut off before it finished has no done.json: the rerun runs it and skips the other
    (jobs[0] / "done.json").unlink()
    capfd.readouterr()
    assert main(sweep) == 0
    said = capfd.readouterr().out
    assert said.count("done already, skipped") == 1 and said.count("objdis eval") == 1
    assert len(pd.read_csv(out / "mask_dropout" / "results.csv")) == 2
    # a done.json without the job's time is still the job's: skipped, and counted as untimed
    done = json.loads((jobs[0] / "done.json").read_text())
    (jobs[0] / "done.json").write_text(json.dumps({k: v for k, v in done.items() if k != "seconds"}))
    assert main(sweep) == 0
    assert capfd.readouterr().out.count("done already, skipped") == 2
    run = json.loads((out / "mask_dropout" / "run.json").read_text())
    assert run["job_seconds"] == 0.0 and run["jobs_untimed"] == 1
    # reuse=false evaluates the identity point: the same numbers as the record it took
    assert main([*sweep, "reuse=false"]) == 0
    said = capfd.readouterr().out
    assert said.count("done already, skipped") == 1 and said.count("objdis eval") == 1
    again = pd.read_csv(out / "mask_dropout" / "results.csv")
    again = again[again["perception.corruption.p"] == 1.0].iloc[0]
    assert again["evaluation"] == "run" and same_summary(again, record)


@pytest.mark.slow
@pytest.mark.parametrize("group,name", [("sweep", n) for n in names("sweep") if read_sweep(n)[0].identity]
                         + [("experiment", "table_depth_noise"), ("experiment", "table_segmentation")])
def test_every_identity_point_evaluates_as_the_agents_record(group, name, tiny_agents, tmp_path):
    """The claim behind reusing a record: at ``sweep.identity`` the job's eval (its sweep overrides included)
    gives the agent's own test evaluation, number for number."""
    from objdis.cli.ablate import read_grid
    from objdis.cli.evaluate import run_eval

    _, s, grid = read_grid(group, name)
    (key, value), = s.identity.items()
    agent = grid["eval.agent"].split(",")[0]
    _, args = tiny_agents
    ship = Path(next(a for a in args if a.startswith("agents.ship_dir=")).split("=", 1)[1])
    record = json.loads((ship / f"{agent}.eval.json").read_text())
    ov = [o for o in record["eval_command"].split()[2:] if not o.startswith("out_dir=")]
    run_eval([*ov, *s.eval, f"{key}={value}", f"out_dir={tmp_path}"], progress=False)
    got = pd.read_csv(next(tmp_path.glob("eval-*/latest/summary.csv"))).iloc[0]
    assert same_summary(got, record["summary"]), name


def same_summary(row, record: dict) -> bool:
    """Every metric of an eval summary row equal to the record's (NaN = None = NaN)."""
    def value(v):
        return None if v is None or (isinstance(v, float) and math.isnan(v)) else v

    metrics = [k for k in record if k.endswith(("_mean", "_ci95", "_low", "_high")) or k == "n"]
    return bool(metrics) and all(value(row[k]) == value(record[k]) for k in metrics)


@pytest.mark.parametrize("argv,message", [
    (["ablate", "sweep=nope"], "sweep=nope: no such sweep"),
    (["ablate"], "name the sweep"),
    (["ablate", "sweep=mask_dropout", "launcher=pbs"], "launcher=pbs: use one of"),
    (["ablate", "sweep=mask_dropout", "eval.nope=1"], "eval.nope"),
    (["ablate", "sweep=mask_dropout", "reuse=maybe"], "reuse=maybe: use reuse=true"),
    (["ablate", "sweep=mask_dropout", "redraw=maybe"], "redraw=maybe: use redraw=true"),
    (["ablate", "sweep=mask_dropout", "redraw=true", "out_dir=/nonexistent/objdis"],
     "run `objdis ablate sweep=mask_dropout` first"),
    (["ablate", "sweep=mask_dropout", "profile=tiny"],
     "profile=tiny: the agents evaluated here (agents.profile) are the cpu"),
    (["experiment", "table_main", "profile=tiny"], "pass agents=tiny for that profile's agents"),
])
def test_bad_sweeps_and_overrides_are_one_line_exit_2(argv, message, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err and err.count("\n") == 1


def test_a_job_reads_the_agents_shipped_segmenter_unless_it_names_another():
    from dataclasses import replace

    from objdis.cli.sweep_app import job_segmenter
    from objdis.config import build
    from objdis.experiments.agents import AgentsSettings

    cfg = load_config(["agents=cpu", "+sweep=mask_dropout"])
    shipped = build(AgentsSettings, cfg.agents, "agents")
    assert shipped.mask_segmenter and job_segmenter(cfg, shipped, ["eval.agent=mvole-pred"]) == shipped.mask_segmenter
    # no masks file of their own: the predicted masks read agents.segmenter
    a = replace(shipped, mask_segmenter=None, segmenter="docs/results/cpu/a-segmenter.pt")
    assert job_segmenter(cfg, a, ["eval.agent=mvole-pred"]) == a.segmenter
    assert job_segmenter(cfg, a, ["segmenter_model=conditional"]) == a.segmenter
    category = load_config(["agents=cpu", "+sweep=mask_dropout", "segmenter_model=category"])
    assert shipped.category_segmenter and job_segmenter(category, shipped, ["segmenter_model=category"]) == \
        shipped.category_segmenter  # the category arm's own shipped file
    a = replace(a, category_segmenter=None)
    assert job_segmenter(category, a, ["segmenter_model=category"]) == str(category.segmenter.checkpoint)
    assert "category" in str(category.segmenter.checkpoint)
    named = load_config(["agents=cpu", "+sweep=mask_dropout", "segmenter.checkpoint=/x/seg.pt"])
    assert job_segmenter(named, a, ["segmenter.checkpoint=/x/seg.pt"]) == "/x/seg.pt"
    better = replace(a, mask_segmenter="/x/masks.pt")  # the predicted-mask rows' own masks file
    assert job_segmenter(cfg, better, ["eval.agent=mvole-pred"]) == "/x/masks.pt"


def test_a_boolean_override_matches_the_records_command_in_either_case():
    """Hydra's multirun hands the job ``train_policy.progress=False`` for the ``=false`` typed, and the shipped
    record's eval command holds what was typed: the identity point's reuse must not hang on the case."""
    from objdis.cli.sweep_app import canonical

    assert canonical("train_policy.progress=False") == canonical("train_policy.progress=false")
    assert canonical("eval.checkpoint=docs/True.pt") == "eval.checkpoint=docs/True.pt"  # only whole booleans
    assert canonical("model=mvole") == "model=mvole" and canonical("+x") == "+x"


def test_a_sweep_pictures_interval_is_wilson_for_rates_and_the_half_width_for_means():
    from objdis.experiments.sweeps import interval

    t = pd.DataFrame({"SR_mean": [40.0], "SR_ci95_low": [34.0], "SR_ci95_high": [45.5],
                      "belief_error_final_mean": [1.3], "belief_error_final_ci95": [0.2], "return_mean": [2.0]})
    assert [list(v) for v in interval(t, "SR")] == [[34.0], [45.5]]
    lo, hi = interval(t, "belief_error_final")
    assert lo[0] == pytest.approx(1.1) and hi[0] == pytest.approx(1.5)
    assert all(math.isnan(v[0]) for v in interval(t, "return"))  # no half-width in the table: no whisker


def test_redraw_draws_the_pictures_again_from_results_csv_and_runs_nothing(tmp_path, capsys):
    folder = tmp_path / "mask_dropout"
    folder.mkdir()
    rows = [{"eval.agent": a, "perception.corruption.p": p, "SR_mean": 30.0 * p, "SR_ci95_low": 25.0 * p,
             "SR_ci95_high": 36.0 * p, "PU_mean": 50.0 * p, "PU_ci95_low": 45.0 * p, "PU_ci95_high": 55.0 * p,
             "SRwD_mean": 20.0 * p, "SRwD_ci95_low": 15.0 * p, "SRwD_ci95_high": 25.0 * p}
            for a in ("mvole-gt", "mdm-gt") for p in (0.0, 0.5, 1.0)]
    (folder / "results.csv").write_text(pd.DataFrame(rows).to_csv(index=False))
    before = (folder / "results.csv").read_text()
    assert main(["ablate", "sweep=mask_dropout", "redraw=true", f"out_dir={tmp_path}"]) == 0
    assert "redrew" in capsys.readouterr().out
    assert (folder / "SR.png").is_file() and (folder / "results.csv").read_text() == before
    assert not (folder / "run.json").exists() and not (folder / "runs").exists()  # nothing was run


def test_the_category_segmenter_is_shipped_once_from_its_trained_file(tmp_path):
    from dataclasses import replace

    from objdis.cli.ablate import ship_category_segmenter
    from objdis.config import build
    from objdis.errors import UserError
    from objdis.experiments.agents import AgentsSettings

    a = build(AgentsSettings, load_config(["agents=cpu"]).agents, "agents")
    target = tmp_path / "segmenter-category.pt"
    missing = replace(a, category_segmenter=str(target), category_segmenter_from=str(tmp_path / "none.pt"))
    with pytest.raises(UserError, match="train_seg.condition=category"):
        ship_category_segmenter(missing)
    target.write_bytes(b"shipped")  # there already: left as it is, the trained file not read
    ship_category_segmenter(missing)
    assert target.read_bytes() == b"shipped"
    ship_category_segmenter(replace(a, category_segmenter=None))  # no category file named: nothing to ship
