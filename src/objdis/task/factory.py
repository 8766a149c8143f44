"""Making ObjDis envs: one env with the wrappers its config asks for, and vector envs that cannot deadlock.

| function   | what                                                                                    |
|------------|-----------------------------------------------------------------------------------------|
| create_env | `ObjDisEnv`, wrapped in `ExpertLabels` when `expert_labels` is set (the `ObjDis-v0` entry) |
| vector_env | `gymnasium.vector.AsyncVectorEnv` of N envs in *spawned* processes                       |

Why spawn: a process forked from one that has created an OpenGL context deadlocks for good in MuJoCo's
context creation (llvmpipe), and gymnasium's default on Linux is fork. The renderer refuses, with a
RuntimeError naming this function, to create a context in such a child (objdis.sim.renderer).
"""

from __future__ import annotations

import functools
from dataclasses import replace

import gymnasium as gym

from objdis.task.env import EnvConfig, ObjDisEnv
from objdis.task.wrappers import ExpertLabels

VECTOR_CONTEXT = "spawn"


def create_env(config: EnvConfig | None = None, render_mode: str | None = None, **overrides) -> gym.Env:
    """An ObjDis env for `config` (+ field overrides); `expert_labels=True` adds info["expert_action"]."""
    cfg = replace(config or EnvConfig(), **overrides)
    env = ObjDisEnv(replace(cfg, expert_labels=False), render_mode=render_mode)
    return ExpertLabels(env) if cfg.expert_labels else env


def vector_env(config: EnvConfig | None = None, num_envs: int = 2, **vector_kwargs) -> gym.vector.AsyncVectorEnv:
    """`num_envs` ObjDis envs, each in its own spawned process (renderers are made there, after the start)."""
    if num_envs < 1:
        raise ValueError(f"num_envs must be >= 1, got {num_envs}")
    context = vector_kwargs.pop("context", VECTOR_CONTEXT)
    if context != VECTOR_CONTEXT:
        raise ValueError(f"vector_env starts its workers with {VECTOR_CONTEXT!r} only (fork deadlocks rendering)")
    make = functools.partial(create_env, config or EnvConfig())
    return gym.vector.AsyncVectorEnv([make] * num_envs, context=context, **vector_kwargs)
