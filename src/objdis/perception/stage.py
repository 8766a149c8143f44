"""The perception stage as a Gymnasium wrapper: m-VOLE's location estimates added to the observations.

`LocationEstimates(env)` keeps one `ObjectLocator` for the source and one for the destination and
adds three observations: `source_location`, `destination_location` and `object_location` (the
source's before pickup, the destination's after, like `arm_pointnav`). Masks are the env's GT
instance masks through the original's gate (`MaskGate`), or the trained segmenter's through
`mask_source=predicted_masks(segmenter)` (needs the sensors `rgb_gripper_free`, `query_source` and
`query_destination`). The estimator reads clean depth at the env's render
size (the policy's own image input may be smaller and noisier).

Needed from the env: obs `depth`, `source_mask`, `destination_mask`, `relative_agent_pose`,
`hand_position`, `pickup`; info `camera_pose`, `agent_pose`, `source_position`, `destination_position`.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import replace

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from objdis.perception.corruption import MaskCorruption
from objdis.perception.depth_noise import RedwoodDepthNoise
from objdis.perception.gate import MaskGate
from objdis.perception.geometry import backproject, belief_of
from objdis.perception.locator import LocatorConfig, ObjectLocator
from objdis.sim.robot import world_to_agent

REQUIRED_OBS = ("depth", "source_mask", "destination_mask", "relative_agent_pose", "hand_position", "pickup")
OUTPUT_RANGE_M = 50.0


def gt_masks(gate: MaskGate) -> Callable[[dict, dict], tuple[np.ndarray, np.ndarray]]:
    """The env's instance masks of source and destination through `gate` (the GT-mask input)."""

    def masks(obs: dict, info: dict) -> tuple[np.ndarray, np.ndarray]:
        agent = info["agent_pose"][:2]
        return tuple(gate.apply(obs[f"{role}_mask"].astype(bool), agent, info[f"{role}_position"][:2])
                     for role in ("source", "destination"))

    return masks


def target_map(segmenter, obs: dict, info: dict, role: str):
    """What the segmenter is asked for: the episode's query image of ``role`` (a conditional segmenter) or
    its category's name from the info (a category model, `condition == "category"`)."""
    if getattr(segmenter, "condition", "query") == "category":
        return segmenter.category_map([info[role]])
    return segmenter.query_map(obs[f"query_{role}"][None])


def predicted_masks(segmenter) -> Callable[[dict, dict], tuple[np.ndarray, np.ndarray]]:
    """The predicted-mask input: `segmenter` (an `objdis.perception.seg_model.Segmenter`) on the
    gripper-free frame (obs `rgb_gripper_free`) with the episode's query images (obs `query_source`,
    `query_destination`). The query trunk runs once per episode (at its step 0), the scene trunk once per
    step, the decoder once per role. For vectorised envs call `Segmenter.predict` on the batch instead."""
    maps: list = []

    def masks(obs: dict, info: dict) -> tuple[np.ndarray, np.ndarray]:
        if int(info["step"]) == 0 or not maps:
            maps[:] = [target_map(segmenter, obs, info, role) for role in ("source", "destination")]
        m = segmenter.predict(obs["rgb_gripper_free"][None], *maps)[0]
        return m[0], m[1]

    return masks


class LocationEstimates(gym.Wrapper):
    def __init__(self, env: gym.Env, config: LocatorConfig | None = None, gate: MaskGate | None = None,
                 mask_source: Callable[[dict, dict], tuple[np.ndarray, np.ndarray]] | None = None,
                 corruption: MaskCorruption | None = None, write_masks: bool = False, seed: int = 0,
                 depth_noise: RedwoodDepthNoise | None = None, seen_gate: MaskGate | None = None,
                 corrupted_gate: MaskGate | None = None):
        """`mask_source`: the masks (GT through `gate` by default); `seen_gate`: a gate on `mask_source`'s
        masks judged from their own depth (`MaskGate.keep_seen`: predicted masks); `corruption` is applied
        to them, whichever they are; `corrupted_gate`: the same judgement on the corrupted masks.
        `write_masks`: the masks the estimator used replace the observations'
        `source_mask` / `destination_mask`, so the policy sees what the estimator sees. `depth_noise`:
        the observation's `depth` (the policy's) becomes noisy; the estimator reads the clean depth
        (the original)."""
        super().__init__(env)
        need = REQUIRED_OBS + (("segmentation",) if corruption is not None and corruption.kind == "confusion" else ())
        missing = [k for k in need if k not in env.observation_space.spaces]
        if missing:
            raise ValueError(f"LocationEstimates needs the env's sensors {missing} (add them to env.sensors)")
        self.config = config or LocatorConfig()
        self.write_masks = write_masks
        self.masks = mask_source or gt_masks(gate or MaskGate())
        self.seen_gate, self.corrupted_gate = seen_gate, corrupted_gate
        self.corruption = corruption if corruption is not None and corruption.kind != "none" else None
        self.depth_noise = depth_noise
        self.rng = np.random.default_rng(seed)
        dest = self.config if self.config.restart_roles == "both" else replace(self.config, restart_m=None)
        self.locators = (ObjectLocator(self.config), ObjectLocator(dest))
        self.last_masks: tuple[np.ndarray, np.ndarray] | None = None
        n = self.config.size
        low = -OUTPUT_RANGE_M if self.config.signed else 0.0
        box = spaces.Box(low, OUTPUT_RANGE_M, (n,), np.float32)
        self.observation_space = spaces.Dict({**env.observation_space.spaces, "source_location": box,
                                              "destination_location": box, "object_location": box})

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        for loc in self.locators:
            loc.reset()
        return self.add_estimates(obs, info), info

    def step(self, action):
        obs, r, term, trunc, info = self.env.step(action)
        return self.add_estimates(obs, info), r, term, trunc, info

    @staticmethod
    def gate_seen(gate: MaskGate, mask: np.ndarray, depth: np.ndarray, K: np.ndarray, camera_pose: np.ndarray,
                  pose: tuple[float, float, float]) -> np.ndarray:
        """``mask`` through ``gate`` judged by itself: its points' horizontal distance from the agent (the
        camera's pose relative to the body is known; the distance does not depend on the body's pose)."""
        if not mask.any():
            return mask
        pts = world_to_agent(*pose, backproject(depth, mask, K, camera_pose))
        keep = gate.keep_seen(mask, np.hypot(pts[:, 0], pts[:, 2]))
        return mask if keep else np.zeros_like(mask)

    def add_estimates(self, obs: dict, info: dict) -> dict:
        """The observations of a step with the estimates added (updates the locators: call once a step)."""
        belief = belief_of(obs["relative_agent_pose"])
        x, y, yaw_deg = (float(v) for v in info["agent_pose"][:3])
        true_pose = (x, y, math.radians(yaw_deg))
        depth = obs["depth"][..., 0]
        K = self.env.unwrapped.intrinsics
        hand = obs["hand_position"].astype(np.float64)
        outs = []
        masks = self.masks(obs, info)
        def gated(gate: MaskGate, masks: tuple) -> tuple:
            return tuple(self.gate_seen(gate, m, depth, K, info["camera_pose"], true_pose) for m in masks)

        if self.seen_gate is not None:
            masks = gated(self.seen_gate, masks)
        if self.corruption is not None:
            ids = self.env.unwrapped.world.object_index
            masks = tuple(self.corruption.apply(m, obs.get("segmentation"), ids[info[role]] + 1, self.rng)
                          for m, role in zip(masks, ("source", "destination"), strict=True))
            if self.corrupted_gate is not None:
                masks = gated(self.corrupted_gate, masks)
        self.last_masks = masks  # what the estimator used this step (the demo draws it)
        info["source_mask_pixels"], info["destination_mask_pixels"] = (int(np.count_nonzero(m)) for m in masks)
        for loc, mask in zip(self.locators, masks, strict=True):
            pts = backproject(depth, mask, K, info["camera_pose"])
            # the camera's pose relative to the body is known exactly; only the body's pose is believed
            loc.observe(world_to_agent(*true_pose, pts), belief)
            outs.append(np.clip(loc.output(hand, belief), -OUTPUT_RANGE_M, OUTPUT_RANGE_M))
        out = dict(obs)
        if self.write_masks:
            out["source_mask"], out["destination_mask"] = (m.astype(np.uint8) for m in masks)
        if self.depth_noise is not None:
            out["depth"] = self.depth_noise.apply(obs["depth"][..., 0], self.rng)[..., None].astype(obs["depth"].dtype)
        out["source_location"], out["destination_location"] = outs
        out["object_location"] = outs[1] if int(obs["pickup"][0]) else outs[0]
        return out
