"""Layer 2-4: the ExpertLabels and PolicyView wrappers, and Stable-Baselines3 on the policy's view."""

from __future__ import annotations

import importlib.util
import warnings

import gymnasium as gym
import numpy as np
import pytest

import objdis.task  # noqa: F401  (registers ObjDis-v0)
from objdis.sim import robot as rb
from objdis.task.env import EnvConfig, ObjDisEnv
from objdis.task.expert import Expert
from objdis.task.factory import create_env
from objdis.task.wrappers import ExpertLabels, PolicyView

TINY = dict(kitchen_size="tiny", width=48, height=48)


def test_expert_labels_come_from_the_wrapper_and_match_an_expert_of_ones_own():
    env = create_env(EnvConfig(**TINY, sensors=("pickup",), expert_labels=True))
    own = Expert()
    try:
        assert isinstance(env, ExpertLabels) and not env.unwrapped.cfg.expert_labels
        obs, info = env.reset(seed=1004)
        own.reset(env.unwrapped.expert_view())
        for _ in range(30):
            a = own.act(env.unwrapped.expert_view())
            assert info["expert_action"] == a
            obs, r, term, trunc, info = env.step(a)
            if term or trunc:
                break
    finally:
        env.close()


def test_gymnasium_make_and_the_bare_env_agree_on_the_switch():
    env = gym.make("ObjDis-v0", expert_labels=True, **TINY, sensors=("pickup",))
    try:
        _, info = env.reset(seed=2)
        assert info["expert_action"] in range(len(rb.ACTIONS))
    finally:
        env.close()
    with pytest.raises(ValueError, match="ExpertLabels"):
        ObjDisEnv(EnvConfig(**TINY, expert_labels=True))


def test_the_config_switch_wraps_through_make_env():
    from objdis.config import load_config
    from objdis.task.make import make_env

    env = make_env(load_config(["profile=tiny", "env.expert_labels=true", "env.width=32", "env.height=32"]))
    try:
        assert isinstance(env, ExpertLabels)
        _, info = env.reset(seed=0)
        assert info["expert_action"] in range(len(rb.ACTIONS))
    finally:
        env.close()
    plain = make_env(load_config(["profile=tiny"]))
    assert isinstance(plain, ObjDisEnv)
    plain.close()


def test_the_policy_view_is_depth_rgb_and_the_current_targets_mask():
    env = ObjDisEnv(EnvConfig(**TINY))
    view8 = PolicyView(env)
    try:
        obs = env.reset(seed=1004)[0]
        v = view8.observation(obs)
        assert view8.observation_space.contains(v)
        img = v["image"]
        assert img.shape == (48, 48, 5) and img.dtype == np.uint8
        np.testing.assert_array_equal(img[..., 1:4], obs["rgb"])
        np.testing.assert_array_equal(img[..., 4], obs["source_mask"] * 255)  # before pickup: the source
        d = obs["depth"][..., 0]
        np.testing.assert_array_equal(img[..., 0], np.round(np.clip(d / 5.0, 0, 1) * 255).astype(np.uint8))
        held = {**obs, "pickup": np.array([1], np.int8)}
        np.testing.assert_array_equal(view8.observation(held)["image"][..., 4], obs["destination_mask"] * 255)
        f = PolicyView(env, dtype="float32").observation(obs)["image"]
        assert f.dtype == np.float32 and f.shape == (48, 48, 5)
        np.testing.assert_array_equal(f[..., 0], d)
        assert f[..., 1:4].max() <= 1.0
    finally:
        env.close()


def test_the_policy_view_names_what_it_lacks():
    env = ObjDisEnv(EnvConfig(**TINY, sensors=("rgb", "depth")))
    with pytest.raises(ValueError, match="lacks"):
        PolicyView(env)
    env.close()


needs_sb3 = pytest.mark.skipif(importlib.util.find_spec("stable_baselines3") is None,
                               reason="stable-baselines3 is optional: pip install -e .[sb3]")


@needs_sb3
def test_sb3_check_env_passes_without_warnings_on_the_policy_view():
    from stable_baselines3.common.env_checker import check_env

    env = PolicyView(create_env(EnvConfig(**TINY)))
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            check_env(env, warn=True)
    finally:
        env.close()


@needs_sb3
@pytest.mark.slow
def test_sb3_ppo_trains_on_the_policy_view():
    """Stable-Baselines3's PPO runs unmodified on ObjDis (a smoke run of its CNN + MLP, not a learning check)."""
    from stable_baselines3 import PPO

    env = PolicyView(create_env(EnvConfig(**TINY, max_steps=64)))
    try:
        model = PPO("MultiInputPolicy", env, n_steps=64, batch_size=32, n_epochs=1, seed=0, verbose=0, device="cpu")
        model.learn(total_timesteps=128)
        assert model.num_timesteps >= 128
        obs, _ = env.reset(seed=0)
        action, _ = model.predict(obs, deterministic=True)
        assert int(action) in range(len(rb.ACTIONS))
    finally:
        env.close()
