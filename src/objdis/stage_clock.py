"""Where a process's time goes, by stage: one clock per process that the training stack's layers add to
(``with timed("render"): ...``), read and reset with :func:`take`. A vector env's worker sends its own clock
back on `VecEnv.stage_times()`; `objdis bench train` prints them as ms per step.

| stage        | where                                                                                  |
|--------------|----------------------------------------------------------------------------------------|
| reset        | ObjDisEnv.reset: the kitchen loaded or reused, objects placed, physics settled         |
| physics      | ObjDisEnv.step up to the render: the action's motion, IK, contacts, odometry           |
| render       | the step's render passes (RGB, depth, segmentation, the gripper-free RGB)              |
| sensors      | the rest of ObjDisEnv.step: reward terms, info, the observation's sensors              |
| expert       | ExpertLabels: the expert's label after the step (planning included)                    |
| segmenter    | the predicted masks' forward passes (objdis.perception.stage.resolve)                  |
| estimator    | the perception stage besides the segmenter: gate, back-projection, the locators, noise |
| policy_input | PolicyObservation: the policy's small images, masks and vectors                        |
| transport    | a worker writing its envs' observations into the shared arrays                         |
| wait         | the main process waiting for the workers' step results                                 |
| inference    | the trainer's policy forward passes while collecting                                   |

The clock costs two ``perf_counter`` calls a stage a step (about a microsecond), so it is always on.
"""

from __future__ import annotations

import time
from collections import defaultdict
from collections.abc import Iterator, Mapping
from contextlib import contextmanager

STAGES = ("reset", "physics", "render", "sensors", "expert", "segmenter", "estimator", "policy_input", "transport",
          "wait", "inference")
_SECONDS: defaultdict[str, float] = defaultdict(float)


@contextmanager
def timed(stage: str) -> Iterator[None]:
    """Add the block's wall time to ``stage``."""
    t0 = time.perf_counter()
    try:
        yield
    finally:
        _SECONDS[stage] += time.perf_counter() - t0


def add(stage: str, seconds: float) -> None:
    _SECONDS[stage] += seconds


def take() -> dict[str, float]:
    """This process's seconds by stage since the last take (the clock starts again from zero)."""
    out = dict(_SECONDS)
    _SECONDS.clear()
    return out


def combined(clocks: list[Mapping[str, float]]) -> dict[str, float]:
    """Several processes' clocks added up, stage by stage."""
    out: defaultdict[str, float] = defaultdict(float)
    for clock in clocks:
        for stage, seconds in clock.items():
            out[stage] += seconds
    return dict(out)


def ms_per_step(seconds: Mapping[str, float], steps: int) -> dict[str, float]:
    """ms per env step of each stage (in STAGES' order, then any other), over ``steps`` env steps."""
    order = [s for s in STAGES if s in seconds] + sorted(s for s in seconds if s not in STAGES)
    return {s: 1e3 * seconds[s] / max(1, steps) for s in order}
