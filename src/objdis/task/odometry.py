"""The agent's belief of its own pose (what "relative agent location" observations report).

m-VOLE moves the agent exactly and corrupts only the odometry. The env calls an odometry model
after every successful base motion with the true motion in the agent's frame; the model returns the
motion it *believes*. `ExactOdometry` is the default; `objdis.task.motion_noise.LoCoBotOdometry`
(env.motion_noise > 0) adds PyRobot's LoCoBot motion noise.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

import numpy as np


class Odometry(Protocol):
    def __call__(self, forward_m: float, yaw_rad: float, rng: np.random.Generator) -> tuple[float, float, float]:
        """(forward m, lateral-left m, yaw rad) the agent believes it moved, given the true motion."""


class ExactOdometry:
    def __call__(self, forward_m: float, yaw_rad: float, rng: np.random.Generator) -> tuple[float, float, float]:
        return forward_m, 0.0, yaw_rad


def heading_axes(yaw: float) -> tuple[tuple[float, float], tuple[float, float]]:
    """The agent's right and forward unit vectors in the start frame's (x right, z forward) plane at
    yaw (rad, + = turned left): right = (cos, sin), forward = (-sin, cos)."""
    s, c = math.sin(yaw), math.cos(yaw)
    return (c, s), (-s, c)


def start_to_agent(belief: tuple[float, float, float], point: np.ndarray) -> np.ndarray:
    """A start-frame point (x, up, z) into the agent frame (right, up, forward) of a believed pose (x, z, yaw)."""
    bx, bz, yaw = belief
    (rx, rz), (fx, fz) = heading_axes(yaw)
    dx, dz = float(point[0]) - bx, float(point[2]) - bz
    return np.array([dx * rx + dz * rz, float(point[1]), dx * fx + dz * fz])


@dataclass
class BeliefPose:
    """Pose in the episode's start frame: x right, z forward (m), yaw (rad, + = turned left)."""

    x: float = 0.0
    z: float = 0.0
    yaw: float = 0.0

    def move(self, forward: float, left: float, dyaw: float) -> None:
        (rx, rz), (fx, fz) = heading_axes(self.yaw)
        self.x += fx * forward - rx * left
        self.z += fz * forward - rz * left
        self.yaw = math.atan2(math.sin(self.yaw + dyaw), math.cos(self.yaw + dyaw))

    def as_observation(self) -> np.ndarray:
        """6-d (x, y, z, Euler x, y, z in degrees) as the original's relative-location sensor.
        Turning left is a negative rotation about the up axis (Unity's left-handed convention)."""
        return np.array([self.x, 0.0, self.z, 0.0, -math.degrees(self.yaw), 0.0], dtype=np.float32)
