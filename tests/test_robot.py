"""Layer 1-3: the robot's kinematics against MuJoCo's forward kinematics and the action step sizes."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from objdis.sim import robot as rb
from objdis.sim.compile import compile_xml

ROBOT_ONLY = """<mujoco><compiler angle="radian" autolimits="true"/><include file="robot.xml"/>
<worldbody><geom name="floor" type="plane" size="3 3 0.1"/></worldbody></mujoco>"""


def test_action_order_is_the_originals():
    assert rb.ACTIONS == ("MoveArmHeightP", "MoveArmHeightM", "MoveArmXP", "MoveArmXM", "MoveArmYP",
                          "MoveArmYM", "MoveArmZP", "MoveArmZM", "MoveAhead", "RotateRight", "RotateLeft")


@pytest.mark.parametrize("hand", [(0.0, 0.0, 0.25), (0.2, -0.3, 0.35), (-0.15, 0.2, 0.4), (0.0, -0.55, 0.2),
                                  (0.3, 0.1, 0.1), (0.0, 0.0, 0.6)])
def test_ik_matches_mujoco_forward_kinematics(hand):
    m = compile_xml(ROBOT_ONLY)
    d = mujoco.MjData(m)
    st = rb.RobotState(0.7, -0.4, math.radians(135), 0.35, hand, 30.0)
    for j, v in rb.joint_positions(st).items():
        d.qpos[m.jnt_qposadr[m.joint(j).id]] = v
    mujoco.mj_kinematics(m, d)
    expected = rb.agent_to_world(st, rb.hand_in_agent(st))
    np.testing.assert_allclose(d.site_xpos[m.site("hand_site").id], expected, atol=1e-9)


def test_unreachable_targets_are_refused():
    assert rb.arm_ik((0.0, 0.0, 0.9)) is None  # beyond reach
    assert rb.arm_ik((0.0, 0.0, 0.0)) is None  # inside the minimum reach
    assert rb.arm_ik((0.0, 0.0, -0.3)) is None  # behind the arm root (the mast)


def test_step_sizes():
    st = rb.RobotState(1.0, 2.0, math.radians(30), 0.4, (0.0, 0.0, 0.25))
    a = rb.apply_action(st, rb.ACTION_INDEX["MoveAhead"])
    assert math.hypot(a.x - st.x, a.y - st.y) == pytest.approx(0.20)
    assert math.atan2(a.y - st.y, a.x - st.x) == pytest.approx(st.yaw)
    r = rb.apply_action(st, rb.ACTION_INDEX["RotateRight"])
    assert math.degrees(r.yaw - st.yaw) == pytest.approx(-45.0)
    left = rb.apply_action(st, rb.ACTION_INDEX["RotateLeft"])
    assert math.degrees(left.yaw - st.yaw) == pytest.approx(45.0)
    for name, axis, sign in [("MoveArmXP", 0, 1), ("MoveArmXM", 0, -1), ("MoveArmYP", 1, 1),
                             ("MoveArmYM", 1, -1), ("MoveArmZP", 2, 1), ("MoveArmZM", 2, -1)]:
        n = rb.apply_action(st, rb.ACTION_INDEX[name])
        delta = np.subtract(n.hand, st.hand)
        assert delta[axis] == pytest.approx(0.05 * sign) and np.count_nonzero(np.round(delta, 9)) == 1
    up = rb.apply_action(st, rb.ACTION_INDEX["MoveArmHeightP"])
    assert up.lift_m - st.lift_m == pytest.approx(0.05 * (rb.LIFT_MAX_M - rb.LIFT_MIN_M))
    top = rb.RobotState(0, 0, 0, 1.0, (0.0, 0.0, 0.25))
    assert rb.apply_action(top, rb.ACTION_INDEX["MoveArmHeightP"]) is None


def test_agent_frame_round_trip():
    st = rb.RobotState(1.5, -0.5, math.radians(-60), 0.5, (0.0, 0.0, 0.25))
    p = np.array([0.3, 0.9, 0.8])
    w = rb.agent_to_world(st, p)
    np.testing.assert_allclose(rb.world_to_agent(st.x, st.y, st.yaw, w), p, atol=1e-12)


def test_intrinsics_match_fov():
    K = rb.camera_intrinsics(224, 224, 100.0)
    assert 2 * math.degrees(math.atan(112 / K[1, 1])) == pytest.approx(100.0)
