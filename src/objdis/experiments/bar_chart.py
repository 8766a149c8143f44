"""Grouped bar charts drawn with OpenCV (the project has no plotting library): one panel per call, panels
put side by side by :func:`side_by_side`."""

from __future__ import annotations

import math

import cv2
import numpy as np

FONT = cv2.FONT_HERSHEY_SIMPLEX
INK, GRID, WHITE = (30, 30, 30), (210, 210, 210), (255, 255, 255)
PALETTE = ((70, 120, 200), (230, 140, 40), (70, 170, 90), (200, 70, 70), (140, 100, 190),  # RGB: ten that
           (140, 90, 70), (220, 120, 190), (120, 120, 120), (180, 180, 40), (40, 180, 200))  # tell apart
LEGEND_ROW = 14  # px a legend row takes


def text(img, s: str, org, scale: float = 0.42, colour=INK, align: str = "left", thick: int = 1) -> None:
    (w, _), _ = cv2.getTextSize(s, FONT, scale, thick)
    x, y = org
    x = x - w // 2 if align == "center" else x - w if align == "right" else x
    cv2.putText(img, s, (int(x), int(y)), FONT, scale, colour, thick, cv2.LINE_AA)


def legend_layout(names, x0: int, x1: int, scale: float) -> tuple[list[tuple[int, int]], int]:
    """(x, row) of each legend entry (a swatch, then its name), wrapped into rows between x0 and x1, and the
    number of rows (at least 1)."""
    out, lx, row = [], x0, 0
    for name in names:
        (w, _), _ = cv2.getTextSize(name, FONT, scale, 1)
        if lx > x0 and lx + 14 + w > x1:
            lx, row = x0, row + 1
        out.append((lx, row))
        lx += w + 28
    return out, row + 1


def draw_legend(img, names, layout: list[tuple[int, int]], top: int, scale: float) -> None:
    """The swatches (PALETTE's colours, in order) and names of :func:`legend_layout`'s entries, the first row's
    swatch from y = top to its name's baseline at top + 9."""
    for j, (name, (lx, row)) in enumerate(zip(names, layout, strict=True)):
        y = top + LEGEND_ROW * row
        cv2.rectangle(img, (lx, y), (lx + 10, y + 9), PALETTE[j % len(PALETTE)], -1)
        text(img, name, (lx + 14, y + 9), scale)


def grouped_bars(title: str, groups: list[str], series: dict[str, list[float]], y_max: float,
                 y_label: str = "", reference: tuple[float, str] | None = None, width: int = 560,
                 height: int = 380) -> np.ndarray:
    """(height, width, 3) uint8 RGB: for each group a bar per series (NaN: no bar), a legend, an optional
    dashed reference line with its label (e.g. the paper's number). The legend wraps into as many rows as it
    needs, and the group names (written upwards under their bars) get the room their longest needs: the image
    grows by both, the plot keeps its size."""
    x0, x1 = 48, width - 10
    layout, rows = legend_layout(series, x0, x1, 0.36)
    extra = LEGEND_ROW * (rows - 1)
    longest = max((cv2.getTextSize(g, FONT, 0.36, 1)[0][0] for g in groups), default=0) + 4
    below = max(78, longest + 8)
    height += extra + below - 78
    img = np.full((height, width, 3), 255, np.uint8)
    y0, y1 = 44 + extra, height - below
    text(img, title, (width // 2, 20), 0.5, align="center")
    for k in range(6):
        v = y_max * k / 5
        y = int(round(y1 - (y1 - y0) * k / 5))
        cv2.line(img, (x0, y), (x1, y), GRID, 1)
        text(img, f"{v:g}", (x0 - 4, y + 4), 0.35, align="right")
    if y_label:
        text(img, y_label, (4, y0 - 10), 0.35)
    n, m = len(groups), max(len(series), 1)
    slot = (x1 - x0) / max(n, 1)
    bar = slot * 0.8 / m
    for j, values in enumerate(series.values()):
        colour = PALETTE[j % len(PALETTE)]
        for i, v in enumerate(values):
            if v is None or (isinstance(v, float) and math.isnan(v)):
                continue
            left = x0 + i * slot + slot * 0.1 + j * bar
            top = y1 - (y1 - y0) * min(max(v / y_max, 0.0), 1.0)
            cv2.rectangle(img, (int(left), int(top)), (int(left + bar) - 1, y1), colour, -1)
    for i, g in enumerate(groups):
        cx = int(x0 + (i + 0.5) * slot)
        label = np.full((18, longest, 3), 255, np.uint8)
        text(label, g, (longest - 2, 13), 0.36, align="right")
        rot = cv2.rotate(label, cv2.ROTATE_90_COUNTERCLOCKWISE)  # (longest, 18): the name's end at the top
        left = min(max(cx - 9, 0), width - 18)
        img[y1 + 4:y1 + 4 + longest, left:left + 18] = np.minimum(img[y1 + 4:y1 + 4 + longest, left:left + 18], rot)
    if reference is not None:
        v, label = reference
        y = int(round(y1 - (y1 - y0) * min(v / y_max, 1.0)))
        for x in range(x0, x1, 12):
            cv2.line(img, (x, y), (min(x + 6, x1), y), INK, 1)
        text(img, label, (x1 - 2, y - 4), 0.36, align="right")
    draw_legend(img, list(series), layout, 28, 0.36)
    return img


def side_by_side(panels: list[np.ndarray]) -> np.ndarray:
    h = max(p.shape[0] for p in panels)
    padded = [np.pad(p, ((0, h - p.shape[0]), (0, 0), (0, 0)), constant_values=255) for p in panels]
    return np.concatenate(padded, axis=1)


def one_above_another(panels: list[np.ndarray]) -> np.ndarray:
    w = max(p.shape[1] for p in panels)
    padded = [np.pad(p, ((0, 0), (0, w - p.shape[1]), (0, 0)), constant_values=255) for p in panels]
    return np.concatenate(padded, axis=0)
