"""The head camera's images (the arm visible, the robot's body hidden)."""

from __future__ import annotations

import numpy as np
from gymnasium import spaces

from objdis.task.sensors.base import Sensor, StepView, register

DEPTH_MAX_M = 20.0  # the kitchens' far plane (zfar x extent): pixels that see nothing read this


def _image_box(cfg, channels: int) -> spaces.Box:
    return spaces.Box(0, 255, (cfg.height, cfg.width, channels), np.uint8)


@register
class Rgb(Sensor):
    """uint8 (H, W, 3): the head camera, arm visible."""

    name = "rgb"
    renders = frozenset({"rgb"})

    def space(self) -> spaces.Box:
        return _image_box(self.cfg, 3)

    def read(self, view: StepView) -> np.ndarray:
        return view.frames["rgb"]  # the renderer's copy, fresh every step


@register
class Depth(Sensor):
    """float32 (H, W, 1): planar depth along the optical axis (m), 0..zfar."""

    name = "depth"
    renders = frozenset({"depth"})

    def space(self) -> spaces.Box:
        return spaces.Box(0.0, DEPTH_MAX_M, (self.cfg.height, self.cfg.width, 1), np.float32)

    def read(self, view: StepView) -> np.ndarray:
        return np.clip(view.frames[self.name], 0.0, min(view.zfar, DEPTH_MAX_M))[..., None]  # its render's


@register
class Segmentation(Sensor):
    """int32 (H, W): 0 structure / background, i+1 object i, -1 the robot's arm."""

    name = "segmentation"
    renders = frozenset({"segmentation"})

    def space(self) -> spaces.Box:
        return spaces.Box(-1, 4096, (self.cfg.height, self.cfg.width), np.int32)

    def read(self, view: StepView) -> np.ndarray:
        return view.frames["segmentation"].copy()  # the env keeps its own for the masks


@register
class RgbGripperFree(Sensor):
    """uint8 (H, W, 3): the same view rendered without the arm (the segmenter's input)."""

    name = "rgb_gripper_free"
    renders = frozenset({"rgb_gripper_free"})

    def space(self) -> spaces.Box:
        return _image_box(self.cfg, 3)

    def read(self, view: StepView) -> np.ndarray:
        return view.frames["rgb_gripper_free"]


@register
class DepthGripperFree(Depth):
    """float32 (H, W, 1): planar depth (m) of the same view without the arm (a segmenter's depth input,
    beside rgb_gripper_free: segmenter.depth_input)."""

    name = "depth_gripper_free"
    renders = frozenset({"depth_gripper_free"})
