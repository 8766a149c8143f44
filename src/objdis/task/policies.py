"""Policies that need no training, behind one interface: `reset(env, obs, info)`, `act(obs, info)`.

| name   | what                                                                         |
|--------|------------------------------------------------------------------------------|
| random | uniform over the 11 actions (the paper's floor)                              |
| expert | the privileged scripted planner (`objdis.task.expert`): a teacher and a check |
"""

from __future__ import annotations

import numpy as np

from objdis.errors import UserError
from objdis.sim.robot import ACTIONS
from objdis.task.expert import Expert, ExpertView


class RandomPolicy:
    def __init__(self, seed: int = 0):
        self.rng = np.random.default_rng(seed)

    def reset(self, env, obs, info) -> None:
        pass

    def act(self, obs, info) -> int:
        return int(self.rng.integers(len(ACTIONS)))


class ExpertPolicy:
    def __init__(self, seed: int = 0):
        self.expert = Expert()
        self.env = None

    def reset(self, env, obs, info) -> None:
        e = env.unwrapped
        self.expert.reset(ExpertView(e.world, e.task, e.scene.layout))

    def act(self, obs, info) -> int:
        return self.expert.act()


POLICIES = {"random": RandomPolicy, "expert": ExpertPolicy}


def make_policy(name: str, seed: int = 0):
    if name not in POLICIES:
        raise UserError(f"unknown policy {name!r}; valid: {', '.join(POLICIES)} (trained models come with train-policy)")
    return POLICIES[name](seed)
