"""`objdis agents run|table` on agents=tiny: rows trained, shipped once, evaluated on the same seeded tasks,
tabulated beside the paper's numbers; a second run redoes nothing (the agents pipeline, in seconds)."""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import pytest

from objdis.cli.agents import agents_settings, row_picks, run_agents
from objdis.cli.main import main
from objdis.config import load_config
from objdis.errors import UserError
from objdis.experiments import agents as ag
from objdis.experiments import paper

ROOT = Path(__file__).resolve().parents[1]


def tiny_agents(tiny_tasks, stand_in_queries, out, *extra):
    return ["agents=tiny", f"paths.tasks={tiny_tasks}", f"paths.queries={stand_in_queries}", "env.query_size=64",
            "policy.query_extractor=random", "env.max_steps=20", f"out_dir={out}", *extra]


def test_agents_run_trains_ships_evaluates_and_tabulates_then_skips(tiny_tasks, stand_in_queries, tmp_path,
                                                                  capsys):
    args = tiny_agents(tiny_tasks, stand_in_queries, tmp_path, "agents.only=[mvole-gt,mdm-gt,random,expert]")
    assert main(["agents", "run", *args]) == 0
    ship = tmp_path / "agents" / "tiny" / "ship"
    assert sorted(p.stem for p in ship.glob("*.pt")) == ["mdm-gt", "mvole-gt"]
    table = pd.read_csv(ship / "results.csv")
    assert list(table["row"]) == ["mvole-gt", "mdm-gt", "random", "expert"]
    assert (table["episodes"] == 2).all() and (table.loc[:1, "frames"] == 32).all()
    assert table.loc[0, "paper_SR"] == paper.main_row(8)["SR"]
    assert "train-policy profile=tiny model=mvole" in table.loc[0, "train_command"]
    readme = (ship / "README.md").read_text()
    assert ag.TABLE_START in readme and "| 8 | m-VOLE (GT mask) | behaviour cloning | 32 |" in readme
    assert (ship / "learning_curves.png").is_file()
    # the two policies were evaluated from the shipped files, on the same tasks
    ids = [set(pd.read_csv(next((tmp_path / "agents" / "tiny" / r).glob("eval-*/latest/episodes.csv")))["task_id"])
           for r in ("mvole-gt", "random")]
    assert ids[0] == ids[1] and len(ids[0]) == 2
    capsys.readouterr()
    stamp = (ship / "mvole-gt.pt").stat().st_mtime_ns
    assert main(["agents", "run", *args]) == 0
    said = capsys.readouterr().out
    assert said.count("evaluated already") == 4 and "train-policy" not in said.split("wrote")[0]
    assert (ship / "mvole-gt.pt").stat().st_mtime_ns == stamp  # written once
    # the table says the commands that ran (the shipped records'), not those of a later call's overrides
    assert sorted(p.name for p in ship.glob("*.train.json")) == ["mdm-gt.train.json", "mvole-gt.train.json"]
    assert main(["agents", "table", *args, "train_policy.progress=false"]) == 0
    later = pd.read_csv(ship / "results.csv")
    assert list(later["train_command"].fillna("")) == list(table["train_command"].fillna(""))
    assert list(later["eval_command"]) == list(table["eval_command"])
    assert "progress" not in (ship / "README.md").read_text()
    # a fresh clone: the run folders are gone, the shipped files are in git: nothing is trained again, and the
    # table keeps each row's frames and time from the shipped <row>.metrics.csv
    import shutil

    assert sorted(p.name for p in ship.glob("*.metrics.csv")) == ["mdm-gt.metrics.csv", "mvole-gt.metrics.csv"]
    # ... and the eval folders are gone too: each row's shipped <row>.eval.json keeps its summary (no eval rerun)
    assert sorted(p.name for p in ship.glob("*.eval.json")) == [f"{r}.eval.json" for r in
                                                                ("expert", "mdm-gt", "mvole-gt", "random")]
    shutil.rmtree(tmp_path / "train-policy")
    for row in ("mvole-gt", "mdm-gt", "random", "expert"):
        shutil.rmtree(tmp_path / "agents" / "tiny" / row)
    capsys.readouterr()
    assert main(["agents", "run", *args]) == 0
    said = capsys.readouterr().out
    assert said.count("shipped already") == 2 and "train-policy profile" not in said
    assert said.count("evaluated already") == 4 and "eval profile" not in said.split("wrote")[0]
    again = pd.read_csv(ship / "results.csv")
    assert (again.loc[:1, "frames"] == 32).all() and (again["train_minutes"].iloc[:2] > 0).all()
    pd.testing.assert_frame_equal(again.drop(columns="train_minutes"), table.drop(columns="train_minutes"))
    assert (ship / "mvole-gt.pt").stat().st_mtime_ns == stamp
    # eval agent=<row>: the row's shipped file (or its scripted policy), by name
    for agent, folder in (("mdm-gt", "eval-mdm-gt-test"), ("expert", "eval-expert-test")):
        assert main(["eval", "profile=tiny", *args, f"agent={agent}", "split=test", "episodes=1",
                     "eval.workers=1"]) == 0
        assert (tmp_path / folder / "latest" / "summary.csv").is_file()
    capsys.readouterr()
    assert main(["eval", "profile=tiny", *args, "agent=nope", "split=test"]) == 2
    assert "eval.agent: no row 'nope'" in capsys.readouterr().err
    s = agents_settings(load_config(args))
    # a record holding the table's columns only ("partial") serves a caller reading those columns (the
    # main table), not one reading others (the episode lengths): that caller evaluates the row again, in full
    import json

    from objdis.experiments.tables import AGENT_COLUMNS, summary_columns

    record = json.loads((ship / "mvole-gt.eval.json").read_text())
    for table, columns in AGENT_COLUMNS.items():  # an evaluation's record holds what each table reads
        assert set(columns) <= set(record["summary"]), table
    kept = {k: v for k, v in record["summary"].items() if k.startswith(("n", "PU", "SR", "ep_length_mean"))}
    (ship / "mvole-gt.eval.json").write_text(json.dumps({**record, "summary": kept, "partial": True}))
    assert ag.eval_done(s, "mvole-gt") and ag.eval_done(s, "mvole-gt", summary_columns("main"))
    assert not ag.eval_done(s, "mvole-gt", summary_columns("episode_lengths"))
    assert not ag.eval_done(s, "mvole-gt", None)  # None: every column
    capsys.readouterr()
    run_agents(args, "run", columns=summary_columns("main"))
    assert "mvole-gt: objdis eval" not in capsys.readouterr().out
    run_agents(args, "run", columns=summary_columns("episode_lengths"))
    said = capsys.readouterr().out
    assert said.count("evaluated already") == 3 and "mvole-gt: objdis eval" in said
    again = json.loads((ship / "mvole-gt.eval.json").read_text())
    assert "partial" not in again and set(record["summary"]) == set(again["summary"])
    # a row's record is of its shipped file: another file (retrained, shipped anew) is evaluated again
    (ship / "mdm-gt.pt").write_bytes((ship / "mvole-gt.pt").read_bytes())
    assert not ag.eval_done(s, "mdm-gt") and ag.eval_done(s, "mvole-gt")


def test_agents_evaluate_false_trains_and_ships_without_the_tables_evaluation(tiny_tasks, stand_in_queries, tmp_path,
                                                                              capsys):
    args = tiny_agents(tiny_tasks, stand_in_queries, tmp_path, "agents.only=[mdm-gt]", "agents.evaluate=false")
    assert main(["agents", "run", *args]) == 0
    ship = tmp_path / "agents" / "tiny" / "ship"
    assert (ship / "mdm-gt.pt").is_file() and not (ship / "mdm-gt.eval.json").exists()
    assert not (tmp_path / "agents" / "tiny" / "mdm-gt").exists()  # no eval folder
    said = capsys.readouterr().out
    assert "mdm-gt: not evaluated (agents.evaluate=false); its evaluation: objdis eval" in said


def test_agents_table_keeps_the_readme_text_around_its_block(tmp_path):
    readme = tmp_path / "README.md"
    readme.write_text(f"# Results\n\nintro\n\n{ag.TABLE_START}\nold\n{ag.TABLE_END}\n\nreading\n")
    text = ag.write_readme_table(readme, "new\n")
    assert text.startswith("# Results\n\nintro") and "new\n" in text and "old" not in text
    assert text.endswith("reading\n")
    readme.write_text(f"{ag.TABLE_START}\nno end\n")
    with pytest.raises(Exception, match="markers"):
        ag.write_readme_table(readme, "x")


@pytest.mark.parametrize("extra,message", [
    (["agents.only=[nope]"], "agents.only: no row 'nope'"),
    (["agents=nosuch"], "agents"),
])
def test_agents_bad_input_is_one_line_exit_2(extra, message, capsys):
    assert main(["agents", "run", *extra]) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err and err.count("\n") == 1


def test_agents_unknown_action_is_exit_2(capsys):
    assert main(["agents", "train"]) == 2
    assert "use run or table" in capsys.readouterr().err


def test_agents_ship_the_segmenter_once_with_its_threshold_and_every_row_reads_it(tmp_path, capsys):
    import torch

    from objdis.experiments.agents.pipeline import ship_segmenter
    from objdis.perception import seg_model
    from objdis.perception.segmenter import ConditionalSegmenter

    trained, target = tmp_path / "train-seg" / "model.pt", tmp_path / "ship" / "segmenter.pt"
    with pytest.raises(UserError, match="run objdis train-seg profile=cpu resume=true, then objdis eval-seg"):
        ship_segmenter(trained, target, "cpu")
    torch.manual_seed(0)
    seg_model.save(trained, ConditionalSegmenter(query_fusion="global"), query_size=64, trained={})
    with pytest.raises(UserError, match="no mask threshold yet"):
        ship_segmenter(trained, target, "cpu")
    seg_model.set_threshold(trained, 0.8)
    ship_segmenter(trained, target, "cpu")
    assert seg_model.load(target)[1]["threshold"] == 0.8 and target.stat().st_size < 0.55 * trained.stat().st_size
    stamp = target.stat().st_mtime_ns
    seg_model.set_threshold(trained, 0.6)
    ship_segmenter(trained, target, "cpu")  # written once
    assert target.stat().st_mtime_ns == stamp
    s = ag.AgentsSettings(rows={"a": ag.AgentRow(train=("model=mvole", "mask=pred"))}, segmenter=str(target))
    assert f"segmenter.checkpoint={target}" in ag.train_overrides(s, "a")
    assert f"segmenter.checkpoint={target}" in ag.eval_overrides(s, "a", str(target))


def test_predicted_mask_rows_can_take_their_masks_from_another_segmenter(tmp_path, capsys):
    """agents.mask_segmenter: a predicted-mask row's masks (train and eval) from that file, its query features
    still from agents.segmenter; GT-mask rows unchanged; its evaluation is keyed by the masks' file too."""
    from objdis.errors import FieldError

    seg, masks = tmp_path / "segmenter.pt", tmp_path / "masks.pt"
    seg.write_bytes(b"features")
    masks.write_bytes(b"masks")
    rows = {"g": ag.AgentRow(train=("model=mvole", "mask=gt")), "p": ag.AgentRow(train=("model=mvole", "mask=pred"))}
    s = ag.AgentsSettings(ship_dir=str(tmp_path), rows=rows, segmenter=str(seg), mask_segmenter=str(masks))
    assert f"segmenter.checkpoint={masks}" in ag.train_overrides(s, "p")
    assert f"policy.query_segmenter={seg}" in ag.train_overrides(s, "p")
    assert f"segmenter.checkpoint={seg}" in ag.train_overrides(s, "g")
    assert not any(o.startswith("policy.query_segmenter") for o in ag.train_overrides(s, "g"))
    assert f"segmenter.checkpoint={masks}" in ag.eval_overrides(s, "p", str(seg))
    assert not any(o.startswith("segmenter.") for o in ag.eval_overrides(s, "g", str(seg)))
    (tmp_path / "p.pt").write_bytes(b"policy")
    (tmp_path / "g.pt").write_bytes(b"policy")
    key = ag.eval_key(s, "p")
    assert key["masks"] == ag.sha256(masks) and "masks" not in ag.eval_key(s, "g")
    masks.write_bytes(b"better masks")
    assert ag.eval_key(s, "p") != key  # another masks file: the row's record no longer serves
    masks.unlink()
    assert ag.eval_key(s, "p")["masks"] == "missing"  # (the table still lists the rows; nothing matches it)
    plain = ag.AgentsSettings(ship_dir=str(tmp_path), rows=rows, segmenter=str(seg))
    assert "masks" not in ag.eval_key(plain, "p") and f"segmenter.checkpoint={seg}" in ag.train_overrides(plain, "p")
    with pytest.raises(FieldError, match="mask_segmenter"):
        ag.AgentsSettings(rows=rows, mask_segmenter=str(masks))
    capsys.readouterr()
    missing = [f"agents.mask_segmenter={tmp_path / 'none.pt'}", f"agents.ship_dir={tmp_path / 'ship'}"]
    assert main(["agents", "run", "agents=cpu", "agents.train=false", "agents.only=[mvole-gt]", *missing,
                 "agents.mask_segmenter_from=null"]) == 2
    err = capsys.readouterr().err
    assert "agents.mask_segmenter_from" in err and err.count("\n") == 1
    assert main(["agents", "run", "agents=cpu", "agents.train=false", "agents.only=[mvole-gt]", *missing,
                 f"agents.mask_segmenter_from={tmp_path / 'untrained' / 'model.pt'}"]) == 2
    err = capsys.readouterr().err
    assert "untrained" in err and "objdis train-seg" in err and err.count("\n") == 1
    assert not (tmp_path / "none.pt").exists() and not (tmp_path / "ship").exists()


def test_the_cpu_agents_read_the_shipped_query_table_and_no_segmenter_for_their_features():
    """conf/agents/cpu.yaml: the rows' query features from the shipped table (the one 16 shipped policies hold);
    their training names no segmenter for them, a predicted-mask row's only for its masks."""
    import torch

    s = agents_settings(load_config(["agents=cpu"]))
    assert s.query_table == "docs/results/cpu/query-features.pt" and s.segmenter is None
    gt = ag.train_overrides(s, "mvole-gt")
    assert "policy.query_extractor=table" in gt and f"policy.query_table={s.query_table}" in gt
    assert not any(o.startswith(("segmenter.", "policy.query_segmenter")) for o in gt)
    pred = ag.train_overrides(s, "mvole-pred")
    assert f"segmenter.checkpoint={s.mask_segmenter}" in pred and "policy.query_extractor=table" in pred
    table = torch.load(ROOT / s.query_table, weights_only=True)
    policy = torch.load(ROOT / "docs/results/cpu/mvole-gt.pt", map_location="cpu", weights_only=False)
    assert torch.equal(table["features"], policy["state_dict"]["query_table"])
    assert table["tag"] == policy["query_extractor"]["tag"] and table["bank"] == policy["query_extractor"]["bank"]


def test_a_query_table_replaces_the_segmenter_in_every_rows_training(tmp_path):
    rows = {"g": ag.AgentRow(train=("model=mvole", "mask=gt")), "p": ag.AgentRow(train=("model=mvole", "mask=pred"))}
    s = ag.AgentsSettings(ship_dir=str(tmp_path), rows=rows, query_table="t.pt", mask_segmenter="m.pt")
    assert ag.train_overrides(s, "g")[-3:] == ["policy.query_extractor=table", "policy.query_table=t.pt",
                                               "resume=true"]
    assert "segmenter.checkpoint=m.pt" in ag.train_overrides(s, "p")
    assert not any(o.startswith("policy.query_segmenter") for o in ag.train_overrides(s, "p"))


def test_a_row_after_another_starts_from_its_shipped_policy_and_counts_its_training(tmp_path):
    """agents rows as stages of one recipe (`after`): the second starts from the first's shipped file, and
    the table counts both trainings; the first is labelled as such."""
    from objdis.errors import FieldError

    rows = {"m-bc": ag.AgentRow(train=("model=mvole", "mask=gt", "trainer=bc")),
            "m": ag.AgentRow(paper_row=8, after="m-bc", train=("model=mvole", "mask=gt", "trainer=dagger")),
            "m-ppo": ag.AgentRow(after="m", train=("model=mvole", "mask=gt", "trainer=ppo"))}
    s = ag.AgentsSettings(ship_dir=str(tmp_path), rows=rows)
    assert f"init_from={tmp_path / 'm-bc.pt'}" in ag.train_overrides(s, "m")
    assert not any(o.startswith("init_from=") for o in ag.train_overrides(s, "m-bc"))
    for name, frames, seconds in (("m-bc", 1000, 60.0), ("m", 300, 30.0), ("m-ppo", 50, 6.0)):
        (tmp_path / f"{name}.pt").write_bytes(b"x")
        pd.DataFrame({"frames": [frames // 2, frames], "collect_s": [seconds / 4] * 2,
                      "update_s": [seconds / 4] * 2}).to_csv(tmp_path / f"{name}.metrics.csv", index=False)
    assert ag.training_cost(s, "m-bc", {}) == (1000, 1.0)
    assert ag.training_cost(s, "m", {}) == (1300, 1.5)
    assert ag.training_cost(s, "m-ppo", {}) == (1350, 1.6)
    picks = row_picks(s)
    assert ag.label(s, "m-bc", picks) == "m-VOLE (GT mask): the first stage of m"
    assert ag.label(s, "m", picks) == ag.label(s, "m-ppo", picks) == "m-VOLE (GT mask)"
    with pytest.raises(FieldError, match="rows.m.after: must name a row listed before it"):
        ag.AgentsSettings(rows={"m": rows["m"], "m-bc": rows["m-bc"]})


def test_learning_curves_leave_out_a_run_still_training(tmp_path):
    rows = {"done": ag.AgentRow(train=("model=mvole",)), "partial": ag.AgentRow(train=("model=mdm",))}
    s = ag.AgentsSettings(ship_dir=str(tmp_path / "ship"), rows=rows)
    runs = {n: tmp_path / n for n in rows}
    for run in runs.values():
        run.mkdir()
        pd.DataFrame({"frames": [10], "collect_s": [1.0], "update_s": [1.0]}).to_csv(run / "metrics.csv", index=False)
    assert ag.curve_records(s, ["done"], runs) == {"done": runs["done"] / "metrics.csv"}
    assert ag.curve_records(s, ["done", "random"], runs) == {"done": runs["done"] / "metrics.csv"}


def test_learning_curves_put_each_stage_in_its_own_row_of_panels(tmp_path):
    rows = {"m-bc": ag.AgentRow(train=("model=mvole", "trainer=bc")),
            "a-bc": ag.AgentRow(train=("model=armpointnav", "trainer=bc")),
            "m": ag.AgentRow(after="m-bc", recipe="mix", train=("model=mvole",)),
            "m-ppo": ag.AgentRow(after="m", train=("model=mvole", "trainer=ppo"))}
    s = ag.AgentsSettings(ship_dir=str(tmp_path), rows=rows, recipes={"mix": ("trainer=dagger",)})
    records = {n: tmp_path / f"{n}.csv" for n in rows}
    assert ag.curve_groups(s, records, row_picks(s)) == {
        "trainer=bc": {"m-bc": records["m-bc"], "a-bc": records["a-bc"]}, "mix": {"m": records["m"]},
        "trainer=ppo": {"m-ppo": records["m-ppo"]}}


def test_the_cpu_rows_go_on_from_their_behaviour_cloning_stage():
    s = agents_settings(load_config(["agents=cpu"]))
    for name in ("mvole-gt", "armpointnav-gt", "locmdm-gt", "mdm-gt", "nomask"):
        assert s.rows[name].after == f"{name}-bc" and "trainer=bc" in s.rows[f"{name}-bc"].train
    assert [s.rows[n].after for n in ("mvole-pred", "locmdm-pred", "mdm-pred")] == ["mvole-gt", "locmdm-gt", "mdm-gt"]


def test_a_recipe_is_put_before_the_rows_own_overrides_and_must_exist():
    from objdis.errors import FieldError

    recipes = {"stage2": ("trainer=dagger", "train_policy.frames=40960")}
    rows = {"m": ag.AgentRow(recipe="stage2", train=("model=mvole", "train_policy.frames=100"))}
    over = ag.train_overrides(ag.AgentsSettings(recipes=recipes, rows=rows), "m")
    assert over[:4] == ["profile=cpu", "trainer=dagger", "train_policy.frames=100", "model=mvole"]
    # the row's own value stands in the recipe's place: each key once, the row's winning
    assert ag.train_overrides(ag.AgentsSettings(recipes=recipes, rows={"r": ag.AgentRow(recipe="stage2")}), "r")
    labelled = ag.AgentsSettings(recipes={"gt-mvole": ("model=mvole", "mask=gt")},
                                 rows={"x": ag.AgentRow(recipe="gt-mvole", train=("trainer=bc",))})
    assert ag.label(labelled, "x", row_picks(labelled)) == "m-VOLE (GT mask)"  # model and mask from the recipe too
    named = ag.AgentsSettings(rows={"y": ag.AgentRow(train=("model=mvole", "mask=gt"), label="m-VOLE (no gate)")})
    assert ag.label(named, "y", row_picks(named)) == "m-VOLE (no gate)"  # a row beyond the paper names itself
    with pytest.raises(FieldError, match="rows.m.recipe: no recipe 'stage2'; recipes: none"):
        ag.AgentsSettings(rows=rows)


def test_a_rows_picks_are_what_its_overrides_give_last():
    """The CLI reads a row's model=, mask=, trainer= and reward= off its recipe's then its own overrides (the row's
    win); the table, the charts and the reward ablation name it by them. A policy row picks nothing."""
    s = ag.AgentsSettings(recipes={"r": ("trainer=dagger", "model=mdm")},
                          rows={"x": ag.AgentRow(recipe="r", train=("model=mvole", "mask=pred", "reward=no_visibility",
                                                                     "train_policy.frames=3")),
                                "e": ag.AgentRow(policy="expert")})
    picks = row_picks(s)
    assert picks["x"] == ag.RowPicks(model="mvole", mask="pred", trainer="dagger", reward="no_visibility")
    assert picks["e"] == ag.RowPicks()
    assert ag.label(s, "x", picks) == "m-VOLE (predicted mask)" and ag.label(s, "e", picks) == "expert"
    assert ag.train_overrides(s, "x")[1:6] == ["trainer=dagger", "model=mvole", "mask=pred", "reward=no_visibility",
                                               "train_policy.frames=3"]  # each key once: the row's value in place


def test_the_cpu_second_stages_share_one_recipe():
    s = agents_settings(load_config(["agents=cpu"]))
    second = [n for n, r in s.rows.items() if r.recipe == "dagger-mix40k"]
    # the 8 main rows (4 GT second stages, 3 predicted-mask rows, No-Mask), the improvement rows (mvole-gt-nogate,
    # mvole-pred-gated, -doubt, -mode, -strict, -forget, -confirm), the predicted-from-the-start route's second stage
    # (mvole-pred-own) and the baselines' input ablation's (mdm-gt-mask3)
    assert len(second) == 17 and "train_policy.imitation.beta_start=0.5" in s.recipes["dagger-mix40k"]
    assert all(not any(o.startswith("trainer=") for o in s.rows[n].train) for n in second)
    ppo = [n for n, r in s.rows.items() if r.recipe == "ppo-finetune160k"]
    assert sorted(ppo) == ["locmdm-gt-ppo160k", "mdm-gt-ppo160k", "mvole-gt-ppo160k"]  # issue 39's one rule
    for n in ppo:
        frames = [o for o in ag.train_overrides(s, n) if o.startswith("train_policy.frames=")]
        assert frames == ["train_policy.frames=163840"] and ag.shipped(s, s.rows[n].after).name == f"{n[:-8]}.pt"


def test_a_row_whose_first_stage_is_not_shipped_is_one_line_exit_2(tmp_path, capsys):
    args = ["agents=cpu", "agents.only=[armpointnav-gt]", f"agents.ship_dir={tmp_path}", "agents.segmenter=null",
            "agents.mask_segmenter=null", f"out_dir={tmp_path / 'out'}"]
    assert main(["agents", "run", *args]) == 2
    err = capsys.readouterr().err
    assert "armpointnav-gt goes on from armpointnav-gt-bc, which is not shipped yet" in err and err.count("\n") == 1
    # agents.train=false (an experiment over what is done): the row is skipped, nothing trains
    assert main(["agents", "run", *args, "agents.train=false"]) == 0
    said = capsys.readouterr().out
    assert "armpointnav-gt: not trained (0 of" in said and "agents.train=false: skipped" in said
    assert not (tmp_path / "armpointnav-gt.pt").exists()


def test_sha256_is_computed_once_per_file_version(tmp_path, monkeypatch):
    """The table hashes each policy file once (not once per record it checks), and a rewritten file again."""
    import hashlib

    import objdis.hashing as hashing

    calls = []
    real = hashing.sha256_file
    monkeypatch.setattr(hashing, "sha256_file", lambda p: calls.append(p) or real(p))
    f = tmp_path / "policy.pt"
    f.write_bytes(b"one")
    first = [ag.sha256(f) for _ in range(3)]
    assert first == [hashlib.sha256(b"one").hexdigest()] * 3 and len(calls) == 1
    f.write_bytes(b"second")
    assert ag.sha256(f) == hashlib.sha256(b"second").hexdigest() and len(calls) == 2
