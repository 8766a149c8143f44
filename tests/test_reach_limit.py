"""No state the world can be in makes a later action or probe raise (the reach limit)."""

from __future__ import annotations

import dataclasses
import math

import pytest

from conftest import TEST_OBJECTS, TEST_ROOM
from objdis.sim import robot as rb
from objdis.sim.compile import compile_xml
from objdis.sim.world import OUT_OF_REACH, World


def caught_at_reach_limit() -> World:
    """The hand at full reach (0.65 m), yawed 30 deg, lowered onto the apple: the magnet catches part-way
    and the state is read back from forward kinematics (0.6500000000000001 m unrounded: out of reach for
    every later action)."""
    yaw = math.radians(30.0)
    w = World(compile_xml(TEST_ROOM), TEST_OBJECTS)
    w.reset()
    x, y = 0.80 - 0.77 * math.cos(yaw), -0.77 * math.sin(yaw)  # hand (0.12 + 0.65 ahead) over the apple
    w.set_robot(rb.RobotState(x, y, yaw, 0.45, (0.0, 0.0, 0.65), 30.0))
    w.settle(0.5)
    w.take_snapshot()
    w.magnet_object = "Apple"
    r = w.step_action(rb.ACTION_INDEX["MoveArmHeightM"])
    assert r.success and r.picked_up and w.held_name == "Apple"
    assert 0.40 < w.state.height < 0.45  # caught part-way: the state came from forward kinematics
    return w


def test_state_after_a_catch_at_the_reach_limit_is_reachable():
    w = caught_at_reach_limit()
    assert rb.reachable(w.state)
    assert abs(math.dist((0, 0, 0), w.state.hand) - 0.65) < 1e-6  # still at the limit
    hits, _ = w.check_state(w.state)
    assert OUT_OF_REACH not in hits


@pytest.mark.parametrize("action", range(len(rb.ACTIONS)), ids=rb.ACTIONS)
def test_every_action_after_a_catch_at_the_reach_limit(action):
    w = caught_at_reach_limit()
    r = w.step_action(action)
    assert r.reason in ("", "collision", "out_of_reach", "height_limit")
    assert rb.reachable(w.state)
    for a in range(len(rb.ACTIONS)):  # and every probe from there reports, never raises
        nxt = rb.apply_action(w.state, a)
        if nxt is not None:
            w.check_state(nxt)


def test_check_state_reports_unreachable_as_a_refusal(room_world):
    w = room_world
    st = w.state
    assert w.check_state(dataclasses.replace(st, hand=(-1.1e-16, 0.0, 0.6500000000000002)))[0] != [OUT_OF_REACH]
    assert w.check_state(dataclasses.replace(st, hand=(0.0, 0.0, 0.9))) == ([OUT_OF_REACH], set())
    assert w.check_state(dataclasses.replace(st, hand=(0.0, 0.0, -0.3))) == ([OUT_OF_REACH], set())
    assert w.state == st  # nothing moved
    with pytest.raises(ValueError, match="reach"):
        w.set_robot(dataclasses.replace(st, hand=(0.0, 0.0, 0.9)))


def test_arm_ik_tolerates_float_error_at_the_limits_only():
    assert rb.arm_ik((0.0, 0.0, 0.6500000000000002)) is not None
    assert rb.arm_ik((0.0, 0.0, rb.REACH_MAX_M + 1e-3)) is None
    assert rb.arm_ik((0.0, 0.0, rb.REACH_MIN_M - 1e-3)) is None


def test_headings_have_one_value():
    assert rb.wrap_yaw(-math.pi) == math.pi
    assert rb.wrap_yaw(math.atan2(-1e-17, -1.0)) == math.pi
    st = rb.RobotState(0.0, 0.0, math.radians(135.0), 0.4, rb.ARM_START_HAND)
    turned = rb.apply_action(st, rb.ACTION_INDEX["RotateLeft"])
    assert turned.yaw == pytest.approx(math.pi) and turned.yaw > 0
