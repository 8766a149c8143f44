"""`objdis diagnose locator-accuracy`: the expert drives, the estimator watches; a mask ablation
(corruption=...) reaches what the estimator reads."""

from __future__ import annotations

import pandas as pd
import pytest

from objdis.cli.main import main
from objdis.experiments import locator_accuracy as la
from objdis.perception.corruption import MaskCorruption


def test_a_mask_ablation_reaches_the_estimator(tiny_tasks):
    seen = la.run(episodes=1, width=64, dataset=str(tiny_tasks))
    assert len(seen) > 0 and (seen["distance_m"] >= 0).all()  # the expert's episode sees its source
    none = la.run(episodes=1, width=64, dataset=str(tiny_tasks), corruption=MaskCorruption("missing", 0.0))
    assert none.empty  # every mask removed: no estimate on any step


@pytest.mark.parametrize("args,needle", [
    (["corruption=sometimes"], "corruption: use one of none, missing, partial, confusion, got 'sometimes'"),
    (["corruption=confusion", "p=2"], "p: must be 0..1, got 2"),
])
def test_bad_corruption_is_one_line(args, needle, capsys):
    capsys.readouterr()
    assert main(["diagnose", "locator-accuracy", *args]) == 2
    err = capsys.readouterr().err
    assert err.startswith("objdis: error: locator-accuracy: ") and err.count("\n") == 1 and needle in err, err


def test_the_command_writes_the_steps_and_a_line_a_role(tiny_tasks, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["diagnose", "locator-accuracy", "episodes=1", "width=64", f"dataset={tiny_tasks}"]) == 0
    out = capsys.readouterr().out
    steps = list(tmp_path.glob("outputs/locator-accuracy/*/steps.csv"))
    assert len(steps) == 1 and len(pd.read_csv(steps[0])) > 0 and "pickup_step" in pd.read_csv(steps[0])
    assert "source: " in out and "(gate on, 64 px, count, motion noise 0, restart None (source), masks GT)" in out


def test_corrupt_gate_leaves_the_estimator_fewer_confused_frames(tiny_tasks):
    """Every frame confused: with the corrupted masks gated by their own depth the estimator has an estimate on
    fewer steps than without (the gate keeps far replacement masks from starting one). One seeded episode (the
    tiny test split's first draw: 200 against 193 estimated steps); two episodes take 8x as long."""
    confused = MaskCorruption("confusion", 1.0)
    plain = la.run(episodes=1, width=64, dataset=str(tiny_tasks), corruption=confused)
    gated = la.run(episodes=1, width=64, dataset=str(tiny_tasks), corruption=confused, corrupt_gate=True)
    assert len(plain) > 0 and len(gated) < len(plain)


def test_split_val_drives_the_val_tasks(tiny_tasks, tmp_path, capsys, monkeypatch):
    """split=val: an estimator option is chosen on the val tasks, not the test tasks it is reported on."""
    monkeypatch.chdir(tmp_path)
    asked = []
    real = la.load_tasks
    monkeypatch.setattr(la, "load_tasks", lambda d, split: asked.append(split) or real(d, split))
    assert main(["diagnose", "locator-accuracy", "episodes=1", "width=64", "split=val", f"dataset={tiny_tasks}"]) == 0
    assert asked == ["val"] and "masks GT, val tasks)" in capsys.readouterr().out


def test_the_pickup_line_reads_the_last_source_steps_before_the_pickup():
    """The source's last PICKUP_STEPS steps before its pickup (where the arm reaches for the estimate); an episode
    that never picked up (pickup_step NaN) is left out."""
    nan = float("nan")
    rows = [{"task": 0, "step": k, "role": "source", "distance_m": 1.0 if k < 4 else 0.1, "moved_m": 0.0,
             "pickup_step": 9} for k in range(9)]
    rows += [{"task": 0, "step": 9, "role": "destination", "distance_m": 0.5, "moved_m": 0.0, "pickup_step": 9}]
    rows += [{"task": 1, "step": k, "role": "source", "distance_m": 3.0, "moved_m": 0.0, "pickup_step": nan}
             for k in range(6)]
    steps = pd.DataFrame(rows)
    near = la.before_pickup(steps)
    assert list(near.step) == [4, 5, 6, 7, 8] and set(near.task) == {0}
    line = la.summary_lines(steps, "x")[-1]
    assert line == "source at the pickup (its last 5 steps, 1 episodes): median 10.0 cm, p90 10.0 cm"
    assert la.before_pickup(steps.drop(columns="pickup_step")).empty  # a table written before the column
