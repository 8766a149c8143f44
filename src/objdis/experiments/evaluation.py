"""A policy's evaluation on a fixed task set, written to a run folder: the episode loop
(:mod:`objdis.train.evaluate`), then

| file                 | contents                                                          |
|----------------------|-------------------------------------------------------------------|
| episodes.csv         | one row per episode (columns: objdis.task.metrics)                |
| summary.csv          | one row: policy, split, the means and 95 % intervals              |
| summary_by_pair.csv  | the same per source->destination pair                             |
| summary.png          | the rates with their 95% intervals and SR per pair (matplotlib)   |

An interrupted evaluation goes on where it stopped when run again (objdis.experiments.partial_eval).
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import pandas as pd
from tqdm import tqdm

from objdis import formats
from objdis.experiments.charts import summary_plot
from objdis.experiments.partial_eval import ChunkStore, evaluation_key
from objdis.media import write_png
from objdis.runs import atomic_write_text
from objdis.task.metrics import summarize
from objdis.task.spec import Task
from objdis.train.evaluate import evaluate_tasks

FILES = ("episodes.csv", "summary.csv", "summary_by_pair.csv", "summary.png")


@dataclass
class EvalReport:
    episodes: pd.DataFrame
    summary: pd.Series  # the one overall row of summary.csv
    files: list[Path]
    seconds: float
    resumed: int = 0  # episodes taken from an interrupted run of the same evaluation (not run again)

    def line(self) -> str:
        """The console line: rates with 95 % intervals, episode length, time."""
        s = self.summary
        return (f"{s.policy} on {s.split}: {int(s.n)} episodes in {formats.seconds(self.seconds)} | "
                f"PU {formats.percent(s.PU_mean)}  SR {formats.rate_ci(s.SR_mean, s.SR_ci95_low, s.SR_ci95_high)}  "
                f"SRwD {formats.rate_ci(s.SRwD_mean, s.SRwD_ci95_low, s.SRwD_ci95_high)}  "
                f"EpLen {formats.fixed(s.ep_length_mean, 1)}"
                + (f" ({self.resumed} episodes from the interrupted run)" if self.resumed else ""))


STRIP_FRAMES = 6


def evaluate_policy(env_config, policy, split: str, tasks: Sequence[Task], run: Path,
                    seed: int = 0, workers: int = 1, progress: bool = True, random_prefix: int = 0,
                    name: str | None = None, videos: int = 0, video_height: int = 224, paths: int = 0) -> EvalReport:
    """Run ``policy`` (random | expert, or a `TrainedPolicyRef`) on ``tasks`` (the fixed set of ``split``)
    in the env of ``env_config`` (an EnvConfig, or a trained policy's EnvStack) and write FILES into
    ``run``; ``name`` labels the rows (default: the policy's name). ``videos`` = K: the first K tasks are run
    once more (same task and seed, in this process) and drawn: ``episode_<k>.mp4`` with the egocentric
    views, the estimate (yellow cross) and the predicted mask when there is one, and the top-down map.
    ``paths`` = K: the first K tasks re-run for their true and believed paths (objdis.experiments.paths)."""
    name = name or str(policy)
    t0 = time.perf_counter()
    n = max(1, min(int(workers), len(tasks)))
    store = ChunkStore.for_run(run, evaluation_key(env_config, policy, tasks, seed, n, random_prefix))
    done = store.load()  # an interrupted run of the same evaluation: its finished chunks (partial_eval)
    if done and progress:
        print(f"resuming an interrupted evaluation: {len(done)} finished chunks kept in {store.folder} "
              f"({sum(len(p) for p in done.values())} of {len(tasks)} episodes), the rest runs now")
    bar = tqdm(total=len(tasks), desc=f"eval {name} on {split} ({n} workers)", unit="ep", disable=not progress)
    try:
        df = evaluate_tasks(env_config, policy, tasks, seed=seed, workers=n, on_episodes=bar.update,
                            random_prefix=random_prefix, done=done, on_chunk=store.put)
    finally:
        bar.close()
    seconds = time.perf_counter() - t0
    summary = summarize(df)
    summary.insert(0, "policy", name)
    summary.insert(1, "split", split)
    by_pair = summarize(df, by="pair")
    row = summary.iloc[0]
    files = [atomic_write_text(run / "episodes.csv", df.to_csv(index=False)),
             atomic_write_text(run / "summary.csv", summary.to_csv(index=False)),
             atomic_write_text(run / "summary_by_pair.csv", by_pair.to_csv(index=False))]
    title = f"{name} on {split}: {len(df)} episodes"
    files.append(write_png(run / "summary.png", summary_plot(row, df, title)))
    files += write_videos(env_config, policy, tasks[:videos], run, seed, video_height)
    if paths:
        from objdis.experiments.paths import write_paths

        files += write_paths(env_config, policy, tasks[:paths], run, seed, 2 * video_height)
    store.clear()
    return EvalReport(df, row, files, seconds, resumed=sum(len(p) for p in done.values()))


def write_videos(env_source, policy, tasks: Sequence[Task], run: Path, seed: int, height: int) -> list[Path]:
    """One video per task, re-run in this process (see evaluate_policy), and its strip of STRIP_FRAMES steps
    (episode_<k>.png: the qualitative figure's egocentric frames, masks, estimate and map over time)."""
    from objdis.experiments.demo import record_episode, strip
    from objdis.media import write_video
    from objdis.train.evaluate import rerun_tasks

    def each(env, agent, k, task, task_seed):
        ep = record_episode(env, agent, task, task_seed, height, env.unwrapped.cfg.max_steps)
        path = run / f"episode_{k:03d}.mp4"
        write_video(path, ep.views, 5)
        return [path, write_png(run / f"episode_{k:03d}.png", strip(ep.views, STRIP_FRAMES))]

    return [f for files in rerun_tasks(env_source, policy, tasks, seed, each) for f in files]
