"""The original's gate on ground-truth masks: a GT mask counts only when the object is near and big.

The original zeroes the simulator's instance mask when the agent-object horizontal distance is over
1.5 m or the mask has fewer than 20 pixels at 224 x 224 (our measure: that zeroes 120 of 404 frames
where the source is visible). Every GT-mask input applies it unless switched off; the pixel
threshold scales with the image area so a 64 x 64 frame gates like its 224 x 224 render.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

REFERENCE_SIDE = 224  # px: the size the original's 20 px threshold was set at


@dataclass(frozen=True)
class MaskGate:
    enabled: bool = True
    max_distance: float = 1.5  # m, horizontal agent-object distance
    min_pixels: int = 20  # at 224 x 224

    def min_pixels_at(self, height: int, width: int) -> float:
        return self.min_pixels * (height * width) / (REFERENCE_SIDE * REFERENCE_SIDE)

    def keep(self, mask: np.ndarray, agent_xy, object_xy) -> bool:
        """Does this GT mask pass (or is the gate off)?"""
        if not self.enabled:
            return True
        if math.dist(agent_xy, object_xy) > self.max_distance:
            return False
        return int(np.count_nonzero(mask)) >= self.min_pixels_at(*mask.shape)

    def apply(self, mask: np.ndarray, agent_xy, object_xy) -> np.ndarray:
        """The mask, or all zeros where the gate refuses it."""
        return mask if self.keep(mask, agent_xy, object_xy) else np.zeros_like(mask)
