"""The paper's mask-corruption ablations: what the policy and the estimator see when masks fail.

| kind      | per frame, with parameter p                                                          |
|-----------|---------------------------------------------------------------------------------------|
| missing   | the whole mask is kept with probability p (recall), zeroed otherwise                  |
| partial   | each mask pixel is kept with probability p                                            |
| confusion | with probability p the target's mask is replaced by the mask of a random other        |
|           | instance in the frame (an empty mask when no other instance is in view)               |
| none      | the mask as it is                                                                     |

The corrupted mask feeds the policy's mask channel and the estimator alike (the original's
ablations); corruption is evaluation-only (models are trained on clean masks).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

KINDS = ("none", "missing", "partial", "confusion")


@dataclass(frozen=True)
class MaskCorruption:
    kind: str = "none"  # none | missing | partial | confusion (mask_corruption=<kind>: conf/mask_corruption/)
    p: float = 1.0  # missing / partial: the probability of keeping; confusion: of replacing

    def __post_init__(self):
        if self.kind not in KINDS:
            raise ValueError(f"kind must be one of {KINDS}, got {self.kind!r}")
        if not 0.0 <= self.p <= 1.0:
            raise ValueError(f"p must be in [0, 1], got {self.p}")

    def apply(self, mask: np.ndarray, segmentation: np.ndarray, target_id: int, rng: np.random.Generator) -> np.ndarray:
        """The corrupted copy of a bool mask. `segmentation` holds instance values (objects > 0);
        `target_id` is the target's value in it."""
        mask = np.asarray(mask, dtype=bool)
        if self.kind == "none":
            return mask.copy()
        if self.kind == "missing":
            return mask.copy() if rng.random() < self.p else np.zeros_like(mask)
        if self.kind == "partial":
            return mask & (rng.random(mask.shape) < self.p)
        # confusion
        if rng.random() >= self.p:
            return mask.copy()
        others = np.unique(segmentation[(segmentation > 0) & (segmentation != target_id)])
        if len(others) == 0:
            return np.zeros_like(mask)
        return segmentation == others[rng.integers(len(others))]
