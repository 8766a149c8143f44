"""`objdis bench train`: end-to-end training frames/s against env-only frames/s, with the same worker
layout, measured in one run.

0. the raw env: the stack's task env alone in the same layout (same envs and workers, same sensors and render
   size), random actions, nothing but a flag carried back (``raw_env_fps``): what the stack costs beyond it;
1. env only: the trainer's vector env (same envs, workers, env stack: expert labels, perception, the
   policy observation), stepped with the expert's labels as actions (the imitation trainers' behaviour
   at beta = 1), no policy, no learning, for as many frames as the training times;
2. training: the trainer itself for a few updates (collection with policy inference + the update), the
   first update (start-up) excluded; an imitation trainer's replay filled to its steady-state draw
   (``steady_replay``) after the first, so each timed update costs what a long run's does.

Every env starts with its split's kitchens loaded (``warmed``), as a long run's resets find them; the first
minutes of a run load them one by one (~0.3 s a kitchen and env, once).

The three alternate in rounds (``paired_rounds``): raw env, env only, training, then raw env again, ... Each
round's ratio compares two measurements a minute apart, and the ratio reported is the median over rounds.
On a shared 2-core machine the speed drifts by 50% over minutes (env only, the same seed, the same
episodes: 78 then 51 frames/s, 4 minutes apart), so one env-only measurement against a
training run minutes later measures the machine's drift as much as the trainer's cost.

Also reported: the time split of an update (collect / learn), minutes per 100k frames, from which
``profile=cpu``'s budget is sized, and where a frame's time goes: each stage's ms per frame
(objdis.stage_clock: physics, render, sensors, expert, segmenter, estimator, policy_input, transport in the
workers, wait in the main process while env-only; inference and update while training), every process's
time added up, so with two workers the stages sum to about twice a frame's wall time.
"""

from __future__ import annotations

import functools
import statistics
import tempfile
import time
from dataclasses import replace

import numpy as np

from objdis import stage_clock
from objdis.train.env_stack import INFO_KEYS, build_env, expert_labels

RAW_ACTIONS_STREAM = 17  # the raw env's random actions: default_rng([seed, 17])
STAGE_PREFIX = "ms_"  # the rows' stage columns: ms per frame of each stage (objdis.stage_clock), all processes'
# time added up (env-only: the workers' stages and the main process's wait; training: inference and update)


WARM_UP_STEPS = 5  # steps before the timing: caches filled (their stage times discarded)


def warmed(make_env, index: int):
    """``make_env(index)`` with its split's kitchens loaded (ObjDisEnv.load_split_kitchens): the resets of a long
    run, which find them loaded, not the first minutes' (picklable as a partial, like make_env)."""
    env = make_env(index)
    env.unwrapped.load_split_kitchens()
    return env


def stepped_fps(make_env, num_envs: int, workers: int | None, steps: int, seed: int, info_keys, act,
                blocks: bool = False) -> dict:
    """frames/s and ms per frame by stage of ``steps`` steps of a vector env of ``make_env`` after the warm-up;
    ``act(infos)``: the actions of the envs whose last infos (at first the reset's) are given. ``blocks``: each
    worker's envs step on their own, as the trainer's with ``overlap_workers`` (VecEnv.step_block_async), else
    all together."""
    from objdis.train.vec_env import VecEnv

    with VecEnv(functools.partial(warmed, make_env), num_envs, workers, info_keys=info_keys, seed=seed) as envs:
        envs.reset()
        groups = list(envs.blocks) if blocks and len(envs.blocks) > 1 else None
        infos = list(envs.reset_infos)

        def run(n: int) -> None:
            nonlocal infos
            if groups is None:
                for _ in range(n):
                    infos = envs.step(act(infos))[4]
                return
            for t in range(n):
                for w, b in enumerate(groups):
                    if t > 0:
                        infos[b.start:b.stop] = envs.step_block_wait(w)[4]
                    envs.step_block_async(w, act(infos[b.start:b.stop]))
            for w, b in enumerate(groups):
                infos[b.start:b.stop] = envs.step_block_wait(w)[4]

        run(WARM_UP_STEPS)
        envs.stage_times()  # (the warm-up's: discarded)
        t0 = time.perf_counter()
        run(steps)
        dt = time.perf_counter() - t0
        clocks = stage_clock.combined(envs.stage_times())
    n = steps * num_envs
    return {"frames": n, "seconds": dt, "fps": n / dt, "stages_ms": stage_clock.ms_per_step(clocks, n)}


def env_only_fps(stack, num_envs: int, workers: int | None, steps: int, seed: int, blocks: bool = False) -> dict:
    """The trainer's vector env stepped with the expert's labels as actions."""
    return stepped_fps(functools.partial(build_env, stack), num_envs, workers, steps, seed, INFO_KEYS,
                       lambda infos: np.maximum(expert_labels(infos), 0), blocks)


def raw_env_fps(stack, num_envs: int, workers: int | None, steps: int, seed: int, blocks: bool = False) -> dict:
    """The stack's task env alone in the same vector env layout (same envs, workers, sensors and render size),
    uniform random actions (seeded), nothing carried back but a flag: what the stack's env-only rate is judged
    against."""
    from objdis.sim.robot import ACTIONS
    from objdis.train.env_stack import build_raw_env

    rng = np.random.default_rng([seed, RAW_ACTIONS_STREAM])
    return stepped_fps(functools.partial(build_raw_env, stack), num_envs, workers, steps, seed, (),
                       lambda infos: rng.integers(len(ACTIONS), size=len(infos)), blocks)


def gym_vector_fps(stack, num_envs: int, steps: int, seed: int) -> dict:
    """The env-only measurement in gymnasium's ``AsyncVectorEnv`` (spawn, shared memory; one process an env, as
    it has it): what the trainer's own VecEnv is judged against."""
    import gymnasium as gym

    fns = [functools.partial(warmed, functools.partial(build_env, stack), i) for i in range(num_envs)]
    envs = gym.vector.AsyncVectorEnv(fns, context="spawn", shared_memory=True)
    try:
        _, infos = envs.reset(seed=seed)

        def act(infos):
            return np.maximum(np.asarray(infos.get("expert_action", np.zeros(num_envs)), np.int64), 0)

        for _ in range(WARM_UP_STEPS):
            infos = envs.step(act(infos))[4]
        t0 = time.perf_counter()
        for _ in range(steps):
            infos = envs.step(act(infos))[4]
        dt = time.perf_counter() - t0
    finally:
        envs.close()
    return {"frames": steps * num_envs, "seconds": dt, "fps": steps * num_envs / dt}


def steady_replay(trainer) -> None:
    """After ``trainer``'s first update, its imitation replay holds ``replay_sample`` rollouts (copies of the
    first): each timed update trains on as many rollouts as a long run's do, not on the one or two a short
    measurement has collected (which made an update look 4x cheaper with the cpu recipe's 8)."""
    s = trainer.s
    want = s.imitation.replay if s.imitation.replay_sample is None else s.imitation.replay_sample
    first = trainer.update

    def update(rollout, total_updates):
        stats = first(rollout, total_updates)
        while len(trainer.replay) < min(want, trainer.replay.maxlen):
            trainer.replay.append(trainer.replay[-1])
        return stats

    trainer.update = update


def training_fps(s, spec, stack, extractor, updates: int) -> dict:
    import csv

    from objdis.train.policy_trainer import Trainer

    stage_clock.take()
    with tempfile.TemporaryDirectory(prefix="objdis-bench-train-") as tmp:
        s = replace(s, out=tmp, progress=False, resume=False, init_from=None, checkpoint_minutes=1e6,
                    frames=10**12, max_minutes=None)
        factory = functools.partial(warmed, functools.partial(build_env, stack))
        trainer = Trainer(s, spec, stack, extractor, env_factory=factory)
        if s.trainer in ("bc", "dagger"):
            steady_replay(trainer)
        trainer.run(max_updates=updates + 1)
        with open(f"{tmp}/metrics.csv", newline="") as f:
            rows = list(csv.DictReader(f))[1:]  # the first update includes the start-up
    per_update = s.ppo.rollout * s.num_envs
    collect = sum(float(r["collect_s"]) for r in rows)
    learn = sum(float(r["update_s"]) for r in rows)
    total = collect + learn
    n = per_update * len(rows)
    main = stage_clock.ms_per_step(stage_clock.take(), per_update * (len(rows) + 1))  # (the first update's too)
    return {"frames": n, "seconds": total, "fps": n / total, "collect_s_per_update": collect / len(rows),
            "learn_s_per_update": learn / len(rows),
            "stages_ms": {"inference": main.get("inference", 0.0), "update": 1e3 * learn / n}}


LAYOUT_KEYS = ("overlap_workers", "overlap_update")  # the train_policy settings a layout sets


def paired_rounds(s, spec, stack, extractor, updates: int, rounds: int, layouts: tuple[dict, ...],
                  seed: int, gym_vector: bool = False) -> list[dict]:
    """``rounds`` rounds of [raw env, env only, (with ``gym_vector``: env only in gymnasium's AsyncVectorEnv),
    then training in each of ``layouts`` (train_policy settings of LAYOUT_KEYS)]; one dict per round and layout:
    the frames/s and their ratios. The raw env and env only step each worker's envs on their own when ``s`` has
    ``overlap_workers`` (the trainer's way then). Every round runs the same seed's episodes, so what differs
    between rounds is the machine."""
    out = []
    steps = s.ppo.rollout * updates
    for r in range(rounds):
        raw = raw_env_fps(stack, s.num_envs, s.workers, steps, seed, blocks=s.overlap_workers)
        env = env_only_fps(stack, s.num_envs, s.workers, steps, seed, blocks=s.overlap_workers)
        theirs = {}
        if gym_vector:
            g = gym_vector_fps(stack, s.num_envs, steps, seed)
            theirs = {"gym_vector_fps": g["fps"], "vec_env_over_gym_vector": env["fps"] / g["fps"]}
        for layout in layouts:
            mine = replace(s, **layout)
            train = training_fps(mine, spec, stack, extractor, updates)
            out.append({"round": r, **{k: getattr(mine, k) for k in LAYOUT_KEYS},
                        "raw_env_fps": raw["fps"], "env_only_fps": env["fps"],
                        "env_only_over_raw": env["fps"] / raw["fps"], "training_over_raw": train["fps"] / raw["fps"],
                        "training_fps": train["fps"], "training_over_env_only": train["fps"] / env["fps"],
                        "frames": train["frames"], "seconds": train["seconds"],
                        "env_only_frames": env["frames"], "env_only_seconds": env["seconds"],
                        "raw_env_frames": raw["frames"], "raw_env_seconds": raw["seconds"],
                        "collect_s_per_update": train["collect_s_per_update"],
                        "learn_s_per_update": train["learn_s_per_update"], **theirs,
                        **{f"raw_{STAGE_PREFIX}{k}": v for k, v in raw["stages_ms"].items()},
                        **{f"{STAGE_PREFIX}{k}": v for k, v in env["stages_ms"].items()},
                        **{f"{STAGE_PREFIX}{k}": v for k, v in train["stages_ms"].items()}})
    return out


def summarise_rounds(rows: list[dict]) -> list[dict]:
    """Per layout over its rounds: the median of the rounds' ratios (the figures the goals are judged on), their
    range, the frames/s pooled (all frames over all seconds) and each stage's mean ms per frame."""
    out = []
    for layout in dict.fromkeys(tuple(r.get(k, False) for k in LAYOUT_KEYS) for r in rows):
        mine = [r for r in rows if tuple(r.get(k, False) for k in LAYOUT_KEYS) == layout]
        ratios = [r["training_over_env_only"] for r in mine]
        train_fps = sum(r["frames"] for r in mine) / sum(r["seconds"] for r in mine)
        env_fps = sum(r["env_only_frames"] for r in mine) / sum(r["env_only_seconds"] for r in mine)
        over_raw = {f"{k}_median": statistics.median(r[k] for r in mine)
                    for k in ("env_only_over_raw", "training_over_raw", "vec_env_over_gym_vector")
                    if all(k in r for r in mine)}
        if all("raw_env_frames" in r for r in mine):
            over_raw["raw_env_fps"] = sum(r["raw_env_frames"] for r in mine) / sum(r["raw_env_seconds"] for r in mine)
        out.append({**dict(zip(LAYOUT_KEYS, layout, strict=True)), "rounds": len(mine),
                    "ratio_median": statistics.median(ratios), **over_raw,
                    "ratio_min": min(ratios), "ratio_max": max(ratios), "env_only_fps": env_fps,
                    "training_fps": train_fps,
                    "collect_s_per_update": statistics.mean(r["collect_s_per_update"] for r in mine),
                    "learn_s_per_update": statistics.mean(r["learn_s_per_update"] for r in mine),
                    "minutes_per_100k_frames": 1e5 / train_fps / 60,
                    **{k: statistics.mean(r.get(k, 0.0) for r in mine)
                       for k in dict.fromkeys(k for r in mine for k in r if STAGE_PREFIX in k)}})
    return out
