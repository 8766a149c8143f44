"""The results rendered: the Markdown table (between README.md's markers) and what the learning curves show
(the rows' training records, grouped into panels)."""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path

import pandas as pd

from objdis import formats
from objdis.errors import UserError
from objdis.experiments import paper
from objdis.experiments.agents.records import training_record
from objdis.experiments.agents.settings import AgentsSettings, RowPicks
from objdis.experiments.agents.tables import label

TABLE_START, TABLE_END = "<!-- agents-table: start (objdis agents table writes this block) -->", \
    "<!-- agents-table: end -->"


# ---------------------------------------------------------------------------------- the Markdown table
def markdown(s: AgentsSettings, table: pd.DataFrame, picks: Mapping[str, RowPicks]) -> str:
    """The results as a Markdown table (ours with 95% intervals | the paper's), then each row's commands."""
    head = ("| # | agent | trainer | frames | train time | PU | SR | SRwD | EpLen | paper PU / SR / SRwD | note |\n"
            "|---|---|---|---|---|---|---|---|---|---|---|\n")
    lines = []
    for _, r in table.iterrows():
        ours = [formats.rate_ci(r[m], r[f"{m}_low"], r[f"{m}_high"]) for m in paper.METRICS]
        num = _row_number(r["paper_row"])
        ref = " / ".join(formats.fixed(r[f"paper_{m}"], 1) for m in paper.METRICS) if num else "-"
        trained = bool(r["frames"])
        lines.append(f"| {num or '-'} | {label(s, r['row'], picks)} | {r['trainer']} | "
                     f"{f'{r.frames:,}' if trained else '-'} | "
                     f"{f'{r.train_minutes:.0f} min' if trained else '-'} | {ours[0]} | {ours[1]} | {ours[2]} | "
                     f"{r['EpLen']:.1f} | {ref} | {r['note']} |")
    cmds = ["", f"Evaluated on {int(table['episodes'].iloc[0]) if len(table) else 0} {s.eval.split} tasks "
            f"(subset seed {s.eval.subset_seed}), the same for every row. Train time: collection + updates "
            "(no start-up or checkpoint writes). Commands:", ""]
    for _, r in table.iterrows():
        if r["train_command"]:
            cmds.append(f"- `{r['row']}` train: `{r['train_command']}`")
        cmds.append(f"- `{r['row']}` eval: `{r['eval_command']}`")
    return head + "\n".join(lines) + "\n" + "\n".join(cmds) + "\n"


def _row_number(v) -> int | None:
    return None if v is None or (isinstance(v, float) and math.isnan(v)) else int(v)


def write_readme_table(readme: Path, block: str) -> str:
    """README.md's text with ``block`` between the table markers (appended when the markers are absent)."""
    text = readme.read_text() if readme.is_file() else "# Agents\n\n"
    wrapped = f"{TABLE_START}\n{block}{TABLE_END}"
    if TABLE_START in text and TABLE_END in text:
        before, rest = text.split(TABLE_START, 1)
        after = rest.split(TABLE_END, 1)[1]
        return before + wrapped + after
    if (TABLE_START in text) != (TABLE_END in text):
        raise UserError(f"{readme}: one of the agents-table markers is missing: restore both or remove both")
    return text.rstrip("\n") + "\n\n" + wrapped + "\n"


# ---------------------------------------------------------------------------------- the learning curves
def curve_records(s: AgentsSettings, evaluated: list[str], train_runs: Mapping[str, Path]) -> dict[str, Path]:
    """Row name -> the metrics.csv of its training, for the learning curves: only rows in the table (evaluated,
    so their training finished and was shipped), never a run folder that is still training or was given up."""
    return {n: r for n in evaluated if n in train_runs and (r := training_record(s, n, train_runs[n])) is not None}


def curve_groups(s: AgentsSettings, records: dict[str, Path], picks: Mapping[str, RowPicks]) \
        -> dict[str, dict[str, Path]]:
    """The learning curves' panels, one row of them a stage: rows grouped by their recipe, or their trainer=
    where they have none (the first stages), so that runs of one frames axis share a chart."""
    groups: dict[str, dict[str, Path]] = {}
    for name, record in records.items():
        recipe = s.rows[name].recipe
        trainer = picks[name].trainer or "the profile's trainer"
        groups.setdefault(recipe or f"trainer={trainer}", {})[name] = record
    return groups
