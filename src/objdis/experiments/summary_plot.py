"""Eval's summary picture, drawn with OpenCV (no plotting library): the rates PU, SR and SRwD with
their 95 % intervals as bars, and SR per ordered category pair as a grid (source rows, destination
columns; grey where the run had no episode of that pair)."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pandas as pd

from objdis import formats
from objdis.sim.objects import CATEGORIES

FONT = cv2.FONT_HERSHEY_SIMPLEX
INK, GRID, EMPTY, WHITE = (30, 30, 30), (200, 200, 200), (215, 215, 215), (255, 255, 255)
BAR_COLOURS = {"PU": (90, 140, 210), "SR": (70, 170, 90), "SRwD": (230, 150, 40)}  # RGB
CELL = 22  # px of one pair cell
HEIGHT = 400


def _text(img, s: str, org: tuple[int, int], scale: float = 0.45, colour=INK, thick: int = 1,
          align: str = "left") -> None:
    (w, h), _ = cv2.getTextSize(s, FONT, scale, thick)
    x, y = org
    if align == "center":
        x -= w // 2
    elif align == "right":
        x -= w
    cv2.putText(img, s, (int(x), int(y)), FONT, scale, colour, thick, cv2.LINE_AA)


def _rate_bars(summary: pd.Series, width: int = 330) -> np.ndarray:
    img = np.full((HEIGHT, width, 3), 255, np.uint8)
    x0, x1, y0, y1 = 46, width - 12, 50, HEIGHT - 52  # plot area: y0 = 100 %, y1 = 0 %
    _text(img, "rates (95% CI)", (width // 2, 24), 0.55, align="center")
    for p in range(0, 101, 20):
        y = int(round(y1 - (y1 - y0) * p / 100))
        cv2.line(img, (x0, y), (x1, y), GRID, 1)
        _text(img, f"{p}", (x0 - 6, y + 4), 0.4, align="right")
    slot = (x1 - x0) / len(BAR_COLOURS)
    for i, (m, colour) in enumerate(BAR_COLOURS.items()):
        cx = int(x0 + slot * (i + 0.5))
        mean, lo, hi = (float(summary.get(f"{m}{k}", math.nan)) for k in ("_mean", "_ci95_low", "_ci95_high"))
        _text(img, m, (cx, y1 + 20), 0.5, align="center")
        _text(img, formats.percent(mean), (cx, y1 + 40), 0.45, align="center")
        if math.isnan(mean):
            continue
        top = int(round(y1 - (y1 - y0) * mean / 100))
        cv2.rectangle(img, (int(cx - slot * 0.3), top), (int(cx + slot * 0.3), y1), colour, -1)
        if not (math.isnan(lo) or math.isnan(hi)):
            ylo, yhi = (int(round(y1 - (y1 - y0) * v / 100)) for v in (lo, hi))
            cv2.line(img, (cx, ylo), (cx, yhi), INK, 1)
            for y in (ylo, yhi):
                cv2.line(img, (cx - 6, y), (cx + 6, y), INK, 1)
    cv2.line(img, (x0, y1), (x1, y1), INK, 1)
    return img


def _sr_colour(sr: float) -> tuple[int, int, int]:
    """0 -> red, 0.5 -> yellow, 1 -> green (RGB)."""
    r = 220 if sr < 0.5 else int(220 - 150 * (sr - 0.5) * 2)
    g = int(70 + 120 * min(1.0, sr * 2))
    return r, g, 70


def _pair_grid(episodes: pd.DataFrame, categories: tuple[str, ...] = CATEGORIES) -> np.ndarray:
    n = len(categories)
    left, top = 92, 96
    width, height = left + n * CELL + 16, max(HEIGHT, top + n * CELL + 30)
    img = np.full((height, width, 3), 255, np.uint8)
    _text(img, "SR per pair (source row, destination column)", (width // 2, 24), 0.5, align="center")
    sr = episodes.groupby(["source", "destination"])["SR"].mean() if len(episodes) else pd.Series(dtype=float)
    for i, s in enumerate(categories):
        _text(img, s, (left - 6, top + i * CELL + 15), 0.38, align="right")
        for j, d in enumerate(categories):
            x, y = left + j * CELL, top + i * CELL
            v = sr.get((s, d), math.nan)
            colour = EMPTY if (s == d or math.isnan(v)) else _sr_colour(float(v))
            cv2.rectangle(img, (x, y), (x + CELL - 2, y + CELL - 2), colour, -1)
    for j, d in enumerate(categories):  # destination names, written upwards above their column
        (w, h), _ = cv2.getTextSize(d, FONT, 0.38, 1)
        label = np.full((h + 6, w + 4, 3), 255, np.uint8)
        _text(label, d, (2, h + 2), 0.38)
        label = np.ascontiguousarray(np.rot90(label))
        x = left + j * CELL + (CELL - label.shape[1]) // 2
        y = top - 4 - label.shape[0]
        if y >= 32:
            img[y : y + label.shape[0], x : x + label.shape[1]] = label
    y = top + n * CELL + 8  # legend: the colour ramp, and grey for pairs without an episode
    _text(img, "SR 0%", (left - 6, y + 11), 0.38, align="right")
    ramp = 4 * CELL
    for k in range(ramp):
        cv2.line(img, (left + k, y), (left + k, y + 12), _sr_colour(k / (ramp - 1)), 1)
    _text(img, "100%", (left + ramp + 4, y + 11), 0.38)
    cv2.rectangle(img, (left + ramp + 52, y), (left + ramp + 64, y + 12), EMPTY, -1)
    _text(img, "no episode", (left + ramp + 70, y + 11), 0.38)
    return img


def summary_plot(summary: pd.Series, episodes: pd.DataFrame, title: str) -> np.ndarray:
    """(H, W, 3) uint8 RGB: a title line over the rate bars beside the per-pair SR grid."""
    bars, grid = _rate_bars(summary), _pair_grid(episodes)
    h = max(bars.shape[0], grid.shape[0])
    pad = [np.pad(p, ((0, h - p.shape[0]), (0, 0), (0, 0)), constant_values=255) for p in (bars, grid)]
    body = np.concatenate(pad, axis=1)
    head = np.full((34, body.shape[1], 3), 255, np.uint8)
    _text(head, title, (12, 23), 0.55, thick=1)
    return np.concatenate([head, body], axis=0)


def encode_png(rgb: np.ndarray) -> bytes:
    ok, png = cv2.imencode(".png", np.ascontiguousarray(rgb[..., ::-1]))
    if not ok:
        raise RuntimeError("OpenCV could not encode the summary plot")
    return png.tobytes()
