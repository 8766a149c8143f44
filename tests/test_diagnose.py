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
    (["locator-accuracy", "restart=0"], "restart: must be > 0"),
    (["locator-accuracy", "noise=nan"], "noise: expected a finite number"),
    (["locator-accuracy", "threshold=1.5"], "threshold: must be 0..1, got 1.5"),
    (["locator-accuracy", "width=100000"], "width: must be 1..640, got 100000"),
    (["locator-accuracy", "noise=11"], "noise: must be 0..10, got 11"),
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
    (["no-such-measurement"], "No such command 'no-such-measurement'"),
]


@pytest.mark.parametrize("args,needle", BAD_INPUTS, ids=[" ".join(a) for a, _ in BAD_INPUTS])
def test_bad_input_exits_2_with_one_line_before_any_work(args, needle, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)  # (a measurement writes under outputs/: none may appear)
    (tmp_path / "file").write_text("not a model")
    args = [a.format(missing=tmp_path / "missing", file=tmp_path / "file") for a in args]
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
    for name in ("locator-accuracy", "mask-operating-point", "feature-probe", "failure-modes"):
        assert name in captured.out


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
