"""Charts, drawn with matplotlib (the Agg canvas, no pyplot state, its bundled DejaVu Sans font, so a picture
does not depend on the machine's fonts or display): grouped bars, lines against x, and eval's summary.png.

Each returns an RGB (height, width, 3) uint8 image of the size asked for (``objdis.media.write_png`` writes
it); an interval is a 95% interval drawn as a whisker with caps from its low to its high (NaN: none drawn).
"""

from __future__ import annotations

import math
import textwrap

import numpy as np
import pandas as pd
from matplotlib import rc_context
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.colors import LinearSegmentedColormap
from matplotlib.figure import Figure
from matplotlib.ticker import EngFormatter

from objdis import formats
from objdis.sim.objects import CATEGORIES

DPI = 100
STYLE = {"font.family": "sans-serif", "font.sans-serif": ["DejaVu Sans"], "font.size": 8,
         "axes.titlesize": 9, "figure.titlesize": 10, "axes.spines.top": False, "axes.spines.right": False}
PALETTE = ("#4678c8", "#e68c28", "#46aa5a", "#c84646", "#8c64be",  # ten that tell apart
           "#8c5a46", "#dc78be", "#787878", "#b4b428", "#28b4c8")
INK = "#1e1e1e"  # the whiskers, the reference line, the text
RATE_COLOURS = {"PU": "#5a8cd2", "SR": "#46aa5a", "SRwD": "#e69628"}
EMPTY = "#d7d7d7"  # a pair cell without an episode
SR_MAP = LinearSegmentedColormap.from_list("sr", ["#dc4646", "#dcbe46", "#46be46"])


def figure(width: int, height: int) -> Figure:
    return Figure(figsize=(width / DPI, height / DPI), dpi=DPI, layout="constrained")


def rgb(fig: Figure, width: int, height: int) -> np.ndarray:
    """The figure drawn on the Agg canvas: (height, width, 3) uint8 (padded / cut to that size exactly)."""
    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    img = np.asarray(canvas.buffer_rgba())[:height, :width, :3]
    out = np.full((height, width, 3), 255, np.uint8)
    out[:img.shape[0], :img.shape[1]] = img
    return out


def whiskers(ax, x, low, high, colour: str = INK) -> None:
    """95% intervals: a vertical line from low to high at each x, with caps; NaN or inverted bounds: none."""
    x, low, high = (np.asarray(v, float).reshape(-1) for v in (x, low, high))
    ok = np.isfinite(x) & np.isfinite(low) & np.isfinite(high) & (high >= low)
    if ok.any():
        ax.errorbar(x[ok], (low[ok] + high[ok]) / 2, yerr=(high[ok] - low[ok]) / 2, fmt="none", ecolor=colour,
                    elinewidth=1.2, capsize=4, capthick=1.2, zorder=3)


def legend(ax, names, width: int) -> None:
    """The series' legend above the plot, in as many columns as its longest name leaves room for."""
    names = [str(s) for s in names]
    if names:
        ncols = max(1, min(len(names), int(width // (6 * max(map(len, names)) + 40))))
        ax.legend(loc="lower center", bbox_to_anchor=(0.5, 1.0), ncols=ncols, frameon=False, fontsize=7,
                  borderaxespad=0.2)


def wrapped(label: str, chars: int = 18) -> str:
    return "\n".join(textwrap.wrap(str(label), chars)) or str(label)


def finite(values) -> np.ndarray:
    a = np.asarray([math.nan if v is None else v for v in values], float).reshape(-1)
    return a[np.isfinite(a)]


def grouped_bars(title: str, groups: list[str], series: dict[str, list[float]], y_max: float, y_label: str = "",
                 reference: tuple[float, str] | None = None, width: int = 560, height: int = 380,
                 intervals: dict[str, tuple] | None = None) -> np.ndarray:
    """For each group a bar per series (NaN: no bar) and, where ``intervals`` gives that series' (low, high)
    per group, its 95% interval as a whisker (a series without one, e.g. the paper's, gets none); a legend,
    an optional dashed reference line with its label (e.g. the paper's number). The y axis runs from 0 (or
    the lowest value below it) to y_max."""
    intervals = intervals or {}
    with rc_context(STYLE):
        fig = figure(width, height)
        ax = fig.add_subplot()
        n, m = len(groups), max(len(series), 1)
        bar = 0.8 / m
        x = np.arange(n, dtype=float)
        lows = [0.0]
        for j, (name, values) in enumerate(series.items()):
            v = np.asarray([math.nan if a is None else a for a in values], float)
            at = np.arange(len(v), dtype=float) - 0.4 + bar * (j + 0.5)
            ax.bar(at, v, bar, color=PALETTE[j % len(PALETTE)], label=name, zorder=2)
            if name in intervals:
                low, high = intervals[name]
                whiskers(ax, at, low, high)
                lows += list(finite(low))
            lows += list(finite(v))
        bottom = min(lows)
        ax.set_ylim(bottom * 1.05 if bottom < 0 else 0.0, y_max)
        rotation = 0 if n <= 3 else 30 if n <= 8 else 90  # many groups: names upwards, one beside the next
        ax.set_xticks(x, [wrapped(g, {0: 18, 30: 40, 90: 28}[rotation]) for g in groups], rotation=rotation,
                      ha="right" if rotation == 30 else "center", rotation_mode="anchor" if rotation == 30 else None,
                      fontsize=7)
        ax.set_xlim(-0.5, max(n, 1) - 0.5)
        ax.yaxis.grid(True, color="#d2d2d2", zorder=0)
        ax.set_axisbelow(True)
        if y_label:
            ax.set_ylabel(y_label)
        if reference is not None:
            v, label = reference
            ax.axhline(v, color=INK, linestyle="--", linewidth=1)
            ax.annotate(label, (1.0, v), xycoords=("axes fraction", "data"), ha="right", va="bottom", fontsize=7)
        fig.suptitle(title)
        legend(ax, series, width)
        return rgb(fig, width, height)


def line_chart(title: str, series: dict[str, tuple[np.ndarray, np.ndarray]], x_label: str, y_min: float | None = None,
               y_max: float | None = None, width: int = 460, height: int = 320,
               intervals: dict[str, tuple[np.ndarray, np.ndarray]] | None = None) -> np.ndarray:
    """A line per series (x, y; NaN y: a gap) with its points' 95% intervals (``intervals``: per series label,
    (low, high) per point) as whiskers; the y axis from y_min to y_max (None: to fit the lines and whiskers,
    0 included)."""
    intervals = intervals or {}
    with rc_context(STYLE):
        fig = figure(width, height)
        ax = fig.add_subplot()
        xmax = 0.0
        for j, (label, (x, y)) in enumerate(series.items()):
            x, y = np.asarray(x, float), np.asarray(y, float)
            colour = PALETTE[j % len(PALETTE)]
            ax.plot(x, y, color=colour, linewidth=1.8, marker="o" if np.isfinite(y).sum() <= 12 else None,
                    markersize=3.5, label=label, zorder=2)
            if label in intervals:
                whiskers(ax, x, *intervals[label], colour=colour)
            xmax = max([xmax, *finite(x)])
        ax.grid(True, color="#d2d2d2", zorder=0)
        if y_min is None:
            ax.set_ylim(bottom=min(0.0, ax.get_ylim()[0]))
        else:
            ax.set_ylim(bottom=y_min)
        if y_max is not None:
            ax.set_ylim(top=y_max)
        if xmax >= 10_000:
            ax.xaxis.set_major_formatter(EngFormatter(sep=""))
        ax.set_xlabel(x_label)
        fig.suptitle(title)
        legend(ax, series, width)
        return rgb(fig, width, height)


def summary_plot(summary: pd.Series, episodes: pd.DataFrame, title: str, categories: tuple[str, ...] = CATEGORIES,
                 width: int = 900, height: int = 440) -> np.ndarray:
    """Eval's summary.png: the rates PU, SR, SRwD (%) as bars with their 95% intervals, beside SR per ordered
    category pair (source rows, destination columns; grey where the run had no episode of that pair)."""
    with rc_context(STYLE):
        fig = figure(width, height)
        left, right = fig.subplots(1, 2, width_ratios=(1, 1.6))
        names = list(RATE_COLOURS)
        mean, low, high = ([float(summary.get(f"{m}{k}", math.nan)) for m in names]
                           for k in ("_mean", "_ci95_low", "_ci95_high"))
        x = np.arange(len(names), dtype=float)
        left.bar(x, mean, 0.6, color=list(RATE_COLOURS.values()), zorder=2)
        whiskers(left, x, low, high)
        left.set_xticks(x, [f"{m}\n{formats.percent(v)}" for m, v in zip(names, mean, strict=True)])
        left.set_ylim(0, 100)
        left.set_ylabel("%")
        left.yaxis.grid(True, color="#d2d2d2", zorder=0)
        left.set_axisbelow(True)
        left.set_title("rates (95% intervals)")
        n = len(categories)
        sr = episodes.groupby(["source", "destination"])["SR"].mean() if len(episodes) else pd.Series(dtype=float)
        grid = np.array([[float(sr.get((s, d), math.nan)) if s != d else math.nan for d in categories]
                         for s in categories]).reshape(n, n)
        cmap = SR_MAP.with_extremes(bad=EMPTY)
        image = right.imshow(np.ma.masked_invalid(grid), cmap=cmap, vmin=0.0, vmax=1.0, aspect="auto")
        right.set_xticks(range(n), categories, rotation=90, fontsize=7)
        right.set_yticks(range(n), categories, fontsize=7)
        right.tick_params(top=True, bottom=False, labeltop=True, labelbottom=False, length=0)
        right.set_xticks(np.arange(n + 1) - 0.5, minor=True)
        right.set_yticks(np.arange(n + 1) - 0.5, minor=True)
        right.grid(which="minor", color="white", linewidth=1.5)
        right.tick_params(which="minor", length=0)
        right.set_xlabel("SR per pair (source row, destination column; grey: no episode)")
        bar = fig.colorbar(image, ax=right, fraction=0.05, ticks=[0, 0.5, 1])
        bar.ax.set_yticklabels(["0%", "50%", "100%"])
        fig.suptitle(title, x=0.01, ha="left")
        return rgb(fig, width, height)


def caption(title: str, width: int, height: int = 26) -> np.ndarray:
    """A white strip of the given width with ``title`` written at its left (a title over side-by-side panels)."""
    with rc_context(STYLE):
        fig = Figure(figsize=(width / DPI, height / DPI), dpi=DPI)
        fig.text(8 / width, 0.5, title, ha="left", va="center", fontsize=9, color=INK)
        return rgb(fig, width, height)


def side_by_side(panels: list[np.ndarray]) -> np.ndarray:
    h = max(p.shape[0] for p in panels)
    padded = [np.pad(p, ((0, h - p.shape[0]), (0, 0), (0, 0)), constant_values=255) for p in panels]
    return np.concatenate(padded, axis=1)


def one_above_another(panels: list[np.ndarray]) -> np.ndarray:
    w = max(p.shape[1] for p in panels)
    padded = [np.pad(p, ((0, 0), (0, w - p.shape[1]), (0, 0)), constant_values=255) for p in panels]
    return np.concatenate(padded, axis=0)
