"""The episode loop: a policy on a list of tasks, one metrics row per episode
(:class:`objdis.task.metrics.EpisodeRecorder`), in this process or spread over spawned workers.

`objdis eval` runs it on the dataset's fixed val/test sets, `objdis curves` on a training run's
snapshots. Episode ``k`` of the list is reset with seed ``seed + k`` and worker ``i``'s policy
is seeded ``seed + i``, so a run is reproducible for a given number of workers (the expert is
deterministic whatever the workers).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace

import numpy as np
import pandas as pd

from objdis.parallel import spawn_pool
from objdis.task.env import EnvConfig, ObjDisEnv
from objdis.task.metrics import EpisodeRecorder
from objdis.task.spec import Task

FREE_CELL_RESOLUTION_M = 0.05  # fine grid the room's free floor is sampled on for the coverage denominator
MAX_CHUNK = 25  # tasks per job at most: consecutive tasks share a kitchen, chunks keep it loaded
RANDOM_PREFIX_STREAM = 11  # the prefix's actions are drawn from default_rng([episode seed, 11])


def reachable_cells(layout, cell: float, fine: float = FREE_CELL_RESOLUTION_M) -> int:
    """Cells of the reward's visited-state grid (``round(x / cell)``, cell = RewardConfig.grid_size, as
    RewardTracker counts them) that hold some reachable base position: the denominator of
    percent_room_visited."""
    ii, jj = np.nonzero(layout.free_region(resolution=fine))
    x0, y0 = layout.room_bounds[0]
    xs, ys = x0 + (jj + 0.5) * fine, y0 + (ii + 0.5) * fine
    cells = {(int(a), int(b)) for a, b in zip(np.round(xs / cell), np.round(ys / cell), strict=True)}
    return max(1, len(cells))


def run_episode(env: ObjDisEnv, policy, task: Task, seed: int, random_prefix: int = 0) -> dict:
    """One episode of ``policy`` on ``task``: its metrics row. With ``random_prefix`` = K, K uniform
    random actions (seeded by ``seed``) come first and the policy takes over from the state they leave
    (the recovery check of imitation learning; the env's max_steps should allow K more steps). The
    row's ep_length and returns include the prefix; ``random_prefix`` is recorded in it."""
    obs, info = env.reset(seed=seed, options={"task": task})
    base = env.unwrapped
    rec = EpisodeRecorder(info, free_cells=reachable_cells(base.scene.layout, base.cfg.reward.grid_size))
    rng = np.random.default_rng([seed, RANDOM_PREFIX_STREAM])

    def row() -> dict:
        return {**rec.result(), "random_prefix": random_prefix} if random_prefix else rec.result()

    for _ in range(random_prefix):
        obs, r, term, trunc, info = env.step(int(rng.integers(env.action_space.n)))
        rec.add(r, info)
        if term or trunc:
            return row()
    policy.reset(env, obs, info)
    while True:
        obs, r, term, trunc, info = env.step(policy.act(obs, info))
        rec.add(r, info)
        if term or trunc:
            return row()


@dataclass(frozen=True)
class TrainedPolicyRef:
    """A trained policy for the episode loop: its file and how it acts (`objdis.policy.agent`)."""

    path: str
    sample: bool = True


def build_env(source, worker: int):
    """The env of a chunk: an `ObjDisEnv` of an EnvConfig, or a policy's env stack (anything with
    `build(index)`, e.g. `objdis.train.env_stack.EnvStack`)."""
    return ObjDisEnv(source) if isinstance(source, EnvConfig) else source.build(worker)


def build_policy(policy, seed: int):
    if isinstance(policy, TrainedPolicyRef):
        from objdis.policy.agent import TrainedAgent

        return TrainedAgent(policy.path, seed, policy.sample)
    from objdis.task.policies import make_policy

    return make_policy(policy, seed)


def rerun_tasks(env_source, policy, tasks: Sequence[Task], seed: int, each: Callable) -> list:
    """Re-run the first tasks of an evaluation in this process, one env and one policy for all of them:
    ``each(env, agent, k, task, seed + k)`` for task k (the seed of task k in `evaluate_tasks`); its results."""
    if not tasks:
        return []
    env = build_env(env_source, 0)
    agent = build_policy(policy, seed)
    try:
        return [each(env, agent, k, task, seed + k) for k, task in enumerate(tasks)]
    finally:
        env.close()


def run_chunk(args: tuple) -> list[tuple[int, dict]]:
    """A chunk of (index, task) pairs in one process (one env, one renderer, one policy): (index, row)
    pairs."""
    env_source, policy_ref, chunk, seed, worker, prefix = args
    env = build_env(env_source, worker)
    policy = build_policy(policy_ref, seed + worker)
    try:
        return [(k, run_episode(env, policy, task, seed + k, prefix)) for k, task in chunk]
    finally:
        env.close()


def run_indexed_chunk(job: tuple[int, tuple]) -> tuple[int, list[tuple[int, dict]]]:
    """(the job's index, run_chunk(job)): so that finished chunks can be kept as they come back."""
    return job[0], run_chunk(job[1])


def chunks(tasks: Sequence[Task], workers: int) -> list[list[tuple[int, Task]]]:
    """The tasks as (index, task) chunks of consecutive tasks (about 4 per worker, <= MAX_CHUNK)."""
    indexed = list(enumerate(tasks))
    size = max(1, min(MAX_CHUNK, len(indexed) // (4 * workers) or 1))
    return [indexed[i : i + size] for i in range(0, len(indexed), size)]


def evaluate_tasks(env_config, policy_name, tasks: Sequence[Task], seed: int = 0,
                   workers: int = 1, on_episodes: Callable[[int], None] | None = None,
                   random_prefix: int = 0, done: dict[int, list] | None = None,
                   on_chunk: Callable[[int, list], None] | None = None) -> pd.DataFrame:
    """Run ``policy_name`` on every task; one row per episode, in task order. ``workers`` > 1 spreads
    chunks over spawned processes (which leave Ctrl-C to this one); ``on_episodes(n)`` is called as
    every n episodes finish (a progress bar). ``random_prefix`` = K: K random actions first, and the
    episode gets K more steps, so the policy keeps its full budget (see run_episode). ``done``: job index ->
    its (index, row) pairs from an interrupted run of the same evaluation (not run again: a chunk's episodes
    and its policy's seed depend only on its index); ``on_chunk(i, pairs)`` as each job finishes."""
    if not tasks:
        raise ValueError("evaluate_tasks needs at least one task")
    if random_prefix:
        if isinstance(env_config, EnvConfig):
            env_config = replace(env_config, max_steps=env_config.max_steps + int(random_prefix))
        else:
            env_config = replace(env_config, env=replace(env_config.env,
                                                         max_steps=env_config.env.max_steps + int(random_prefix)))
    workers = max(1, min(int(workers), len(tasks)))
    done = done or {}
    jobs = [(i, (env_config, policy_name, c, int(seed), i, int(random_prefix)))
            for i, c in enumerate(chunks(tasks, workers)) if i not in done]
    rows: list[tuple[int, dict]] = [kr for part in done.values() for kr in part]
    if on_episodes and rows:
        on_episodes(len(rows))

    def finished(i: int, part: list) -> None:
        rows.extend(part)
        if on_chunk:
            on_chunk(i, part)
        if on_episodes:
            on_episodes(len(part))

    if workers == 1:
        for job in jobs:
            finished(*run_indexed_chunk(job))
    elif jobs:
        with spawn_pool(min(workers, len(jobs))) as pool:
            for i, part in pool.imap_unordered(run_indexed_chunk, jobs):
                finished(i, part)
    return pd.DataFrame([row for _, row in sorted(rows, key=lambda kr: kr[0])])
