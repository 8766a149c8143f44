"""The original's gate on ground-truth masks: a GT mask counts only when the object is near and big.

The original zeroes the simulator's instance mask when the agent-object horizontal distance is over
1.5 m or the mask has fewer than 20 pixels at 224 x 224 (our measure: that zeroes 120 of 404 frames
where the source is visible). Every GT-mask input applies it unless switched off; the pixel
threshold scales with the image area so a 64 x 64 frame gates like its 224 x 224 render.

``predicted=True`` (beyond the paper: the original's predicted masks are not gated) applies the same two
thresholds to predicted masks, judged by what the agent sees: the mask's pixel count and the median horizontal
distance of its back-projected depth points, in place of the object's true distance (`keep_seen`). A policy
trained on gated GT masks then meets predicted masks that look like them, and the estimator does not
aggregate far-away false alarms. ``corrupted=True`` (beyond the paper) applies that judgement after a mask
corruption too (objdis.perception.corruption): a confused frame's replacement mask, another object anywhere in
view, then counts only when it is itself near and big, as the true object's mask had to be. Every mask after the
corruption is judged, the frames left unreplaced too: on GT masks the two judgements differ only near the 1.5 m
border (they agree on >= 90% of frames, tests/test_locator.py).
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
    predicted: bool = False  # also gate predicted masks, from their own depth (keep_seen; beyond the paper)
    corrupted: bool = False  # also gate the corrupted masks so, after the corruption (keep_seen; beyond the paper)

    def min_pixels_at(self, height: int, width: int) -> float:
        return self.min_pixels * (height * width) / (REFERENCE_SIDE * REFERENCE_SIDE)

    def keep(self, mask: np.ndarray, agent_xy, object_xy) -> bool:
        """Does this GT mask pass (or is the gate off)?"""
        if not self.enabled:
            return True
        if math.dist(agent_xy, object_xy) > self.max_distance:
            return False
        return int(np.count_nonzero(mask)) >= self.min_pixels_at(*mask.shape)

    def keep_seen(self, mask: np.ndarray, horizontal_m: np.ndarray) -> bool:
        """Does this predicted mask pass, judged by itself: its pixel count and the median horizontal distance
        from the agent of its masked points (``horizontal_m``, one per masked pixel)?"""
        if not self.enabled:
            return True
        n = int(np.count_nonzero(mask))
        return n > 0 and n >= self.min_pixels_at(*mask.shape) and float(np.median(horizontal_m)) <= self.max_distance

    def apply(self, mask: np.ndarray, agent_xy, object_xy) -> np.ndarray:
        """The mask, or all zeros where the gate refuses it."""
        return mask if self.keep(mask, agent_xy, object_xy) else np.zeros_like(mask)
