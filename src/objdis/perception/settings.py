"""The perception stage's settings (the config's ``perception`` node) and the one function that puts the
stage around an env.

| key           | what                                                                                   |
|---------------|----------------------------------------------------------------------------------------|
| masks         | gt: the env's instance masks through the original's gate; predicted: the segmenter's    |
| arm_occlusion | predicted masks cut where the arm hides the object (stage.behind_arm); false: whole   |
| exclusive_masks | predicted masks: each pixel to the query that scores it higher (off: the original)   |
| gate          | MaskGate (GT masks; predicted ones with gate.predicted, corrupted ones with             |
|               | gate.corrupted): > 1.5 m or < 20 px -> no mask                                          |
| locator       | LocatorConfig: weighting count / recency / mode, signed output, restart distance            |
| corruption    | MaskCorruption: missing / partial / confusion, reaching the policy and the estimator   |
| depth_noise   | Redwood depth noise on the policy's depth input (the estimator reads clean depth)       |

The noise and corruption presets are config groups (``depth_noise=redwood``, ``mask_corruption=missing``,
``motion_noise=locobot``: conf/<group>/<preset>.yaml), composable with each other and with key overrides
(``mask_corruption=missing perception.corruption.p=0.3``). Motion noise is the env's
(``env.motion_noise``): it corrupts the odometry the estimator and the policy read.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import gymnasium as gym

from objdis.errors import one_of
from objdis.perception.corruption import MaskCorruption
from objdis.perception.depth_noise import RedwoodDepthNoise
from objdis.perception.gate import MaskGate
from objdis.perception.locator import LocatorConfig
from objdis.perception.stage import SCENE_DEPTH, LocationEstimates, predicted_masks, scene_sensors

MASKS = ("gt", "predicted")
PREDICTED_SENSORS = ("rgb_gripper_free", "query_source", "query_destination")
ARM_OCCLUSION_SENSORS = (SCENE_DEPTH,)  # what cutting the predicted masks behind the arm reads (stage.behind_arm)


def segmenter_sensors(segmenter, arm_occlusion: bool = True) -> tuple[str, ...]:
    """The env sensors a segmenter's masks need: PREDICTED_SENSORS, the frame's depth for one with a depth
    input (objdis.perception.stage.scene_sensors), and the gripper-free depth for ``arm_occlusion``."""
    extra = ARM_OCCLUSION_SENSORS if arm_occlusion else ()
    return tuple(dict.fromkeys((*scene_sensors(segmenter), *PREDICTED_SENSORS, *extra)))


@dataclass(frozen=True)
class DepthNoiseSettings:
    enabled: bool = False  # Redwood depth noise on the policy's depth input (depth_noise=redwood)
    multiplier: float = 1.0  # x the disparity noise

    def noise(self) -> RedwoodDepthNoise | None:
        return RedwoodDepthNoise(self.multiplier) if self.enabled else None


@dataclass(frozen=True)
class PerceptionSettings:
    masks: str = "gt"  # gt: the env's instance masks through the gate | predicted: the trained segmenter's
    # (segmenter.checkpoint) on the gripper-free frame with the episode's query images (mask=gt|pred)
    arm_occlusion: bool = True  # predicted masks lose the pixels where the arm hides the object, as the GT masks
    # do (the camera's depth there is the arm's); false: the gripper-free frame's masks whole, the rows before
    # 2026-12-25 (at the pickup their estimate landed on the arm: a median 18 cm off, not 5; docs/benchmarks.md)
    exclusive_masks: bool = False  # predicted masks: a pixel marked for both targets goes to the query that
    # scores it higher (beyond the paper: a source query marking the destination object loses it); false: the original
    gate: MaskGate = field(default_factory=MaskGate)  # the original's gate on GT masks
    locator: LocatorConfig = field(default_factory=LocatorConfig)  # the object location estimator
    corruption: MaskCorruption = field(default_factory=MaskCorruption)  # the mask_corruption group's (kind, p)
    depth_noise: DepthNoiseSettings = field(default_factory=DepthNoiseSettings)  # the depth_noise group's

    def __post_init__(self):
        one_of(self, "masks", MASKS)

    def sensors(self) -> tuple[str, ...]:
        """The env sensors the stage needs beyond the defaults."""
        extra = PREDICTED_SENSORS if self.masks == "predicted" else ()
        extra += ARM_OCCLUSION_SENSORS if self.masks == "predicted" and self.arm_occlusion else ()
        extra += ("arm_pointnav_signed",) if self.locator.signed else ()  # ArmPointNav's vector signed too
        return extra + (("segmentation",) if self.corruption.kind == "confusion" else ())


def wrap(env: gym.Env, s: PerceptionSettings, segmenter=None, seed: int = 0) -> LocationEstimates:
    """``env`` inside the perception stage as ``s`` says (``segmenter``: an
    `objdis.perception.seg_model.Segmenter`, needed for predicted masks). The masks the estimator used
    (gated, predicted, corrupted) are the policy's masks too."""
    if s.masks == "predicted" and segmenter is None:
        raise ValueError("perception.masks=predicted needs a trained segmenter (segmenter.checkpoint)")
    source = predicted_masks(segmenter, s.arm_occlusion, s.exclusive_masks) if s.masks == "predicted" else None
    seen = s.gate if s.masks == "predicted" and s.gate.predicted else None
    corrupted = s.gate if s.gate.corrupted and s.corruption.kind != "none" else None
    return LocationEstimates(env, s.locator, s.gate, mask_source=source, corruption=s.corruption,
                             write_masks=True, seed=seed, depth_noise=s.depth_noise.noise(), seen_gate=seen,
                             corrupted_gate=corrupted)
