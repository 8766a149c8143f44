"""How numbers are written for people (console lines, plot labels): one copy of each rule."""

from __future__ import annotations

import math


def fixed(value: float, digits: int = 2) -> str:
    """``value`` with ``digits`` decimals; "n/a" for NaN or None."""
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "n/a"
    return f"{value:.{digits}f}"


def percent(value: float, digits: int = 1) -> str:
    """A rate already in percent: ``97.3%``."""
    s = fixed(value, digits)
    return s if s == "n/a" else f"{s}%"


def rate_ci(mean: float, low: float, high: float, digits: int = 1) -> str:
    """A rate in percent with its 95 % interval: ``97.3% [96.2, 98.1]``."""
    return f"{percent(mean, digits)} [{fixed(low, digits)}, {fixed(high, digits)}]"


def seconds(value: float) -> str:
    """A duration: ``8.4 s`` below a minute, ``9 min 05 s`` above."""
    if value < 60:
        return f"{value:.1f} s"
    m, s = divmod(int(round(value)), 60)
    return f"{m} min {s:02d} s"
