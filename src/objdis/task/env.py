"""`ObjDis-v0`: the Object Displacement task as a Gymnasium env.

Actions (Discrete(11), the original's order): see `objdis.sim.robot.ACTIONS`. Anything but an
integer in [0, 11) (a float, a string, None, NaN) is refused with a TypeError / ValueError.

Observations (Dict of the sensors `EnvConfig.sensors` lists, `objdis.task.sensors`; H x W = env
width/height; images are fresh arrays every step):

| key                 | space                          | meaning                                                    |
|---------------------|--------------------------------|------------------------------------------------------------|
| rgb                 | uint8 (H, W, 3)                | head camera, arm visible                                   |
| depth               | float32 (H, W, 1), metres      | planar depth along the optical axis, 0..zfar               |
| segmentation        | int32 (H, W)                   | 0 structure/background, i+1 object i, -1 the robot's arm   |
| rgb_gripper_free    | uint8 (H, W, 3)                | the same view rendered without the arm (for the segmenter) |
| depth_gripper_free  | float32 (H, W, 1), metres      | its depth (for a segmenter with a depth input)             |
| source_mask         | uint8 (H, W)                   | raw instance mask of the source object                     |
| destination_mask    | uint8 (H, W)                   | raw instance mask of the destination object                |
| relative_agent_pose | float32 (6,)                   | belief pose in the start frame: x, y, z, Euler xyz (deg)   |
| hand_position       | float32 (3,)                   | gripper centre in the agent frame (x right, y up, z fwd)   |
| arm_pointnav        | float32 (3,)                   | ArmPointNav GPS: abs(target - hand) per axis, agent frame; |
|                     |                                | target = source before pickup, destination after, its     |
|                     |                                | true start-frame position seen from the belief pose       |
| arm_pointnav_signed | float32 (3,)                   | the same with its sign: target - hand (not a default)      |
| pickup              | int8 (1,)                      | 1 once the source is held                                  |
| query_source        | uint8 (Q, Q, 3), Q=query_size  | query crop of the source's category (needs queries_dir)    |
| query_destination   | uint8 (Q, Q, 3)                | query crop of the destination's category                   |

Default sensors: all but the gripper-free views and the query images. `info` carries the privileged state
(world poses, visibility, action outcome, disturbance, reward terms) used for metrics. Expert labels
(`info["expert_action"]`) come from the `ExpertLabels` wrapper (`objdis.task.wrappers`), which
`gymnasium.make("ObjDis-v0", expert_labels=True)` and `objdis.task.factory.create_env` apply.
Camera intrinsics: `env.unwrapped.intrinsics`; the camera's pose: `info["camera_pose"]` (4x4
camera-to-world, OpenGL convention: looking along -z, y up).
"""

from __future__ import annotations

import math
import numbers
import time
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from types import MappingProxyType

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from objdis import stage_clock
from objdis.errors import FieldError
from objdis.sim import robot as rb
from objdis.sim import scenes
from objdis.sim.kitchen import SIZES as KITCHEN_SIZES
from objdis.sim.objects import CATEGORIES
from objdis.sim.renderer import Renderer
from objdis.sim.scene import LoadedKitchen, LoadedKitchens, Scene
from objdis.sim.topdown import composite
from objdis.sim.world import MotionConfig, World
from objdis.task.episode import Episode, info_dict, sample_start, step_facts
from objdis.task.motion_noise import UNITS as NOISE_UNITS
from objdis.task.motion_noise import make_odometry
from objdis.task.odometry import BeliefPose, Odometry
from objdis.task.reward import RewardConfig, RewardTracker
from objdis.task.sensors import StepView, build_sensors, check_sensor_names
from objdis.task.sensors.query import QUERY_SENSORS
from objdis.task.spec import Task, check_in_kitchen
from objdis.task.views import ExpertView

SUCCESS_DISTANCE_M = 0.20  # per axis, source to destination (the original)
MAX_STEPS = 200
DEFAULT_SENSORS = ("rgb", "depth", "segmentation", "source_mask", "destination_mask",
                   "relative_agent_pose", "hand_position", "arm_pointnav", "pickup")


@dataclass(frozen=True)
class EnvConfig:
    width: int = 224  # px of the head camera (the original's 224x224)
    height: int = 224
    sensors: tuple[str, ...] = DEFAULT_SENSORS  # the observations built (objdis.task.sensors), in this order; add
    # rgb_gripper_free for predicted-mask models, query_source + query_destination with queries_dir
    split: str = "train"  # kitchens sampled when reset() gets no task
    kitchen_size: str = "full"  # "tiny" for fast tests
    categories: tuple[str, ...] = CATEGORIES  # categories sampled when reset() gets no task
    horizon: float = 30.0  # camera pitch of sampled start poses (deg down)
    max_steps: int = MAX_STEPS  # the original's episode length (200)
    settle_seconds: float = 1.0  # physics after placing objects, before the disturbance snapshot
    dataset_dir: str | None = None  # task dataset (objdis gen-dataset dataset=tasks): sample training tasks
    # from its placement pools like the original; None = the kitchens' own placements, random start poses
    queries_dir: str | None = None  # query images (objdis gen-dataset dataset=queries) for the
    # query_source / query_destination sensors, one crop per role drawn per episode
    query_size: int = 224  # px of the query images (the original's 224)
    expert_labels: bool = False  # info["expert_action"]: the privileged expert's action for the state
    # (imitation / DAgger labels; the expert re-plans when the agent does something else). Applied by
    # the ExpertLabels wrapper: objdis.task.factory.create_env / gymnasium.make wrap when it is set
    kitchens_kept: int = 20  # kitchens kept loaded (a world + renderer, ~12 MB each; 20 = the train split): a
    # reset in one costs ~0.02 s, in a kitchen dropped and loaded again ~0.05 s, in a new one ~0.1 s
    motion_noise: float = 0.0  # LoCoBot motion-noise multiplier on the odometry (objdis.task.motion_noise; the
    # paper's Fig. 5 x axis): the robot moves exactly, the belief pose drifts; 0 = exact odometry
    motion_noise_units: str = "habitat"  # habitat (sample in m / rad, ~a 20 cm step of noise at 1) | mvole_code
    # (the released m-VOLE code's 0.01 m / 1 deg scale, ~100x smaller)
    motion: MotionConfig = field(default_factory=MotionConfig)  # how motions are carried out (objdis.sim.motion)
    reward: RewardConfig = field(default_factory=RewardConfig)  # the config's root reward node (task.make.env_config)

    def __post_init__(self):
        check_sensor_names(self.sensors)
        # FieldError is a ValueError that names the field: the config builder reports "env.<field>: ..."
        if self.split not in ("train", "val", "test"):
            raise FieldError("split", f"unknown split {self.split!r}; use train, val or test")
        if self.kitchen_size not in KITCHEN_SIZES:
            raise FieldError("kitchen_size", f"unknown kitchen size {self.kitchen_size!r}; use "
                             f"{' or '.join(KITCHEN_SIZES)}")
        if self.motion_noise_units not in NOISE_UNITS:
            raise FieldError("motion_noise_units", f"unknown units {self.motion_noise_units!r}; use "
                             f"{' or '.join(NOISE_UNITS)}")
        for c in self.categories:
            if c not in CATEGORIES:
                raise FieldError("categories", f"unknown category {c!r}; valid categories: {', '.join(CATEGORIES)}")
        for key in ("width", "height", "query_size", "max_steps", "kitchens_kept"):
            v = getattr(self, key)
            if not isinstance(v, numbers.Integral) or isinstance(v, bool) or v < 1:
                raise FieldError(key, f"must be a positive integer, got {v!r}")
        queries = [s for s in self.sensors if s in QUERY_SENSORS]
        if self.queries_dir is not None and not queries:
            raise FieldError("queries_dir",
                             f"is set but no query sensor is listed: add {list(QUERY_SENSORS)} to sensors")
        if queries and self.queries_dir is None:
            raise FieldError("queries_dir", f"sensor(s) {queries} need queries_dir: the query images "
                             "(objdis gen-dataset dataset=queries)")


def check_action(action, space: spaces.Discrete) -> int:
    """`action` as an int, or TypeError (not an integer: 3.7, "3", None, NaN) / ValueError (out of range)."""
    what = f"the action space Discrete({space.n}) (objdis.sim.robot.ACTIONS)"
    is_int = isinstance(action, numbers.Integral) and not isinstance(action, bool | np.bool_)
    if isinstance(action, np.ndarray) and action.shape == () and np.issubdtype(action.dtype, np.integer):
        is_int, action = True, action.item()
    if not is_int:
        raise TypeError(f"an action must be an integer of {what}, got {action!r} ({type(action).__name__})")
    if not 0 <= int(action) < space.n:
        raise ValueError(f"action {int(action)} is outside {what}: use 0..{space.n - 1}")
    return int(action)


class ObjDisEnv(gym.Env):
    """ObjDis-v0 (see the module's docstring). `copy.deepcopy(env)` and pickling are clean after a reset:
    the current kitchen's world travels with the copy, renderers never do (GL state cannot be copied);
    the copy makes its own on its next render."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 5}

    def __init__(self, config: EnvConfig | None = None, render_mode: str | None = None,
                 odometry: Odometry | None = None, **overrides):
        self.cfg = replace(config or EnvConfig(), **overrides)
        if self.cfg.expert_labels:
            raise ValueError("expert_labels is applied by a wrapper: build the env with objdis.task.factory.create_env"
                             "(config) or gymnasium.make('ObjDis-v0', expert_labels=True), or wrap it: "
                             "objdis.task.wrappers.ExpertLabels(ObjDisEnv(...))")
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"unknown render_mode {render_mode!r}; use 'rgb_array' or None")
        self.render_mode = render_mode
        # `odometry` (any objdis.task.odometry.Odometry) overrides the config's motion_noise
        self.odometry: Odometry = odometry or make_odometry(self.cfg.motion_noise, self.cfg.motion_noise_units)
        self.intrinsics = rb.camera_intrinsics(self.cfg.width, self.cfg.height)
        self.sensors = build_sensors(self.cfg)
        self.observation_space = spaces.Dict({s.name: s.space() for s in self.sensors})
        self.action_space = spaces.Discrete(len(rb.ACTIONS))
        # the render passes the sensors read; segmentation always (the targets' masks feed reward and info)
        needs = set().union(*(s.renders for s in self.sensors)) | {"segmentation"}
        self._passes = dict(rgb="rgb" in needs, depth="depth" in needs, segmentation=True,
                            gripper_free="rgb_gripper_free" in needs,
                            gripper_free_depth="depth_gripper_free" in needs)
        self.kitchens = LoadedKitchens(self.cfg.kitchen_size, self.cfg.motion, self.cfg.width, self.cfg.height,
                                       keep=self.cfg.kitchens_kept)
        self._kitchen: LoadedKitchen | None = None
        self._episode: Episode | None = None
        self._sampler = None

    # ------------------------------------------------------------------ the loaded kitchen
    @property
    def scene(self) -> Scene | None:
        return None if self._kitchen is None else self._kitchen.scene

    @property
    def world(self) -> World | None:
        return None if self._kitchen is None else self._kitchen.world

    @property
    def renderer(self) -> Renderer:
        """The current kitchen's renderer (created on first use, in the process that renders)."""
        if self._kitchen is None:
            raise RuntimeError("call reset() first: no kitchen is loaded")
        return self._kitchen.renderer

    @property
    def zfar(self) -> float:
        """Depth (m) of pixels that see nothing: the model's far plane."""
        m = self.world.model
        return float(m.vis.map.zfar * m.stat.extent)

    @property
    def task(self) -> Task | None:
        """The episode's task (None before the first successful reset)."""
        return None if self._episode is None else self._episode.task

    @property
    def last_frames(self) -> MappingProxyType:
        """This step's renders (read-only mapping name -> image): rgb / depth / segmentation /
        rgb_gripper_free, as many as the sensors need (segmentation always)."""
        return MappingProxyType(self._require_episode().frames)

    def expert_view(self) -> ExpertView:
        """The episode's state for the privileged expert (objdis.task.wrappers.ExpertLabels)."""
        ep = self._require_episode()
        return ExpertView(self.world, ep.task, self.scene.layout)

    def query_rows(self) -> dict[str, int]:
        """The episode's query crops as rows of the query bank ({"source": i, "destination": j}, the
        roles whose query sensor is listed): the rows of a query-feature table (objdis.policy)."""
        self._require_episode()
        return {s.role: s.row for s in self.sensors if s.name in QUERY_SENSORS}

    def _require_episode(self) -> Episode:
        if self._episode is None:
            raise RuntimeError("call reset() first: no episode is running (the last reset failed or none was made)")
        return self._episode

    # ------------------------------------------------------------------ tasks
    def sample_task(self) -> Task:
        """A random task. With a dataset: the original's sampling from the placement pools of the
        split's kitchens. Without: a kitchen of the split, two distinct categories, the kitchen's own
        placements and (at reset) a random collision-free start pose."""
        rng = self.np_random
        if self.cfg.dataset_dir is not None:
            return self._task_sampler().sample(rng)
        ids = scenes.scenes_in("task", self.cfg.split)
        scene_id = int(ids[rng.integers(len(ids))])
        src, dst = rng.choice(len(self.cfg.categories), size=2, replace=False)
        return Task(scene_id, self.cfg.categories[src], self.cfg.categories[dst])

    def _task_sampler(self):
        """The dataset's task sampler of this split, opened on first use."""
        if self._sampler is None:
            from objdis.task.dataset import TaskSampler

            self._sampler = TaskSampler(self.cfg.dataset_dir, self.cfg.split, self.cfg.categories)
            if self._sampler.kitchen_size != self.cfg.kitchen_size:
                raise ValueError(f"the dataset at {self.cfg.dataset_dir} has {self._sampler.kitchen_size} kitchens "
                                 f"but the env loads {self.cfg.kitchen_size} ones: set env.kitchen_size")
        return self._sampler

    @staticmethod
    def robot_start(pose) -> rb.RobotState:
        """The robot's configuration at a start pose: arm in its start pose, camera at the pose's horizon."""
        return rb.RobotState(pose.x, pose.y, math.radians(pose.yaw), rb.ARM_START_HEIGHT, rb.ARM_START_HAND,
                             pose.horizon)

    def load_split_kitchens(self) -> int:
        """Load the split's kitchens now (scene, world, renderer; with a dataset also its task data), as many as
        ``kitchens_kept`` holds: what a long run's resets find already loaded. The kitchens loaded."""
        sampler = self._task_sampler() if self.cfg.dataset_dir is not None else None
        split = sampler.kitchens if sampler is not None else scenes.scenes_in("task", self.cfg.split)
        ids = [int(i) for i in split][:self.cfg.kitchens_kept]
        for scene_id in ids:
            if sampler is not None:
                sampler.kitchen(scene_id)
            _ = self.kitchens.get(scene_id).renderer
        return len(ids)

    # ------------------------------------------------------------------ gym API
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        with stage_clock.timed("reset"):
            return self._reset(seed, options)

    def _reset(self, seed: int | None, options: dict | None):
        super().reset(seed=seed)
        self._episode = None  # until this reset succeeds, step() asks for a reset
        options = {} if options is None else options
        if not isinstance(options, Mapping):
            raise TypeError(f"reset options must be a dict (e.g. {{'task': ...}}), got {type(options).__name__}")
        unknown = set(options) - {"task"}
        if unknown:
            raise ValueError(f"unknown reset option(s) {sorted(unknown, key=str)}; valid: ['task']")
        task = options.get("task")
        task = self.sample_task() if task is None else Task.from_dict(task)
        self._kitchen = self.kitchens.get(task.scene)
        check_in_kitchen(task, self.scene.layout)
        w = self.world
        w.reset()
        # The original's order: arm to its start pose, place objects + physics, place the agent, snapshot.
        for name, p in ((task.source, task.source_placement), (task.destination, task.destination_placement)):
            if p is not None:
                w.place_object(name, p.position, p.quat)
        if task.agent is None:
            task = replace(task, agent=sample_start(self.scene, w, self.np_random, self.cfg.horizon, self.robot_start))
        start = self.robot_start(task.agent)
        hits, _ = w.check_state(start)
        if hits:
            raise ValueError(f"task {task.task_id or task}: the agent's start pose collides with {hits}")
        w.set_robot(start)
        w.settle(self.cfg.settle_seconds)
        w.take_snapshot(exempt=(task.source, task.destination))
        w.magnet_object = task.source  # only the source is picked up (the original)
        ep = Episode(task, w.object_index[task.source], w.object_index[task.destination], BeliefPose(),
                     start=(w.state.x, w.state.y, w.state.yaw))
        ep.picked_up = w.try_pickup(task.source)
        for s in self.sensors:
            s.reset(task, self.np_random)
        self._render(ep)
        reward = RewardTracker(self.cfg.reward,
                               step_facts(w, ep, self.cfg.reward, action_failed=False, picked_now=False))
        ep.reward = reward
        self._episode = ep
        return self._observation(ep), info_dict(w, ep, result=None, terms=None)

    def step(self, action):
        t0 = time.perf_counter()
        ep = self._require_episode()
        action = check_action(action, self.action_space)
        w = self.world
        ep.last_action = action
        before = w.state
        result = w.step_action(action)
        if result.success and (before.x, before.y, before.yaw) != (w.state.x, w.state.y, w.state.yaw):
            fwd = math.hypot(w.state.x - before.x, w.state.y - before.y)
            dyaw = math.atan2(math.sin(w.state.yaw - before.yaw), math.cos(w.state.yaw - before.yaw))
            ep.belief.move(*self.odometry(fwd, dyaw, self.np_random))
        picked_now = False
        if not ep.picked_up and (result.picked_up or w.held_name == ep.task.source):
            ep.picked_up = picked_now = True
        ep.steps += 1
        t1 = time.perf_counter()
        self._render(ep)
        t2 = time.perf_counter()
        src, dst = w.object_position(ep.task.source), w.object_position(ep.task.destination)
        ep.success = ep.picked_up and bool(np.all(np.abs(src - dst) < SUCCESS_DISTANCE_M))
        terms = ep.reward.step(step_facts(w, ep, self.cfg.reward, action_failed=not result.success,
                                          picked_now=picked_now))
        reward = float(sum(terms.values()))
        terminated = ep.success
        truncated = (not terminated) and ep.steps >= self.cfg.max_steps
        info = info_dict(w, ep, result, terms)
        obs = self._observation(ep)
        stage_clock.add("physics", t1 - t0)
        stage_clock.add("render", t2 - t1)
        stage_clock.add("sensors", time.perf_counter() - t2)
        return obs, reward, terminated, truncated, info

    # ------------------------------------------------------------------ observation
    def _render(self, ep: Episode) -> None:
        """Each pass the sensors need, once; the targets' masks computed once for obs, reward and info."""
        w = self.world
        ep.frames = self.renderer.render_ego(w.data, w.camera_id, **self._passes)
        seg = ep.frames["segmentation"]
        ep.masks = (seg == ep.source_index + 1, seg == ep.destination_index + 1)
        ep.pixels = (int(np.count_nonzero(ep.masks[0])), int(np.count_nonzero(ep.masks[1])))

    def _observation(self, ep: Episode) -> dict[str, np.ndarray]:
        view = StepView(self.world, ep.task, MappingProxyType(ep.frames), ep.masks[0], ep.masks[1], ep.picked_up,
                        ep.belief, self.zfar, ep.start)
        return {s.name: s.read(view) for s in self.sensors}

    # ------------------------------------------------------------------ render / close
    def render(self):
        if self.render_mode != "rgb_array":
            return None
        ep = self._require_episode()
        frames = ep.frames
        if "rgb" not in frames:
            frames = self.renderer.render_ego(self.world.data, self.world.camera_id, depth=False, segmentation=False)
        return composite(self.world, self.renderer, {"rgb": frames["rgb"]}, ep.task.source, ep.task.destination)

    def close(self):
        self.kitchens.close()
        self._kitchen = None
        self._episode = None
        super().close()
