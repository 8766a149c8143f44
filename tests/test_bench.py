"""Layer 4: `objdis bench env` on the tiny profile: both action mixes, resets, a verdict per goal."""

from __future__ import annotations

import pandas as pd
import pytest

from objdis.cli.bench import GOAL_RATIO, MIXES, run_bench_env
from objdis.errors import UserError


def test_bench_env_measures_both_mixes_and_resets_and_says_pass_or_fail(tmp_path, capsys):
    run_bench_env(["profile=tiny", "bench.processes=1", "bench.steps=6", "bench.physics_steps=20",
                   f"out_dir={tmp_path}"])
    out = capsys.readouterr().out
    steps = pd.read_csv(next(tmp_path.glob("bench-env/*/bench_env.csv")))
    resets = pd.read_csv(next(tmp_path.glob("bench-env/*/bench_resets.csv")))
    assert sorted(steps.actions) == sorted(MIXES) and (steps.width == 64).all()
    assert (steps.env_step_over_render > 0).all() and steps.share_of_arm_moves.between(0, 1).all()
    assert resets.reset_revisited_s.iloc[0] > 0 and resets.reset_first_load_s.iloc[0] > 0
    for mix in MIXES:
        assert any(f"64x64 {mix}" in line and f"<= {GOAL_RATIO:.2f}" in line and ("PASS" in line or "FAIL" in line)
                   for line in out.splitlines())
    assert "no steps/s goal at 64x64" in out and "share_of_steps_with_physics = " in out


@pytest.mark.parametrize("bad", ["bench.steps=0", "bench.steps=abc", "bench.resolutions=[64.5]", "bench.processes=-1"])
def test_bench_refuses_meaningless_settings_before_any_work(tmp_path, bad):
    with pytest.raises(UserError, match="must be a positive integer"):
        run_bench_env(["profile=tiny", bad, f"out_dir={tmp_path}"])
    assert not (tmp_path / "bench-env").exists()
