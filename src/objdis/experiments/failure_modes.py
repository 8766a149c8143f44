"""Where an agent's episodes fail: the search, the pickup, or the delivery.

    objdis diagnose failure-modes <row or episodes.csv> [...] [out=<csv>]

reads each evaluation's per-episode table (`episodes.csv`, columns of `objdis.task.metrics`) and prints
one line an agent: the share of episodes whose source was never in view (the search failed), in view but
never picked up (the arm failed), picked up but not delivered, and delivered; the arm actions an
episode; the median step of the pickup; SR split by whether the source was in view at the start. Where the
table has the delivery columns (evaluations from 2026-12-24 on), the undelivered episodes are split further: the
median closest approach (the success criterion's max-axis gap), the share that came within 0.5 m, the share whose
closest step missed on the height (|dz| the largest axis), the share that no longer held the source, and the
share that had the destination in view from the pickup on. Where it has the estimate columns (from 2026-12-25 on),
the episodes in view and not picked up are split by where their source estimate was at the end: right (within
0.2 m) or a false lead (over 0.5 m), and the false leads by whether they were at the destination; with the
estimate-step columns, the share of them whose estimate ever came
right, the median steps they had left after it, the median steps a picked-up episode took from it to the
pickup, and for both the share whose first estimate was wrong (born on a false alarm). A row
name (e.g. ``mvole-gt``) stands for its latest test evaluation under ``outputs/agents/cpu/<row>/``. The
Reading of docs/results/cpu/README.md quotes these numbers. The command (objdis.cli.diagnose) reads its
arguments and calls :func:`failure_table`.
"""

from __future__ import annotations

import math
from pathlib import Path

import pandas as pd

from objdis.errors import UserError
from objdis.experiments.agents import latest_eval_file
from objdis.task.metrics import FALSE_LEAD_M, RIGHT_M

ARM_PREFIX = "count_MoveArm"
AGENTS_OUT = Path("outputs/agents/cpu")  # where a row name's evaluations are


def failure_modes(episodes: pd.DataFrame) -> dict[str, float]:
    """Shares in percent of all episodes, plus per-episode means (NaN where an optional column, the arm action
    counts or the initial visibility, is missing). KeyError when a required column is missing."""
    n = len(episodes)
    if n == 0:
        raise ValueError("no episodes: the table is empty")
    seen = episodes["frames_source_visible"] > 0
    picked = episodes["PU"] > 0
    success = episodes["SR"] > 0
    arm_cols = [c for c in episodes.columns if c.startswith(ARM_PREFIX)]
    out = {
        "episodes": float(n),
        "never_seen": 100.0 * float((~seen & ~picked).mean()),
        "seen_not_picked": 100.0 * float((seen & ~picked).mean()),
        "picked_not_delivered": 100.0 * float((picked & ~success).mean()),
        "delivered": 100.0 * float(success.mean()),
        "arm_actions": float(episodes[arm_cols].sum(axis=1).mean()) if arm_cols else math.nan,
        "median_pickup_step": float(episodes["eplen_pickup"].median()) if picked.any() else math.nan,
    }
    if "delivery_gap_min" in episodes:
        out.update(undelivered(episodes[picked & ~success]))
    if "source_estimate_error_last" in episodes:
        out.update(not_picked(episodes[seen & ~picked]))
    if "source_estimate_right_step" in episodes:
        out.update(when_right(episodes[seen & ~picked], episodes[picked]))
    if "source_initially_visible" in episodes:
        initially = episodes["source_initially_visible"] > 0
        for name, rows in (("SR_source_in_view_at_start", initially), ("SR_source_not_in_view_at_start", ~initially)):
            out[name] = 100.0 * float(success[rows].mean()) if rows.any() else math.nan
    return out


NEAR_M = 0.5  # "came near": the closest max-axis gap under this
AFTER = "frames_destination_visible_after_pickup"


def undelivered(rows: pd.DataFrame) -> dict[str, float]:
    """Of the picked-up, undelivered episodes ``rows``: the median closest gap (m) and the shares (percent of them)
    that came within NEAR_M, whose closest step missed on the height, that ended without the source in hand, and
    that saw the destination from the pickup on (NaN in tables without that column)."""
    gap = rows["delivery_gap_min"]
    known = gap.notna()  # (none known: pandas' median and mean of nothing are NaN)
    height = rows["delivery_dz_at_min"].abs() >= gap - 1e-9
    return {
        "undelivered_gap_median_m": float(gap[known].median()),
        "undelivered_near": 100.0 * float((gap[known] < NEAR_M).mean()),
        "undelivered_height_bound": 100.0 * float(height[known].mean()),
        "undelivered_dropped": 100.0 * float((rows["held_at_end"][known] == 0).mean()),
        "undelivered_destination_seen": (100.0 * float((rows[AFTER][known] > 0).mean()) if AFTER in rows
                                         else math.nan),
    }


def not_picked(rows: pd.DataFrame) -> dict[str, float]:
    """Of the episodes ``rows`` whose source was in view and never picked up: where their source estimate was
    at the end (percent of those with one): within RIGHT_M of the source (the estimate was right: the approach
    or the arm failed) or over FALSE_LEAD_M (the policy was led where the source is not), the median share
    of their steps on a false lead, and (newer tables) of the false leads the share within RIGHT_M of the
    destination: the source query marking the destination object."""
    last = rows["source_estimate_error_last"]
    known = last.notna()
    out = {
        "not_picked_estimate_right": 100.0 * float((last[known] <= RIGHT_M).mean()),
        "not_picked_false_lead": 100.0 * float((last[known] > FALSE_LEAD_M).mean()),
        "not_picked_false_lead_steps": 100.0 * float(rows["source_false_lead_frac"][known].median()),
    }
    if "source_estimate_to_destination_last" in rows:  # (evaluations from 2026-12-25 on)
        lead = known & (last > FALSE_LEAD_M)
        at = rows["source_estimate_to_destination_last"][lead] <= RIGHT_M
        out["not_picked_false_lead_at_destination"] = 100.0 * float(at.mean()) if lead.any() else math.nan
    return out


def when_right(unpicked: pd.DataFrame, picked: pd.DataFrame) -> dict[str, float]:
    """When the source estimate first came within RIGHT_M of the source: the share (percent) of the in-view,
    unpicked episodes ``unpicked`` where it ever did, the median steps they had left after it (episode length
    minus that step), and the median steps the picked-up episodes ``picked`` took from it to the pickup. Many
    steps left against a short way to the pickup says the time was there and the approach or the arm failed.
    Also, for both, the share whose first estimate was wrong (:func:`first_wrong`)."""
    right = unpicked["source_estimate_right_step"]
    came = right.notna()
    took = picked["eplen_pickup"] - picked["source_estimate_right_step"]
    return {
        "not_picked_ever_right": 100.0 * float(came.mean()) if len(unpicked) else math.nan,
        "not_picked_steps_left_when_right": float((unpicked["ep_length"] - right)[came].median()),
        "picked_steps_right_to_pickup": float(took.dropna().median()),
        "not_picked_first_wrong": first_wrong(unpicked),
        "picked_first_wrong": first_wrong(picked),
    }


def first_wrong(rows: pd.DataFrame) -> float:
    """Of the episodes ``rows`` that had a source estimate, the share (percent) whose first one was not within
    RIGHT_M of the source (the estimate was born on a false alarm, or too coarse); NaN when none had one."""
    first = rows["source_estimate_first_step"]
    had = first.notna()
    if not had.any():
        return math.nan
    return 100.0 * float((first[had] != rows["source_estimate_right_step"][had]).mean())


def episodes_path(arg: str, agents_out: Path = AGENTS_OUT) -> Path:
    """An episodes.csv path as given, or a row's latest test evaluation under agents_out."""
    path = Path(arg)
    if path.suffix == ".csv":
        if not path.is_file():
            raise FileNotFoundError(f"{path}: no such file")
        return path
    found = latest_eval_file(agents_out, arg, "test", "episodes.csv")
    if found is None:
        raise FileNotFoundError(f"no test evaluation of row {arg!r} under {agents_out}/{arg}/ "
                                f"(run `objdis agents run 'agents.only=[{arg}]'`, or give an episodes.csv)")
    return found


def failure_table(names: list[str], agents_out: Path = AGENTS_OUT) -> pd.DataFrame:
    """One row an agent (``names``: row names or episodes.csv paths, as given), indexed by ``agent``; UserError
    naming the file when one is missing, empty or not an episodes table of objdis eval."""
    rows = []
    for name in names:
        try:
            path = episodes_path(name, agents_out)
        except FileNotFoundError as err:
            raise UserError(str(err)) from None
        try:
            rows.append({"agent": name, **failure_modes(pd.read_csv(path))})
        except KeyError as err:
            raise UserError(f"{path}: no column {err}: not an episodes.csv of objdis eval") from None
        except ValueError as err:  # (an empty table; pandas: a file with no columns)
            raise UserError(f"{path}: {err}") from None
    return pd.DataFrame(rows).set_index("agent")
