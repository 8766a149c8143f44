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


def test_the_bench_times_imitation_updates_on_a_full_replay_draw():
    """bench train's steady_replay: after the first update the replay holds replay_sample rollouts (at most its
    length), so the timed updates train on as many as a long run's."""
    from collections import deque
    from types import SimpleNamespace

    from objdis.train.bench import steady_replay

    for sample, maxlen, want in ((8, 48, 8), (None, 5, 5), (8, 3, 3)):
        trainer = SimpleNamespace(s=SimpleNamespace(imitation=SimpleNamespace(replay=maxlen, replay_sample=sample)),
                                  replay=deque(maxlen=maxlen))
        seen = []

        def update(rollout, total, trainer=trainer, seen=seen):
            seen.append(len(trainer.replay))
            trainer.replay.append(rollout)
            return {}

        trainer.update = update
        steady_replay(trainer)
        trainer.update("r0", 10)
        trainer.update("r1", 10)
        assert seen == [0, want] and len(trainer.replay) == min(want + 1, maxlen)
