"""Policies that need no training, behind one interface: `reset(env, obs, info)`, `act(obs, info)`.

| name   | what                                                                         |
|--------|------------------------------------------------------------------------------|
| random | uniform over the 11 actions (the paper's floor), or a fixed action mix       |
| expert | the privileged scripted planner (`objdis.task.expert`): a teacher and a check |

`NoisyExpert(p)` (`objdis eval policy=expert eval.expert_noise=p`): the expert with each action uniformly
random with probability p, re-planning after each (DAgger's resync): how well its labels lead back from the
states a learner's slips leave.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from objdis.errors import UserError
from objdis.sim.robot import ACTION_INDEX, ACTIONS
from objdis.task.expert import Expert

# Driving-heavy random actions (so a short random run explores); the other 8 actions share the rest.
# `objdis bench env` uses it as its "expert-like" mix: the expert mostly drives, then moves the arm.
DRIVING_MIX = {"MoveAhead": 0.4, "RotateLeft": 0.15, "RotateRight": 0.15}


def action_probabilities(mix: Mapping[str, float]) -> np.ndarray:
    """(11,) probabilities: the named actions' given shares, the rest split evenly what is left."""
    bad = [a for a in mix if a not in ACTION_INDEX]
    if bad:
        raise ValueError(f"unknown action(s) {bad}; valid: {', '.join(ACTIONS)}")
    rest = 1.0 - sum(mix.values())
    others = len(ACTIONS) - len(mix)
    if rest < -1e-9 or (others == 0 and abs(rest) > 1e-9) or any(p < 0 for p in mix.values()):
        raise ValueError(f"an action mix's shares must be >= 0 and sum to at most 1, got {dict(mix)}")
    p = np.full(len(ACTIONS), max(rest, 0.0) / others if others else 0.0)
    for a, share in mix.items():
        p[ACTION_INDEX[a]] = share
    return p / p.sum()


class RandomPolicy:
    """Random actions: uniform (mix None), or drawn with `action_probabilities(mix)`."""

    def __init__(self, seed: int = 0, mix: Mapping[str, float] | None = None):
        self.rng = np.random.default_rng(seed)
        self.p = None if mix is None else action_probabilities(mix)

    def reset(self, env, obs, info) -> None:
        pass

    def act(self, obs=None, info=None) -> int:
        if self.p is None:
            return int(self.rng.integers(len(ACTIONS)))
        return int(self.rng.choice(len(ACTIONS), p=self.p))


class ExpertPolicy:
    """The expert, reading the episode through the env's read-only `expert_view()`."""

    def __init__(self, seed: int = 0):
        self.expert = Expert()
        self.view = None

    def reset(self, env, obs, info) -> None:
        self.view = env.unwrapped.expert_view()
        self.expert.reset(self.view)

    def act(self, obs, info) -> int:
        return self.expert.act(self.view)


@dataclass(frozen=True)
class NoisyExpert:
    """A picklable reference to `NoisyExpertPolicy` (what evaluation's worker processes build)."""

    noise: float

    def __str__(self) -> str:
        return f"expert-noise{self.noise:g}"


class NoisyExpertPolicy(ExpertPolicy):
    """The expert, each action replaced by a uniform random one with probability ``noise``."""

    def __init__(self, seed: int = 0, noise: float = 0.0):
        super().__init__(seed)
        self.rng = np.random.default_rng(seed)
        self.noise = float(noise)
        self.taken: int | None = None

    def reset(self, env, obs, info) -> None:
        super().reset(env, obs, info)
        self.taken = None

    def act(self, obs, info) -> int:
        label = self.expert.label_after(self.taken, self.view)  # re-plans when the last action was not its own
        self.taken = int(self.rng.integers(len(ACTIONS))) if self.rng.random() < self.noise else label
        return self.taken


POLICIES = {"random": RandomPolicy, "expert": ExpertPolicy}


def make_policy(name, seed: int = 0):
    """A policy by name (random | expert), or a `NoisyExpert` reference."""
    if isinstance(name, NoisyExpert):
        return NoisyExpertPolicy(seed, name.noise)
    if name not in POLICIES:
        raise UserError(f"unknown policy {name!r}; valid: {', '.join(POLICIES)} "
                        "(trained models come with train-policy)")
    return POLICIES[name](seed)
