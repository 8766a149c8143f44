"""Gymnasium wrappers around `ObjDis-v0`: expert action labels, and the policy's view for outside libraries.

| wrapper      | what it adds / changes                                                                 |
|--------------|----------------------------------------------------------------------------------------|
| ExpertLabels | info["expert_action"]: the privileged expert's action for the state (imitation, DAgger) |
| PolicyView   | observations as the paper's policy sees them, in the shapes RL libraries expect       |

`PolicyView` for Stable-Baselines3 (its `check_env` passes without warnings; `MultiInputPolicy` sends
"image" through its CNN and the vectors through its MLP)::

    from stable_baselines3 import PPO
    from objdis.task.factory import create_env
    from objdis.task.wrappers import PolicyView

    env = PolicyView(create_env(kitchen_size="tiny", width=64, height=64))
    PPO("MultiInputPolicy", env, n_steps=128).learn(10_000)

Its observation: "image" = [depth, R, G, B, mask] as one (H, W, 5) image (channel axis last), the
mask being the source's before pickup and the destination's after (the paper's 5-channel input);
"arm_pointnav" (3,) and "pickup" (1,) as float32. dtype "uint8" (default, what SB3's CNN expects:
depth scaled to 0..255 over 0..depth_max_m, masks 0 / 255) or "float32" (depth in m, RGB and mask
0..1, for networks of your own; SB3 then warns that the image is not uint8).
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from objdis import stage_clock
from objdis.task.expert import Expert, ExpertConfig
from objdis.task.sensors.agent import GPS_MAX_M

POLICY_VIEW_SENSORS = ("rgb", "depth", "source_mask", "destination_mask", "arm_pointnav", "pickup")


class ExpertLabels(gym.Wrapper):
    """Adds info["expert_action"] at reset and every step. The expert owns its plan; it sees the episode
    only through the env's read-only `expert_view()`, and re-plans when the action taken was not its
    label (DAgger-style)."""

    def __init__(self, env: gym.Env, config: ExpertConfig | None = None):
        super().__init__(env)
        self.expert = Expert(config)

    def reset(self, *, seed=None, options=None):
        obs, info = self.env.reset(seed=seed, options=options)
        with stage_clock.timed("expert"):
            view = self.env.unwrapped.expert_view()
            self.expert.reset(view)
            info["expert_action"] = self.expert.label_after(None, view)
        return obs, info

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        with stage_clock.timed("expert"):
            info["expert_action"] = self.expert.label_after(action, self.env.unwrapped.expert_view())
        return obs, reward, terminated, truncated, info


class PolicyView(gym.ObservationWrapper):
    """The policy's own view as image channels + vectors (see the module's docstring)."""

    def __init__(self, env: gym.Env, dtype: str = "uint8", depth_max_m: float = 5.0):
        super().__init__(env)
        missing = [s for s in POLICY_VIEW_SENSORS if s not in env.observation_space.spaces]
        if missing:
            raise ValueError(f"PolicyView needs the sensors {list(POLICY_VIEW_SENSORS)}; the env lacks {missing}")
        if dtype not in ("uint8", "float32"):
            raise ValueError(f"dtype must be 'uint8' or 'float32', got {dtype!r}")
        if not depth_max_m > 0:
            raise ValueError(f"depth_max_m must be > 0, got {depth_max_m}")
        self.dtype, self.depth_max_m = dtype, float(depth_max_m)
        h, w = env.observation_space["rgb"].shape[:2]
        if dtype == "uint8":
            image = spaces.Box(0, 255, (h, w, 5), np.uint8)
        else:
            high = np.ones((h, w, 5), np.float32)
            high[..., 0] = env.observation_space["depth"].high.max()
            image = spaces.Box(np.zeros_like(high), high, dtype=np.float32)
        self.observation_space = spaces.Dict({
            "image": image,
            "arm_pointnav": spaces.Box(0.0, GPS_MAX_M, (3,), np.float32),
            "pickup": spaces.Box(0.0, 1.0, (1,), np.float32),
        })

    def observation(self, obs: dict) -> dict:
        held = bool(obs["pickup"][0])
        mask = obs["destination_mask"] if held else obs["source_mask"]
        depth = obs["depth"][..., 0]
        if self.dtype == "uint8":
            d = np.round(np.clip(depth / self.depth_max_m, 0.0, 1.0) * 255.0).astype(np.uint8)
            image = np.concatenate([d[..., None], obs["rgb"], (mask * 255).astype(np.uint8)[..., None]], axis=-1)
        else:
            image = np.concatenate([depth[..., None], obs["rgb"].astype(np.float32) / 255.0,
                                    mask.astype(np.float32)[..., None]], axis=-1)
        return {"image": image, "arm_pointnav": obs["arm_pointnav"].astype(np.float32),
                "pickup": obs["pickup"].astype(np.float32)}
