"""Layer 1-3: the ObjDis-v0 contract (spaces, checker, determinism, registration, reward terms, info)."""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import objdis.task  # noqa: F401  (registers ObjDis-v0)
from objdis.sim import robot as rb
from objdis.sim.world import DISTURBANCE_M
from objdis.task.env import DEFAULT_SENSORS, EnvConfig, ObjDisEnv
from objdis.task.spec import AgentPose, Task

TINY = dict(kitchen_size="tiny", width=48, height=48)
ALL_CAMERA = DEFAULT_SENSORS + ("rgb_gripper_free",)


def tiny_env(**kw) -> ObjDisEnv:
    return ObjDisEnv(EnvConfig(**{**TINY, **kw}))


def rollout(env, seed, n, task=None):
    obs, info = env.reset(seed=seed, options=None if task is None else {"task": task})
    rng = np.random.default_rng(seed)
    out = [(obs, 0.0, info)]
    for _ in range(n):
        obs, r, term, trunc, info = env.step(int(rng.integers(11)))
        out.append((obs, r, info))
        if term or trunc:
            break
    return out


def assert_same_rollouts(ra, rb_):
    assert len(ra) == len(rb_)
    for (oa, ra_, ia), (ob, rb2, ib) in zip(ra, rb_, strict=True):
        assert ra_ == rb2
        assert oa.keys() == ob.keys() and ia.keys() == ib.keys()
        for k in oa:
            np.testing.assert_array_equal(oa[k], ob[k], err_msg=k)
        for k in ia:
            if isinstance(ia[k], dict):
                assert ia[k].keys() == ib[k].keys()
                for n in ia[k]:
                    np.testing.assert_array_equal(ia[k][n], ib[k][n], err_msg=f"{k}.{n}")
            elif isinstance(ia[k], np.ndarray):
                np.testing.assert_array_equal(ia[k], ib[k], err_msg=k)
            else:
                assert ia[k] == ib[k], k


def test_env_checker_passes_with_warnings_as_errors():
    env = tiny_env(sensors=ALL_CAMERA)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            check_env(env, skip_render_check=True)
    finally:
        env.close()


def test_registered_id_makes_the_env_and_honours_max_steps():
    env = gym.make("ObjDis-v0", kitchen_size="tiny", max_steps=300, width=32, height=32, sensors=("pickup",))
    try:
        env.reset(seed=3)
        assert env.unwrapped.cfg.max_steps == 300
        turn = rb.ACTION_INDEX["RotateLeft"]  # turning on the spot never succeeds
        for t in range(1, 301):
            _, _, term, trunc, info = env.step(turn)
            assert not term
            assert trunc == (t == 300), t
        assert info["step"] == 300
    finally:
        env.close()


def test_same_seed_same_episode():
    a, b = tiny_env(), tiny_env()
    try:
        assert_same_rollouts(rollout(a, 11, 25), rollout(b, 11, 25))
    finally:
        a.close()
        b.close()


def test_a_kitchen_visited_again_gives_the_episode_a_fresh_env_gives():
    """The env keeps kitchens loaded (world + renderer): nothing of an earlier episode may leak."""
    fresh, reused = tiny_env(), tiny_env()
    try:
        first = rollout(reused, 1004, 40)  # picks a kitchen, moves things in it
        for seed in (1, 2, 3):  # other kitchens
            rollout(reused, seed, 5)
        again = rollout(reused, 1004, 40)
        assert_same_rollouts(first, again)
        assert_same_rollouts(rollout(fresh, 1004, 40), again)
        assert len(reused.kitchens) >= 2
    finally:
        fresh.close()
        reused.close()


def test_reward_is_the_sum_of_its_terms_obs_are_fresh_and_disturbance_is_the_worlds():
    env = tiny_env()
    try:
        steps = rollout(env, 5, 40)
        assert env.world.moved_objects() == list(steps[-1][2]["moved_objects"])
    finally:
        env.close()
    for _, r, info in steps[1:]:
        terms = {k: v for k, v in info.items() if k.startswith("reward_")}
        assert len(terms) == 8
        assert r == pytest.approx(sum(terms.values()), abs=1e-12)
        assert info["source"] not in info["moved_objects"] and info["destination"] not in info["moved_objects"]
        assert (info["disturbance"] > DISTURBANCE_M) == bool(info["moved_objects"])
    assert not np.shares_memory(steps[1][0]["rgb"], steps[2][0]["rgb"])
    assert all(np.isfinite(o["depth"]).all() for o, _, _ in steps)


def test_task_options_place_agent_and_objects():
    env = tiny_env()
    try:
        env.reset(seed=0)
        layout = env.scene.layout
        x, y, yaw = layout.agent_spawn
        src = layout.object("Apple")
        task = Task(env.scene.scene_id, "Apple", "Pot", agent=AgentPose(x, y, 90.0, 30.0))
        obs, info = env.reset(seed=1, options={"task": task.to_dict()})
        assert info["agent_pose"][:3] == pytest.approx([x, y, 90.0])
        np.testing.assert_allclose(info["source_position"][:2], src.pos[:2], atol=0.02)
        assert obs["pickup"][0] == 0 and obs["arm_pointnav"].shape == (3,)
        assert obs["relative_agent_pose"] == pytest.approx(np.zeros(6))
        # a MoveAhead (the way is clear from the spawn point) shows up in the relative pose: 0.2 m forward (z)
        obs, *_, info = env.step(rb.ACTION_INDEX["MoveAhead"])
        assert info["action_success"]
        assert obs["relative_agent_pose"][2] == pytest.approx(0.2, abs=1e-6)
    finally:
        env.close()


def test_last_frames_are_this_steps_renders_read_only():
    env = tiny_env()
    try:
        obs, _ = env.reset(seed=2)
        frames = env.last_frames
        np.testing.assert_array_equal(frames["rgb"], obs["rgb"])
        np.testing.assert_array_equal(frames["segmentation"], obs["segmentation"])
        with pytest.raises(TypeError):
            frames["rgb"] = None
        obs, *_ = env.step(rb.ACTION_INDEX["RotateLeft"])
        np.testing.assert_array_equal(env.last_frames["rgb"], obs["rgb"])
    finally:
        env.close()


def test_render_shows_ego_and_topdown():
    env = ObjDisEnv(EnvConfig(**TINY), render_mode="rgb_array")
    try:
        env.reset(seed=4)
        img = env.render()
    finally:
        env.close()
    assert img.ndim == 3 and img.shape[1] > img.shape[0] and img.dtype == np.uint8


@pytest.fixture(scope="module")
def tiny_data(tmp_path_factory):
    """A tiny task dataset and query bank, generated once for this module (a few seconds)."""
    from objdis.cli.gen_dataset import run_gen_dataset

    root = tmp_path_factory.mktemp("data")
    run_gen_dataset(["profile=tiny", f"dataset.out={root / 'tasks'}"])
    run_gen_dataset(["profile=tiny", "dataset=queries", f"dataset.out={root / 'queries'}"])
    return root


def test_training_tasks_come_from_the_dataset_with_query_images(tiny_data):
    from objdis.task.dataset import TaskSampler

    sensors = DEFAULT_SENSORS + ("query_source", "query_destination")
    env = ObjDisEnv(EnvConfig(**TINY, sensors=sensors, dataset_dir=str(tiny_data / "tasks"),
                              queries_dir=str(tiny_data / "queries")))
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            check_env(env, skip_render_check=True)
        sampler = TaskSampler(tiny_data / "tasks", "train")
        obs, info = env.reset(seed=7)
        kd = sampler.kitchen(env.task.scene)
        pool = kd.positions(env.task.source)
        assert np.min(np.linalg.norm(pool - np.asarray(env.task.source_placement.position), axis=1)) < 1e-6
        assert obs["query_source"].shape == (224, 224, 3) and obs["query_source"].std() > 5
        assert not np.array_equal(obs["query_source"], obs["query_destination"])
    finally:
        env.close()


@pytest.mark.parametrize("with_dataset", [False, True])
def test_loading_the_split_kitchens_first_leaves_the_episodes_as_they_were(tiny_tasks, with_dataset):
    """ObjDisEnv.load_split_kitchens (the bench's warm start): the split's kitchens loaded, renderers made, and
    the same seeded episodes as an env that loads them on demand (no random number drawn)."""
    cfg = EnvConfig(kitchen_size="tiny", width=32, height=32, sensors=("rgb",),
                    dataset_dir=str(tiny_tasks) if with_dataset else None)
    cold, warm = ObjDisEnv(cfg), ObjDisEnv(cfg)
    try:
        loaded = warm.load_split_kitchens()
        assert loaded >= 1 and len(warm.kitchens) == loaded and len(cold.kitchens) == 0
        for seed in (3, 4):
            a, b = cold.reset(seed=seed)[1], warm.reset(seed=seed)[1]
            assert cold.task == warm.task and a["task_id"] == b["task_id"]
        assert len(warm.kitchens) == loaded  # nothing loaded at reset
    finally:
        cold.close()
        warm.close()
