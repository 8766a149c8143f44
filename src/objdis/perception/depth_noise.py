"""Redwood depth noise (Choi et al. 2015, as habitat-sim models a structured-light sensor).

Per frame: each pixel reads the depth of a jittered position (Gaussian, 0.25 px standard deviation
per axis, rounded to the nearest pixel); depth at or beyond 10 m reads 0 (no return); then the
disparity 35.130 / d gets Gaussian noise (standard deviation 0.027778 x multiplier) and is quantised
to 1/8 disparity steps: d' = 35.130 * 8 / round((35.130 / d + noise) * 8).

Redwood's undistortion table (80 x 80 x 5 multipliers over 640 x 480 images and 5 depth bins) is
published calibration data that is not available offline here; its stand-in is no distortion
(multiplier 1 everywhere). The noise reaches only the policy's depth input: the estimator reads
clean depth (the original).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

BASELINE_FOCAL = 35.130  # disparity = BASELINE_FOCAL / depth (Redwood's sensor)
QUANT = 8.0  # disparity steps of 1/8
MAX_DEPTH_M = 10.0
JITTER_PX = 0.25
DISPARITY_STD = 0.027778


@dataclass(frozen=True)
class RedwoodDepthNoise:
    multiplier: float = 1.0  # scales the disparity noise (0: quantisation and jitter only)

    def __post_init__(self):
        if self.multiplier < 0:
            raise ValueError(f"multiplier must be >= 0, got {self.multiplier}")

    def apply(self, depth: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """A noisy copy of a planar depth image (H, W) or (H, W, 1), metres, float32."""
        d = np.asarray(depth, dtype=np.float64)
        shape = d.shape
        d = d.reshape(shape[0], shape[1])
        h, w = d.shape
        vv, uu = np.mgrid[0:h, 0:w]
        jv = np.clip(np.rint(vv + rng.normal(0.0, JITTER_PX, (h, w))), 0, h - 1).astype(int)
        ju = np.clip(np.rint(uu + rng.normal(0.0, JITTER_PX, (h, w))), 0, w - 1).astype(int)
        d = d[jv, ju]
        valid = (d > 0) & (d < MAX_DEPTH_M)
        out = np.zeros_like(d)
        disp = BASELINE_FOCAL / d[valid] + rng.normal(0.0, DISPARITY_STD * self.multiplier, int(valid.sum()))
        q = np.rint(disp * QUANT)
        ok = q > 0
        vals = np.zeros_like(q)
        vals[ok] = BASELINE_FOCAL * QUANT / q[ok]
        out[valid] = vals
        return out.reshape(shape).astype(np.float32)
