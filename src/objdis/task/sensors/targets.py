"""The simulator's instance masks of the task's two objects (the "GT mask" of the paper's ablations)."""

from __future__ import annotations

import numpy as np
from gymnasium import spaces

from objdis.task.sensors.base import Sensor, StepView, register


class _TargetMask(Sensor):
    renders = frozenset({"segmentation"})

    def space(self) -> spaces.Box:
        return spaces.Box(0, 1, (self.cfg.height, self.cfg.width), np.uint8)


@register
class SourceMask(_TargetMask):
    """uint8 (H, W): raw instance mask of the source object (1 where it is seen)."""

    name = "source_mask"

    def read(self, view: StepView) -> np.ndarray:
        return view.source_mask.astype(np.uint8)


@register
class DestinationMask(_TargetMask):
    """uint8 (H, W): raw instance mask of the destination object."""

    name = "destination_mask"

    def read(self, view: StepView) -> np.ndarray:
        return view.destination_mask.astype(np.uint8)
