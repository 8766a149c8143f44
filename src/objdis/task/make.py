"""Build the env from a composed config (the one place config keys become EnvConfig fields)."""

from __future__ import annotations

from dataclasses import fields

from omegaconf import DictConfig, OmegaConf

from objdis.errors import UserError
from objdis.sim.world import MotionConfig
from objdis.task.env import EnvConfig
from objdis.task.factory import create_env
from objdis.task.reward import RewardConfig


def _check_keys(cls, d: dict, where: str) -> None:
    names = {f.name for f in fields(cls)}
    unknown = set(d) - names
    if unknown:
        raise UserError(f"unknown key(s) {sorted(unknown)} in {where}; valid: {sorted(names)}")


def env_config(cfg: DictConfig) -> EnvConfig:
    e = OmegaConf.to_container(cfg.env, resolve=True)
    r = OmegaConf.to_container(cfg.reward, resolve=True)
    motion = e.pop("motion", {})
    _check_keys(EnvConfig, e, "env")
    _check_keys(MotionConfig, motion, "env.motion")
    _check_keys(RewardConfig, r, "reward")
    for k in ("sensors", "categories"):
        if k in e:
            e[k] = tuple(e[k])
    try:
        return EnvConfig(**e, motion=MotionConfig(**motion), reward=RewardConfig(**r))
    except (ValueError, TypeError) as err:
        raise UserError(str(err)) from None


def make_env(cfg: DictConfig, render_mode: str | None = None):
    """The env of a composed config: an ObjDisEnv, wrapped in ExpertLabels when env.expert_labels is set."""
    return create_env(env_config(cfg), render_mode=render_mode)
