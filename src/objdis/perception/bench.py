"""What perception costs beside the env: the location estimator's time per frame, as a share of the
env step it runs after, both timed in the same run (one process, the expert driving so targets are
in view). The segmenter's rows join when the conditional segmentation network exists (issue 7)."""

from __future__ import annotations

import statistics
import time
from dataclasses import replace

from objdis.perception.stage import LocationEstimates
from objdis.task.env import EnvConfig, ObjDisEnv
from objdis.task.policies import make_policy


def measure_estimator(config: EnvConfig, steps: int, seed: int = 0) -> dict:
    """Median ms of the env step and of the estimator's update (both targets) over `steps` steps."""
    base = ObjDisEnv(config)
    stage = LocationEstimates(base)
    policy = make_policy("expert", seed)
    env_ms, est_ms, seen = [], [], 0
    try:
        obs, info = stage.reset(seed=seed)
        policy.reset(stage, obs, info)
        for _ in range(steps):
            a = policy.act(obs, info)
            t0 = time.perf_counter()
            raw, _, term, trunc, info = base.step(a)
            t1 = time.perf_counter()
            obs = stage.add_estimates(raw, info)
            t2 = time.perf_counter()
            env_ms.append(1e3 * (t1 - t0))
            est_ms.append(1e3 * (t2 - t1))
            seen += bool(info["source_visible"] or info["destination_visible"])
            if term or trunc:
                obs, info = stage.reset()
                policy.reset(stage, obs, info)
    finally:
        stage.close()
    env_step, estimator = statistics.median(env_ms), statistics.median(est_ms)
    return {"width": config.width, "steps": steps, "frames_with_a_target": seen, "env_step_ms": env_step,
            "estimator_ms": estimator, "estimator_share_of_env_step": estimator / env_step}


def bench_perception(config: EnvConfig, widths: list[int], steps: int, seed: int = 0) -> list[dict]:
    return [measure_estimator(replace(config, width=w, height=w), steps, seed) for w in widths]
