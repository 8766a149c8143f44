"""Layer 4: the privileged expert solves fixed tasks of a tiny kitchen, through the 11 actions only."""

from __future__ import annotations

import numpy as np
import pytest

from objdis.sim import robot as rb
from objdis.task.env import EnvConfig, ObjDisEnv
from objdis.task.expert import Expert
from objdis.task.factory import create_env
from objdis.task.spec import AgentPose, Placement, Task


def run(env, task, expert):
    obs, info = env.reset(seed=0, options={"task": task})
    expert.reset(env.expert_view())
    actions = []
    while True:
        a = expert.act()
        assert a in range(len(rb.ACTIONS))
        actions.append(a)
        obs, r, term, trunc, info = env.step(a)
        if term or trunc:
            return info, actions


@pytest.fixture(scope="module")
def env():
    e = ObjDisEnv(EnvConfig(kitchen_size="tiny", width=32, height=32, sensors=("rgb",)))
    yield e
    e.close()


@pytest.mark.parametrize("seed", [1000, 1004, 1008, 1011])
def test_expert_solves_sampled_tasks_of_tiny_kitchens(env, seed):
    env.reset(seed=seed)
    task = env.task
    info, actions = run(env, task, Expert())
    assert info["success"], (task, info["step"])
    assert info["picked_up"] and len(actions) < 200


def test_expert_is_deterministic(env):
    env.reset(seed=1004)
    task = env.task
    a1 = run(env, task, Expert())[1]
    a2 = run(env, task, Expert())[1]
    assert a1 == a2


def test_expert_handles_a_moved_source(env):
    """Placements from a task (not the kitchen's own) are what the expert plans for."""
    env.reset(seed=1000)
    layout = env.scene.layout
    t = env.task
    # swap the source into the destination's old place and vice versa
    sp, dp = layout.object(t.source), layout.object(t.destination)
    task = Task(t.scene, t.source, t.destination,
                source_placement=Placement(tuple(np.add(dp.pos, (0, 0, 0.05))), dp.quat),
                destination_placement=Placement(tuple(np.add(sp.pos, (0, 0, 0.05))), sp.quat),
                agent=AgentPose(*t.agent.__dict__.values()))
    info, _ = run(env, task, Expert())
    assert info["picked_up"]


def test_env_gives_expert_labels_and_following_them_succeeds():
    env = create_env(EnvConfig(kitchen_size="tiny", width=32, height=32, sensors=("rgb",), expert_labels=True))
    try:
        obs, info = env.reset(seed=1004)
        rng = np.random.default_rng(0)
        for t in range(200):
            # DAgger-style: mostly the label, sometimes a random action the expert must recover from
            a = info["expert_action"] if t >= 10 or rng.random() < 0.5 else int(rng.integers(11))
            obs, r, term, trunc, info = env.step(a)
            assert info["expert_action"] in range(11)
            if term or trunc:
                break
        assert info["success"]
    finally:
        env.close()


def test_a_failed_reach_leads_elsewhere(env):
    """Egg in a sink (tiny kitchen, seed 5): the reach fails at the first pose; the retreat must drive to
    another pose (going straight back to reaching livelocks: no pickup in 200 steps),
    lift the wrist clear when it is stuck under the rim, and never repeat a refused turn."""
    env.reset(seed=5)
    assert (env.task.source, env.task.destination) == ("Egg", "Apple")
    info, actions = run(env, env.task, Expert())
    assert info["picked_up"] and info["success"], info["step"]


def _deviate_in(env, expert, phases, wrong) -> tuple[str, int] | None:
    """Follow the expert (through ExpertLabels) until its phase is one of ``phases``, then take the arm action
    ``wrong(label)`` instead of its label: (the phase after the resync, the next label), or None."""
    from objdis.task.wrappers import ExpertLabels

    labelled = ExpertLabels(env)
    labelled.expert = expert
    obs, info = labelled.reset(seed=1004)
    for _ in range(199):
        if expert.phase in phases:
            a = wrong(info["expert_action"])
            if a is None:
                return None
            obs, r, term, trunc, info = labelled.step(a)
            return expert.phase, info["expert_action"]
        obs, r, term, trunc, info = labelled.step(info["expert_action"])
        if term or trunc:
            return None
    return None


def _another_arm_action(label: int) -> int:
    """A wrist step that is not the label (the student's typical slip while reaching)."""
    return next(a for a in (rb.ACTIONS.index("MoveArmXP"), rb.ACTIONS.index("MoveArmXM")) if a != label)


def test_a_wrong_wrist_step_while_reaching_is_corrected_not_answered_by_tucking(env):
    """DAgger's labels after the student's slip: the expert goes on reaching from where the hand is. With
    resume_arm_phase=False it restarts from tucking the arm, so the same state near the source has the label
    "reach" in the expert's own episodes and "go home" after a deviation."""
    from objdis.task.expert import REACH_PHASES, ExpertConfig

    out = _deviate_in(env, Expert(), ("reach_over",), _another_arm_action)
    assert out is not None, "the expert never reached over the source in this task"
    phase, label = out
    assert phase in REACH_PHASES, phase
    old = _deviate_in(env, Expert(ExpertConfig(resume_arm_phase=False)), ("reach_over",), _another_arm_action)
    assert old is not None and old[0] not in REACH_PHASES  # the test tells the two apart


def test_the_expert_recovers_from_random_actions(env):
    """A quarter of the actions uniformly random (labels re-planned after each): the expert still solves the
    task, so its labels off its own path lead somewhere (4 of these 4; 2 with
    resume_arm_phase=False)."""
    from objdis.task.wrappers import ExpertLabels

    labelled = ExpertLabels(env)
    rng = np.random.default_rng(3)
    solved = 0
    for seed in (1000, 1004, 1008, 1011):
        obs, info = labelled.reset(seed=seed)
        while True:
            a = info["expert_action"] if rng.random() < 0.75 else int(rng.integers(len(rb.ACTIONS)))
            obs, r, term, trunc, info = labelled.step(a)
            if term or trunc:
                solved += bool(info["success"])
                break
    assert solved >= 3, solved
