"""What the agent knows of itself: its believed pose, its hand, the ArmPointNav GPS and the pickup flag."""

from __future__ import annotations

import numpy as np
from gymnasium import spaces

from objdis.sim import robot as rb
from objdis.task.odometry import start_to_agent
from objdis.task.sensors.base import Sensor, StepView, register

HAND_RANGE_M = 5.0  # hand_position bounds (the arm reaches < 1 m)
GPS_MAX_M = 50.0  # arm_pointnav bounds (larger than any kitchen)


def hand_and_target(view: StepView) -> tuple[np.ndarray, np.ndarray]:
    """The hand and the current target (source before pickup, destination after) in the agent frame.

    The hand is exact (the arm's own joints). The target is where the agent *believes* it is: its true
    position in the episode's start frame (ArmPointNav's GT "GPS" of the target) seen from the belief pose.
    So the odometry's motion noise moves it, as the paper's ArmPointNav "modified to incorporate the same
    noise model"; with exact odometry (no motion noise) the belief is the true pose and this is exact."""
    w, st, task = view.world, view.world.state, view.task
    target = w.object_position(task.destination if view.picked_up else task.source)
    return (rb.world_to_agent(st.x, st.y, st.yaw, w.hand_position()),
            start_to_agent((view.belief.x, view.belief.z, view.belief.yaw), rb.world_to_agent(*view.start, target)))


@register
class RelativeAgentPose(Sensor):
    """float32 (6,): belief pose in the start frame: x, y, z (m), Euler xyz (deg) (Loc-MDM)."""

    name = "relative_agent_pose"

    def space(self) -> spaces.Box:
        return spaces.Box(-360.0, 360.0, (6,), np.float32)  # m (< room size) and deg

    def read(self, view: StepView) -> np.ndarray:
        return view.belief.as_observation()


@register
class HandPosition(Sensor):
    """float32 (3,): gripper centre in the agent frame (x right, y up, z forward)."""

    name = "hand_position"

    def space(self) -> spaces.Box:
        return spaces.Box(-HAND_RANGE_M, HAND_RANGE_M, (3,), np.float32)

    def read(self, view: StepView) -> np.ndarray:
        hand, _ = hand_and_target(view)
        return np.clip(hand, -HAND_RANGE_M, HAND_RANGE_M).astype(np.float32)


@register
class ArmPointNav(Sensor):
    """float32 (3,): ArmPointNav GPS, abs(target - hand) per axis in the agent frame; target = the
    source before pickup, the destination after, seen from the belief pose (:func:`hand_and_target`)."""

    name = "arm_pointnav"

    def space(self) -> spaces.Box:
        return spaces.Box(0.0, GPS_MAX_M, (3,), np.float32)

    def read(self, view: StepView) -> np.ndarray:
        hand, target = hand_and_target(view)
        return np.clip(np.abs(target - hand), 0.0, GPS_MAX_M).astype(np.float32)


@register
class ArmPointNavSigned(Sensor):
    """float32 (3,): ArmPointNav's GT vector with its sign, target - hand per axis in the agent frame (beyond
    the paper: the policy's GT vector when perception.locator.signed makes m-VOLE's estimate signed, so the
    two stay comparable)."""

    name = "arm_pointnav_signed"

    def space(self) -> spaces.Box:
        return spaces.Box(-GPS_MAX_M, GPS_MAX_M, (3,), np.float32)

    def read(self, view: StepView) -> np.ndarray:
        hand, target = hand_and_target(view)
        return np.clip(target - hand, -GPS_MAX_M, GPS_MAX_M).astype(np.float32)


@register
class Pickup(Sensor):
    """int8 (1,): 1 once the source has been picked up."""

    name = "pickup"

    def space(self) -> spaces.Box:
        return spaces.Box(0, 1, (1,), np.int8)

    def read(self, view: StepView) -> np.ndarray:
        return np.array([int(view.picked_up)], dtype=np.int8)
