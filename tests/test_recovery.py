"""eval.random_prefix: K random actions, then the policy takes over with its full budget."""

from __future__ import annotations

from objdis.task.env import EnvConfig
from objdis.train.evaluate import evaluate_tasks


def tasks_of_a_tiny_kitchen(n: int):
    from objdis.task.env import ObjDisEnv

    env = ObjDisEnv(EnvConfig(kitchen_size="tiny", width=32, height=32))
    try:
        out = []
        for seed in range(n):
            env.reset(seed=1000 + seed)
            out.append(env.task)
        return out
    finally:
        env.close()


def test_the_expert_takes_over_after_random_actions():
    cfg = EnvConfig(kitchen_size="tiny", width=32, height=32)
    tasks = tasks_of_a_tiny_kitchen(2)
    plain = evaluate_tasks(cfg, "expert", tasks, seed=0)
    after = evaluate_tasks(cfg, "expert", tasks, seed=0, random_prefix=10)
    assert (after["random_prefix"] == 10).all() and "random_prefix" not in plain
    assert (after["ep_length"] >= 10).all()
    # the prefix changes the episodes, and the expert still gets 200 steps of its own
    assert not after["ep_length"].equals(plain["ep_length"])
    assert (after["ep_length"] <= 210).all()


def test_the_noisy_expert_takes_random_actions_and_re_plans():
    """eval.expert_noise: with p = 0 the expert's own episodes; with p = 0.25 other ones, still solved (its labels
    lead back after a random action)."""
    from objdis.task.policies import NoisyExpert

    cfg = EnvConfig(kitchen_size="tiny", width=32, height=32)
    tasks = tasks_of_a_tiny_kitchen(3)
    plain = evaluate_tasks(cfg, "expert", tasks, seed=0)
    same = evaluate_tasks(cfg, NoisyExpert(0.0), tasks, seed=0)
    noisy = evaluate_tasks(cfg, NoisyExpert(0.25), tasks, seed=0)
    assert same["ep_length"].tolist() == plain["ep_length"].tolist()
    assert noisy["ep_length"].tolist() != plain["ep_length"].tolist()
    assert noisy["SR"].sum() >= 2, noisy[["SR", "ep_length"]]

