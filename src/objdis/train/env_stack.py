"""The env a policy trains and is evaluated in, built the same way in every worker process:

    ObjDisEnv -> ExpertLabels (info["expert_action"], when asked) -> the perception stage (masks, estimates,
    noise, corruption: objdis.perception.settings.wrap) -> PolicyObservation (the policy's small inputs)

`EnvStack` is the picklable recipe (frozen settings only); `build(index)` runs in the worker, after the
spawn, so every worker makes its own renderer and, for predicted masks, one segmenter (one torch thread) that
all its envs share: their frames go through it together (objdis.perception.stage.step_together).
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field, replace

import gymnasium as gym
import numpy as np

from objdis.perception.corruption import MaskCorruption
from objdis.perception.settings import PerceptionSettings, segmenter_sensors, wrap
from objdis.policy.observation import PolicyObservation
from objdis.task.env import EnvConfig
from objdis.task.factory import create_env
from objdis.task.sensors.query import QUERY_SENSORS
from objdis.train.settings import NO_LABEL

INFO_KEYS = ("expert_action", "success", "picked_up", "moved_objects", "source_visible", "destination_visible")


@dataclass(frozen=True)
class SegmenterRef:
    checkpoint: str
    device: str = "cpu"
    threshold: float | None = None
    role_thresholds: tuple[tuple[str, float | None, float], ...] = ()  # (role, presence, pixel): the file's pairs
    # overridden (segmenter.source_thresholds / destination_thresholds)


_OPEN: dict[tuple, object] = {}  # this process's segmenters: (ref, file mtime, size) -> segmenter


def shared_segmenter(ref: SegmenterRef):
    """The process's segmenter of ``ref``, opened once (a rewritten file is opened again)."""
    st = os.stat(ref.checkpoint) if os.path.isfile(ref.checkpoint) else None
    key = (ref, st and st.st_mtime_ns, st and st.st_size)
    if key not in _OPEN:
        from objdis.perception.seg_model import open_segmenter

        _OPEN.clear()
        _OPEN[key] = open_segmenter(ref.checkpoint, ref.device, threshold=ref.threshold,
                                    role_thresholds=ref.role_thresholds)
    return _OPEN[key]


@dataclass(frozen=True)
class EnvStack:
    env: EnvConfig  # the task env (its sensors: the defaults; the stack adds the query sensors and what the
    queries_dir: str  # perception stage needs); the query images (paths.queries)
    perception: PerceptionSettings = field(default_factory=PerceptionSettings)
    image_size: int = 64
    expert_labels: bool = True
    segmenter: SegmenterRef | None = None  # needed for perception.masks=predicted
    mask_size: int | None = None  # px of the policy's mask (None: image_size; ModelSpec.mask_size)

    def __post_init__(self):
        extra = tuple(dict.fromkeys(s for s in QUERY_SENSORS + self.perception.sensors() if s not in self.env.sensors))
        env = replace(self.env, sensors=tuple(self.env.sensors) + extra, queries_dir=str(self.queries_dir))
        object.__setattr__(self, "env", env)
        if self.perception.masks == "predicted" and self.segmenter is None:
            raise ValueError("perception.masks=predicted needs a segmenter (segmenter.checkpoint)")

    def build(self, index: int = 0) -> gym.Env:
        os.environ.setdefault("MUJOCO_GL", "egl")
        seg = None
        if self.perception.masks == "predicted":
            import torch

            torch.set_num_threads(1)
            seg = shared_segmenter(self.segmenter)
        ec = replace(self.env, expert_labels=self.expert_labels)
        if seg is not None:  # a depth input and the cut behind the arm read the gripper-free depth too
            sensors = segmenter_sensors(seg, self.perception.arm_occlusion)
            ec = replace(ec, sensors=tuple(dict.fromkeys((*ec.sensors, *sensors))))
        env = create_env(ec)
        return PolicyObservation(wrap(env, self.perception, seg, seed=index), self.image_size, self.mask_size)


def with_false_masks(stack: EnvStack, p: float) -> EnvStack:
    """The stack a training's envs run (``train_policy.false_masks``): with probability ``p`` a frame's masks are
    another object's in view (the confusion injector: the policy's mask channel and the estimator read it), so
    the student meets false alarms its expert's labels do not follow. ``stack`` itself stays the run's record (its
    header): the trained policy is evaluated on clean masks. p = 0: ``stack``."""
    if p <= 0.0:
        return stack
    if stack.perception.corruption.kind != "none":
        raise ValueError(f"train_policy.false_masks={p} injects its own mask corruption; the run already corrupts "
                         f"its masks (perception.corruption.kind={stack.perception.corruption.kind}): set one of them")
    return replace(stack, perception=replace(stack.perception, corruption=MaskCorruption("confusion", p)))


def expert_labels(infos) -> np.ndarray:
    """(N,) int64: the expert's action in each env's info (NO_LABEL where it has none)."""
    return np.array([i.get("expert_action", NO_LABEL) for i in infos], np.int64)


def build_env(stack: EnvStack, index: int) -> gym.Env:
    """Module-level (picklable) builder for the vector env's workers."""
    return stack.build(index)


class RawStep(gym.ObservationWrapper):
    """The raw env's step with nothing to carry back but ``pickup`` (what `objdis bench train` compares the
    stack against: the same renders and physics, no labels, perception or policy input, no frames to move)."""

    def __init__(self, env: gym.Env):
        super().__init__(env)
        self.observation_space = gym.spaces.Dict({"pickup": env.observation_space["pickup"]})

    def observation(self, obs: dict) -> dict:
        return {"pickup": obs["pickup"]}


def build_raw_env(stack: EnvStack, index: int) -> gym.Env:
    """The stack's task env alone (its sensors and render size; no expert labels), picklable like build_env."""
    os.environ.setdefault("MUJOCO_GL", "egl")
    return RawStep(create_env(replace(stack.env, expert_labels=False)))
