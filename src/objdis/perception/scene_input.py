"""The segmenter's scene input: the gripper-free RGB frame and, for a segmenter with a depth input (beyond the
paper; ``train_seg.depth_input``), that frame's depth as a fourth channel.

Frames travel as uint8 (B, H, W, 3) RGB or (B, H, W, 4) RGB-D, the depth in 2 cm steps (0 to 5.1 m; what is
farther reads 5.1 m): a training crop and flip move the depth with the colours, and the segmenter reads the same
steps in training (the seg frames' depth) and on the robot (the env's `depth_gripper_free`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    import torch

DEPTH_STEP_M = 0.02  # m per step of the depth channel (255 steps: 5.1 m)
DEPTH_MEAN_M, DEPTH_STD_M = 1.5, 0.8  # the depth channel's normalisation: the cpu seg frames' depth (within the
# channel's range) has mean 1.53 m and std 0.81 m (600 train frames; median 1.32, 5-95% 0.53-3.14 m)


def depth_channel(depth_m: np.ndarray) -> np.ndarray:
    """(..., H, W) depth in metres -> uint8 steps of DEPTH_STEP_M (rounded; 5.1 m and beyond -> 255)."""
    return np.clip(np.rint(np.asarray(depth_m, np.float32) / DEPTH_STEP_M), 0, 255).astype(np.uint8)


def rgbd(rgb: np.ndarray, depth_m: np.ndarray) -> np.ndarray:
    """(..., H, W, 4) uint8: the RGB frames with their depth (metres, (..., H, W) or (..., H, W, 1)) as channel 4."""
    d = np.asarray(depth_m)
    if d.ndim == rgb.ndim:
        d = d[..., 0]
    return np.concatenate([rgb, depth_channel(d)[..., None]], axis=-1)


def scene_tensor(frames: torch.Tensor) -> torch.Tensor:
    """(B, H, W, 3 or 4) uint8 -> (B, 3 or 4, H, W) float: RGB /255 then ImageNet mean/std (the original), the
    depth channel (d - DEPTH_MEAN_M) / DEPTH_STD_M."""
    import torch

    from objdis.perception.resnet import normalise

    x = normalise(frames[..., :3])
    if frames.shape[-1] == 3:
        return x
    d = frames[..., 3:].permute(0, 3, 1, 2).float() * DEPTH_STEP_M
    return torch.cat([x, (d - DEPTH_MEAN_M) / DEPTH_STD_M], dim=1)
