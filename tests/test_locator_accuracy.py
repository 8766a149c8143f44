"""`python -m objdis.experiments.locator_accuracy`: the expert drives, the estimator watches; a mask ablation
(corruption=...) reaches what the estimator reads."""

from __future__ import annotations

import pytest

from objdis.experiments import locator_accuracy as la
from objdis.perception.corruption import MaskCorruption


def test_a_mask_ablation_reaches_the_estimator(tiny_tasks):
    seen = la.run(episodes=1, width=64, dataset=str(tiny_tasks))
    assert len(seen) > 0 and (seen["distance_m"] >= 0).all()  # the expert's episode sees its source
    none = la.run(episodes=1, width=64, dataset=str(tiny_tasks), corruption=MaskCorruption("missing", 0.0))
    assert none.empty  # every mask removed: no estimate on any step


def test_bad_corruption_is_the_usage(capsys):
    with pytest.raises(SystemExit, match="kind must be one of"):
        la.main(["corruption=sometimes"])
    with pytest.raises(SystemExit, match="p must be in"):
        la.main(["corruption=confusion", "p=2"])


def test_corrupt_gate_leaves_the_estimator_fewer_confused_frames(tiny_tasks):
    """Every frame confused: with the corrupted masks gated by their own depth the estimator has an estimate on
    fewer steps than without (the gate keeps far replacement masks from starting one). One seeded episode (the
    tiny test split's first draw: 200 against 193 estimated steps); two episodes take 8x as long."""
    confused = MaskCorruption("confusion", 1.0)
    plain = la.run(episodes=1, width=64, dataset=str(tiny_tasks), corruption=confused)
    gated = la.run(episodes=1, width=64, dataset=str(tiny_tasks), corruption=confused, corrupt_gate=True)
    assert len(plain) > 0 and len(gated) < len(plain)
