"""`objdis bench train`: end-to-end training frames/s against env-only frames/s, with the same worker
layout, measured in one run.

1. env only: the trainer's vector env (same envs, workers, env stack: expert labels, perception, the
   policy observation), stepped with the expert's labels as actions (the imitation trainers' behaviour
   at beta = 1), no policy, no learning, for as many frames as the training times;
2. training: the trainer itself for a few updates (collection with policy inference + the update), the
   first update (start-up) excluded.

Also reported: the time split of an update (collect / learn), and minutes per 100k frames, from which
``profile=cpu``'s budget is sized.
"""

from __future__ import annotations

import functools
import tempfile
import time
from dataclasses import replace

import numpy as np

from objdis.train.env_stack import INFO_KEYS, build_env, expert_labels


def env_only_fps(stack, num_envs: int, workers: int | None, steps: int, seed: int) -> dict:
    from objdis.train.vec_env import VecEnv

    with VecEnv(functools.partial(build_env, stack), num_envs, workers, info_keys=INFO_KEYS, seed=seed) as envs:
        envs.reset()
        labels = expert_labels(envs.reset_infos)
        for _ in range(5):  # warm-up: kitchens loaded, caches filled
            _, _, _, _, infos = envs.step(np.maximum(labels, 0))
            labels = expert_labels(infos)
        t0 = time.perf_counter()
        for _ in range(steps):
            _, _, _, _, infos = envs.step(np.maximum(labels, 0))
            labels = expert_labels(infos)
        dt = time.perf_counter() - t0
    return {"frames": steps * num_envs, "seconds": dt, "fps": steps * num_envs / dt}


def training_fps(s, spec, stack, extractor, updates: int) -> dict:
    import csv

    from objdis.train.policy_trainer import Trainer

    with tempfile.TemporaryDirectory(prefix="objdis-bench-train-") as tmp:
        s = replace(s, out=tmp, progress=False, resume=False, init_from=None, checkpoint_minutes=1e6,
                    frames=10**12, max_minutes=None)
        Trainer(s, spec, stack, extractor).run(max_updates=updates + 1)
        with open(f"{tmp}/metrics.csv", newline="") as f:
            rows = list(csv.DictReader(f))[1:]  # the first update includes the start-up
    per_update = s.ppo.rollout * s.num_envs
    collect = sum(float(r["collect_s"]) for r in rows)
    learn = sum(float(r["update_s"]) for r in rows)
    total = collect + learn
    n = per_update * len(rows)
    return {"frames": n, "seconds": total, "fps": n / total, "collect_s_per_update": collect / len(rows),
            "learn_s_per_update": learn / len(rows)}
