"""The results table: one row per evaluated agent (ours, the training's cost, the paper's numbers, the
commands) as a DataFrame, and each row's name in tables and charts."""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path

import pandas as pd

from objdis.experiments import paper
from objdis.experiments.agents.records import eval_command, eval_row, train_command, training_record
from objdis.experiments.agents.settings import AgentsSettings, RowPicks


def results_table(s: AgentsSettings, train_runs: Mapping[str, Path], trainers: Mapping[str, str],
                  extra: list[str] = (), segmenter: str | None = None) -> pd.DataFrame:
    """One row per selected agent with an evaluation: ours (PU/SR/SRwD with 95% intervals, EpLen), the
    training's frames and time, the trainer, the paper's numbers and the exact commands."""
    rows = []
    for name in s.rows:
        e = eval_row(s, name)
        if e is None:
            continue
        row = s.rows[name]
        r = {"row": name, "paper_row": row.paper_row, "trainer": trainers.get(name, "-" if row.policy else "?"),
             "episodes": int(e["n"])}
        for m in paper.METRICS:
            r.update({m: e[f"{m}_mean"], f"{m}_low": e[f"{m}_ci95_low"], f"{m}_high": e[f"{m}_ci95_high"]})
        r["EpLen"] = e["ep_length_mean"]
        r["frames"], r["train_minutes"] = training_cost(s, name, train_runs)
        ref = paper.main_row(row.paper_row) if row.paper_row else {}
        for m in paper.METRICS:
            r[f"paper_{m}"] = ref.get(m, math.nan)
        r["note"] = row.note
        r["train_command"] = train_command(s, name, extra) if row.train else ""
        r["eval_command"] = eval_command(s, name, extra, segmenter)
        rows.append(r)
    return pd.DataFrame(rows)


def training_cost(s: AgentsSettings, name: str, train_runs: Mapping[str, Path]) -> tuple[int, float]:
    """(frames, minutes of collection + updates) of the row's training, with those of the rows it goes on from
    (``after``); (0, nan) when the row has no training record."""
    record = training_record(s, name, train_runs.get(name))
    if record is None:
        return 0, math.nan
    t = pd.read_csv(record)
    frames, minutes = int(t["frames"].iloc[-1]), float((t["collect_s"] + t["update_s"]).sum()) / 60
    if (after := s.rows[name].after) is not None:
        before = training_cost(s, after, train_runs)
        frames, minutes = frames + before[0], minutes + before[1]
    return frames, minutes


def label(s: AgentsSettings, name: str, picks: Mapping[str, RowPicks]) -> str:
    """The row's name in tables and charts: its own label, its policy, or its model and masks (``picks``: every
    row's, as objdis.cli.agents.row_picks reads them)."""
    row = s.rows[name]
    if row.label:
        return row.label
    if row.policy:
        return row.policy
    model, masks = _model_and_masks(name, picks[name])
    shown = paper.PAPER_NAMES.get(model, model)
    if model != "nomask":
        shown = f"{shown} ({'GT mask' if masks == 'gt' else 'predicted mask'})"
    # a row of no paper row that a paper row of the same model and masks goes on from: its first stage
    stage_of = None if row.paper_row else next(
        (n for n, r in s.rows.items()
         if r.after == name and r.paper_row and _model_and_masks(n, picks[n]) == (model, masks)), None)
    return f"{shown}: the first stage of {stage_of}" if stage_of else shown


def _model_and_masks(name: str, picks: RowPicks) -> tuple[str, str]:
    """The row's model (its name when it picks none) and masks ("" when it picks none)."""
    return picks.model or name, picks.mask or ""
