"""`objdis diagnose <name> key=value ...` (objdis.cli.diagnose): the arguments read and checked once, at the
command line; bad input is one line and exit 2, before any episode or file."""

from __future__ import annotations

import pytest

from objdis.cli.main import main

# (arguments after `objdis diagnose`, what the one line must mention); {missing}: a file that does not exist,
# {file}: a file that is not a model
BAD_INPUTS = [
    (["locator-accuracy", "episodes=abc"], "locator-accuracy: episodes: expected an integer, got 'abc'"),
    (["locator-accuracy", "episodes=0"], "episodes: must be >= 1, got 0"),
    (["locator-accuracy", "no_such_key=1"], "no_such_key: unknown key; valid keys: episodes, gate, width"),
    (["locator-accuracy", "episodes"], "'episodes' is not key=value; usage: objdis diagnose locator-accuracy"),
    (["locator-accuracy", "gate=maybe"], "gate: use off or on, got 'maybe'"),
    (["locator-accuracy", "weighting=newest"], "weighting: use one of count, recency, mode"),
    (["locator-accuracy", "frame_point=trimmed"], "frame_point: use mean or median, got 'trimmed'"),
    (["locator-accuracy", "restart=0"], "restart: must be > 0"),
    (["locator-accuracy", "arm_occlusion=yes"], "arm_occlusion: use off or on, got 'yes'"),
    (["locator-accuracy", "forget=-1"], "forget: must be >= 0, got -1"),
    (["locator-accuracy", "noise=nan"], "noise: expected a finite number"),
    (["locator-accuracy", "threshold=1.5"], "threshold: must be 0..1, got 1.5"),
    (["locator-accuracy", "width=100000"], "width: must be 1..640, got 100000"),
    (["locator-accuracy", "noise=11"], "noise: must be 0..10, got 11"),
    (["locator-accuracy", "split=train"], "split: use test or val"),
    (["locator-accuracy", "segmenter={missing}"], "segmenter: no segmentation model at"),
    (["mask-operating-point", "episodes=3"], "name the segmenter: segmenter=<model.pt>"),
    (["mask-operating-point", "segmenter={missing}"], "segmenter: no segmentation model at"),
    (["mask-operating-point", "segmenter={file}"], "not a readable model file"),
    (["mask-operating-point", "segmenter={missing}", "thresholds=0.5,high"], "thresholds: expected a number"),
    (["mask-operating-point", "segmenter={missing}", "split=train"], "split: use test or val"),
    (["mask-operating-point", "segmenter={missing}", "record=true"], "record=true chooses the threshold"),
    (["mask-operating-point", "segmenter={missing}", "record=yes"], "record: use false or true"),
    (["feature-probe", "size=abc"], "feature-probe: size: expected an integer"),
    (["feature-probe", "threads=0"], "threads: must be >= 1"),
    (["feature-probe", "segmenter={missing}"], "segmenter: no segmentation model at"),
    (["failure-modes"], "failure-modes: name an agent row or an episodes.csv"),
    (["failure-modes", "out="], "out: expected a value"),
    (["failure-modes", "{missing}.csv"], "no such file"),
    (["failure-modes", "no-such-row"], "no test evaluation of row 'no-such-row'"),
    (["presence"], "presence: name the segmenter: segmenter=<model.pt>"),
    (["presence", "segmenter={missing}"], "presence: segmenter: no segmentation model at"),
    (["presence", "segmenter={missing}", "split=train"], "split: use val or test"),
    (["seg-curves"], "seg-curves: name the runs: runs=<label>:<train_seg.out>"),
    (["seg-curves", "runs=scratch"], "runs: expected label:folder, got 'scratch'"),
    (["seg-curves", "runs=a:x,a:y"], "the label 'a' is given twice"),
    (["seg-curves", "runs=a:{missing}"], "metrics.csv does not exist: name a train-seg run folder"),
    (["seg-curves", "runs=a:{dir}"], "is not a segmenter run's metrics"),
    (["no-such-measurement"], "No such command 'no-such-measurement'"),
]


@pytest.mark.parametrize("args,needle", BAD_INPUTS, ids=[" ".join(a) for a, _ in BAD_INPUTS])
def test_bad_input_exits_2_with_one_line_before_any_work(args, needle, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)  # (a measurement writes under outputs/: none may appear)
    (tmp_path / "file").write_text("not a model")
    (tmp_path / "run").mkdir()
    (tmp_path / "run" / "metrics.csv").write_text("epoch,loss\n1,0.5\n")  # a policy run's, not a segmenter's
    args = [a.format(missing=tmp_path / "missing", file=tmp_path / "file", dir=tmp_path / "run") for a in args]
    capsys.readouterr()
    rc = main(["diagnose", *args])
    err = capsys.readouterr().err
    lines = [ln for ln in err.strip().splitlines() if ln.strip()]
    assert rc == 2, err
    assert len(lines) == 1 and lines[0].startswith("objdis: error: ") and "Traceback" not in err, err
    assert needle in lines[0], lines[0]
    assert not (tmp_path / "outputs").exists()


def test_bare_diagnose_lists_the_measurements(capsys):
    assert main(["diagnose"]) == 2  # (as a bare `objdis bench`: the usage, no error line)
    captured = capsys.readouterr()
    assert captured.err.strip() == ""
    for name in ("locator-accuracy", "mask-operating-point", "feature-probe", "failure-modes", "presence",
                 "seg-curves"):
        assert name in captured.out


@pytest.mark.parametrize("name,keys", [("locator-accuracy", "LOCATOR_KEYS"),
                                       ("mask-operating-point", "OPERATING_POINT_KEYS"),
                                       ("feature-probe", "FEATURE_PROBE_KEYS"), ("presence", "PRESENCE_KEYS"),
                                       ("seg-curves", "SEG_CURVES_KEYS")])
def test_every_key_a_measurement_takes_is_in_its_help_and_usage(name, keys):
    from objdis.cli import diagnose
    from objdis.cli import main as cli_main

    command = next(c for c in cli_main.diagnose_app.registered_commands if c.name == name)
    help_text = " ".join(command.callback.__doc__.split())
    for key in getattr(diagnose, keys):
        assert f"{key}=" in help_text, f"`objdis diagnose {name} --help` does not name {key}="
        assert f"{key}=" in diagnose.USAGES[name], f"the usage line of {name} does not name {key}="


def test_record_on_a_shipped_segmenter_is_refused_before_any_episode(tmp_path, capsys, monkeypatch):
    """mask-operating-point record=true writes the threshold into the trained model.pt: a shipped file (written
    once) is refused, one line, before the expert drives."""
    import torch

    from objdis.perception import seg_model
    from objdis.perception.segmenter import ConditionalSegmenter

    monkeypatch.chdir(tmp_path)
    trained, shipped = tmp_path / "model.pt", tmp_path / "segmenter.pt"
    torch.manual_seed(0)
    seg_model.save(trained, ConditionalSegmenter(query_fusion="global"), query_size=64, trained={})
    seg_model.set_threshold(trained, 0.8)
    seg_model.ship(trained, shipped)
    capsys.readouterr()
    assert main(["diagnose", "mask-operating-point", f"segmenter={shipped}", "split=val", "record=true"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "is a shipped segmenter (written once): record on the trained model.pt" in err
    assert not (tmp_path / "outputs").exists()


def test_seg_curves_puts_two_runs_side_by_side(tmp_path, capsys):
    """Two train-seg runs' metrics.csv: one table with a row per run and epoch (in the runs' order), a plot, a
    line per run naming its best epoch."""
    import pandas as pd

    from objdis.media import read_png

    head = "epoch,frames,train_loss,seconds,mean_iou,precision,recall,miss_rate_pct,false_alarm_pct\n"
    for name, ious in (("pre", (0.2, 0.4, 0.35)), ("scratch", (0.05, 0.1))):
        (tmp_path / name).mkdir()
        rows = "".join(f"{e + 1},{8000 * (e + 1)},1.0,{60.0 * (e + 1)},{v},0.5,0.5,30,20\n" for e, v in enumerate(ious))
        (tmp_path / name / "metrics.csv").write_text(head + rows)
    out = tmp_path / "out"
    capsys.readouterr()
    assert main(["diagnose", "seg-curves", f"runs=pretrained:{tmp_path / 'pre'},scratch:{tmp_path / 'scratch'}",
                 f"out={out}"]) == 0
    table = pd.read_csv(out / "curves.csv")
    assert table["run"].tolist() == ["pretrained"] * 3 + ["scratch"] * 2
    assert table["mean_iou"].tolist() == [0.2, 0.4, 0.35, 0.05, 0.1]
    assert read_png(out / "val_curves.png").shape[1] > 1000  # three panels
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].startswith("pretrained: 3 epochs, best val IoU 0.400 at epoch 2; epoch 3: IoU 0.350")
    assert lines[1].startswith("scratch: 2 epochs, best val IoU 0.100 at epoch 2")


def test_presence_tables_split_visible_from_absent_pairs_by_category():
    """objdis diagnose presence: the AUC ranks visible pairs over absent ones (ties half), and each threshold's
    pass / false-alarm shares are of visible (>= min_pixels) and absent pairs of the category."""
    import numpy as np
    import pandas as pd

    from objdis.experiments.presence import by_category, roc_auc

    assert roc_auc(np.array([0.9, 0.8, 0.1]), np.array([True, True, False])) == 1.0
    assert roc_auc(np.array([0.5, 0.5]), np.array([True, False])) == 0.5
    assert np.isnan(roc_auc(np.array([0.5]), np.array([True])))
    pairs = pd.DataFrame({"category": ["Apple"] * 4 + ["Pot"] * 3,
                          "pixels": [50, 30, 5, 0, 100, 0, 0],
                          "presence": [0.8, 0.2, 0.9, 0.6, 0.95, 0.9, 0.1],
                          "max_probability": [0.9] * 7})
    t = by_category(pairs, min_pixels=20, thresholds=(0.5,)).set_index("category")
    assert t.loc["Apple", "visible_pairs"] == 2 and t.loc["Apple", "absent_pairs"] == 1  # the 5 px pair: neither
    assert t.loc["Apple", "pass@0.5"] == 50.0 and t.loc["Apple", "fa@0.5"] == 100.0
    assert t.loc["Pot", "pass@0.5"] == 100.0 and t.loc["Pot", "fa@0.5"] == 50.0
    assert t.loc["all", "visible_pairs"] == 3 and list(t.index) == ["Apple", "Pot", "all"]
