"""Build the env from a composed config: the one place the ``env`` and ``reward`` nodes become an
:class:`EnvConfig` (strictly, through :func:`objdis.config.build`), with the ranges an env needs and
the data folders it will read checked before anything is built."""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

from omegaconf import DictConfig

from objdis.config import build
from objdis.errors import UserError
from objdis.task.env import EnvConfig
from objdis.task.factory import create_env
from objdis.task.reward import RewardConfig

# px: the kitchens' offscreen render buffer (objdis.sim.scene.load_scene's `offscreen`)
MAX_IMAGE_SIDE = 640
HORIZON_LIMIT_DEG = 90.0  # camera pitch, + = looking down
MOTION_NOISE_LIMIT = 10.0  # the paper sweeps 0..1; beyond 10 a 20 cm step's noise is metres


def _check(ok: bool, path: str, reason: str) -> None:
    if not ok:
        raise UserError(f"{path}: {reason}")


def check_env_config(ec: EnvConfig) -> EnvConfig:
    """UserError (naming the key) unless ``ec``'s numbers are in range and its data folders readable.

    The ranges of EnvConfig, MotionConfig and RewardConfig are checked here rather than in their
    ``__post_init__`` so that an env built in code keeps its own rules; every config-built env passes
    through this function."""
    for name in ("width", "height"):
        v = getattr(ec, name)
        _check(1 <= v <= MAX_IMAGE_SIDE, f"env.{name}", f"must be 1..{MAX_IMAGE_SIDE} px, got {v}")
    _check(ec.max_steps >= 1, "env.max_steps", f"must be >= 1, got {ec.max_steps}")
    _check(ec.query_size >= 1, "env.query_size", f"must be >= 1, got {ec.query_size}")
    _check(ec.settle_seconds >= 0, "env.settle_seconds", f"must be >= 0, got {ec.settle_seconds}")
    _check(math.isfinite(ec.motion_noise) and 0 <= ec.motion_noise <= MOTION_NOISE_LIMIT, "env.motion_noise",
           f"must be a multiplier in 0..{MOTION_NOISE_LIMIT:g} (0 = exact odometry), got {ec.motion_noise}")
    _check(abs(ec.horizon) <= HORIZON_LIMIT_DEG, "env.horizon",
           f"must be within +-{HORIZON_LIMIT_DEG:g} deg, got {ec.horizon}")
    _check(len(set(ec.categories)) == len(ec.categories) >= 2, "env.categories",
           f"must be >= 2 distinct categories, got {list(ec.categories)}")
    m = ec.motion
    for name in ("base_speed", "turn_speed_deg", "arm_speed"):
        _check(getattr(m, name) > 0, f"env.motion.{name}", f"must be > 0, got {getattr(m, name)}")
    _check(m.check_points >= 1, "env.motion.check_points", f"must be >= 1, got {m.check_points}")
    _check(m.settle_max_s >= 0, "env.motion.settle_max_s", f"must be >= 0, got {m.settle_max_s}")
    r = ec.reward
    for name in ("shaping_max_distance", "grid_size", "observe_distance"):
        _check(getattr(r, name) > 0, f"reward.{name}", f"must be > 0, got {getattr(r, name)}")
    if ec.dataset_dir is not None:
        check_task_dataset(ec.dataset_dir, ec.kitchen_size, "env.dataset_dir", split=ec.split)
    if ec.queries_dir is not None:
        from objdis.task.queries import QueryBank

        try:
            QueryBank(ec.queries_dir)
        except ValueError as e:  # the folder the user named is missing or not a query set
            raise UserError(f"env.queries_dir: {e}") from None
    return ec


def check_task_dataset(root: str | Path, kitchen_size: str, key: str, split: str | None = None) -> dict:
    """The manifest of the task dataset at ``root`` (the config key ``key`` names it), UserError when
    it is missing or corrupt, made for other kitchens than ``kitchen_size`` or without ``split``
    kitchens: found before any episode runs."""
    from objdis.sim import scenes
    from objdis.task.dataset import COMMAND, dataset_kitchen_size, read_manifest

    root = Path(root)
    if root.exists() and not root.is_dir():
        raise UserError(f"{key}: {root} is a file, not a task dataset folder")
    try:
        manifest = read_manifest(root)
    except UserError as e:
        tiny = " profile=tiny" if kitchen_size == "tiny" and str(e).endswith(COMMAND) else ""
        raise UserError(f"{key}: {e}{tiny}") from None
    size = dataset_kitchen_size(manifest, root)
    if size != kitchen_size:
        hint = "profile=tiny" if size == "tiny" else f"env.kitchen_size={size}"
        raise UserError(f"{key}: the dataset at {root} was made for {size} kitchens but the env loads "
                        f"{kitchen_size} ones ({hint}?)")
    if split is not None and not any(scenes.scene_split(k) == split for k in manifest["kitchens"]):
        raise UserError(f"{key}: the dataset at {root} has no {split} kitchens (kitchens {manifest['kitchens']}); "
                        f"generate them with {COMMAND}")
    return manifest


def env_config(cfg: DictConfig) -> EnvConfig:
    """The checked EnvConfig of the composed config's ``env`` and ``reward`` nodes."""
    reward = build(RewardConfig, cfg.get("reward"), "reward")
    ec = build(EnvConfig, cfg.get("env"), "env")
    return check_env_config(replace(ec, reward=reward))


def make_env(cfg: DictConfig, render_mode: str | None = None):
    """The env of a composed config: an ObjDisEnv, wrapped in ExpertLabels when env.expert_labels is set."""
    return create_env(env_config(cfg), render_mode=render_mode)
