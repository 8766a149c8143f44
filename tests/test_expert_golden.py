"""The expert's labels, replayed: a fixed set of episodes (tiny and full kitchens, the expert's label taken
with probability 0.7, a random action otherwise, so the re-planning after a deviation is in them too) whose
actions and labels were recorded once (``python tests/test_expert_golden.py`` writes them). Any change that
is meant to make the expert or the world cheaper (caches, plans kept) must give the same labels, action for
action."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest

from objdis.sim import robot as rb
from objdis.task.env import EnvConfig
from objdis.task.factory import create_env

GOLDEN = Path(__file__).parent / "golden" / "expert_labels.json"
P_EXPERT = 0.7
EPISODES = ({"kitchen_size": "tiny", "seed": 101}, {"kitchen_size": "tiny", "seed": 102},
            {"kitchen_size": "tiny", "seed": 103}, {"kitchen_size": "full", "seed": 7},
            {"kitchen_size": "full", "seed": 8})


def make_env(kitchen_size: str):
    return create_env(EnvConfig(kitchen_size=kitchen_size, width=32, height=32, sensors=("rgb",),
                                expert_labels=True))


def record(kitchen_size: str, seed: int) -> dict:
    """One episode from ``seed``: the actions taken and the label before each and after the last."""
    env = make_env(kitchen_size)
    rng = np.random.default_rng(seed)
    try:
        _, info = env.reset(seed=seed)
        labels, actions = [int(info["expert_action"])], []
        while True:
            a = labels[-1] if rng.random() < P_EXPERT else int(rng.integers(len(rb.ACTIONS)))
            _, _, term, trunc, info = env.step(a)
            actions.append(a)
            labels.append(int(info["expert_action"]))
            if term or trunc:
                return {"kitchen_size": kitchen_size, "seed": seed, "actions": actions, "labels": labels,
                        "success": bool(info["success"])}
    finally:
        env.close()


def replay(episode: dict) -> list[int]:
    env = make_env(episode["kitchen_size"])
    try:
        _, info = env.reset(seed=episode["seed"])
        labels = [int(info["expert_action"])]
        for a in episode["actions"]:
            _, _, term, trunc, info = env.step(a)
            labels.append(int(info["expert_action"]))
            if term or trunc:
                break
        return labels
    finally:
        env.close()


@pytest.mark.parametrize("index", range(len(EPISODES)))
def test_the_expert_gives_the_recorded_labels(index):
    episode = json.loads(GOLDEN.read_text())["episodes"][index]
    assert {k: episode[k] for k in ("kitchen_size", "seed")} == EPISODES[index]
    labels = replay(episode)
    first = next((t for t, (a, b) in enumerate(zip(labels, episode["labels"], strict=False)) if a != b), None)
    assert first is None and len(labels) == len(episode["labels"]), (
        f"episode {index}: the labels differ from step {first} on (of {len(episode['labels'])})")


def test_the_recorded_episodes_deviate_and_replan():
    episodes = json.loads(GOLDEN.read_text())["episodes"]
    deviations = sum(a != b for e in episodes for a, b in zip(e["actions"], e["labels"], strict=False))
    assert deviations >= 20 and sum(len(e["actions"]) for e in episodes) >= 400
    assert any(e["success"] for e in episodes)


if __name__ == "__main__":  # (re)record: only when the expert's behaviour is meant to change
    out = {"p_expert": P_EXPERT, "episodes": [record(**e) for e in EPISODES]}
    GOLDEN.write_text(json.dumps(out) + "\n")
    print(f"wrote {GOLDEN}: " + ", ".join(f"{len(e['actions'])} steps ({'success' if e['success'] else 'no'})"
                                         for e in out["episodes"]), file=sys.stderr)
