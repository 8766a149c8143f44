"""How the robot's motions are carried out: speeds (so pushes are physical), checks, and an action's outcome."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from objdis.sim import robot as rb


@dataclass(frozen=True)
class MotionConfig:
    """How fast motions are carried out (so pushes are physical) and how they are checked."""

    base_speed: float = 0.5  # m/s (a LoCoBot's top speed)
    turn_speed_deg: float = 90.0  # deg/s
    arm_speed: float = 0.3  # m/s for the wrist and lift
    check_points: int = 4  # configurations checked along a motion (the target included)
    settle_max_s: float = 0.5  # physics after a motion while objects are still moving
    always_simulate: bool = False  # disable the at-rest shortcut (for checks of the shortcut)
    sleep: bool = True  # MuJoCo island sleeping: resting objects cost nothing until touched (10x faster physics)


@dataclass
class ActionResult:
    success: bool
    reason: str = ""  # "", "collision", "out_of_reach", "height_limit", "self_collision"
    collided_with: list[str] = field(default_factory=list)
    simulated: bool = False  # physics substeps were run
    picked_up: bool = False


def motion_duration(motion: MotionConfig, old: rb.RobotState, new: rb.RobotState) -> float:
    """Seconds a motion from `old` to `new` takes at the configured speeds (drive, turn or arm)."""
    if (old.x, old.y) != (new.x, new.y):
        return math.hypot(new.x - old.x, new.y - old.y) / motion.base_speed
    if old.yaw != new.yaw:
        dyaw = abs(math.atan2(math.sin(new.yaw - old.yaw), math.cos(new.yaw - old.yaw)))
        return math.degrees(dyaw) / motion.turn_speed_deg
    dist = float(np.linalg.norm(rb.hand_in_agent(new) - rb.hand_in_agent(old)))
    return max(dist, 1e-3) / motion.arm_speed
