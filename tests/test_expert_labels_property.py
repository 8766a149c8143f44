"""Whatever drives the robot, env.step and the expert's labels never raise.

Episodes in tiny kitchens where each action is the expert's label with probability p_expert and
uniform random otherwise, with expert labels on. The fast layer runs a sample; the slow layer
200 mixed + 50 random-only episodes.
"""

from __future__ import annotations

import numpy as np
import pytest

from objdis.sim import robot as rb
from objdis.task.env import EnvConfig
from objdis.task.factory import create_env

N_ACTIONS = len(rb.ACTIONS)


def drive(n_episodes: int, p_expert: float, seed: int) -> dict:
    """Run episodes; every label must be a valid action. Returns counts (episodes, steps, successes)."""
    env = create_env(EnvConfig(kitchen_size="tiny", width=32, height=32, sensors=("rgb",), expert_labels=True))
    rng = np.random.default_rng(seed)
    steps = successes = 0
    try:
        for ep in range(n_episodes):
            obs, info = env.reset(seed=seed * 100_000 + ep)
            while True:
                label = info["expert_action"]
                assert isinstance(label, int) and 0 <= label < N_ACTIONS, label
                a = label if rng.random() < p_expert else int(rng.integers(N_ACTIONS))
                obs, r, term, trunc, info = env.step(a)
                steps += 1
                if term or trunc:
                    successes += bool(info["success"])
                    break
    finally:
        env.close()
    return {"episodes": n_episodes, "steps": steps, "successes": successes}


def test_mixed_expert_and_random_actions_never_raise():
    out = drive(6, p_expert=0.5, seed=1)
    assert out["steps"] >= 6 * 20


def test_random_actions_with_expert_labels_never_raise():
    out = drive(2, p_expert=0.0, seed=2)
    assert out["steps"] == 2 * 200  # random actions never succeed in 200 steps here


@pytest.mark.slow
def test_issue_11_property_200_mixed_and_50_random_episodes():
    drive(200, p_expert=0.5, seed=11)
    drive(50, p_expert=0.0, seed=12)
