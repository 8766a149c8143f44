"""The ``bench`` node: what `objdis bench env / perception / train` time, and how often."""

from __future__ import annotations

from dataclasses import dataclass

from objdis.errors import FieldError, at_least
from objdis.task.make import MAX_IMAGE_SIDE


@dataclass(frozen=True)
class BenchSettings:
    steps: int = 200  # env steps timed per measurement
    processes: int = 2  # N for the multi-process measurement (one renderer per process)
    resolutions: tuple[int, ...] = (224, 128)  # px, the env's width and height of each measurement
    physics_steps: int = 2000  # raw mj_step calls timed
    train_updates: int = 1  # bench train: updates timed after the first, each round (env-only: as many rollouts)
    train_rounds: int = 3  # bench train: alternating rounds of env only, then training (the ratio: their median;
    # this machine's speed drifts over minutes, so each ratio compares neighbours)
    train_overlap: bool = False  # bench train: time training with overlap_workers false and true in each round
    train_overlap_update: bool = False  # bench train: also time train_policy.overlap_update=true in each round
    train_gym_vector: bool = False  # bench train: also step the stack's envs in gymnasium's AsyncVectorEnv (one
    # process an env, spawn, shared memory) each round, against the trainer's VecEnv

    def __post_init__(self):
        at_least(self, 1, "steps", "processes", "physics_steps", "train_updates", "train_rounds")
        if not self.resolutions:
            raise FieldError("resolutions", "must list at least one resolution")
        for i, r in enumerate(self.resolutions):
            if not 1 <= r <= MAX_IMAGE_SIDE:
                raise FieldError(f"resolutions[{i}]", f"must be 1..{MAX_IMAGE_SIDE} px, got {r}")
