"""What perception costs beside the env: the location estimator's time per frame, as a share of the
env step it runs after, both timed in the same run (one process, the expert driving so targets are
in view), and the conditional segmenter's: per frame at batch 1 (one role, and both roles: the scene
trunk once, the decoder twice, as m-VOLE needs), per frame at batch 8, and its query trunk once per
episode. The segmenter's time does not depend on its weights: without a trained model the bench times
a freshly initialised one and says so."""

from __future__ import annotations

import statistics
import time
from dataclasses import replace

import numpy as np

from objdis.perception.stage import LocationEstimates, scene_frame, scene_sensors
from objdis.task.env import EnvConfig, ObjDisEnv
from objdis.task.policies import make_policy


def measure_estimator(config: EnvConfig, steps: int, seed: int = 0, segmenter=None) -> dict:
    """Median ms of the env step and of the estimator's update (both targets) over `steps` steps; with a
    `segmenter` (objdis.perception.seg_model.Segmenter) its times on the same steps' gripper-free frames."""
    if segmenter is not None:
        config = replace(config, sensors=tuple(dict.fromkeys((*config.sensors, *scene_sensors(segmenter)))))
    base = ObjDisEnv(config)
    stage = LocationEstimates(base)
    policy = make_policy("expert", seed)
    env_ms, est_ms, seen, frames = [], [], 0, []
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
            if segmenter is not None:
                frames.append(scene_frame(segmenter, raw))
            if term or trunc:
                obs, info = stage.reset()
                policy.reset(stage, obs, info)
    finally:
        stage.close()
    env_step, estimator = statistics.median(env_ms), statistics.median(est_ms)
    row = {"width": config.width, "steps": steps, "frames_with_a_target": seen, "env_step_ms": env_step,
           "estimator_ms": estimator, "estimator_share_of_env_step": estimator / env_step}
    if segmenter is not None and config.width % 32 == 0 and config.height % 32 == 0:
        row.update(segmenter_times(segmenter, np.stack(frames)))
        for key in ("segmenter_b1_ms", "segmenter_b1_two_roles_ms", "segmenter_b8_ms_per_frame"):
            row[f"{key.removesuffix('_ms').removesuffix('_ms_per_frame')}_over_env_step"] = row[key] / env_step
    return row


def segmenter_times(segmenter, frames: np.ndarray) -> dict:
    """Median ms: the query trunk on one query (once per episode and role), a frame at batch 1 with one
    role and with both, and a frame within batches of 8."""
    q = frames[:1]
    query_ms = _median_ms(lambda: segmenter.query_map(q), 5)
    qmap = segmenter.query_map(q)
    for _ in range(2):  # warm-up: the first calls allocate
        segmenter.predict(frames[:1], qmap, qmap)
    b1 = [_time_ms(lambda f=f: segmenter.predict(f[None], qmap)) for f in frames]
    b1_two = [_time_ms(lambda f=f: segmenter.predict(f[None], qmap, qmap)) for f in frames]
    qmap8 = qmap.expand(8, -1, -1, -1)
    idx = [frames[k:k + 8] for k in range(0, len(frames) - 7, 8)] or [np.repeat(frames[:1], 8, 0)]
    b8 = [_time_ms(lambda b=b: segmenter.predict(b, qmap8)) / 8 for b in idx]
    return {"segmenter_query_ms": query_ms, "segmenter_b1_ms": statistics.median(b1),
            "segmenter_b1_two_roles_ms": statistics.median(b1_two), "segmenter_b8_ms_per_frame": statistics.median(b8)}


def _time_ms(fn) -> float:
    t0 = time.perf_counter()
    fn()
    return 1e3 * (time.perf_counter() - t0)


def _median_ms(fn, n: int) -> float:
    return statistics.median(_time_ms(fn) for _ in range(n))


def bench_perception(config: EnvConfig, widths: list[int], steps: int, seed: int = 0, segmenter=None) -> list[dict]:
    return [measure_estimator(replace(config, width=w, height=w), steps, seed, segmenter) for w in widths]
