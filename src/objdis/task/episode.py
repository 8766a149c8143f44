"""One running episode's state and the facts read from it: the reward's `StepFacts` and the env's `info`.

`ObjDisEnv` keeps one `Episode` (None until a reset succeeds) and computes each step's facts once
here, for the reward, the info dict and (through `objdis.task.sensors.StepView`) the observations.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from objdis.sim import robot as rb
from objdis.sim.scene import Scene
from objdis.sim.world import ActionResult, World
from objdis.task.odometry import BeliefPose
from objdis.task.reward import RewardConfig, RewardTracker, StepFacts
from objdis.task.spec import AgentPose, Task

START_GRID_M = 0.05  # cells of the free floor that sampled start poses are drawn from
START_MARGIN_M = 0.05  # extra clearance around the base for sampled start poses
START_TRIES = 200


@dataclass
class Episode:
    task: Task
    source_index: int
    destination_index: int
    belief: BeliefPose
    start: tuple[float, float, float] = (0.0, 0.0, 0.0)  # the base's true (x, y, yaw) at reset: the belief's origin
    steps: int = 0
    picked_up: bool = False
    success: bool = False
    last_action: int | None = None
    reward: RewardTracker | None = None
    frames: dict[str, np.ndarray] = field(default_factory=dict)  # this step's renders
    masks: tuple[np.ndarray, np.ndarray] | None = None  # source, destination (H, W) bool
    pixels: tuple[int, int] = (0, 0)  # of source, destination


_START_CELLS: dict[tuple[int, str], np.ndarray] = {}


def start_cells(scene: Scene) -> np.ndarray:
    """(N, 2) (row, col) cells of the floor a start pose may be drawn from (computed once per kitchen)."""
    key = (scene.scene_id, scene.size)
    if key not in _START_CELLS:
        free = scene.layout.free_region(resolution=START_GRID_M, inflate=rb.BASE_RADIUS_M + START_MARGIN_M)
        _START_CELLS[key] = np.argwhere(free)
    return _START_CELLS[key]


def sample_start(scene: Scene, world: World, rng: np.random.Generator, horizon: float, robot_start) -> AgentPose:
    """A random collision-free start pose on the reachable floor, heading a multiple of 45 deg."""
    origin = scene.layout.room_bounds[0]
    free = start_cells(scene)
    for _ in range(START_TRIES):
        iy, ix = free[rng.integers(len(free))]
        pose = AgentPose(origin[0] + (ix + 0.5) * START_GRID_M, origin[1] + (iy + 0.5) * START_GRID_M,
                         float(rng.integers(8)) * 45.0, horizon)
        hits, _ = world.check_state(robot_start(pose))
        if not hits:
            return pose
    raise RuntimeError(f"no collision-free start pose found in scene {scene.scene_id}")


def step_facts(w: World, ep: Episode, reward: RewardConfig, action_failed: bool, picked_now: bool) -> StepFacts:
    """What the reward needs to know about the step just taken."""
    st = w.state
    src, dst, hand = w.object_position(ep.task.source), w.object_position(ep.task.destination), w.hand_position()
    near_src = math.hypot(src[0] - st.x, src[1] - st.y) <= reward.observe_distance
    near_dst = math.hypot(dst[0] - st.x, dst[1] - st.y) <= reward.observe_distance
    return StepFacts(
        action_failed=action_failed,
        picked_up_now=picked_now,
        success=ep.success,
        hand_to_source=float(np.linalg.norm(hand - src)),
        source_to_destination=float(np.linalg.norm(src - dst)),
        agent_xy=(st.x, st.y),
        held=ep.picked_up,
        source_seen_near=near_src and ep.pixels[0] > 0,
        destination_seen_near=near_dst and ep.pixels[1] > 0,
    )


def believed_position(ep: Episode) -> np.ndarray:
    """The base position the odometry believes (world x, y): the belief pose from the episode's start."""
    sx, sy, syaw = ep.start
    c, s = math.cos(syaw), math.sin(syaw)  # the start frame: z forward = (c, s), x right = (s, -c)
    return np.array([sx + ep.belief.z * c + ep.belief.x * s, sy + ep.belief.z * s - ep.belief.x * c])


def info_dict(w: World, ep: Episode, result: ActionResult | None, terms: dict | None) -> dict:
    """The step's privileged facts (metrics read them; no policy should)."""
    st, task = w.state, ep.task
    moved, disturbance = w.disturbance_report()
    true = rb.world_to_agent(*ep.start, np.array([st.x, st.y, 0.0]))  # the true pose in the start frame
    info = {
        "belief_error": float(math.hypot(true[0] - ep.belief.x, true[2] - ep.belief.z)),  # odometry drift (m)
        "belief_position": believed_position(ep),  # where the odometry puts the base (world x, y)
        "task_id": task.task_id,
        "scene": task.scene,
        "source": task.source,
        "destination": task.destination,
        "step": ep.steps,
        "agent_pose": np.array([st.x, st.y, math.degrees(st.yaw), st.horizon]),
        "hand_position": w.hand_position(),
        "source_position": w.object_position(task.source),
        "destination_position": w.object_position(task.destination),
        "object_positions": dict(zip(w.object_names, w.object_positions(), strict=True)),  # name -> (3,) world
        "camera_pose": w.camera_pose(),
        "held": w.held_name == task.source,
        "picked_up": ep.picked_up,
        "success": ep.success,
        "source_pixels": ep.pixels[0],
        "destination_pixels": ep.pixels[1],
        "source_visible": ep.pixels[0] > 0,
        "destination_visible": ep.pixels[1] > 0,
        "action": "" if result is None else rb.ACTIONS[ep.last_action],
        "action_success": True if result is None else result.success,
        "failure_reason": "" if result is None else result.reason,
        "collided_with": () if result is None else tuple(result.collided_with),
        "simulated": False if result is None else result.simulated,
        "moved_objects": tuple(moved),  # SRwD: objects other than source / destination moved
        "disturbance": disturbance,  # m, the largest such displacement
        "visited_cells": len(ep.reward.visited),  # the reward's grid cells
    }
    if terms is not None:
        info.update(terms)
    return info
