"""Layer 1-2: observations are registered sensors; the env renders each pass once, only when needed."""

from __future__ import annotations

import re
import warnings

import mujoco
import numpy as np
import pytest
from gymnasium import spaces
from gymnasium.utils.env_checker import check_env

import objdis.task.env as env_module
from objdis.sim import robot as rb
from objdis.task.env import DEFAULT_SENSORS, EnvConfig, ObjDisEnv
from objdis.task.sensors import SENSORS, Sensor, StepView, register

TINY = dict(kitchen_size="tiny", width=40, height=32)


def test_the_docstring_table_lists_every_registered_sensor():
    names = re.findall(r"^\| (\w+)\s+\|", env_module.__doc__, flags=re.M)
    assert names[0] == "key"
    assert sorted(names[1:]) == sorted(SENSORS)


def test_the_env_builds_exactly_the_listed_sensors_in_order():
    sensors = ("pickup", "depth", "source_mask")
    env = ObjDisEnv(EnvConfig(**TINY, sensors=sensors))
    try:
        obs, _ = env.reset(seed=1)
        assert list(obs) == list(sensors)
        assert set(env.observation_space.spaces) == set(sensors)
        assert obs["depth"].shape == (32, 40, 1) and obs["source_mask"].shape == (32, 40)
    finally:
        env.close()


@pytest.mark.parametrize("sensors,passes,frames", [
    (DEFAULT_SENSORS, 2, {"rgb", "depth", "segmentation"}),  # rgb + depth in one pass, segmentation
    (DEFAULT_SENSORS + ("rgb_gripper_free",), 3, {"rgb", "depth", "segmentation", "rgb_gripper_free"}),
    (DEFAULT_SENSORS + ("rgb_gripper_free", "depth_gripper_free"), 3,  # the gripper-free pass gives both
     {"rgb", "depth", "segmentation", "rgb_gripper_free", "depth_gripper_free"}),
    (("depth", "pickup"), 2, {"depth", "segmentation"}),
    (("pickup", "arm_pointnav"), 1, {"segmentation"}),  # the masks feed reward and info: always rendered
])
def test_each_render_pass_happens_once_per_step_and_only_when_needed(monkeypatch, sensors, passes, frames):
    env = ObjDisEnv(EnvConfig(**TINY, sensors=sensors))
    calls = []
    real = mujoco.mjr_render

    def counting(*args):
        calls.append(1)
        return real(*args)

    try:
        env.reset(seed=2)
        monkeypatch.setattr(mujoco, "mjr_render", counting)
        for _ in range(3):
            env.step(2)
        assert len(calls) == 3 * passes
        assert set(env.last_frames) == frames
    finally:
        monkeypatch.undo()
        env.close()


def test_a_new_sensor_is_one_class_and_one_config_entry():
    @register
    class HandHeight(Sensor):
        """float32 (1,): the hand's height above the floor (m)."""

        name = "test_hand_height"

        def space(self):
            return spaces.Box(0.0, 3.0, (1,), np.float32)

        def read(self, view: StepView):
            return np.array([view.world.hand_position()[2]], np.float32)

    try:
        env = ObjDisEnv(EnvConfig(**TINY, sensors=("rgb", "test_hand_height")))
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("error")
                check_env(env, skip_render_check=True)
            obs, info = env.reset(seed=3)
            assert obs["test_hand_height"][0] == pytest.approx(info["hand_position"][2], abs=1e-6)
        finally:
            env.close()
    finally:
        del SENSORS["test_hand_height"]


def test_the_registry_refuses_a_second_sensor_of_a_name_and_unknown_renders():
    with pytest.raises(ValueError, match="two sensors named 'rgb'"):
        @register
        class OtherRgb(Sensor):
            name = "rgb"

    with pytest.raises(ValueError, match="unknown render outputs"):
        @register
        class Lidar(Sensor):
            name = "test_lidar"
            renders = frozenset({"lidar"})
    assert "test_lidar" not in SENSORS


def test_sensor_values_are_the_documented_functions_of_the_step():
    env = ObjDisEnv(EnvConfig(**{**TINY, "sensors": (*EnvConfig().sensors, "arm_pointnav_signed")}))
    try:
        obs, info = env.reset(seed=1004)
        rng = np.random.default_rng(0)
        for _ in range(15):
            w, task = env.world, env.task
            st = w.state
            i_src, i_dst = w.object_index[task.source], w.object_index[task.destination]
            np.testing.assert_array_equal(obs["source_mask"], (obs["segmentation"] == i_src + 1).astype(np.uint8))
            np.testing.assert_array_equal(obs["destination_mask"], (obs["segmentation"] == i_dst + 1).astype(np.uint8))
            np.testing.assert_array_equal(obs["depth"][..., 0], np.clip(env.last_frames["depth"], 0, env.zfar))
            hand = rb.world_to_agent(st.x, st.y, st.yaw, info["hand_position"])
            target = info["destination_position"] if info["picked_up"] else info["source_position"]
            signed = rb.world_to_agent(st.x, st.y, st.yaw, target) - hand
            np.testing.assert_allclose(obs["hand_position"], hand, atol=1e-6)
            np.testing.assert_allclose(obs["arm_pointnav"], np.abs(signed), atol=1e-6)
            np.testing.assert_allclose(obs["arm_pointnav_signed"], signed, atol=1e-6)
            assert obs["pickup"][0] == int(info["picked_up"])
            obs, _, term, trunc, info = env.step(int(rng.integers(11)))
            if term or trunc:
                break
    finally:
        env.close()
