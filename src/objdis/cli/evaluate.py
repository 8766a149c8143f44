"""`objdis eval policy=random|expert split=val|test`: the fixed task set, per-episode and summary CSVs."""

from __future__ import annotations

import multiprocessing as mp
import time

import numpy as np
import pandas as pd
import typer
from tqdm import tqdm

from objdis.config import load_config
from objdis.errors import UserError
from objdis.runs import atomic_write_text, make_run_dir


def reachable_cells(layout, cell: float = 0.25, fine: float = 0.05) -> int:
    """Cells of the reward's visited-state grid (round(x / 0.25), as RewardTracker) that hold some
    reachable base position: the denominator of percent_room_visited."""
    ii, jj = np.nonzero(layout.free_region(resolution=fine))
    x0, y0 = layout.room_bounds[0]
    xs, ys = x0 + (jj + 0.5) * fine, y0 + (ii + 0.5) * fine
    cells = {(int(a), int(b)) for a, b in zip(np.round(xs / cell), np.round(ys / cell), strict=True)}
    return max(1, len(cells))


def _episodes(args) -> list[dict]:
    """Run a chunk of tasks in one process (one env, one renderer)."""
    overrides, tasks, policy_name, seed, worker = args
    from objdis.task.make import make_env
    from objdis.task.metrics import EpisodeRecorder
    from objdis.task.policies import make_policy

    cfg = load_config(overrides)
    env = make_env(cfg)
    policy = make_policy(policy_name, seed + worker)
    rows = []
    try:
        for k, task in tasks:
            obs, info = env.reset(seed=seed + k, options={"task": task})
            free_cells = reachable_cells(env.scene.layout)
            rec = EpisodeRecorder(info, free_cells=free_cells)
            policy.reset(env, obs, info)
            while True:
                obs, r, term, trunc, info = env.step(policy.act(obs, info))
                rec.add(r, info)
                if term or trunc:
                    break
            rows.append(rec.result())
    finally:
        env.close()
    return rows


def run_eval(overrides: list[str]) -> None:
    from objdis.task.dataset import load_tasks
    from objdis.task.metrics import summarize
    from objdis.task.policies import make_policy

    cfg = load_config(overrides)
    e = cfg.eval
    make_policy(str(e.policy))  # validates the name before any work
    if e.split not in ("val", "test"):
        raise UserError(f"eval.split must be val or test, not {e.split!r}")
    try:
        tasks = load_tasks(cfg.dataset.out, e.split)
    except (ValueError, FileNotFoundError) as err:
        raise UserError(str(err)) from None
    if e.episodes is not None:
        tasks = tasks[: int(e.episodes)]
    run = make_run_dir(cfg, f"eval-{e.policy}-{e.split}")
    indexed = list(enumerate(tasks))
    n = max(1, min(int(e.workers), len(indexed)))
    # consecutive tasks share a kitchen: chunks of them keep each worker's kitchen loaded
    size = max(1, min(25, len(indexed) // (4 * n) or 1))
    chunks = [indexed[i : i + size] for i in range(0, len(indexed), size)]
    args = [(list(overrides), c, str(e.policy), int(cfg.seed), i) for i, c in enumerate(chunks)]
    t0 = time.time()
    rows: list[dict] = []
    bar = tqdm(total=len(indexed), desc=f"eval {e.policy} on {e.split} ({n} workers)", unit="ep")
    if n == 1:
        for a in args:
            rows += _episodes(a)
            bar.update(len(a[1]))
    else:
        with mp.get_context("spawn").Pool(n) as pool:
            for part in pool.imap_unordered(_episodes, args):
                rows += part
                bar.update(len(part))
    bar.close()
    df = pd.DataFrame(rows).sort_values("task_id").reset_index(drop=True)
    atomic_write_text(run / "episodes.csv", df.to_csv(index=False))
    summary = summarize(df)
    summary.insert(0, "policy", str(e.policy))
    summary.insert(1, "split", str(e.split))
    atomic_write_text(run / "summary.csv", summary.to_csv(index=False))
    atomic_write_text(run / "summary_by_pair.csv", summarize(df, by="pair").to_csv(index=False))
    s = summary.iloc[0]
    typer.echo(f"{e.policy} on {e.split}: {len(df)} episodes in {time.time() - t0:.0f} s | "
               f"PU {s.PU_mean:.1f}%  SR {s.SR_mean:.1f}% [{s.SR_ci95_low:.1f}, {s.SR_ci95_high:.1f}]  "
               f"SRwD {s.SRwD_mean:.1f}% [{s.SRwD_ci95_low:.1f}, {s.SRwD_ci95_high:.1f}]  "
               f"EpLen {s.ep_length_mean:.1f}")
    typer.echo(f"wrote {run / 'episodes.csv'}, {run / 'summary.csv'}, {run / 'summary_by_pair.csv'}")
