"""Line charts drawn with OpenCV (no plotting library here), and the learning curves of training runs: success,
return and loss against frames from each run's metrics.csv.

`objdis curves runs=[a,b] labels=[A,B] out=curves.png` (or `learning_curves(...)`): one panel per metric,
one line per run.
"""

from __future__ import annotations

import math
from pathlib import Path

import cv2
import numpy as np
import pandas as pd

from objdis.experiments.bar_chart import (
    GRID,
    INK,
    LEGEND_ROW,
    PALETTE,
    draw_legend,
    legend_layout,
    side_by_side,
    text,
)

CURVES = (("success_recent", "success (last 100 episodes, as run)", 1.0),  # imitation: the expert runs a beta share
          ("return_recent", "return (last 100 episodes)", None),
          ("accuracy", "agreement with the expert's labels", 1.0),  # imitation runs only
          ("loss", "loss", None))


def _nice_max(v: float) -> float:
    if not v > 0 or math.isnan(v):
        return 1.0
    e = 10 ** math.floor(math.log10(v))
    for m in (1, 2, 2.5, 5, 10):
        if v <= m * e:
            return m * e
    return 10 * e


def line_chart(title: str, series: dict[str, tuple[np.ndarray, np.ndarray]], x_label: str, y_min: float | None = None,
               y_max: float | None = None, width: int = 460, height: int = 320,
               intervals: dict[str, tuple[np.ndarray, np.ndarray]] | None = None) -> np.ndarray:
    """(height, width, 3) uint8 RGB: a line per series (x, y), axes with 5 ticks each, a legend (wrapped into
    as many rows as it needs; the image grows by those rows, the plot keeps its size). ``intervals``: per series
    label, the (low, high) of each point (a 95% interval), drawn as a whisker with caps at the point's x."""
    intervals = intervals or {}
    x0, x1 = 56, width - 12
    legend, rows = legend_layout(series, x0, x1, 0.34)
    extra = LEGEND_ROW * (rows - 1)
    height += extra
    img = np.full((height, width, 3), 255, np.uint8)
    y0, y1 = 44 + extra, height - 40
    text(img, title, (width // 2, 18), 0.48, align="center")
    xs = [x for x, _ in series.values() if len(x)]
    ys = [y[np.isfinite(y)] for _, y in series.values() if len(y)]
    ys += [v[np.isfinite(v)] for band in intervals.values() for v in band if len(v)]
    xmax = _nice_max(max((float(np.max(x)) for x in xs), default=1.0))
    lo = min((float(np.min(y)) for y in ys if len(y)), default=0.0) if y_min is None else y_min
    hi = max((float(np.max(y)) for y in ys if len(y)), default=1.0) if y_max is None else y_max
    lo = min(lo, 0.0) if y_min is None else lo
    hi = _nice_max(hi) if y_max is None and hi > 0 else (hi if hi > lo else lo + 1.0)

    def px(x, y):
        return (int(round(x0 + (x1 - x0) * x / xmax)), int(round(y1 - (y1 - y0) * (y - lo) / (hi - lo))))

    for k in range(6):
        yv = lo + (hi - lo) * k / 5
        _, yy = px(0, yv)
        cv2.line(img, (x0, yy), (x1, yy), GRID, 1)
        text(img, f"{yv:.3g}", (x0 - 4, yy + 4), 0.33, align="right")
        xv = xmax * k / 5
        xx, _ = px(xv, lo)
        text(img, f"{xv / 1000:.0f}k" if xmax >= 5000 else f"{xv:g}", (xx, y1 + 14), 0.33, align="center")
    cv2.rectangle(img, (x0, y0), (x1, y1), INK, 1)
    text(img, x_label, (x1, height - 8), 0.35, align="right")
    for j, (label, (x, y)) in enumerate(series.items()):
        colour = PALETTE[j % len(PALETTE)]
        ok = np.isfinite(y)
        pts = np.array([px(a, b) for a, b in zip(x[ok], y[ok], strict=True)], np.int32)
        for xv, a, b in zip(x, *intervals.get(label, ((), ())), strict=False):
            if np.isfinite(xv) and np.isfinite(a) and np.isfinite(b):
                (xx, ya), (_, yb) = px(xv, max(a, lo)), px(xv, min(b, hi))
                cv2.line(img, (xx, ya), (xx, yb), colour, 1)
                for yy in (ya, yb):
                    cv2.line(img, (xx - 4, yy), (xx + 4, yy), colour, 1)
        if len(pts) > 1:
            cv2.polylines(img, [pts], False, colour, 2, cv2.LINE_AA)
        elif len(pts) == 1:
            cv2.circle(img, tuple(int(v) for v in pts[0]), 3, colour, -1)
    draw_legend(img, list(series), legend, 28, 0.34)
    return img


def learning_curves(runs: dict[str, str | Path], title: str = "") -> np.ndarray:
    """One panel per curve (success, return, the imitation runs' agreement with the expert, loss vs frames) that
    some run logs, a line per run (label -> run folder, or its metrics.csv under another name)."""
    tables = {label: pd.read_csv(Path(run) if Path(run).suffix == ".csv" else Path(run) / "metrics.csv")
              for label, run in runs.items()}
    panels = []
    for key, name, top in CURVES:
        series = {label: (t["frames"].to_numpy(float), pd.to_numeric(t[key], errors="coerce").to_numpy(float))
                  for label, t in tables.items() if key in t}
        if not series:
            continue
        panels.append(line_chart(f"{title}{': ' if title else ''}{name}", series, "frames",
                                 y_min=0.0 if top else None, y_max=top))
    return side_by_side(panels)
