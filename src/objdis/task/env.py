"""`ObjDis-v0`: the Object Displacement task as a Gymnasium env.

Actions (Discrete(11), the original's order): see `objdis.sim.robot.ACTIONS`.

Observations (Dict; H x W = env width/height; images are fresh arrays every step):

| key                 | space                          | meaning                                                    |
|---------------------|--------------------------------|------------------------------------------------------------|
| rgb                 | uint8 (H, W, 3)                | head camera, arm visible                                   |
| depth               | float32 (H, W, 1), metres      | planar depth along the optical axis, 0..zfar               |
| segmentation        | int32 (H, W)                   | 0 structure/background, i+1 object i, -1 the robot's arm   |
| rgb_gripper_free    | uint8 (H, W, 3), if enabled    | the same view rendered without the arm (for the segmenter) |
| source_mask         | uint8 (H, W)                   | raw instance mask of the source object                     |
| destination_mask    | uint8 (H, W)                   | raw instance mask of the destination object                |
| relative_agent_pose | float32 (6,)                   | belief pose in the start frame: x, y, z, Euler xyz (deg)   |
| hand_position       | float32 (3,)                   | gripper centre in the agent frame (x right, y up, z fwd)   |
| arm_pointnav        | float32 (3,)                   | ArmPointNav GPS: abs(target - hand) per axis, agent frame; |
|                     |                                | target = source before pickup, destination after          |
| pickup              | int8 (1,)                      | 1 once the source is held                                  |

`info` carries the privileged state (world poses, visibility, action outcome, disturbance, reward
terms) used for metrics and the expert. Camera intrinsics: `env.unwrapped.intrinsics`; the camera's
pose: `info["camera_pose"]` (4x4 camera-to-world, OpenGL convention: looking along -z, y up).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from objdis.sim import robot as rb
from objdis.sim import scenes
from objdis.sim.objects import CATEGORIES
from objdis.sim.renderer import Renderer
from objdis.sim.scene import Scene, load_scene
from objdis.sim.topdown import composite
from objdis.sim.world import MotionConfig, World
from objdis.task.odometry import BeliefPose, ExactOdometry, Odometry
from objdis.task.reward import RewardConfig, RewardTracker, StepFacts
from objdis.task.spec import AgentPose, Task

SUCCESS_DISTANCE_M = 0.20  # per axis, source to destination (the original)
MAX_STEPS = 200
DEFAULT_SENSORS = ("rgb", "depth", "segmentation")
ALL_SENSORS = ("rgb", "depth", "segmentation", "rgb_gripper_free")


@dataclass(frozen=True)
class EnvConfig:
    width: int = 224
    height: int = 224
    sensors: tuple[str, ...] = DEFAULT_SENSORS
    split: str = "train"  # kitchens sampled when reset() gets no task
    kitchen_size: str = "full"  # "tiny" for fast tests
    categories: tuple[str, ...] = CATEGORIES  # categories sampled when reset() gets no task
    horizon: float = 30.0  # camera pitch of sampled start poses (deg down)
    max_steps: int = MAX_STEPS
    settle_seconds: float = 1.0  # physics after placing objects, before the disturbance snapshot
    dataset_dir: str | None = None  # task dataset (objdis gen-dataset dataset=tasks): sample training tasks
    # from its placement pools like the original; None = the kitchens' own placements, random start poses
    queries_dir: str | None = None  # query images (objdis gen-dataset dataset=queries): adds query_source /
    # query_destination observations, one crop per role drawn per episode
    query_size: int = 224
    expert_labels: bool = False  # info["expert_action"]: the privileged expert's action for the state
    # (imitation / DAgger labels; the expert re-plans when the agent does something else)
    motion: MotionConfig = field(default_factory=MotionConfig)
    reward: RewardConfig = field(default_factory=RewardConfig)

    def __post_init__(self):
        bad = [s for s in self.sensors if s not in ALL_SENSORS]
        if bad:
            raise ValueError(f"unknown sensor(s) {bad}; valid: {list(ALL_SENSORS)}")
        if self.split not in ("train", "val", "test"):
            raise ValueError(f"unknown split {self.split!r}; use train, val or test")
        for c in self.categories:
            if c not in CATEGORIES:
                raise ValueError(f"unknown category {c!r}; valid categories: {', '.join(CATEGORIES)}")


class ObjDisEnv(gym.Env):
    metadata = {"render_modes": ["rgb_array"], "render_fps": 5}

    def __init__(self, config: EnvConfig | None = None, render_mode: str | None = None,
                 odometry: Odometry | None = None, **overrides):
        self.cfg = replace(config or EnvConfig(), **overrides)
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"unknown render_mode {render_mode!r}; use 'rgb_array' or None")
        self.render_mode = render_mode
        self.odometry: Odometry = odometry or ExactOdometry()
        h, w = self.cfg.height, self.cfg.width
        self.intrinsics = rb.camera_intrinsics(w, h)
        self.zfar = 20.0
        obs = {}
        if "rgb" in self.cfg.sensors:
            obs["rgb"] = spaces.Box(0, 255, (h, w, 3), np.uint8)
        if "depth" in self.cfg.sensors:
            obs["depth"] = spaces.Box(0.0, self.zfar, (h, w, 1), np.float32)
        if "segmentation" in self.cfg.sensors:
            obs["segmentation"] = spaces.Box(-1, 4096, (h, w), np.int32)
        if "rgb_gripper_free" in self.cfg.sensors:
            obs["rgb_gripper_free"] = spaces.Box(0, 255, (h, w, 3), np.uint8)
        obs["source_mask"] = spaces.Box(0, 1, (h, w), np.uint8)
        obs["destination_mask"] = spaces.Box(0, 1, (h, w), np.uint8)
        obs["relative_agent_pose"] = spaces.Box(-360.0, 360.0, (6,), np.float32)  # m (< room size) and deg
        obs["hand_position"] = spaces.Box(-5.0, 5.0, (3,), np.float32)
        obs["arm_pointnav"] = spaces.Box(0.0, 50.0, (3,), np.float32)
        obs["pickup"] = spaces.Box(0, 1, (1,), np.int8)
        if self.cfg.queries_dir is not None:
            q = self.cfg.query_size
            obs["query_source"] = spaces.Box(0, 255, (q, q, 3), np.uint8)
            obs["query_destination"] = spaces.Box(0, 255, (q, q, 3), np.uint8)
        self.observation_space = spaces.Dict(obs)
        self._sampler = None
        self._queries = None
        self._expert = None
        self._expert_label: int | None = None
        self.action_space = spaces.Discrete(len(rb.ACTIONS))
        self.scene: Scene | None = None
        self.world: World | None = None
        self._renderer: Renderer | None = None
        self.task: Task | None = None
        self._last_frames: dict[str, np.ndarray] = {}

    # ------------------------------------------------------------------ setup
    def _load(self, scene_id: int) -> None:
        if self.scene is not None and self.scene.scene_id == scene_id:
            return
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        self.scene = load_scene(scene_id, self.cfg.kitchen_size)
        self.world = World(self.scene.fresh_model(), list(self.scene.object_names), self.cfg.motion)
        self.zfar = float(self.world.model.vis.map.zfar * self.world.model.stat.extent)

    @property
    def renderer(self) -> Renderer:
        if self._renderer is None:  # created lazily: after any fork, in the process that renders
            self._renderer = Renderer(self.world.model, self.cfg.width, self.cfg.height, self.scene.geom_instance)
        return self._renderer

    def sample_task(self) -> Task:
        """A random task. With a dataset: the original's sampling from the placement pools of the
        split's kitchens. Without: a kitchen of the split, two distinct categories, the kitchen's own
        placements and (at reset) a random collision-free start pose."""
        rng = self.np_random
        if self.cfg.dataset_dir is not None:
            if self._sampler is None:
                from objdis.task.dataset import TaskSampler

                self._sampler = TaskSampler(self.cfg.dataset_dir, self.cfg.split, self.cfg.categories)
                if self._sampler.kitchen_size != self.cfg.kitchen_size:
                    raise ValueError(f"the dataset at {self.cfg.dataset_dir} has {self._sampler.kitchen_size} kitchens "
                                     f"but the env loads {self.cfg.kitchen_size} ones: set env.kitchen_size")
            return self._sampler.sample(rng)
        ids = scenes.scenes_in("task", self.cfg.split)
        scene_id = int(ids[rng.integers(len(ids))])
        src, dst = rng.choice(len(self.cfg.categories), size=2, replace=False)
        return Task(scene_id, self.cfg.categories[src], self.cfg.categories[dst])

    def _sample_start(self) -> AgentPose:
        layout = self.scene.layout
        origin = layout.room_bounds[0]
        free = np.argwhere(layout.free_region(resolution=0.05, inflate=rb.BASE_RADIUS_M + 0.05))
        rng = self.np_random
        for _ in range(200):
            iy, ix = free[rng.integers(len(free))]
            pose = AgentPose(origin[0] + (ix + 0.5) * 0.05, origin[1] + (iy + 0.5) * 0.05,
                             float(rng.integers(8)) * 45.0, self.cfg.horizon)
            if self._start_is_free(pose):
                return pose
        raise RuntimeError(f"no collision-free start pose found in scene {self.scene.scene_id}")

    def _robot_start(self, pose: AgentPose) -> rb.RobotState:
        return rb.RobotState(pose.x, pose.y, math.radians(pose.yaw), rb.ARM_START_HEIGHT, rb.ARM_START_HAND, pose.horizon)

    def _start_is_free(self, pose: AgentPose) -> bool:
        hits, _ = self.world.check_state(self._robot_start(pose))
        return not hits

    # ------------------------------------------------------------------ gym API
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        options = options or {}
        task = options.get("task")
        if task is None:
            task = self.sample_task()
        elif not isinstance(task, Task):
            task = Task.from_dict(task)
        self._load(task.scene)
        w = self.world
        w.reset()
        # The original's order: arm to its start pose, place objects + physics, place the agent, snapshot.
        if task.source_placement is not None:
            w.place_object(task.source, task.source_placement.position, task.source_placement.quat)
        if task.destination_placement is not None:
            w.place_object(task.destination, task.destination_placement.position, task.destination_placement.quat)
        if task.agent is None:
            task = replace(task, agent=self._sample_start())
        start = self._robot_start(task.agent)
        hits, _ = w.check_state(start)
        if hits:
            raise ValueError(f"task {task.task_id or task}: the agent's start pose collides with {hits}")
        w.set_robot(start)
        w.settle(self.cfg.settle_seconds)
        w.take_snapshot()
        w.magnet_object = task.source  # only the source is picked up (the original)
        self.task = task
        self._steps = 0
        self._picked_up = False
        self._success = False
        self._belief = BeliefPose()
        self._src_i = w.object_index[task.source]
        self._dst_i = w.object_index[task.destination]
        if w.try_pickup(task.source):
            self._picked_up = True
        self._query_images = self._draw_queries()
        frames = self._render_frames()
        facts = self._facts(frames, action_failed=False, picked_now=False)
        self._reward = RewardTracker(self.cfg.reward, facts)
        obs = self._observation(frames)
        info = self._info(frames, result=None, terms=None)
        if self.cfg.expert_labels:
            if self._expert is None:
                from objdis.task.expert import Expert

                self._expert = Expert()
            from objdis.task.expert import ExpertView

            self._expert.reset(ExpertView(self.world, self.task, self.scene.layout))
            info["expert_action"] = self._expert_label = self._expert.act()
        return obs, info

    def step(self, action):
        if self.task is None:
            raise RuntimeError("call reset() before step()")
        action = int(action)
        if not self.action_space.contains(action):
            raise ValueError(f"action {action} outside Discrete({self.action_space.n})")
        w = self.world
        self._last_action = action
        before = w.state
        result = w.step_action(action)
        if result.success and (before.x, before.y, before.yaw) != (w.state.x, w.state.y, w.state.yaw):
            fwd = math.hypot(w.state.x - before.x, w.state.y - before.y)
            dyaw = math.atan2(math.sin(w.state.yaw - before.yaw), math.cos(w.state.yaw - before.yaw))
            self._belief.move(*self.odometry(fwd, dyaw, self.np_random))
        picked_now = False
        if not self._picked_up and (result.picked_up or w.held_name == self.task.source):
            self._picked_up = picked_now = True
        self._steps += 1
        frames = self._render_frames()
        src, dst = w.object_position(self.task.source), w.object_position(self.task.destination)
        self._success = self._picked_up and bool(np.all(np.abs(src - dst) < SUCCESS_DISTANCE_M))
        facts = self._facts(frames, action_failed=not result.success, picked_now=picked_now)
        terms = self._reward.step(facts)
        reward = float(sum(terms.values()))
        terminated = self._success
        truncated = (not terminated) and self._steps >= self.cfg.max_steps
        info = self._info(frames, result, terms)
        if self._expert is not None and self.cfg.expert_labels:
            if action != self._expert_label:
                self._expert.resync()
            info["expert_action"] = self._expert_label = self._expert.act()
        return self._observation(frames), reward, terminated, truncated, info

    # ------------------------------------------------------------------ observation
    def _render_frames(self) -> dict[str, np.ndarray]:
        s = self.cfg.sensors
        frames = self.renderer.render_ego(
            self.world.data, self.world.camera_id,
            rgb="rgb" in s, depth="depth" in s, segmentation=True, gripper_free="rgb_gripper_free" in s,
        )
        self._last_frames = frames
        seg = frames["segmentation"]  # the targets' masks, computed once per step for obs, reward and info
        self._masks = (seg == self._src_i + 1, seg == self._dst_i + 1)
        self._pixels = tuple(int(np.count_nonzero(mk)) for mk in self._masks)
        return frames

    def _target_position(self) -> np.ndarray:
        return self.world.object_position(self.task.destination if self._picked_up else self.task.source)

    def _observation(self, frames) -> dict[str, np.ndarray]:
        w, st = self.world, self.world.state
        seg = frames["segmentation"]
        obs = {}
        if "rgb" in frames:
            obs["rgb"] = frames["rgb"]
        if "depth" in frames:
            obs["depth"] = np.clip(frames["depth"], 0.0, self.zfar)[..., None]
        if "segmentation" in self.cfg.sensors:
            obs["segmentation"] = seg.copy()
        if "rgb_gripper_free" in frames:
            obs["rgb_gripper_free"] = frames["rgb_gripper_free"]
        obs["source_mask"] = self._masks[0].astype(np.uint8)
        obs["destination_mask"] = self._masks[1].astype(np.uint8)
        obs["relative_agent_pose"] = self._belief.as_observation()
        hand = rb.world_to_agent(st.x, st.y, st.yaw, w.hand_position())
        target = rb.world_to_agent(st.x, st.y, st.yaw, self._target_position())
        obs["hand_position"] = np.clip(hand, -5.0, 5.0).astype(np.float32)
        obs["arm_pointnav"] = np.clip(np.abs(target - hand), 0.0, 50.0).astype(np.float32)
        obs["pickup"] = np.array([int(self._picked_up)], dtype=np.int8)
        if self._query_images is not None:
            obs["query_source"], obs["query_destination"] = (im.copy() for im in self._query_images)
        return obs

    def _draw_queries(self) -> tuple[np.ndarray, np.ndarray] | None:
        if self.cfg.queries_dir is None:
            return None
        if self._queries is None:
            from objdis.task.queries import QueryBank

            self._queries = QueryBank(self.cfg.queries_dir)
        out = []
        for cat in (self.task.source, self.task.destination):
            im = self._queries.sample(cat, self.np_random)
            if im.shape[0] != self.cfg.query_size:
                import cv2

                im = cv2.resize(im, (self.cfg.query_size, self.cfg.query_size), interpolation=cv2.INTER_AREA)
            out.append(im)
        return out[0], out[1]

    def _facts(self, frames, action_failed: bool, picked_now: bool) -> StepFacts:
        w, st = self.world, self.world.state
        src, dst, hand = w.object_position(self.task.source), w.object_position(self.task.destination), w.hand_position()
        obs_d = self.cfg.reward.observe_distance
        near_src = math.hypot(src[0] - st.x, src[1] - st.y) <= obs_d
        near_dst = math.hypot(dst[0] - st.x, dst[1] - st.y) <= obs_d
        return StepFacts(
            action_failed=action_failed,
            picked_up_now=picked_now,
            success=self._success,
            hand_to_source=float(np.linalg.norm(hand - src)),
            source_to_destination=float(np.linalg.norm(src - dst)),
            agent_xy=(st.x, st.y),
            held=self._picked_up,
            source_seen_near=near_src and self._pixels[0] > 0,
            destination_seen_near=near_dst and self._pixels[1] > 0,
        )

    def _info(self, frames, result, terms) -> dict:
        w, st = self.world, self.world.state
        disp = w.displacements()
        others = [i for i in range(len(w.object_names)) if i not in (self._src_i, self._dst_i)]
        moved = [w.object_names[i] for i in others if disp[i] > 0.02]
        info = {
            "task_id": self.task.task_id,
            "scene": self.task.scene,
            "source": self.task.source,
            "destination": self.task.destination,
            "step": self._steps,
            "agent_pose": np.array([st.x, st.y, math.degrees(st.yaw), st.horizon]),
            "hand_position": w.hand_position(),
            "source_position": w.object_position(self.task.source),
            "destination_position": w.object_position(self.task.destination),
            "object_positions": dict(zip(w.object_names, w.object_positions(), strict=True)),  # name -> (3,) world
            "camera_pose": w.camera_pose(),
            "held": w.held_name == self.task.source,
            "picked_up": self._picked_up,
            "success": self._success,
            "source_pixels": self._pixels[0],
            "destination_pixels": self._pixels[1],
            "source_visible": self._pixels[0] > 0,
            "destination_visible": self._pixels[1] > 0,
            "action": "" if result is None else rb.ACTIONS[self._last_action],
            "action_success": True if result is None else result.success,
            "failure_reason": "" if result is None else result.reason,
            "collided_with": () if result is None else tuple(result.collided_with),
            "simulated": False if result is None else result.simulated,
            "moved_objects": tuple(moved),
            "disturbance": float(disp[others].max()) if others else 0.0,
            "visited_cells": len(self._reward.visited),  # the reward's 0.25 m grid cells
        }
        if terms is not None:
            info.update(terms)
        return info

    # ------------------------------------------------------------------ render / close
    def render(self):
        if self.render_mode != "rgb_array":
            return None
        if self.task is None:
            raise RuntimeError("call reset() before render()")
        frames = self._last_frames
        if "rgb" not in frames:
            frames = self.renderer.render_ego(self.world.data, self.world.camera_id, depth=False, segmentation=False)
        return composite(self.world, self.renderer, {"rgb": frames["rgb"]}, self.task.source, self.task.destination)

    def close(self):
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        super().close()
