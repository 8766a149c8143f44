"""Layer 1: the per-process stage clock (objdis.stage_clock) the training stack's layers add to."""

from __future__ import annotations

import time

from objdis import stage_clock


def test_timed_blocks_add_up_by_stage_and_take_starts_the_clock_again():
    stage_clock.take()
    with stage_clock.timed("render"):
        time.sleep(0.02)
    with stage_clock.timed("render"):
        time.sleep(0.01)
    stage_clock.add("physics", 0.5)
    clock = stage_clock.take()
    assert set(clock) == {"render", "physics"}
    assert 0.029 <= clock["render"] < 0.5 and clock["physics"] == 0.5
    assert stage_clock.take() == {}


def test_an_exception_inside_a_stage_still_counts_its_time():
    stage_clock.take()
    try:
        with stage_clock.timed("expert"):
            time.sleep(0.01)
            raise RuntimeError("boom")
    except RuntimeError:
        pass
    assert stage_clock.take()["expert"] >= 0.009


def test_clocks_of_several_processes_combine_into_ms_per_step_in_the_stack_order():
    workers = [{"render": 1.0, "physics": 0.5}, {"render": 3.0, "custom": 0.1}, {"wait": 2.0}]
    total = stage_clock.combined(workers)
    assert total == {"render": 4.0, "physics": 0.5, "custom": 0.1, "wait": 2.0}
    ms = stage_clock.ms_per_step(total, 1000)
    assert list(ms) == ["physics", "render", "wait", "custom"]  # STAGES' order, then the others
    assert ms["render"] == 4.0 and ms["wait"] == 2.0
