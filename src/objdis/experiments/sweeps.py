"""A sweep's results: every job of a Hydra multirun (objdis.cli.sweep_app) gathered into one table and one
picture (`objdis ablate sweep=<name>` calls :func:`gather` after the multirun).

| file               | what                                                                          |
|--------------------|-------------------------------------------------------------------------------|
| results.csv        | one row per job: its grid values, the eval summary (PU / SR / SRwD with 95%    |
|                    | intervals, EpLen, ...), the profile, the policy file and its trainer           |
| <metric>.png       | the metric against ``sweep.x``, a line per ``sweep.series`` value              |
| paths.png          | with ``eval.paths=K`` in ``sweep.eval``: each job's first episode, its true and |
|                    | believed paths on the map, side by side (objdis.experiments.paths)             |

The sweep config (``conf/sweep/<name>.yaml``) names its grid in ``hydra.sweeper.params`` and says in
``sweep.x`` / ``sweep.series`` which grid keys the picture's axis and lines are.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from objdis.errors import FieldError

METRICS = ("PU", "SR", "SRwD")  # rates in percent; any continuous metric of objdis.task.metrics plots too


@dataclass(frozen=True)
class SweepSettings:
    name: str
    title: str = ""
    x: str | None = None  # the grid key on the picture's x axis (numeric)
    series: str | None = None  # the grid key whose values are the picture's lines
    metrics: tuple[str, ...] = ("SR",)
    eval: tuple[str, ...] = ()  # overrides every job's eval gets (split, episodes, a corruption preset, ...)
    # grid key -> the value at which a job is the agent's own test evaluation (no corruption, no noise): such a
    # job takes the row's shipped record (objdis.cli.sweep_app; `objdis ablate ... reuse=false` evaluates it anyway)
    identity: dict[str, float | str] = field(default_factory=dict)

    def __post_init__(self):
        from objdis.task.metrics import CONTINUOUS_METRICS

        for m in self.metrics:
            if m not in METRICS + CONTINUOUS_METRICS:
                raise FieldError("metrics", f"{m!r} is not one of {', '.join(METRICS + CONTINUOUS_METRICS)}")


@dataclass
class Job:
    """A job folder of a multirun and its grid values (key -> the value as the grid writes it), read from the
    job's record of its overrides by the CLI (objdis.cli.ablate.sweep_jobs)."""
    folder: Path
    values: dict[str, str] = field(default_factory=dict)


def gather(found: list[Job], grid: dict[str, str]) -> pd.DataFrame:
    """One row per finished job of ``found`` (done.json and an eval summary.csv): grid values + the summary, in
    the grid's order (``grid``: key -> its comma-separated values, as in hydra.sweeper.params)."""
    order = {k: [x.strip() for x in str(v).split(",")] for k, v in grid.items()}

    def rank(j: Job) -> tuple:
        return tuple(order[k].index(j.values[k]) if j.values.get(k) in order[k] else len(order[k]) for k in order)

    rows = []
    for j in sorted(found, key=rank):
        summaries = sorted(j.folder.glob("eval-*/latest/summary.csv"))
        if not (j.folder / "done.json").is_file() or not summaries:
            continue
        s = pd.read_csv(summaries[-1]).iloc[0].to_dict()
        done = json.loads((j.folder / "done.json").read_text())
        rows.append({**j.values, **s, "job": j.folder.name, "policy_sha256": done.get("policy_sha256"),
                     "evaluation": f"reused {done['reused_from']}" if done.get("reused_from") else "run",
                     "job_seconds": float(done.get("seconds", math.nan))})  # (NaN: a done.json without its time)
    return pd.DataFrame(rows)


def pictures(table: pd.DataFrame, s: SweepSettings) -> dict[str, np.ndarray]:
    """metric -> its line chart against s.x (a line per s.series value)."""
    from objdis.experiments.charts import line_chart

    if s.x is None or table.empty:
        return {}
    from objdis.task.metrics import UNITS

    out = {}
    groups = table.groupby(s.series) if s.series else [("all", table)]
    for m in s.metrics:
        series, intervals = {}, {}
        for label, t in groups:
            t = t.assign(_x=pd.to_numeric(t[s.x], errors="coerce")).sort_values("_x")
            series[str(label)] = (t["_x"].to_numpy(float), t[f"{m}_mean"].to_numpy(float))
            intervals[str(label)] = interval(t, m)
        rate = m in METRICS
        unit = "%" if rate else UNITS.get(m, "")
        out[m] = line_chart(f"{s.title or s.name}: {m}{f' ({unit})' if unit else ''}, 95% intervals", series, s.x,
                            y_min=0.0, y_max=100.0 if rate else None, intervals=intervals)
    return out


def interval(t: pd.DataFrame, m: str) -> tuple[np.ndarray, np.ndarray]:
    """Metric m's 95% interval per row of a results table: a rate's Wilson bounds (``_ci95_low`` / ``_high``), a
    continuous metric's mean -/+ its half-width (``_ci95``); NaN where the table has neither."""
    if f"{m}_ci95_low" in t and f"{m}_ci95_high" in t:
        return t[f"{m}_ci95_low"].to_numpy(float), t[f"{m}_ci95_high"].to_numpy(float)
    mean = t[f"{m}_mean"].to_numpy(float)
    half = t[f"{m}_ci95"].to_numpy(float) if f"{m}_ci95" in t else np.full(len(t), math.nan)
    return mean - half, mean + half


def path_pictures(table: pd.DataFrame, sweep_dir: Path, s: SweepSettings) -> dict[str, np.ndarray]:
    """{"paths": every job's first path picture (eval.paths) side by side, captioned by its grid values}, or
    {} when the jobs drew none."""
    from objdis.experiments.paths import side_by_side
    from objdis.media import read_png

    if "job" not in table:  # (a results table written without its job folders' names)
        return {}
    found = []
    for _, r in table.iterrows():
        pictures = sorted((sweep_dir / str(r["job"])).glob("eval-*/latest/paths_000.png"))
        if pictures:
            caption = ", ".join(f"{k}={r[k]}" for k in (s.x, s.series) if k and k in r)
            found.append((caption, read_png(pictures[-1])))
    return {"paths": side_by_side(found)} if found else {}
