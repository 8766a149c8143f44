"""The header a training run writes into its checkpoint and policy file (what rebuilds the policy and its env,
and the settings a resume must share), and the check a resume makes against it."""

from __future__ import annotations

from dataclasses import asdict
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import torch

from objdis.hashing import file_sha256
from objdis.policy.models import ModelSpec

if TYPE_CHECKING:
    from objdis.train.env_stack import EnvStack
    from objdis.train.policy_trainer import TrainPolicySettings


def rng_state(np_rng: np.random.Generator) -> dict:
    return {"torch": torch.get_rng_state(), "numpy": np_rng.bit_generator.state}


def masks_segmenter(stack: EnvStack) -> dict | None:
    """A predicted-mask run's masks: the segmenter file (path as given, sha256); None for GT masks. `objdis eval`
    names it when the policy is evaluated without a segmenter file."""
    if stack.segmenter is None:
        return None
    p = Path(stack.segmenter.checkpoint)
    out = {"file": str(p), "sha256": file_sha256(p)}  # (once per file version: written at every checkpoint)
    if stack.segmenter.role_thresholds:  # the file's per-role pairs overridden (segmenter.<role>_thresholds)
        out["role_thresholds"] = [list(r) for r in stack.segmenter.role_thresholds]
    return out


def run_header(spec: ModelSpec, stack: EnvStack, s: TrainPolicySettings, extractor: dict, state: dict) -> dict:
    return {"spec": asdict(spec), "perception": asdict(stack.perception), "image_size": stack.image_size,
            "render": [stack.env.width, stack.env.height], "kitchen_size": stack.env.kitchen_size,
            "query_extractor": {k: extractor[k] for k in ("tag", "extractor", "bank")},
            "masks_segmenter": masks_segmenter(stack),
            "trainer": s.trainer, "frames": state["frames"], "seconds": state["seconds"],
            "settings": {"trainer": s.trainer, "num_envs": s.num_envs, "ppo": asdict(s.ppo),
                         "imitation": asdict(s.imitation), "init_from": s.init_from, "seed": s.seed,
                         "false_masks": s.false_masks}}


def differs_from(saved: dict, spec: ModelSpec, s: TrainPolicySettings, stack: EnvStack) -> str | None:
    """What differs between a checkpoint's run and these settings (None: the same run)."""
    checks = {"model": (ModelSpec.saved(saved["spec"]), asdict(spec)),
              "trainer": (saved["settings"]["trainer"], s.trainer),
              "ppo": (saved["settings"]["ppo"], asdict(s.ppo)),
              "imitation": (saved["settings"]["imitation"], asdict(s.imitation)),
              "num_envs": (saved["settings"]["num_envs"], s.num_envs),
              "false_masks": (saved["settings"].get("false_masks", 0.0), s.false_masks),
              "segmenter thresholds": ((saved.get("masks_segmenter") or {}).get("role_thresholds"),
                                       (masks_segmenter(stack) or {}).get("role_thresholds")),
              "perception": (with_defaults(saved["perception"], asdict(type(stack.perception)())),
                             asdict(stack.perception))}
    for name, (a, b) in checks.items():
        if a != b:
            return name
    return None


def with_defaults(saved: dict, defaults: dict) -> dict:
    """A saved settings dict with every key it lacks (e.g. perception.gate.predicted) at its default, so a run
    saved without an option resumes."""
    out = dict(saved)
    for k, v in defaults.items():
        if k not in out:
            out[k] = v
        elif isinstance(v, dict) and isinstance(out[k], dict):
            out[k] = with_defaults(out[k], v)
    return out
