"""The policy's observation: what every model reads, cut from the perception stage's output in the env's
process, small enough to ship through shared memory at training speed.

`PolicyObservation(env, image_size, ...)` wraps an env inside the perception stage
(`objdis.perception.settings.wrap`) and replaces its observations by one model-independent set (each model
reads the keys it needs, `objdis.policy.models`). The current target is the source before pickup and the
destination after (the original's switch on the pickup flag), for the mask, the query and the vectors.

| key        | space                      | what                                                                    |
|------------|----------------------------|-------------------------------------------------------------------------|
| rgb        | uint8 (3, S, S)            | the head camera, area-downsampled from the render size to S = image_size |
| depth      | float32 (1, S, S), metres  | planar depth, area-downsampled (noisy when perception.depth_noise is on) |
| mask       | uint8 (1, M, M)            | the current target's mask (what the estimator used: gated GT, predicted, |
|            |                            | corrupted), max-pooled: a pixel is 1 if any pixel of its area is; M =    |
|            |                            | mask_size (default S; model.mask_scale x S)                             |
| query      | int64 (1,)                 | the current target's query crop, as its row in the query bank           |
| location   | float32 (3,) or (4,)       | m-VOLE's estimate of the current target (`object_location`)             |
| pose       | float32 (6,)               | the believed pose in the start frame (Loc-MDM's input)                  |
| gps        | float32 (3,)               | the GT |target - hand| per axis (ArmPointNav's input); target - hand    |
|            |                            | when the env has arm_pointnav_signed (perception.locator.signed)        |
| pickup     | float32 (1,)               | 1 once the source is held                                               |

Max-pooling keeps a small object: a 3-pixel egg at 224 is still a pixel at 64 (area averaging would
drop it below any threshold), while RGB and depth are averaged, as a lower-resolution camera would see.
"""

from __future__ import annotations

import cv2
import gymnasium as gym
import numpy as np
from gymnasium import spaces

from objdis import stage_clock

POSE_RANGE = 360.0
VECTOR_RANGE = 50.0
NEEDS = ("rgb", "depth", "source_mask", "destination_mask", "relative_agent_pose", "arm_pointnav", "pickup",
         "object_location")


def area_resize(image: np.ndarray, size: int) -> np.ndarray:
    """(H, W[, C]) -> (size, size[, C]) by area averaging (no-op at the same size)."""
    if image.shape[0] == size and image.shape[1] == size:
        return image
    return cv2.resize(image, (size, size), interpolation=cv2.INTER_AREA)


def max_pool_mask(mask: np.ndarray, size: int) -> np.ndarray:
    """(H, W) bool/uint8 -> (size, size) uint8: 1 where any pixel of the output pixel's area is set."""
    if mask.shape[0] == size and mask.shape[1] == size:
        return (mask > 0).astype(np.uint8)
    return (cv2.resize(mask.astype(np.float32), (size, size), interpolation=cv2.INTER_AREA) > 0).astype(np.uint8)


def check_mask_size(mask_size: int, width: int) -> None:
    """ValueError unless the policy's mask (max-pooled from the render) is at most the render's size."""
    if mask_size > width:
        raise ValueError(f"the policy's mask at {mask_size} px (model.image_size x model.mask_scale) is larger than "
                         f"the render ({width} px): lower model.mask_scale or raise env.width / env.height")


class PolicyObservation(gym.ObservationWrapper):
    """The policy's observation (see the module's docstring) from an env inside the perception stage."""

    def __init__(self, env: gym.Env, image_size: int, mask_size: int | None = None):
        super().__init__(env)
        missing = [k for k in NEEDS if k not in env.observation_space.spaces]
        if missing:
            raise ValueError(f"PolicyObservation needs {missing}: wrap the env in the perception stage "
                             "(objdis.perception.settings.wrap) with the default sensors")
        if not {"query_source", "query_destination"} <= set(env.unwrapped.cfg.sensors):
            raise ValueError("PolicyObservation needs the query sensors (env.queries_dir and query_source, "
                             "query_destination in env.sensors): the policy's query feature is a row of the bank")
        self.size = int(image_size)
        self.mask_size = self.size if mask_size is None else int(mask_size)
        check_mask_size(self.mask_size, env.unwrapped.cfg.width)
        self.last_raw: dict | None = None
        s, m = self.size, self.mask_size
        loc = env.observation_space["object_location"]
        signed = "arm_pointnav_signed" in env.observation_space.spaces
        self.gps_key = "arm_pointnav_signed" if signed else "arm_pointnav"
        gps_low = -VECTOR_RANGE if self.gps_key == "arm_pointnav_signed" else 0.0
        self.observation_space = spaces.Dict({
            "rgb": spaces.Box(0, 255, (3, s, s), np.uint8),
            "depth": spaces.Box(0.0, np.inf, (1, s, s), np.float32),
            "mask": spaces.Box(0, 1, (1, m, m), np.uint8),
            "query": spaces.Box(0, np.iinfo(np.int64).max, (1,), np.int64),
            "location": spaces.Box(loc.low, loc.high, loc.shape, np.float32),
            "pose": spaces.Box(-POSE_RANGE, POSE_RANGE, (6,), np.float32),
            "gps": spaces.Box(gps_low, VECTOR_RANGE, (3,), np.float32),
            "pickup": spaces.Box(0.0, 1.0, (1,), np.float32),
        })

    def step_phases(self, action):
        """`step` as a generator: the perception stage's segmenter request passes through (several envs' requests
        are answered in one pass: objdis.perception.stage.step_together)."""
        obs, r, term, trunc, info = yield from self.env.step_phases(action)
        return self.observation(obs), r, term, trunc, info

    def observation(self, obs: dict) -> dict:
        with stage_clock.timed("policy_input"):
            return self._observation(obs)

    def _observation(self, obs: dict) -> dict:
        self.last_raw = obs  # the perception stage's full observation (pictures of an episode draw from it)
        held = bool(obs["pickup"][0])
        role = "destination" if held else "source"
        s = self.size
        rows = self.env.unwrapped.query_rows()
        return {
            "rgb": np.ascontiguousarray(area_resize(obs["rgb"], s).transpose(2, 0, 1)),
            "depth": area_resize(obs["depth"][..., 0], s)[None].astype(np.float32),
            "mask": max_pool_mask(obs[f"{role}_mask"], self.mask_size)[None],
            "query": np.array([rows[role]], np.int64),
            "location": obs["object_location"].astype(np.float32),
            "pose": obs["relative_agent_pose"].astype(np.float32),
            "gps": obs[self.gps_key].astype(np.float32),
            "pickup": np.array([float(held)], np.float32),
        }
