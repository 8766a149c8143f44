"""The perception stage as a Gymnasium wrapper: m-VOLE's location estimates added to the observations.

`LocationEstimates(env)` keeps one `ObjectLocator` for the source and one for the destination and
adds three observations: `source_location`, `destination_location` and `object_location` (the
source's before pickup, the destination's after, like `arm_pointnav`). Masks are the env's GT
instance masks through the original's gate (`MaskGate`), or the trained segmenter's through
`mask_source=predicted_masks(segmenter)` (needs the sensors `rgb_gripper_free`, `query_source` and
`query_destination`, and `depth_gripper_free` to cut them where the arm hides the object: `behind_arm`).
The estimator reads clean depth at the env's render
size (the policy's own image input may be smaller and noisier).

Needed from the env: obs `depth`, `source_mask`, `destination_mask`, `relative_agent_pose`,
`hand_position`, `pickup`; info `camera_pose`, `agent_pose`, `source_position`, `destination_position`.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Generator, Sequence
from dataclasses import replace
from typing import NamedTuple

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from objdis import stage_clock
from objdis.perception.corruption import MaskCorruption
from objdis.perception.depth_noise import RedwoodDepthNoise
from objdis.perception.gate import MaskGate
from objdis.perception.geometry import backproject, belief_of, in_clear_view
from objdis.perception.locator import LocatorConfig, ObjectLocator
from objdis.perception.scene_input import rgbd
from objdis.sim.robot import world_to_agent

ROLES = ("source", "destination")  # the order of a request's maps and of the masks it gets
REQUIRED_OBS = ("depth", "source_mask", "destination_mask", "relative_agent_pose", "hand_position", "pickup")
OUTPUT_RANGE_M = 50.0


def gt_masks(gate: MaskGate) -> Callable[[dict, dict], tuple[np.ndarray, np.ndarray]]:
    """The env's instance masks of source and destination through `gate` (the GT-mask input)."""

    def masks(obs: dict, info: dict) -> tuple[np.ndarray, np.ndarray]:
        agent = info["agent_pose"][:2]
        return tuple(gate.apply(obs[f"{role}_mask"].astype(bool), agent, info[f"{role}_position"][:2])
                     for role in ROLES)

    return masks


def target_map(segmenter, obs: dict, info: dict, role: str):
    """What the segmenter is asked for: the episode's query image of ``role`` (a conditional segmenter) or
    its category's name from the info (a category model, `condition == "category"`)."""
    if getattr(segmenter, "condition", "query") == "category":
        return segmenter.category_map([info[role]])
    return segmenter.query_map(obs[f"query_{role}"][None])


SCENE_DEPTH = "depth_gripper_free"  # the env sensor a segmenter with a depth input reads beside rgb_gripper_free
ARM_DEPTH_MARGIN_M = 0.01  # a pixel whose depth with the arm is this much nearer than without it shows the arm


def behind_arm(obs: dict) -> np.ndarray:
    """(H, W) bool: the pixels where the arm lies in front of the scene (obs `depth` nearer than
    `depth_gripper_free`). The segmenter reads the frame without the arm, so its mask covers an object the arm
    hides; the camera's depth there is the arm's, and those pixels back-projected land on the arm."""
    if SCENE_DEPTH not in obs:
        raise ValueError(f"cutting predicted masks behind the arm needs the env sensor {SCENE_DEPTH} "
                         "(perception.arm_occlusion adds it)")
    return obs["depth"][..., 0] < obs[SCENE_DEPTH][..., 0] - ARM_DEPTH_MARGIN_M


def scene_sensors(segmenter) -> tuple[str, ...]:
    """The env sensors of a segmenter's scene: the gripper-free frame, and its depth for one with a depth input."""
    return ("rgb_gripper_free",) + ((SCENE_DEPTH,) if getattr(segmenter, "depth_input", False) else ())


def scene_frame(segmenter, obs: dict) -> np.ndarray:
    """What ``segmenter`` reads of a step: obs `rgb_gripper_free` (H, W, 3), with a depth input as RGB-D (H, W, 4)
    with obs `depth_gripper_free` (objdis.perception.scene_input.rgbd)."""
    frame = obs["rgb_gripper_free"]
    if not getattr(segmenter, "depth_input", False):
        return frame
    if SCENE_DEPTH not in obs:
        raise ValueError(f"the segmenter reads depth: the env needs the sensor {SCENE_DEPTH} (scene_sensors)")
    return rgbd(frame, obs[SCENE_DEPTH])


class MaskRequest(NamedTuple):
    """What one env's step asks the segmenter for: its gripper-free frame and the episode's two target maps."""

    segmenter: object
    frame: np.ndarray  # (H, W, 3) uint8, (H, W, 4) RGB-D for a segmenter with a depth input (scene_input.rgbd)
    maps: tuple  # (source map, destination map), each with a batch dimension of 1
    exclusive: bool = False  # the two queries compete for the pixels (perception.exclusive_masks)


def resolve(requests: Sequence[MaskRequest]) -> list[tuple[np.ndarray, np.ndarray]]:
    """(source mask, destination mask) for each request: one forward pass per segmenter over all the frames
    that ask it (the frames of a worker's envs: `step_together`)."""
    t0 = time.perf_counter()
    out: list = [None] * len(requests)
    groups: dict[tuple[int, bool], list[int]] = {}  # (segmenter, exclusive) -> the requests it answers
    for k, r in enumerate(requests):
        groups.setdefault((id(r.segmenter), r.exclusive), []).append(k)
    for ks in groups.values():
        seg, exclusive = requests[ks[0]].segmenter, requests[ks[0]].exclusive
        maps = [_concatenated([requests[k].maps[role] for k in ks]) for role in (0, 1)]
        frames = np.stack([requests[k].frame for k in ks])
        m = seg.predict(frames, *maps, roles=ROLES, **({"exclusive": True} if exclusive else {}))
        for j, k in enumerate(ks):
            out[k] = (m[j, 0], m[j, 1])
    stage_clock.add("segmenter", time.perf_counter() - t0)
    return out


def _concatenated(maps: list):
    """Maps of one role stacked along their batch dimension (torch tensors, or arrays of a stand-in)."""
    if isinstance(maps[0], np.ndarray):
        return np.concatenate(maps)
    import torch

    return torch.cat(maps)


class PredictedMasks:
    """The predicted-mask input: `segmenter` (an `objdis.perception.seg_model.Segmenter`) on the gripper-free
    frame (obs `rgb_gripper_free`) with the episode's query images (obs `query_source`, `query_destination`).
    The query trunk runs once per episode (at its step 0), the scene trunk once per step, the decoder once per
    role. `request` gives what a step asks for (the stage yields it: `step_together` answers the requests of
    several envs in one pass); calling it answers one at once. A segmenter with a depth input also reads the
    frame's depth (obs `depth_gripper_free`: `scene_sensors`). ``arm_occlusion`` (the default): the masks lose
    the pixels where the arm hides the object (`behind_arm`), as the camera sees it and as the GT masks do;
    False: the gripper-free frame's masks whole, so where the arm is in front the estimator back-projects the
    arm's depth (what every predicted-mask row before 2026-12-25 read). ``exclusive``: the source's and the
    destination's queries compete for the pixels (`Segmenter.predict`'s exclusive; perception.exclusive_masks)."""

    def __init__(self, segmenter, arm_occlusion: bool = True, exclusive: bool = False):
        self.segmenter = segmenter
        self.arm_occlusion = arm_occlusion
        self.exclusive = exclusive
        self.maps: tuple = ()

    def request(self, obs: dict, info: dict) -> MaskRequest:
        if int(info["step"]) == 0 or not self.maps:
            self.maps = tuple(target_map(self.segmenter, obs, info, role) for role in ("source", "destination"))
        return MaskRequest(self.segmenter, scene_frame(self.segmenter, obs), self.maps, self.exclusive)

    def seen(self, masks: tuple[np.ndarray, np.ndarray], obs: dict) -> tuple[np.ndarray, np.ndarray]:
        """The answered masks as the camera sees them: without the pixels behind the arm (``arm_occlusion``)."""
        if not self.arm_occlusion or not any(m.any() for m in masks):
            return masks
        arm = behind_arm(obs)
        return tuple(m & ~arm for m in masks)

    def __call__(self, obs: dict, info: dict) -> tuple[np.ndarray, np.ndarray]:
        return self.seen(resolve([self.request(obs, info)])[0], obs)


def predicted_masks(segmenter, arm_occlusion: bool = True, exclusive: bool = False) -> PredictedMasks:
    """The segmenter's masks as the stage's ``mask_source`` (:class:`PredictedMasks`)."""
    return PredictedMasks(segmenter, arm_occlusion, exclusive)


def run_alone(phases: Generator):
    """What a phased step (`LocationEstimates.step_phases`) returns, its requests answered one at a time."""
    try:
        request = next(phases)
        while True:
            request = phases.send(resolve([request])[0])
    except StopIteration as done:
        return done.value


def step_together(envs: Sequence[gym.Env], actions: Sequence, on_env: Callable[[int], None] | None = None) -> list:
    """``env.step(action)`` of every env, their segmenter requests answered together (one forward pass a round
    for the frames of all the envs, not one per env): the envs' step results in order. Envs without
    ``step_phases`` step on their own. ``on_env(j)``: called before env j's code runs (error reports)."""
    results: list = [None] * len(envs)
    pending: dict[int, MaskRequest] = {}
    phases: dict[int, Generator] = {}

    def advance(j: int, answer) -> None:
        if on_env is not None:
            on_env(j)
        try:
            pending[j] = next(phases[j]) if answer is None else phases[j].send(answer)
        except StopIteration as done:
            results[j] = done.value

    for j, (env, action) in enumerate(zip(envs, actions, strict=True)):
        if hasattr(env, "step_phases"):
            phases[j] = env.step_phases(action)
            advance(j, None)
        else:
            if on_env is not None:
                on_env(j)
            results[j] = env.step(action)
    while pending:
        asked = sorted(pending)
        answers = resolve([pending.pop(j) for j in asked])
        for j, answer in zip(asked, answers, strict=True):
            advance(j, answer)
    return results


def estimate_error(est: np.ndarray | None, true_pose: tuple[float, float, float], position) -> float:
    """How far an estimate in the believed agent frame (`ObjectLocator.estimate_agent`) is from the object at
    ``position`` (world, m), seen from the true pose (motion noise's drift counts); NaN when there is no estimate
    yet or no position."""
    if est is None or position is None:
        return math.nan
    return float(np.linalg.norm(est - world_to_agent(*true_pose, np.asarray(position, np.float64))))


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
        return run_alone(self.step_phases(action))

    def step_phases(self, action) -> Generator:
        """`step` as a generator: it yields its `MaskRequest` (predicted masks; none for GT masks), is sent the
        masks and returns the step's result (`step_together` steps several envs so)."""
        obs, r, term, trunc, info = self.env.step(action)
        out = yield from self.estimate_phases(obs, info)
        return out, r, term, trunc, info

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
        return run_alone(self.estimate_phases(obs, info))

    def estimate_phases(self, obs: dict, info: dict) -> Generator:
        """`add_estimates` as a generator: a predicted-mask source's request is yielded and answered."""
        if isinstance(self.masks, PredictedMasks):
            answer = yield self.masks.request(obs, info)
            t0 = time.perf_counter()
            masks = self.masks.seen(answer, obs)
        else:
            t0 = time.perf_counter()
            masks = self.masks(obs, info)
        out = self._estimates(obs, info, masks)
        stage_clock.add("estimator", time.perf_counter() - t0)
        return out

    def _estimates(self, obs: dict, info: dict, masks: tuple) -> dict:
        belief = belief_of(obs["relative_agent_pose"])
        x, y, yaw_deg = (float(v) for v in info["agent_pose"][:3])
        true_pose = (x, y, math.radians(yaw_deg))
        depth = obs["depth"][..., 0]
        K = self.env.unwrapped.intrinsics
        hand = obs["hand_position"].astype(np.float64)
        outs = []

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
        for role, loc, mask in zip(ROLES, self.locators, masks, strict=True):
            pts = backproject(depth, mask, K, info["camera_pose"])
            # negative evidence (forget_after): is the estimate's place in clear view of the camera this step?
            looked = bool(loc.cfg.forget_after) and loc.seen and in_clear_view(
                loc.estimate_agent(belief), true_pose, depth, K, info["camera_pose"], loc.cfg.forget_range_m)
            # the camera's pose relative to the body is known exactly; only the body's pose is believed
            loc.observe(world_to_agent(*true_pose, pts), belief, looked)
            est = loc.estimate_agent(belief)  # once: the policy's input and the episode's estimate_error_* metrics
            outs.append(np.clip(loc.output_of(est, hand), -OUTPUT_RANGE_M, OUTPUT_RANGE_M))
            info[f"{role}_estimate_error"] = estimate_error(est, true_pose, info.get(f"{role}_position"))
            if role == "source":  # a false lead's place: is it the destination (the source query marking it)?
                info["source_estimate_to_destination"] = estimate_error(est, true_pose,
                                                                        info.get("destination_position"))
        out = dict(obs)
        if self.write_masks:
            out["source_mask"], out["destination_mask"] = (m.astype(np.uint8) for m in masks)
        if self.depth_noise is not None:
            out["depth"] = self.depth_noise.apply(obs["depth"][..., 0], self.rng)[..., None].astype(obs["depth"].dtype)
        out["source_location"], out["destination_location"] = outs
        out["object_location"] = outs[1] if int(obs["pickup"][0]) else outs[0]
        return out
