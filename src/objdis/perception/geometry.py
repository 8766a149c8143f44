"""Camera and frame geometry of the estimator: masked depth to 3D points, and the agent's frames.

Frames (see `objdis.sim.robot`): the *agent frame* is x right, y up, z forward; the *start frame* of
an episode (where the agent's belief of its own pose lives, `objdis.task.odometry.BeliefPose`) is x
right, z forward at the start pose, y up, with yaw positive when turned left. The camera pose is
camera-to-world in MuJoCo's OpenGL convention: looking along -z, y up, image rows going down.
"""

from __future__ import annotations

import math

import numpy as np

from objdis.sim.robot import pose_to_world
from objdis.task.odometry import heading_axes


def backproject(depth: np.ndarray, mask: np.ndarray, intrinsics: np.ndarray, camera_pose: np.ndarray) -> np.ndarray:
    """(N, 3) world points of the masked pixels of a planar depth image (metres along the optical
    axis), at pixel centres (u + 0.5, v + 0.5): without the half pixel the points are off by ~0.4%
    at 224 px and ~1.3% at 64 px. An empty mask returns (0, 3) without scanning for its pixels (``any`` stops
    early; ``nonzero`` reads the whole image, and most frames' masks are empty for one of the two roles)."""
    if not mask.any():
        return np.zeros((0, 3))
    v, u = np.nonzero(mask)
    z = np.asarray(depth).reshape(mask.shape)[v, u].astype(np.float64)  # (only the masked pixels converted)
    fx, fy, cx, cy = intrinsics[0, 0], intrinsics[1, 1], intrinsics[0, 2], intrinsics[1, 2]
    pc = np.stack([(u + 0.5 - cx) / fx * z, -(v + 0.5 - cy) / fy * z, -z], axis=1)  # OpenGL camera frame
    return pc @ camera_pose[:3, :3].T + camera_pose[:3, 3]


def start_axes(yaw: float) -> tuple[np.ndarray, np.ndarray]:
    """The agent's right and forward unit vectors in the start frame's (x, z) plane at belief yaw
    (the odometry's own definition, `objdis.task.odometry.heading_axes`)."""
    right, fwd = heading_axes(yaw)
    return np.array(right), np.array(fwd)


def agent_to_start(belief: tuple[float, float, float], points: np.ndarray) -> np.ndarray:
    """Agent-frame points (N, 3: right, up, forward) into the start frame (x, up, z) of a believed
    pose (x, z, yaw)."""
    bx, bz, yaw = belief
    right, fwd = start_axes(yaw)
    xz = np.array([bx, bz]) + points[:, :1] * right + points[:, 2:3] * fwd
    return np.stack([xz[:, 0], points[:, 1], xz[:, 1]], axis=1)


def belief_of(relative_agent_pose: np.ndarray) -> tuple[float, float, float]:
    """(x, z, yaw rad) of the `relative_agent_pose` observation (x, y, z, Euler xyz deg; turning
    left is a negative Euler y, the original's convention)."""
    p = np.asarray(relative_agent_pose, dtype=np.float64)
    return float(p[0]), float(p[2]), -math.radians(float(p[4]))


def in_clear_view(point_agent: np.ndarray, pose: tuple[float, float, float], depth: np.ndarray,
                  intrinsics: np.ndarray, camera_pose: np.ndarray, max_range_m: float, margin_m: float = 0.1,
                  border: float = 0.05) -> bool:
    """Whether a point in the agent frame (right, up, forward) of a base at ``pose`` (world x, y, yaw) is in clear
    view of the camera: within ``max_range_m`` horizontally of the agent, in front of the camera, inside the frame
    (``border``: a share of each side left out) and not hidden (the frame's depth at its pixel is not nearer than
    the point by more than ``margin_m``). The locator's negative evidence (LocatorConfig.forget_after) reads it."""
    p = np.asarray(point_agent, dtype=np.float64)
    if math.hypot(p[0], p[2]) > max_range_m:
        return False
    world = pose_to_world(*pose, p)
    pc = camera_pose[:3, :3].T @ (world - camera_pose[:3, 3])  # the OpenGL camera frame: looking along -z
    z = -pc[2]
    if z <= 0.05:
        return False
    depth = np.asarray(depth)
    h, w = depth.shape[:2]
    u = pc[0] / z * intrinsics[0, 0] + intrinsics[0, 2] - 0.5
    v = -pc[1] / z * intrinsics[1, 1] + intrinsics[1, 2] - 0.5
    if not (border * w <= u <= (1 - border) * w - 1 and border * h <= v <= (1 - border) * h - 1):
        return False
    return bool(depth.reshape(h, w)[int(round(v)), int(round(u))] >= z - margin_m)
