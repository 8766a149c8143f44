"""Layer 2: the reward terms on hand-built step facts (the original's conditions)."""

from __future__ import annotations

import pytest

from objdis.task.reward import TERMS, RewardConfig, RewardTracker, StepFacts


def facts(**kw) -> StepFacts:
    base = dict(action_failed=False, picked_up_now=False, success=False, hand_to_source=1.0,
                source_to_destination=1.5, agent_xy=(0.0, 0.0), held=False, source_seen_near=False,
                destination_seen_near=False)
    return StepFacts(**{**base, **kw})


def test_step_failed_pickup_success_values():
    t = RewardTracker(RewardConfig(), facts())
    r = t.step(facts(action_failed=True))
    assert r["reward_step"] == -0.01 and r["reward_failed_action"] == -0.03
    r = t.step(facts(picked_up_now=True, held=True))
    assert r["reward_pickup"] == 5.0
    r = t.step(facts(success=True, held=True))
    assert r["reward_success"] == 10.0
    assert set(r) == {f"reward_{k}" for k in TERMS}


def test_distance_shaping_and_its_two_metre_cutoff():
    t = RewardTracker(RewardConfig(), facts(hand_to_source=1.0, source_to_destination=2.5))
    r = t.step(facts(hand_to_source=0.8, source_to_destination=2.4))
    assert r["reward_hand_to_source"] == pytest.approx(0.2)
    assert r["reward_source_to_destination"] == 0.0  # previous distance 2.5 m > 2 m
    r = t.step(facts(hand_to_source=0.9, source_to_destination=1.9))
    assert r["reward_hand_to_source"] == pytest.approx(-0.1)
    assert r["reward_source_to_destination"] == 0.0  # previous 2.4 m > 2 m
    r = t.step(facts(hand_to_source=0.9, source_to_destination=1.5))
    assert r["reward_source_to_destination"] == pytest.approx(0.4)


def test_new_state_only_while_the_target_is_unseen_and_once_per_cell():
    t = RewardTracker(RewardConfig(), facts(agent_xy=(0.0, 0.0)))
    assert t.step(facts(agent_xy=(0.25, 0.0)))["reward_new_state"] == 0.1
    assert t.step(facts(agent_xy=(0.0, 0.0)))["reward_new_state"] == 0.0  # visited
    assert t.step(facts(agent_xy=(0.26, 0.02)))["reward_new_state"] == 0.0  # same 0.25 m cell
    r = t.step(facts(agent_xy=(0.5, 0.0), source_seen_near=True))
    assert r["reward_object_observed"] == 1.0
    assert t.step(facts(agent_xy=(0.75, 0.0)))["reward_new_state"] == 0.0  # source seen: no bonus
    # after pickup the bonus returns until the destination is seen
    assert t.step(facts(agent_xy=(1.0, 0.0), held=True))["reward_new_state"] == 0.1
    r = t.step(facts(agent_xy=(1.25, 0.0), held=True, destination_seen_near=True))
    assert r["reward_object_observed"] == 1.0 and r["reward_new_state"] == 0.0
    assert t.step(facts(agent_xy=(1.5, 0.0), held=True, destination_seen_near=True))["reward_object_observed"] == 0.0


def test_each_term_has_a_switch():
    cfg = RewardConfig(use_new_state=False, use_object_observed=False, use_hand_to_source=False,
                       use_source_to_destination=False)
    t = RewardTracker(cfg, facts())
    r = t.step(facts(agent_xy=(1.0, 1.0), source_seen_near=True, hand_to_source=0.5, source_to_destination=1.0))
    assert r["reward_new_state"] == r["reward_object_observed"] == r["reward_hand_to_source"] == 0.0
    assert r["reward_source_to_destination"] == 0.0 and r["reward_step"] == -0.01


def test_unknown_reward_key_is_refused():
    from omegaconf import OmegaConf

    from objdis.config import build
    from objdis.errors import UserError

    with pytest.raises(UserError, match="reward.disturbance"):
        build(RewardConfig, OmegaConf.create({"step": -0.01, "disturbance": -1.0}), "reward")
