"""Layer 1-2: the env refuses what a hostile user passes it, with one clear error each, never a half-reset env."""

from __future__ import annotations

import math

import numpy as np
import pytest

from objdis.sim import robot as rb
from objdis.task.env import EnvConfig, ObjDisEnv
from objdis.task.spec import AgentPose, Placement, Task

TINY = dict(kitchen_size="tiny", width=32, height=32)
SCENE = 18  # a tiny train kitchen: room (-1.52, -1.62) .. (1.52, 1.62), walls 2.5 m high


@pytest.fixture(scope="module")
def env():
    e = ObjDisEnv(EnvConfig(**TINY))
    e.reset(seed=0)
    yield e
    e.close()


def good_task(**kw) -> dict:
    spawn = (-0.4433, -0.5405)
    d = {"scene": SCENE, "source": "Apple", "destination": "Pot",
         "agent": {"x": spawn[0], "y": spawn[1], "yaw": 90.0, "horizon": 30.0}}
    d.update(kw)
    return d


# ------------------------------------------------------------------ actions
@pytest.mark.parametrize("action", [3.7, 10.9, 3.0, "3", None, math.nan, np.float32(2.0), True, [3], np.array([3])])
def test_a_non_integer_action_is_a_type_error_naming_the_space(env, action):
    env.reset(seed=0)
    with pytest.raises(TypeError, match=r"Discrete\(11\)"):
        env.step(action)


@pytest.mark.parametrize("action", [11, -1, 100, np.int64(11)])
def test_an_action_out_of_range_is_a_value_error_naming_the_space(env, action):
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"Discrete\(11\)"):
        env.step(action)


@pytest.mark.parametrize("action", [3, np.int64(3), np.int8(3), np.array(3), np.uint8(3)])
def test_integer_actions_of_any_integer_type_are_taken(env, action):
    env.reset(seed=0)
    *_, info = env.step(action)
    assert info["action"] == rb.ACTIONS[3]


# ------------------------------------------------------------------ tasks
BAD_TASKS = [
    ("a string", "MyTask", "must be a Task or a dict"),
    ("no source", {"scene": SCENE, "destination": "Pot"}, r"missing field\(s\) \['source'\]"),
    ("unknown field", good_task(colour="red"), r"unknown field\(s\) \['colour'\]"),
    ("fractional scene", good_task(scene=12.5), "unknown scene id 12.5"),
    ("scene as text", good_task(scene="12"), "unknown scene id '12'"),
    ("scene that does not exist", good_task(scene=31), "unknown scene id 31"),
    ("scene true", good_task(scene=True), "unknown scene id True"),
    ("unknown category", good_task(source="Banana"), "unknown source category"),
    ("same categories", good_task(destination="Apple"), "must differ"),
    ("agent as a list", good_task(agent=[0.0, 0.0, 0.0]), "agent must be a dict"),
    ("agent missing yaw", good_task(agent={"x": 0.0, "y": 0.0}), r"missing key\(s\) \['yaw'\]"),
    ("agent nan", good_task(agent={"x": math.nan, "y": 0.0, "yaw": 0.0}), "must be finite"),
    ("agent text", good_task(agent={"x": "0", "y": 0.0, "yaw": 0.0}), "agent.x must be a number"),
    ("horizon 120", good_task(agent={"x": 0.0, "y": 0.0, "yaw": 0.0, "horizon": 120.0}), "horizon must be in"),
    ("placement without position", good_task(source_placement={"pos": [0, 0, 1]}), r"missing key\(s\) \['position'\]"),
    ("placement of 2 numbers", good_task(source_placement={"position": [0.0, 1.0]}), "position must be 3 numbers"),
    ("placement nan", good_task(source_placement={"position": [0.0, math.nan, 1.0]}), "must be finite"),
    ("placement inf", good_task(destination_placement={"position": [0.0, 0.0, math.inf]}), "must be finite"),
    ("placement text", good_task(source_placement={"position": ["0", 0, 1]}), "position must be 3 numbers"),
    ("zero quat", good_task(source_placement={"position": [0, 0, 1], "quat": [0, 0, 0, 0]}), "must be a rotation"),
    ("placement as a number", good_task(source_placement=3), "source_placement must be a dict"),
    ("task id a number", good_task(task_id=7), "task_id must be a string"),
]


@pytest.mark.parametrize("name,task,needle", BAD_TASKS, ids=[b[0] for b in BAD_TASKS])
def test_a_malformed_task_is_one_value_error(env, name, task, needle):
    with pytest.raises(ValueError, match=needle):
        Task.from_dict(task)
    with pytest.raises(ValueError, match=needle):
        env.reset(seed=0, options={"task": task})


NOT_IN_KITCHEN = [
    ("agent 100 m outside the room", good_task(agent={"x": 100.0, "y": 0.0, "yaw": 0.0}), "not inside the room"),
    ("agent half through the wall", good_task(agent={"x": 1.45, "y": 0.0, "yaw": 0.0}), "not inside the room"),
    ("placement underground", good_task(source_placement={"position": [0.0, 0.0, -0.1]}), "not in the room"),
    ("placement outside", good_task(destination_placement={"position": [5.0, 0.0, 1.0]}), "not in the room"),
    ("placement above the walls", good_task(source_placement={"position": [0.0, 0.0, 9.0]}), "not in the room"),
]


@pytest.mark.parametrize("name,task,needle", NOT_IN_KITCHEN, ids=[b[0] for b in NOT_IN_KITCHEN])
def test_a_task_that_does_not_fit_its_kitchen_is_refused_at_reset(env, name, task, needle):
    Task.from_dict(task)  # well-formed: only the kitchen says it is wrong
    with pytest.raises(ValueError, match=needle):
        env.reset(seed=0, options={"task": task})


def test_an_agent_inside_furniture_is_refused(env):
    env.reset(seed=0, options={"task": good_task()})
    table = env.scene.layout.structure("table").boxes[0].center
    with pytest.raises(ValueError, match="collides with"):
        env.reset(seed=0, options={"task": good_task(agent={"x": table[0], "y": table[1], "yaw": 0.0})})


def test_task_objects_take_tuples_lists_and_numpy_numbers():
    t = Task.from_dict(good_task(source_placement={"position": np.array([0.1, 0.2, 1.0]), "quat": (1, 0, 0, 0)}))
    assert t.source_placement == Placement((0.1, 0.2, 1.0), (1.0, 0.0, 0.0, 0.0))
    assert Task(np.int64(SCENE), "Apple", "Pot", agent=AgentPose(np.float64(0.1), 0.2, 0.0)).scene == SCENE
    assert Task.from_dict(Task(SCENE, "Apple", "Pot").to_dict()) == Task(SCENE, "Apple", "Pot")


def test_unknown_reset_options_are_refused(env):
    with pytest.raises(ValueError, match=r"unknown reset option\(s\) \['tsak'\]"):
        env.reset(seed=0, options={"tsak": good_task()})
    with pytest.raises(TypeError, match="reset options must be a dict"):
        env.reset(seed=0, options=["task"])


# ------------------------------------------------------------------ the episode's state after a failure
def test_step_before_any_reset_and_after_a_failed_one_says_call_reset():
    e = ObjDisEnv(EnvConfig(**TINY))
    try:
        with pytest.raises(RuntimeError, match=r"call reset\(\)"):
            e.step(0)
        e.reset(seed=0)
        e.step(0)
        with pytest.raises(ValueError):
            e.reset(seed=0, options={"task": good_task(agent={"x": 100.0, "y": 0.0, "yaw": 0.0})})
        with pytest.raises(RuntimeError, match=r"call reset\(\)"):
            e.step(0)
        with pytest.raises(RuntimeError, match=r"call reset\(\)"):
            e.expert_view()
        e.reset(seed=0)  # and a good reset makes it usable again
        e.step(0)
    finally:
        e.close()


def test_bad_env_configs_are_value_errors():
    with pytest.raises(ValueError, match="unknown sensor"):
        EnvConfig(sensors=("rgb", "lidar"))
    with pytest.raises(ValueError, match="listed twice"):
        EnvConfig(sensors=("rgb", "rgb"))
    with pytest.raises(ValueError, match="need queries_dir"):
        EnvConfig(sensors=("rgb", "query_source"))
    with pytest.raises(ValueError, match="no query sensor is listed"):
        EnvConfig(queries_dir="data/queries")
    for bad in (0, -5, 64.5, "abc", True):
        with pytest.raises(ValueError, match="width: must be a positive integer"):
            EnvConfig(width=bad)
    with pytest.raises(ValueError, match="max_steps"):
        EnvConfig(max_steps=0)
