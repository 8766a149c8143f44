"""Per-episode ObjDis metrics and their aggregation over episodes.

`EpisodeRecorder` consumes the `info` dicts of one episode (the one from `reset()`, then one per
`step()`, see `ObjDisEnv._info`) and the step rewards; `result()` gives one flat row. It works on
plain dicts and needs no simulator. `summarize` turns a table of such rows (a `pandas.DataFrame`)
into means and 95 % confidence intervals, overall or per group (e.g. per `pair` or `scene`).

Per-episode columns (`EpisodeRecorder.result()`):

| column                     | paper name    | meaning                                                                 |
|----------------------------|---------------|-------------------------------------------------------------------------|
| task_id, scene             |               | copied from the reset info                                              |
| source, destination        |               | object categories of the task                                           |
| pair                       |               | category pair, `"<source>-><destination>"`, e.g. `"Apple->Pot"`         |
| PU                         | PU            | 1.0 if the source was picked up at any time, else 0.0                   |
| SR                         | SR            | 1.0 if the episode succeeded (after pickup, abs dx, dy, dz between      |
|                            |               | source and destination each < 0.20 m; computed by the env), else 0.0    |
| SRwD                       | SRwD          | 1.0 if SR and no object other than source / destination moved > 0.02 m  |
|                            |               | on any axis since the episode start (`moved_objects` empty at the end)  |
| ep_length                  | EpLen         | number of steps of the episode                                          |
| eplen_pickup               | EpLen PU      | step index (`info["step"]`) of the first pickup; NaN if never picked up |
| eplen_success              | EpLen Success | step index at success; NaN if no success                                |
| unwanted_moved             |               | number of other objects moved > 0.02 m at the end of the episode        |
| failed_actions             |               | number of steps whose action failed (`action_success` False)            |
| frames_source_visible      |               | number of step frames with the source visible (reset frame excluded)    |
| frames_destination_visible |               | the same for the destination                                            |
| frac_source_visible        |               | frames_source_visible / ep_length (NaN when ep_length is 0)             |
| belief_error_final         |               | the believed position's distance from the true one at the end (m): the  |
|                            |               | odometry's drift (0 without motion noise; NaN when the infos lack it)   |
| belief_error_mean          |               | the same, averaged over the episode's steps                             |
| source_initially_visible   |               | 1.0 if the source is visible in the reset frame, else 0.0 (NaN when the |
|                            |               | reset info does not say)                                                |
| frac_destination_visible   |               | frames_destination_visible / ep_length                                  |
| frac_source_missed         |               | of the frames with the source visible, the share whose policy mask      |
|                            |               | (`info["source_mask_pixels"]`, set by the perception stage) is empty:   |
|                            |               | the gate's or the segmenter's misses; NaN when never visible or the     |
|                            |               | env has no perception stage                                             |
| frac_destination_missed    |               | the same for the destination                                            |
| percent_room_visited       |               | 100 * visited_cells (end) / free_cells of the room, in percent;         |
|                            |               | NaN when the caller gives no `free_cells`                               |
| delivery_gap_min           |               | after the pickup, the smallest over steps of max(abs dx, dy, dz) from   |
|                            |               | the source to the destination (m; success is < 0.20); NaN if never      |
|                            |               | picked up or the infos lack the positions                               |
| delivery_xy_at_min         |               | at that closest step, the horizontal source-destination distance (m)    |
| delivery_dz_at_min         |               | at that closest step, source z - destination z (m; > 0: above it)       |
| delivery_gap_final         |               | max(abs dx, dy, dz) at the last step (NaN as delivery_gap_min)          |
| frames_destination_visible_after_pickup |  | frames with the destination visible from the pickup's step on (NaN if   |
|                            |               | never picked up)                                                        |
| held_at_end                |               | 1.0 if the source is in the hand at the last step, 0.0 if not; NaN if   |
|                            |               | never picked up or the infos lack `held`                                |
| source_estimate_error_median |             | before the pickup, the median over steps with a source estimate of its  |
|                            |               | distance from the source (m; `info["source_estimate_error"]`, set by    |
|                            |               | the perception stage); NaN without an estimate or a perception stage    |
| source_estimate_error_last |               | the same on the last step before the pickup (the episode's last step    |
|                            |               | when never picked up): where the arm was sent                           |
| source_false_lead_frac     |               | of those steps, the share whose estimate was over FALSE_LEAD_M (0.5 m)  |
|                            |               | from the source: the policy led to a place where the source is not      |
| source_estimate_to_destination_last |      | on source_estimate_error_last's step, the source estimate's distance    |
|                            |               | from the destination                                                    |
|                            |               | (m; `info["source_estimate_to_destination"]`): a false lead at the      |
|                            |               | destination is the source query marking the destination object          |
| source_estimate_first_step |               | step index of the first step before the pickup with a source estimate;  |
|                            |               | NaN if none                                                             |
| source_estimate_right_step |               | step index of the first step before the pickup whose source estimate    |
|                            |               | was within RIGHT_M (0.2 m) of the source; NaN if never                  |
| destination_estimate_error_median |        | the destination's, on the steps from the pickup on                      |
| return                     |               | sum of the step rewards                                                 |
| return_<term>              |               | sum of the step info's `reward_<term>` (e.g. `return_pickup`)           |
| count_<action>             |               | number of steps taking <action> (all 11 actions, 0 when unused)         |
| success_rate_<action>      |               | fraction of those steps whose action succeeded; NaN when count is 0     |

Summary columns (`summarize`), one row per group (group keys as columns) or one row overall:

| column                                   | meaning                                                         |
|------------------------------------------|-----------------------------------------------------------------|
| n                                        | number of episodes in the group                                 |
| PU/SR/SRwD_mean                          | rate in PERCENT (0..100)                                        |
| PU/SR/SRwD_ci95_low, _ci95_high          | 95 % Wilson score interval of the rate, in percent              |
| <m>_mean                                 | mean of continuous metric <m> (NaNs ignored)                    |
| <m>_ci95                                 | half-width 1.96 * std(ddof=1) / sqrt(k), k = number of non-NaN  |
|                                          | values; NaN when k < 2                                          |

Continuous metrics <m>: ep_length, eplen_pickup, eplen_success, unwanted_moved, failed_actions,
frac_source_visible, frac_destination_visible, frac_source_missed, frac_destination_missed,
source_initially_visible, belief_error_final, belief_error_mean, percent_room_visited, delivery_gap_min,
delivery_gap_final, held_at_end, source_estimate_error_median, source_estimate_error_last,
source_false_lead_frac, source_estimate_to_destination_last, source_estimate_first_step,
source_estimate_right_step, destination_estimate_error_median, return. A metric missing from
the input table gives NaN columns. Rates also ignore NaN values (n counts all episodes).
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np
import pandas as pd

from objdis.sim.robot import ACTIONS

Z95 = 1.96  # two-sided 95 % normal quantile (as in the usual "1.96 * std / sqrt(n)")

RATE_METRICS: tuple[str, ...] = ("PU", "SR", "SRwD")
CONTINUOUS_METRICS: tuple[str, ...] = (
    "ep_length",
    "eplen_pickup",
    "eplen_success",
    "unwanted_moved",
    "failed_actions",
    "frac_source_visible",
    "frac_destination_visible",
    "frac_source_missed",
    "frac_destination_missed",
    "source_initially_visible",
    "belief_error_final",
    "belief_error_mean",
    "percent_room_visited",
    "delivery_gap_min",
    "delivery_gap_final",
    "held_at_end",
    "source_estimate_error_median",
    "source_estimate_error_last",
    "source_false_lead_frac",
    "source_estimate_to_destination_last",
    "source_estimate_first_step",
    "source_estimate_right_step",
    "destination_estimate_error_median",
    "return",
)
UNITS: dict[str, str] = {  # what a continuous metric's mean is counted in (the pictures' axis labels)
    "ep_length": "steps", "eplen_pickup": "steps", "eplen_success": "steps", "unwanted_moved": "objects",
    "failed_actions": "steps", "frac_source_visible": "share of steps", "frac_destination_visible": "share of steps",
    "frac_source_missed": "share of visible steps", "frac_destination_missed": "share of visible steps",
    "source_initially_visible": "share", "belief_error_final": "m", "belief_error_mean": "m",
    "percent_room_visited": "%", "delivery_gap_min": "m", "delivery_gap_final": "m", "held_at_end": "share",
    "source_estimate_error_median": "m", "source_estimate_error_last": "m", "source_false_lead_frac": "share",
    "source_estimate_first_step": "steps", "source_estimate_right_step": "steps",
    "source_estimate_to_destination_last": "m",
    "destination_estimate_error_median": "m", "return": "reward",
}
FALSE_LEAD_M = 0.5  # a source estimate this far from the source leads the policy where it is not
RIGHT_M = 0.2  # a source estimate within this of the source is right (the GT masks' estimate: a few cm)

_REWARD_PREFIX = "reward_"


class EpisodeRecorder:
    """Accumulates one episode's infos and rewards into the per-episode metrics (see module doc)."""

    def __init__(self, reset_info: Mapping, free_cells: int | None = None):
        if free_cells is not None and not free_cells > 0:
            raise ValueError(f"free_cells must be positive, got {free_cells!r}")
        self.free_cells = free_cells
        self.task_id = reset_info.get("task_id")
        self.scene = reset_info.get("scene")
        self.source = reset_info["source"]
        self.destination = reset_info["destination"]
        self._last = dict(reset_info)
        self._steps = 0
        self._return = 0.0
        self._terms: dict[str, float] = {}
        self._counts: dict[str, int] = {a: 0 for a in ACTIONS}
        self._succeeded: dict[str, int] = {a: 0 for a in ACTIONS}
        self._failed = 0
        self._src_frames = 0
        self._dst_frames = 0
        self._missed = {"source": 0, "destination": 0}
        self._masked_frames = {"source": 0, "destination": 0}  # visible frames that carried a mask count
        self._eplen_pickup = float(reset_info.get("step", 0)) if reset_info.get("picked_up") else math.nan
        self._belief_errors: list[float] = []
        seen = reset_info.get("source_visible")
        self._initially_visible = math.nan if seen is None else float(bool(seen))
        self._eplen_success = float(reset_info.get("step", 0)) if reset_info.get("success") else math.nan
        self._delivery = _Delivery()
        self._estimate_errors: dict[str, list[float]] = {"source": [], "destination": []}
        self._source_error_last = math.nan  # the source estimate's error on the last step before the pickup
        self._source_first_step = self._source_right_step = math.nan  # when it first came, and first came right
        self._source_to_destination_last = math.nan  # that last step's source estimate from the destination

    def add(self, reward: float, info: Mapping) -> None:
        """Record one env step: its reward and the info `step()` returned."""
        if self.task_id is not None and info.get("task_id", self.task_id) != self.task_id:
            raise ValueError(
                f"info of task {info.get('task_id')!r} added to the episode of task {self.task_id!r}"
            )
        self._steps += 1
        step = float(info.get("step", self._steps))
        self._return += float(reward)
        for key, value in info.items():
            if key.startswith(_REWARD_PREFIX):
                term = key[len(_REWARD_PREFIX) :]
                self._terms[term] = self._terms.get(term, 0.0) + float(value)
        ok = bool(info.get("action_success", True))
        action = info.get("action", "")
        if action:
            self._counts[action] = self._counts.get(action, 0) + 1
            self._succeeded[action] = self._succeeded.get(action, 0) + int(ok)
        self._failed += int(not ok)
        self._src_frames += int(bool(info.get("source_visible", False)))
        if "belief_error" in info:
            self._belief_errors.append(float(info["belief_error"]))
        self._dst_frames += int(bool(info.get("destination_visible", False)))
        for role in ("source", "destination"):
            if info.get(f"{role}_visible") and f"{role}_mask_pixels" in info:
                self._masked_frames[role] += 1
                self._missed[role] += int(info[f"{role}_mask_pixels"] == 0)
        if info.get("picked_up") and math.isnan(self._eplen_pickup):
            self._eplen_pickup = step
        if info.get("picked_up"):
            self._delivery.add(info)
        role = "destination" if info.get("picked_up") else "source"
        error = info.get(f"{role}_estimate_error", math.nan)
        if not math.isnan(error):
            self._estimate_errors[role].append(float(error))
        if not info.get("picked_up") and "source_estimate_error" in info:
            self._source_error_last = float(info["source_estimate_error"])
            self._source_to_destination_last = float(info.get("source_estimate_to_destination", math.nan))
            if not math.isnan(error) and math.isnan(self._source_first_step):
                self._source_first_step = step
            if error <= RIGHT_M and math.isnan(self._source_right_step):
                self._source_right_step = step
        if info.get("success") and math.isnan(self._eplen_success):
            self._eplen_success = step
        self._last = dict(info)

    def result(self) -> dict:
        """The episode's flat metrics row (column meanings in the module docstring)."""
        last = self._last
        success = not math.isnan(self._eplen_success)
        picked = not math.isnan(self._eplen_pickup)
        moved = tuple(last.get("moved_objects", ()))
        n = self._steps
        visited = last.get("visited_cells")
        if self.free_cells is None or visited is None:
            room = math.nan
        else:
            room = 100.0 * float(visited) / float(self.free_cells)
        out = {
            "task_id": self.task_id,
            "scene": self.scene,
            "source": self.source,
            "destination": self.destination,
            "pair": f"{self.source}->{self.destination}",
            "PU": float(picked),
            "SR": float(success),
            "SRwD": float(success and len(moved) == 0),
            "ep_length": n,
            "eplen_pickup": self._eplen_pickup,
            "eplen_success": self._eplen_success,
            "unwanted_moved": len(moved),
            "failed_actions": self._failed,
            "frames_source_visible": self._src_frames,
            "frames_destination_visible": self._dst_frames,
            "frac_source_visible": self._src_frames / n if n else math.nan,
            "frac_destination_visible": self._dst_frames / n if n else math.nan,
            **{f"frac_{r}_missed": self._missed[r] / self._masked_frames[r] if self._masked_frames[r] else math.nan
               for r in ("source", "destination")},
            "source_initially_visible": self._initially_visible,
            "belief_error_final": self._belief_errors[-1] if self._belief_errors else math.nan,
            "belief_error_mean": float(np.mean(self._belief_errors)) if self._belief_errors else math.nan,
            "percent_room_visited": room,
            **self._delivery.result(),
            **self._estimates(),
            "return": self._return,
        }
        for term, total in self._terms.items():
            out[f"return_{term}"] = total
        for action, count in self._counts.items():
            out[f"count_{action}"] = count
        for action, count in self._counts.items():
            out[f"success_rate_{action}"] = self._succeeded[action] / count if count else math.nan
        return out

    def _estimates(self) -> dict[str, float]:
        src, dst = (np.asarray(self._estimate_errors[r]) for r in ("source", "destination"))
        return {"source_estimate_error_median": float(np.median(src)) if len(src) else math.nan,
                "source_estimate_error_last": self._source_error_last,
                "source_false_lead_frac": float(np.mean(src > FALSE_LEAD_M)) if len(src) else math.nan,
                "source_estimate_to_destination_last": self._source_to_destination_last,
                "source_estimate_first_step": self._source_first_step,
                "source_estimate_right_step": self._source_right_step,
                "destination_estimate_error_median": float(np.median(dst)) if len(dst) else math.nan}


class _Delivery:
    """The carried source's distance from the destination on the steps after the pickup (the delivery_* columns)."""

    def __init__(self):
        self.gap_min = self.xy_at_min = self.dz_at_min = self.gap_final = self.held = math.nan
        self.destination_frames = 0
        self.steps = 0

    def add(self, info: Mapping) -> None:
        self.steps += 1
        self.destination_frames += int(bool(info.get("destination_visible", False)))
        if "held" in info:
            self.held = float(bool(info["held"]))
        if "source_position" not in info or "destination_position" not in info:
            return
        d = np.asarray(info["source_position"], float) - np.asarray(info["destination_position"], float)
        self.gap_final = float(np.max(np.abs(d)))
        if not self.gap_final >= self.gap_min:  # (also the first step: gap_min is NaN)
            self.gap_min, self.xy_at_min, self.dz_at_min = self.gap_final, float(np.hypot(d[0], d[1])), float(d[2])

    def result(self) -> dict[str, float]:
        return {"delivery_gap_min": self.gap_min, "delivery_xy_at_min": self.xy_at_min,
                "delivery_dz_at_min": self.dz_at_min, "delivery_gap_final": self.gap_final,
                "held_at_end": self.held,
                "frames_destination_visible_after_pickup": float(self.destination_frames) if self.steps else math.nan}


def wilson_interval(successes: float, n: int, z: float = Z95) -> tuple[float, float]:
    """The Wilson score interval (low, high) of a binomial proportion, as fractions; NaNs when n == 0."""
    if n <= 0:
        return math.nan, math.nan
    p = successes / n
    denom = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    return max(0.0, centre - half), min(1.0, centre + half)


def _summarize_group(df: pd.DataFrame) -> dict:
    row: dict = {"n": len(df)}
    for m in RATE_METRICS:
        vals = pd.to_numeric(df[m], errors="coerce").dropna().to_numpy(float) if m in df else np.array([])
        k = len(vals)
        lo, hi = wilson_interval(float(vals.sum()), k)
        row[f"{m}_mean"] = 100.0 * float(vals.mean()) if k else math.nan
        row[f"{m}_ci95_low"] = 100.0 * lo
        row[f"{m}_ci95_high"] = 100.0 * hi
    for m in CONTINUOUS_METRICS:
        vals = pd.to_numeric(df[m], errors="coerce").dropna().to_numpy(float) if m in df else np.array([])
        k = len(vals)
        row[f"{m}_mean"] = float(vals.mean()) if k else math.nan
        row[f"{m}_ci95"] = Z95 * float(vals.std(ddof=1)) / math.sqrt(k) if k >= 2 else math.nan
    return row


def summarize(episodes: pd.DataFrame, by: str | list[str] | None = None) -> pd.DataFrame:
    """Means and 95 % CIs of the episode metrics, one row overall or one row per group of `by`.

    Rates (PU, SR, SRwD) in percent with Wilson intervals (`_mean`, `_ci95_low`, `_ci95_high`);
    continuous metrics with the normal half-width (`_mean`, `_ci95`). Group keys come first.
    """
    if by is None:
        return pd.DataFrame([_summarize_group(episodes)])
    keys = [by] if isinstance(by, str) else list(by)
    missing = [k for k in keys if k not in episodes.columns]
    if missing:
        raise KeyError(f"group columns not in the episode table: {missing}")
    rows = []
    for values, group in episodes.groupby(keys, sort=True, dropna=False):
        values = values if isinstance(values, tuple) else (values,)
        rows.append({**dict(zip(keys, values, strict=True)), **_summarize_group(group)})
    columns = keys + list(_summarize_group(episodes.iloc[:0]).keys())
    return pd.DataFrame(rows, columns=columns)
