"""`objdis experiment <name>`: every experiment config composes; the tables build from the tiny agents'
evaluations with the paper's numbers beside ours; bad names -> one line, exit 2."""

from __future__ import annotations

import pandas as pd

from objdis.cli.ablate import names, read_grid
from objdis.cli.main import main
from objdis.config import build, load_config
from objdis.experiments import paper, tables


def test_every_experiment_config_composes_and_names_a_table():
    assert {"table_main", "table_episode_lengths", "table_depth_noise", "table_zero_shot",
            "table_reward_ablation"} <= set(names("experiment"))
    for name in names("experiment"):
        raw, s, grid = read_grid("experiment", name)
        e = build(tables.ExperimentSettings, raw.experiment, "experiment")
        assert e.name == name and e.table in tables.TABLES
        assert (e.source == "grid") == bool(grid) and (s is None) == (not grid)
        for agents in ("cpu", "tiny"):
            cfg = load_config([f"agents={agents}", f"+experiment={name}"])
            wanted = list(e.rows) + [r for r in grid.get("eval.agent", "").split(",") if r]
            assert set(wanted) <= set(cfg.agents.rows), (name, agents)


def test_the_report_orders_every_experiment_and_sweep_as_the_paper_does():
    from objdis.experiments.report import PAPER_ORDER, paper_order

    assert set(PAPER_ORDER) == set(names("experiment")) | set(names("sweep"))  # a new config takes its place
    shuffled = sorted(PAPER_ORDER, reverse=True) + ["my_sweep", "table_mine"]
    assert paper_order(shuffled) == [*PAPER_ORDER, "table_mine", "my_sweep"]


def test_main_and_episode_length_tables_from_the_agents_and_the_report(tiny_agents, tmp_path):
    out, args = tiny_agents
    for name in ("table_main", "table_episode_lengths"):  # (launcher settings are for grids: ignored here)
        assert main(["experiment", name, *args, f"out_dir={out}", "launcher=joblib", "hydra.launcher.n_jobs=2"]) == 0
    t = pd.read_csv(out / "table_main" / "results.csv")
    assert list(t["agent"]) == ["nomask", "mdm-pred", "locmdm-pred", "mvole-pred", "mdm-gt", "locmdm-gt",
                                "armpointnav-gt", "mvole-gt", "random", "expert"] and (t["episodes"] == 2).all()
    assert list(t["paper_row"][:8]) == [1, 2, 3, 4, 5, 6, 7, 8] and (t["profile"] == "tiny").all()
    assert t.loc[7, "paper_SR"] == paper.main_row(8)["SR"]
    # how each agent was trained, from the agents table: after its label, the trained rows' frames positive
    assert list(t.columns[t.columns.get_loc("label") + 1:][:3]) == ["trainer", "frames", "train_minutes"]
    assert (t["frames"][:8] > 0).all() and t.loc[9, "trainer"] == "-" and t.loc[7, "trainer"] != "-"
    assert (out / "table_main" / "SR.png").is_file() and (out / "table_main" / "run.json").is_file()
    e = pd.read_csv(out / "table_episode_lengths" / "results.csv")
    assert list(e["agent"]) == ["armpointnav-gt", "mvole-gt"]
    assert list(e["paper_EpLen_success"]) == [paper.EPISODE_LENGTHS["armpointnav"][1],
                                              paper.EPISODE_LENGTHS["mvole"][1]]
    # the report: both tables, their pictures copied beside report.md
    report = tmp_path / "report"
    assert main(["report", f"out_dir={out}", f"report.dir={report}",
                 "report.names=[table_main,table_episode_lengths]"]) == 0
    text = (report / "report.md").read_text()
    assert text.index("## table_main") < text.index("## table_episode_lengths")
    assert "| agent | label | trainer | frames | train_minutes | paper_row |" in text and "59.6" in text
    assert "Command: `objdis experiment table_main" in text
    assert "](table_main/SR.png)" in text and (report / "table_main" / "SR.png").is_file()
    assert main(["report", f"out_dir={out}", f"report.dir={report}", "report.names=[table_nope]"]) == 2
    # a report's folder feeds a later one (report.earlier): its run.json copied, the section marked as taken
    assert (report / "table_main" / "run.json").is_file()
    later, empty = tmp_path / "later", tmp_path / "empty"
    empty.mkdir()
    assert main(["report", f"out_dir={empty}", f"report.dir={later}", f"report.earlier={report}",
                 "report.names=[table_main]"]) == 0
    text = (later / "report.md").read_text()
    assert "From the earlier report" in text and "Command: `objdis experiment table_main" in text and "59.6" in text
    assert (later / "table_main" / "SR.png").is_file()
    assert main(["report", f"out_dir={out}", f"report.dir={later}", f"report.earlier={report}",
                 "report.names=[table_main]"]) == 0  # out_dir's own results first
    assert "From the earlier report" not in (later / "report.md").read_text()
    assert main(["report", f"out_dir={empty}", f"report.dir={later}", f"report.earlier={tmp_path / 'nope'}"]) == 2
    # readings: the introduction under the title, each section's under its pictures; a stray one -> exit 2
    readings = tmp_path / "readings.md"
    readings.write_text("Two tables.\n\n## table_episode_lengths\nShorter with the GT vector.\n")
    assert main(["report", f"out_dir={out}", f"report.dir={report}", f"report.readings={readings}",
                 "report.names=[table_main,table_episode_lengths]"]) == 0
    text = (report / "report.md").read_text()
    assert text.index("Two tables.") < text.index("## table_main")
    assert text.index("](table_episode_lengths/") < text.index("**Reading.**\n\nShorter with the GT vector.")
    assert text.count("**Reading.**") == 1
    readings.write_text("## table_nope\nLost.\n")
    assert main(["report", f"out_dir={out}", f"report.dir={report}", f"report.readings={readings}"]) == 2
    assert main(["report", f"out_dir={out}", f"report.dir={report}", f"report.readings={tmp_path / 'no.md'}"]) == 2


def test_depth_noise_table_from_its_grid(tiny_agents, tmp_path):
    _, args = tiny_agents
    assert main(["experiment", "table_depth_noise", *args, f"out_dir={tmp_path}", "launcher=joblib",
                 "hydra.launcher.n_jobs=2"]) == 0
    jobs = pd.read_csv(tmp_path / "table_depth_noise" / "jobs.csv")
    assert len(jobs) == 6 and set(jobs["depth_noise"]) == {"none", "redwood"}
    t = pd.read_csv(tmp_path / "table_depth_noise" / "results.csv")
    assert list(t["agent"]) == ["mdm-gt", "locmdm-gt", "mvole-gt"]
    assert t.loc[2, "paper_SR_drop_pct"] == paper.DEPTH_NOISE["mvole"][1][1]
    assert (tmp_path / "table_depth_noise" / "SR_drop.png").is_file()


def test_relative_drop():
    assert tables.relative_drop(50.0, 25.0) == -50.0
    assert pd.isna(tables.relative_drop(0.0, 0.0))


def test_command_line_says_this_run_and_the_jobs_summed_over_runs():
    from objdis.experiments.report import command_line

    assert command_line({"command": "objdis x"}) == "Command: `objdis x`"
    assert command_line({"command": "objdis x", "seconds": 600}) == "Command: `objdis x` (10 min)"
    resumed = {"command": "objdis ablate sweep=s", "seconds": 1800, "job_seconds": 3000, "jobs_untimed": 0}
    assert command_line(resumed) == ("Command: `objdis ablate sweep=s` (this run 30 min; its jobs' evaluations "
                                     "50 min, summed over the runs that did them)")
    assert command_line({**resumed, "jobs_untimed": 2}).endswith("did them, 2 more untimed)")


def test_unknown_experiment_is_one_line_exit_2(capsys):
    assert main(["experiment", "table_nope"]) == 2
    err = capsys.readouterr().err
    assert "experiment=table_nope: no such experiment" in err and err.count("\n") == 1


def test_zero_shot_and_reward_ablation_tables(tiny_agents, tmp_path):
    out, args = tiny_agents
    assert main(["experiment", "table_zero_shot", *args, f"out_dir={tmp_path}"]) == 0
    z = pd.read_csv(tmp_path / "table_zero_shot" / "results.csv")
    assert list(zip(z["agent"], z["object_set"], strict=True)) == [
        ("locmdm-gt-zs", "seen"), ("locmdm-gt-zs", "novel"), ("mvole-gt-zs", "seen"), ("mvole-gt-zs", "novel")]
    assert z.loc[3, "paper_SR"] == paper.ZERO_SHOT[("mvole", "novel")][1]
    seen = set(paper.ZERO_SHOT_TRAIN)
    for job in (tmp_path / "table_zero_shot" / "runs").glob("*object_set=novel*"):
        eps = pd.read_csv(next(job.glob("eval-*/latest/episodes.csv")))
        assert not (set(eps["source"]) | set(eps["destination"])) & seen  # novel objects only
    assert main(["experiment", "table_reward_ablation", *args, f"out_dir={out}"]) == 0
    r = pd.read_csv(out / "table_reward_ablation" / "results.csv")
    assert list(r["reward"]) == ["no_arm_control", "no_exploration", "no_visibility", "original"]
    assert list(r["paper_SR"]) == [0.0, 15.4, 53.6, 59.6]


def test_qualitative_numbers_from_the_agents(tiny_agents):
    out, args = tiny_agents
    assert main(["experiment", "table_qualitative", *args, f"out_dir={out}"]) == 0
    t = pd.read_csv(out / "table_qualitative" / "results.csv")
    assert list(t["quantity"].unique()) == [q[0] for q in tables.QUALITATIVE]
    miss = t[t["quantity"] == "segmenter_miss_rate"]
    assert list(miss["agent"]) == ["mvole-pred"] and miss["paper_pct"].iloc[0] == 70.5
    assert t["ours_pct"].between(0, 100).all()  # every one measured (tiny: 2 episodes each)
    # the qualitative figure: each row's first test task drawn over time (6 steps of egocentric views and map)
    from objdis.media import read_png

    for row in ("mvole-gt", "mvole-pred"):
        strip = read_png(out / "table_qualitative" / f"strip_{row}.png")
        one = read_png(next((out / "table_qualitative" / "strips" / row).glob("eval-*/latest/episode_000.png")))
        assert strip.shape == one.shape and strip.shape[0] > 3 * strip.shape[1] / 4  # six views, one under another


def test_every_detector_row_is_the_papers_mask_rcnn_row_and_says_its_protocol():
    rate = {f"{m}_{k}": v for m in ("PU", "SR", "SRwD") for k, v in (("mean", 10.0), ("ci95_low", 5.0),
                                                                        ("ci95_high", 15.0))}
    jobs = pd.DataFrame([{"eval.agent": "mvole-pred", "segmenter_model": m, "n": 300, **rate}
                         for m in ("category", "maskrcnn", "conditional")])
    t, pictures = tables.build_table(tables.ExperimentSettings(name="table_segmentation", table="segmentation"),
                                     jobs, "cpu")
    assert list(t["paper_input"]) == ["MaskRCNN detection"] * 2 + ["conditional segmentation"]
    assert list(t["paper_SR"]) == [paper.SEGMENTATION["detector"][1]] * 2 + [paper.SEGMENTATION["conditional"][1]]
    assert t["protocol"][0] == t["protocol"][1] != t["protocol"][2] and set(pictures) == {"SR"}


def test_segmentation_table_evaluates_the_policy_with_each_mask_model(tiny_agents, tmp_path):
    import torch

    from objdis.perception import seg_model
    from objdis.perception.segmenter import ConditionalSegmenter

    _, args = tiny_agents
    args = [a for a in args if not a.startswith("segmenter.checkpoint=")]  # the group's paths, under out_dir
    torch.manual_seed(0)
    for folder, condition in (("tiny", "query"), ("tiny-category", "category")):
        seg_model.save(tmp_path / "train-seg" / folder / "model.pt",
                       ConditionalSegmenter(query_fusion="global", condition=condition), 64, {}, half=True)
    assert main(["experiment", "table_segmentation", *args, f"out_dir={tmp_path}"]) == 0
    t = pd.read_csv(tmp_path / "table_segmentation" / "results.csv")
    assert list(t["masks"]) == ["category", "conditional"]
    assert "not trained on" in t["protocol"][0] and "own masks" in t["protocol"][1]  # the protocol in the row
    assert list(t["paper_SR"]) == [paper.SEGMENTATION["detector"][1], paper.SEGMENTATION["conditional"][1]]
    import json

    for job in (tmp_path / "table_segmentation" / "runs").glob("*segmenter_model=*"):
        folder = "tiny-category" if "segmenter_model=category" in job.name else "tiny"
        said = " ".join(json.loads((job / "done.json").read_text())["overrides"])
        assert f"train-seg/{folder}/model.pt" in said  # each job evaluated with its own mask model
