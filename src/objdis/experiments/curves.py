"""Learning curves of training runs: the student's own success, measured by evaluating the run's snapshots
(``train_policy.snapshot_frames``) on a fixed task set, beside the trainer's metrics.csv (for imitation its
"recent success" is the teacher-forced episodes', not the student's).

`objdis curves runs=[<run folder>, ...] labels=[...] split=test episodes=50` writes ``curves.csv`` (one row
per run and snapshot: frames, PU / SR / SRwD with 95% intervals) and ``curves.png`` (the student's SR and PU
against frames with their 95% intervals, and each run's training loss).

:func:`learning_curves` draws the curves of the runs' metrics.csv alone (success, return and loss against
frames; the agents table's learning_curves.png), one panel per metric, one line per run.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from objdis.experiments.charts import line_chart, side_by_side
from objdis.task.metrics import summarize

CURVES = (("success_recent", "success (last 100 episodes, as run)", 1.0),  # imitation: the expert runs a beta share
          ("return_recent", "return (last 100 episodes)", None),
          ("accuracy", "agreement with the expert's labels", 1.0),  # imitation runs only
          ("loss", "loss", None))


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


def column(t: pd.DataFrame, name: str) -> np.ndarray:
    return t[name].to_numpy(float) if name in t else np.full(len(t), np.nan)


def curves_picture(table: pd.DataFrame, runs: dict[str, Path], title: str) -> np.ndarray:
    """The snapshots' SR and PU (%) against frames, each point with its 95% interval, and the training loss."""
    panels = []
    for m in ("SR", "PU"):
        series, intervals = {}, {}
        for label, g in table.groupby("run", sort=False):
            series[label] = (g["frames"].to_numpy(float), g[f"{m}_mean"].to_numpy(float))
            intervals[label] = (column(g, f"{m}_ci95_low"), column(g, f"{m}_ci95_high"))
        panels.append(line_chart(f"{title}: {m} (%) of the snapshots, 95% intervals", series, "frames", 0.0, 100.0,
                                 intervals=intervals))
    loss = {}
    for label, run in runs.items():
        m = pd.read_csv(Path(run) / "metrics.csv")
        loss[label] = (m["frames"].to_numpy(float), pd.to_numeric(m["loss"], errors="coerce").to_numpy(float))
    return side_by_side([*panels, line_chart(f"{title}: training loss", loss, "frames")])


def learning_curves(runs: dict[str, str | Path], title: str = "") -> np.ndarray:
    """One panel per curve (success, return, the imitation runs' agreement with the expert, loss vs frames) that
    some run logs, a line per run (label -> run folder, or its metrics.csv under another name)."""
    tables = {label: pd.read_csv(Path(run) if Path(run).suffix == ".csv" else Path(run) / "metrics.csv")
              for label, run in runs.items()}
    panels = []
    for key, name, top in CURVES:
        series = {label: (t["frames"].to_numpy(float), pd.to_numeric(t[key], errors="coerce").to_numpy(float))
                  for label, t in tables.items() if key in t}
        if series:
            panels.append(line_chart(f"{title}{': ' if title else ''}{name}", series, "frames",
                                     y_min=0.0 if top else None, y_max=top))
    return side_by_side(panels)
