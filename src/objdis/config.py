"""One config loader for every command and test: Hydra's Compose API over the repo's conf/ folder."""

from __future__ import annotations

import os
from pathlib import Path

from omegaconf import DictConfig, OmegaConf

from objdis.errors import UserError


def conf_dir() -> Path:
    """conf/ of this checkout (or $OBJDIS_CONF_DIR)."""
    env = os.environ.get("OBJDIS_CONF_DIR")
    candidates = [Path(env)] if env else []
    candidates += [Path(__file__).resolve().parents[2] / "conf", Path.cwd() / "conf"]
    for c in candidates:
        if (c / "config.yaml").is_file():
            return c
    raise UserError(f"no conf/config.yaml found (looked in {', '.join(map(str, candidates))}); set OBJDIS_CONF_DIR")


def load_config(overrides: list[str] | tuple[str, ...] = (), config_name: str = "config") -> DictConfig:
    """Compose conf/<config_name>.yaml with Hydra overrides (`key=value`, `group=option`, `+new=...`).

    Unknown keys, groups or options raise UserError with Hydra's one-line reason.
    """
    from hydra import compose, initialize_config_dir
    from hydra.errors import HydraException
    from omegaconf.errors import OmegaConfBaseException

    for o in overrides:
        if "=" not in o:
            raise UserError(f"argument {o!r} is not an override: write key=value (e.g. scene=12 profile=tiny)")
    try:
        with initialize_config_dir(config_dir=str(conf_dir()), version_base="1.3", job_name="objdis"):
            cfg = compose(config_name=config_name, overrides=list(overrides))
    except (HydraException, OmegaConfBaseException) as e:
        msg = str(e).strip().splitlines()[0]
        raise UserError(f"bad config override: {msg}") from None
    OmegaConf.set_readonly(cfg, False)
    return cfg


def to_yaml(cfg: DictConfig) -> str:
    return OmegaConf.to_yaml(cfg, resolve=True)
