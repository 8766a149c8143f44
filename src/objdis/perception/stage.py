"""The perception stage as a Gymnasium wrapper: m-VOLE's location estimates added to the observations.

`LocationEstimates(env)` keeps one `ObjectLocator` for the source and one for the destination and
adds three observations: `source_location`, `destination_location` and `object_location` (the
source's before pickup, the destination's after, like `arm_pointnav`). Masks are the env's GT
instance masks through the original's gate (`MaskGate`); the predicted-mask stage of the perception
issue plugs its masks in through `mask_source`. The estimator reads clean depth at the env's render
size (the policy's own image input may be smaller and noisier).

Needed from the env: obs `depth`, `source_mask`, `destination_mask`, `relative_agent_pose`,
`hand_position`, `pickup`; info `camera_pose`, `agent_pose`, `source_position`, `destination_position`.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from objdis.perception.gate import MaskGate
from objdis.perception.geometry import backproject, belief_of, world_to_agent
from objdis.perception.locator import LocatorConfig, ObjectLocator

REQUIRED_OBS = ("depth", "source_mask", "destination_mask", "relative_agent_pose", "hand_position", "pickup")
OUTPUT_RANGE_M = 50.0


def gt_masks(gate: MaskGate) -> Callable[[dict, dict], tuple[np.ndarray, np.ndarray]]:
    """The env's instance masks of source and destination through `gate` (the GT-mask input)."""

    def masks(obs: dict, info: dict) -> tuple[np.ndarray, np.ndarray]:
        agent = info["agent_pose"][:2]
        src = gate.apply(obs["source_mask"].astype(bool), agent, info["source_position"][:2])
        dst = gate.apply(obs["destination_mask"].astype(bool), agent, info["destination_position"][:2])
        return src, dst

    return masks


class LocationEstimates(gym.Wrapper):
    def __init__(self, env: gym.Env, config: LocatorConfig | None = None, gate: MaskGate | None = None,
                 mask_source: Callable[[dict, dict], tuple[np.ndarray, np.ndarray]] | None = None):
        super().__init__(env)
        missing = [k for k in REQUIRED_OBS if k not in env.observation_space.spaces]
        if missing:
            raise ValueError(f"LocationEstimates needs the env's sensors {missing} (add them to env.sensors)")
        self.config = config or LocatorConfig()
        self.masks = mask_source or gt_masks(gate or MaskGate())
        self.locators = (ObjectLocator(self.config), ObjectLocator(self.config))
        n = self.config.size
        low = -OUTPUT_RANGE_M if self.config.signed else 0.0
        box = spaces.Box(low, OUTPUT_RANGE_M, (n,), np.float32)
        self.observation_space = spaces.Dict({**env.observation_space.spaces, "source_location": box,
                                              "destination_location": box, "object_location": box})

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        for loc in self.locators:
            loc.reset()
        return self._add(obs, info), info

    def step(self, action):
        obs, r, term, trunc, info = self.env.step(action)
        return self._add(obs, info), r, term, trunc, info

    def _add(self, obs: dict, info: dict) -> dict:
        belief = belief_of(obs["relative_agent_pose"])
        x, y, yaw_deg = (float(v) for v in info["agent_pose"][:3])
        true_pose = (x, y, math.radians(yaw_deg))
        depth = obs["depth"][..., 0]
        K = self.env.unwrapped.intrinsics
        hand = obs["hand_position"].astype(np.float64)
        outs = []
        for loc, mask in zip(self.locators, self.masks(obs, info), strict=True):
            pts = backproject(depth, mask, K, info["camera_pose"])
            # the camera's pose relative to the body is known exactly; only the body's pose is believed
            loc.observe(world_to_agent(true_pose, pts), belief)
            outs.append(np.clip(loc.output(hand, belief), -OUTPUT_RANGE_M, OUTPUT_RANGE_M))
        out = dict(obs)
        out["source_location"], out["destination_location"] = outs
        out["object_location"] = outs[1] if int(obs["pickup"][0]) else outs[0]
        return out
