"""The original m-VOLE reward, one switch and one weight per term.

| term (info key)              | paper / original                         | default |
|------------------------------|------------------------------------------|---------|
| reward_step                  | every step                               | -0.01   |
| reward_failed_action         | the simulator refused the action         | -0.03   |
| reward_pickup                | source picked up (once)                  | +5      |
| reward_success               | episode success                          | +10     |
| reward_hand_to_source        | (prev - cur) hand->source distance,      | x1      |
|                              | 0 when prev > 2 m                        |         |
| reward_source_to_destination | (prev - cur) source->destination dist.,  | x1      |
|                              | 0 when prev > 2 m                        |         |
| reward_new_state             | agent cell (0.25 m grid) not visited yet,| +0.1    |
|                              | only while the current target is unseen  |         |
| reward_object_observed       | first sight of source / destination      | +1 each |
|                              | within 1.5 m (once each)                 |         |

The paper's reward-ablation table switches off "exploration" (new_state), "arm control"
(hand_to_source, source_to_destination) and "object visibility" (object_observed).
No disturbance penalty (as in the original). The original multiplied the stored last distance:
a bug, not reproduced.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

TERMS = (
    "step",
    "failed_action",
    "pickup",
    "success",
    "hand_to_source",
    "source_to_destination",
    "new_state",
    "object_observed",
)


@dataclass(frozen=True)
class RewardConfig:
    """The original m-VOLE reward (conf: reward=original); each term has a weight and a use_ switch (the reward
    ablation's reward=no_exploration | no_arm_control | no_visibility switch groups of them off)."""

    step: float = -0.01
    failed_action: float = -0.03
    pickup: float = 5.0
    success: float = 10.0
    hand_to_source: float = 1.0  # weight of the distance shaping
    source_to_destination: float = 1.0
    new_state: float = 0.1
    object_observed: float = 1.0
    use_step: bool = True
    use_failed_action: bool = True
    use_pickup: bool = True
    use_success: bool = True
    use_hand_to_source: bool = True
    use_source_to_destination: bool = True
    use_new_state: bool = True
    use_object_observed: bool = True
    shaping_max_distance: float = 2.0  # shaping pays nothing when the previous distance was larger
    grid_size: float = 0.25  # cell size of the visited-state map
    observe_distance: float = 1.5  # horizontal agent-object distance for "object observed"


@dataclass
class StepFacts:
    """What the reward needs to know about one step."""

    action_failed: bool
    picked_up_now: bool
    success: bool
    hand_to_source: float
    source_to_destination: float
    agent_xy: tuple[float, float]
    held: bool
    source_seen_near: bool  # source visible and within observe_distance this step
    destination_seen_near: bool


class RewardTracker:
    """Per-episode state of the reward (previous distances, visited cells, what was observed)."""

    def __init__(self, cfg: RewardConfig, first: StepFacts):
        self.cfg = cfg
        self.prev_hand_to_source = first.hand_to_source
        self.prev_source_to_destination = first.source_to_destination
        self.visited = {self._cell(first.agent_xy)}
        self.source_observed = first.source_seen_near
        self.destination_observed = first.destination_seen_near

    def _cell(self, xy) -> tuple[int, int]:
        return (int(np.round(xy[0] / self.cfg.grid_size)), int(np.round(xy[1] / self.cfg.grid_size)))

    def _shaping(self, prev: float, cur: float) -> float:
        return 0.0 if prev > self.cfg.shaping_max_distance else prev - cur

    def step(self, f: StepFacts) -> dict[str, float]:
        """The reward terms of one step (keys reward_<term>); their sum is the reward."""
        c = self.cfg
        t = dict.fromkeys(TERMS, 0.0)
        t["step"] = c.step
        t["failed_action"] = c.failed_action if f.action_failed else 0.0
        t["pickup"] = c.pickup if f.picked_up_now else 0.0
        t["success"] = c.success if f.success else 0.0
        t["hand_to_source"] = c.hand_to_source * self._shaping(self.prev_hand_to_source, f.hand_to_source)
        t["source_to_destination"] = c.source_to_destination * self._shaping(
            self.prev_source_to_destination, f.source_to_destination
        )
        observed = 0.0
        if f.source_seen_near and not self.source_observed:
            self.source_observed = True
            observed += c.object_observed
        if f.destination_seen_near and not self.destination_observed:
            self.destination_observed = True
            observed += c.object_observed
        # Exploration: paid while the current target has not been seen yet (this step included).
        target_unseen = (not f.held and not self.source_observed) or (f.held and not self.destination_observed)
        cell = self._cell(f.agent_xy)
        if cell not in self.visited:
            self.visited.add(cell)
            if target_unseen:
                t["new_state"] = c.new_state
        t["object_observed"] = observed
        self.prev_hand_to_source = f.hand_to_source
        self.prev_source_to_destination = f.source_to_destination
        out = {}
        for k in TERMS:
            out[f"reward_{k}"] = float(t[k]) if getattr(c, f"use_{k}") else 0.0
        return out
