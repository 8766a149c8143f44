"""The sensor contract and registry: one class per observation, keyed by the name the config uses.

A sensor declares its name, the render outputs it reads (`renders`: any of "rgb", "depth",
"segmentation", "rgb_gripper_free", "depth_gripper_free"; the env renders each pass once per step, and only the passes
some sensor or the reward needs), its space, what it draws at the start of an episode (`reset`) and
how it reads a step (`read`). Adding an observation = one class with `@register` in a module of
this package + its name in the env config's `sensors` list.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, ClassVar

import numpy as np
from gymnasium import spaces

from objdis.sim.world import World
from objdis.task.odometry import BeliefPose
from objdis.task.spec import Task

if TYPE_CHECKING:
    from objdis.task.env import EnvConfig

# what Renderer.render_ego gives
RENDER_OUTPUTS = ("rgb", "depth", "segmentation", "rgb_gripper_free", "depth_gripper_free")


@dataclass(frozen=True)
class StepView:
    """What one step leaves for the sensors (read-only by contract): the world after the action, the
    task, this step's renders, the targets' instance masks (computed once for sensors, reward and
    info), whether the source was picked up, the agent's belief of its pose, and the far plane."""

    world: World
    task: Task
    frames: Mapping[str, np.ndarray]
    source_mask: np.ndarray  # (H, W) bool
    destination_mask: np.ndarray  # (H, W) bool
    picked_up: bool
    belief: BeliefPose
    zfar: float  # m: depth of pixels that see nothing
    start: tuple[float, float, float]  # the base's true (x, y, yaw) at reset: the belief's origin


class Sensor:
    """One observation. Subclasses set `name` (the config's name) and implement `space` and `read`."""

    name: ClassVar[str]
    renders: ClassVar[frozenset[str]] = frozenset()

    def __init__(self, cfg: EnvConfig):
        self.cfg = cfg

    def space(self) -> spaces.Box:
        raise NotImplementedError

    def reset(self, task: Task, rng: np.random.Generator) -> None:
        """Start of an episode, after the task is fixed (per-episode draws use `rng`, in sensor order)."""

    def read(self, view: StepView) -> np.ndarray:
        """The observation of this step: a fresh array inside `space()`."""
        raise NotImplementedError


SENSORS: dict[str, type[Sensor]] = {}


def register(cls: type[Sensor]) -> type[Sensor]:
    """Class decorator: make a sensor buildable by its name."""
    name = getattr(cls, "name", None)
    if not isinstance(name, str) or not name:
        raise TypeError(f"{cls.__name__} has no sensor name")
    if name in SENSORS and SENSORS[name] is not cls:
        raise ValueError(f"two sensors named {name!r}: {SENSORS[name].__name__} and {cls.__name__}")
    bad = set(cls.renders) - set(RENDER_OUTPUTS)
    if bad:
        raise ValueError(f"sensor {name!r} reads unknown render outputs {sorted(bad)}; valid: {list(RENDER_OUTPUTS)}")
    SENSORS[name] = cls
    return cls


def check_sensor_names(names) -> None:
    """ValueError for unknown or repeated names (the registry's names are the valid ones)."""
    names = list(names)
    bad = [n for n in names if n not in SENSORS]
    if bad:
        raise ValueError(f"unknown sensor(s) {bad}; valid: {sorted(SENSORS)}")
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise ValueError(f"sensor(s) listed twice: {dup}")


def build_sensors(cfg: EnvConfig) -> list[Sensor]:
    """The sensors `cfg.sensors` names, in that order."""
    check_sensor_names(cfg.sensors)
    return [SENSORS[n](cfg) for n in cfg.sensors]
