"""Segmenter training runs side by side (`objdis diagnose seg-curves`): each run's validation after every
epoch, read from its ``metrics.csv`` (written by `objdis train-seg`), as one table and one plot.

The issue's comparison, pretrained trunks against the same recipe from scratch, is two runs here:
``runs=pretrained:outputs/train-seg/cpu-lite0,scratch:outputs/train-seg/cpu-lite0-scratch``. The plot has
three panels by epoch: val mean IoU (the pairs as the trainer scores them), the miss rate and the false-alarm
rate, with the issue's targets drawn in where it sets one.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from objdis.experiments.charts import caption, line_chart, side_by_side

METRICS_FILE = "metrics.csv"
COLUMNS = ("epoch", "frames", "seconds", "train_loss", "mean_iou", "miss_rate_pct", "false_alarm_pct")
TARGET_FALSE_ALARM_PCT = 5.0  # the perception issue's bar for the seg test split's absent pairs


def read_run(folder: str | Path) -> pd.DataFrame:
    """The run's metrics.csv (one row per finished epoch); ValueError saying what to do when it is missing or
    is no segmenter run's."""
    path = Path(folder) / METRICS_FILE
    if not path.is_file():
        raise ValueError(f"{path} does not exist: name a train-seg run folder (train_seg.out) with a finished epoch")
    table = pd.read_csv(path)
    missing = [c for c in COLUMNS if c not in table.columns]
    if missing or table.empty:
        raise ValueError(f"{path} is not a segmenter run's metrics (missing columns {missing} or no epoch): "
                         "name a train-seg run folder")
    return table[list(COLUMNS)]


def curves(runs: dict[str, str | Path]) -> pd.DataFrame:
    """One row per (run, epoch): the label, the folder and the run's metrics."""
    parts = []
    for label, folder in runs.items():
        t = read_run(folder)
        t.insert(0, "folder", str(folder))
        t.insert(0, "run", label)
        parts.append(t)
    return pd.concat(parts, ignore_index=True)


def summary_lines(table: pd.DataFrame) -> list[str]:
    """A line per run: its epochs, its best val IoU (at which epoch) and its last epoch's numbers."""
    lines = []
    for label, t in table.groupby("run", sort=False):
        best = t.loc[t["mean_iou"].idxmax()]
        last = t.iloc[-1]
        lines.append(f"{label}: {len(t)} epochs, best val IoU {best['mean_iou']:.3f} at epoch {int(best['epoch'])}; "
                     f"epoch {int(last['epoch'])}: IoU {last['mean_iou']:.3f}, miss {last['miss_rate_pct']:.1f}%, "
                     f"false alarms {last['false_alarm_pct']:.1f}%, {last['seconds'] / 60:.0f} min trained")
    return lines


def plot(table: pd.DataFrame, title: str) -> np.ndarray:
    """(H, W, 3) uint8: val IoU, miss % and false-alarm % against epoch, a line per run."""
    def series(column: str) -> dict:
        return {label: (t["epoch"].to_numpy(), t[column].to_numpy()) for label, t in table.groupby("run", sort=False)}

    fa = series("false_alarm_pct")
    fa[f"target {TARGET_FALSE_ALARM_PCT:g}%"] = (table["epoch"].agg(["min", "max"]).to_numpy(),
                                                 np.full(2, TARGET_FALSE_ALARM_PCT))
    panels = [line_chart("val mean IoU", series("mean_iou"), "epoch", 0.0, 1.0),
              line_chart("val miss rate %", series("miss_rate_pct"), "epoch", 0.0, 100.0),
              line_chart("val false alarms % (absent pairs)", fa, "epoch", 0.0, 100.0)]
    img = side_by_side(panels)
    return np.concatenate([caption(title, img.shape[1]), img], 0)
