"""Layer 0: every config composes, profiles apply, and bad overrides are one clear UserError."""

from __future__ import annotations

from pathlib import Path

import pytest

from objdis.config import conf_dir, load_config
from objdis.errors import UserError
from objdis.task.make import env_config

PROFILES = sorted(p.stem for p in (Path(conf_dir()) / "profile").glob("*.yaml"))


@pytest.mark.parametrize("profile", PROFILES)
def test_every_profile_composes_into_an_env_config(profile):
    cfg = load_config([f"profile={profile}"])
    ec = env_config(cfg)
    assert ec.max_steps == 200 and len(ec.categories) == 12


def test_tiny_profile_is_tiny():
    ec = env_config(load_config(["profile=tiny"]))
    assert ec.kitchen_size == "tiny" and ec.width == 64


def test_overrides_apply():
    cfg = load_config(["scene=12", "env.width=128", "reward.use_new_state=false"])
    assert cfg.scene == 12 and env_config(cfg).width == 128 and not env_config(cfg).reward.use_new_state


@pytest.mark.parametrize("bad", [["no_such_key=1"], ["profile=nope"], ["env.sensors=[rgb,lidar]"], ["scene"],
                                 ["env.split=holdout"], ["env.categories=[Apple,Banana]"]])
def test_bad_overrides_raise_user_error(bad):
    with pytest.raises(UserError):
        env_config(load_config(bad))


@pytest.mark.parametrize("variant,off", [("no_exploration", ["use_new_state"]),
                                         ("no_arm_control", ["use_hand_to_source", "use_source_to_destination"]),
                                         ("no_visibility", ["use_object_observed"])])
def test_reward_ablation_configs_switch_off_their_terms(variant, off):
    r = env_config(load_config([f"reward={variant}"])).reward
    for f in ("use_step", "use_failed_action", "use_pickup", "use_success", "use_hand_to_source",
              "use_source_to_destination", "use_new_state", "use_object_observed"):
        assert getattr(r, f) == (f not in off), f
