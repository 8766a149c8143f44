"""Learning curves of training runs: the student's own success, measured by evaluating the run's snapshots
(``train_policy.snapshot_frames``) on a fixed task set, beside the trainer's metrics.csv (for imitation its
"recent success" is the teacher-forced episodes', not the student's).

`objdis curves runs=[<run folder>, ...] labels=[...] split=test episodes=50` writes ``curves.csv`` (one row
per run and snapshot: frames, PU / SR / SRwD with 95% intervals) and ``curves.png`` (the student's SR
against frames, and each run's training loss).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from objdis.experiments.bar_chart import side_by_side
from objdis.experiments.line_chart import line_chart
from objdis.task.metrics import summarize


def snapshots(run: Path) -> list[tuple[int, Path]]:
    files = sorted((run / "snapshots").glob("policy_*.pt"))
    out = [(int(f.stem.split("_")[1]), f) for f in files]
    if (run / "policy.pt").is_file():
        from objdis.policy import checkpoint

        frames = int(checkpoint.read(run / "policy.pt")["frames"])
        if not out or out[-1][0] != frames:
            out.append((frames, run / "policy.pt"))
    return out


def evaluate_snapshots(stack_for, runs: dict[str, Path], tasks, seed: int, workers: int, on_done=None) -> pd.DataFrame:
    """``stack_for(header) -> env stack``; one summary row per (run, snapshot)."""
    from objdis.policy import checkpoint
    from objdis.train.evaluate import TrainedPolicyRef, evaluate_tasks

    rows = []
    for label, run in runs.items():
        for frames, path in snapshots(Path(run)):
            _, header = checkpoint.load(path)
            df = evaluate_tasks(stack_for(header), TrainedPolicyRef(str(path)), tasks, seed=seed, workers=workers)
            summary = summarize(df).iloc[0]
            rows.append({"run": label, "frames": frames, "trainer": header["trainer"], "file": str(path),
                         **{k: summary[k] for k in summary.index if k.split("_")[0] in ("PU", "SR", "SRwD", "n")
                            or k == "ep_length_mean"}})
            if on_done is not None:
                on_done(rows[-1])
    return pd.DataFrame(rows)


def curves_picture(table: pd.DataFrame, runs: dict[str, Path], title: str) -> np.ndarray:
    sr = {label: (g["frames"].to_numpy(float), g["SR_mean"].to_numpy(float)) for label, g in table.groupby("run", sort=False)}
    pu = {label: (g["frames"].to_numpy(float), g["PU_mean"].to_numpy(float)) for label, g in table.groupby("run", sort=False)}
    loss = {}
    for label, run in runs.items():
        m = pd.read_csv(Path(run) / "metrics.csv")
        loss[label] = (m["frames"].to_numpy(float), pd.to_numeric(m["loss"], errors="coerce").to_numpy(float))
    return side_by_side([line_chart(f"{title}: SR (%) of the snapshots", sr, "frames", 0.0, 100.0),
                         line_chart(f"{title}: PU (%) of the snapshots", pu, "frames", 0.0, 100.0),
                         line_chart(f"{title}: training loss", loss, "frames")])
