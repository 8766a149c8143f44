"""The expert's labels, replayed: a fixed set of episodes (tiny and full kitchens, the expert's label taken
with probability 0.7, a random action otherwise, so the re-planning after a deviation is in them too) whose
actions and labels were recorded once (``python tests/test_expert_golden.py`` writes them). Any change that
is meant to make the expert or the world cheaper (caches, plans kept) must give the same labels, action for
action."""

from __future__ import annotations

import heapq
import json
import math
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from objdis.sim import robot as rb
from objdis.task.env import EnvConfig
from objdis.task.expert import ExpertConfig
from objdis.task.expert_planner import BASE_ACTIONS, BasePlanner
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


def reference_plan(p: BasePlanner, start: rb.RobotState, target, blocked: set, bad_goals: set):
    """The planner's search written plainly on RobotState objects (rb.apply_action, pose_ok, in_reach): what
    BasePlanner.plan's float arithmetic must reproduce plan for plan."""
    c = p.cfg
    tx, ty = float(target[0]), float(target[1])

    def h(st):
        return max(0.0, math.hypot(st.x - tx, st.y - ty) - c.reach_max) / rb.MOVE_AHEAD_M

    start_key = p.key(start)
    frontier = [(h(start) * c.heuristic_weight, 0, 0, start)]
    parents, g_cost, tie, expansions = {start_key: (None, None)}, {start_key: 0}, 0, 0
    while frontier and expansions < c.max_expansions:
        _, _, g, st = heapq.heappop(frontier)
        k = p.key(st)
        if g > g_cost.get(k, 1 << 30):
            continue
        expansions += 1
        if p.in_reach(st, target) and k not in bad_goals:
            actions = []
            while parents[k][0] is not None:
                k, a = parents[k]
                actions.append(a)
            return actions[::-1]
        for a in BASE_ACTIONS:
            nxt = rb.apply_action(st, a)
            nk = p.key(nxt)
            if (k, a) in blocked:
                continue
            if a == rb.ACTION_INDEX["MoveAhead"]:
                mid = replace(st, x=(st.x + nxt.x) / 2, y=(st.y + nxt.y) / 2)
                if not (p.pose_ok(nxt) and p.pose_ok(mid)):
                    continue
            if g + 1 < g_cost.get(nk, 1 << 30):
                g_cost[nk], parents[nk] = g + 1, (k, a)
                tie += 1
                heapq.heappush(frontier, (g + 1 + c.heuristic_weight * h(nxt), tie, g + 1, nxt))
    return None


def test_the_planner_finds_the_reference_searchs_plans():
    """Starts across a full kitchen, every object as a target, with blocked moves and bad goals taken from the
    first plan (so the search detours), and a budget small enough that some searches give up."""
    env = make_env("full")
    try:
        env.reset(seed=5)
        view = env.unwrapped.expert_view()
        targets = [view.world.object_position(n) for n in view.world.object_names]
        rng = np.random.default_rng(0)
        found = 0
        for budget in (12000, 300):
            planner = BasePlanner(view.layout, ExpertConfig(max_expansions=budget))
            free = np.argwhere(planner.base_free)
            for trial in range(12):
                i, j = free[rng.integers(len(free))]
                x, y = (planner.origin + (np.array([j, i]) + rng.uniform(0, 1, 2)) * planner.cfg.grid).tolist()
                start = rb.RobotState(x, y, float(rng.uniform(-math.pi, math.pi)), 0.4, (0.05, 0.0, 0.2))
                target = targets[trial % len(targets)]
                first = planner.plan(start, target, set(), set())
                assert first == reference_plan(planner, start, target, set(), set())
                if not first:
                    continue
                found += 1
                blocked = {(planner.key(start), first[0])}
                bad = {planner.key(rb.apply_action(start, first[0]))}
                assert planner.plan(start, target, blocked, bad) == reference_plan(planner, start, target, blocked,
                                                                                     bad)
        assert found >= 10
    finally:
        env.close()


def test_a_target_no_pose_can_reach_is_refused_without_a_search_and_the_plans_stay_the_same():
    """Targets anywhere in a full kitchen (many of them deep in counters or walls, where no free floor is within
    the arm's band): BasePlanner.plan, which refuses those at once (goal_possible), gives the reference search's
    plan or None for every one, and the refusals save the search's whole budget."""
    env = make_env("full")
    try:
        env.reset(seed=3)
        view = env.unwrapped.expert_view()
        planner = BasePlanner(view.layout, ExpertConfig(max_expansions=3000))
        (x0, y0), (x1, y1) = view.layout.room_bounds
        free = np.argwhere(planner.base_free)
        rng = np.random.default_rng(1)
        refused = planned = 0
        for _ in range(48):
            i, j = free[rng.integers(len(free))]
            x, y = (planner.origin + (np.array([j, i]) + rng.uniform(0, 1, 2)) * planner.cfg.grid).tolist()
            start = rb.RobotState(x, y, float(rng.uniform(-math.pi, math.pi)), 0.4, (0.05, 0.0, 0.2))
            target = np.array([rng.uniform(x0, x1), rng.uniform(y0, y1), 0.9])
            ours = planner.plan(start, target, set(), set())
            assert ours == reference_plan(planner, start, target, set(), set())
            refused += not planner.goal_possible(start, target)
            planned += ours is not None
        assert refused >= 3 and planned >= 3
    finally:
        env.close()


if __name__ == "__main__":  # (re)record: only when the expert's behaviour is meant to change
    out = {"p_expert": P_EXPERT, "episodes": [record(**e) for e in EPISODES]}
    GOLDEN.write_text(json.dumps(out) + "\n")
    print(f"wrote {GOLDEN}: " + ", ".join(f"{len(e['actions'])} steps ({'success' if e['success'] else 'no'})"
                                         for e in out["episodes"]), file=sys.stderr)
