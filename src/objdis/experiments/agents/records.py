"""What is done for a row, read off its records: the frames its training reached, the key of an evaluation
(the done-cache: the policy file's hash and the tasks), the shipped eval record (ship_dir/<row>.eval.json) and
which callers a partial one serves, and the commands the shipped records say ran."""

from __future__ import annotations

import json
import math
from collections.abc import Collection
from pathlib import Path

import pandas as pd

from objdis.experiments.agents.files import (
    done_marker,
    eval_summary,
    shipped,
    shipped_eval,
    shipped_metrics,
    shipped_train,
)
from objdis.experiments.agents.overrides import command, eval_overrides, predicted, train_overrides
from objdis.experiments.agents.settings import AgentsSettings
from objdis.hashing import file_sha256 as sha256


# ---------------------------------------------------------------------------------- training
def trained_frames(run: Path) -> int:
    """The frames a train-policy run folder has reached (0 without metrics)."""
    metrics = run / "metrics.csv"
    if not metrics.is_file():
        return 0
    t = pd.read_csv(metrics)
    return int(t["frames"].iloc[-1]) if len(t) else 0


def training_record(s: AgentsSettings, name: str, run: Path | None) -> Path | None:
    """The metrics.csv of the training behind the row: the shipped one beside a shipped policy (the run folder
    may be gone, or retrained since), else the run folder's; None when neither exists."""
    if shipped(s, name).is_file() and shipped_metrics(s, name).is_file():
        return shipped_metrics(s, name)
    if run is not None and (run / "metrics.csv").is_file():
        return run / "metrics.csv"
    return None


# ---------------------------------------------------------------------------------- evaluation
def eval_key(s: AgentsSettings, name: str) -> dict:
    """What an evaluation of the row depends on: the policy file's hash (or the scripted policy) and tasks."""
    row = s.rows[name]
    who = row.policy if row.policy else sha256(shipped(s, name))
    key = {"policy": who, "eval": s.eval.overrides(), "profile": s.profile}
    if s.mask_segmenter and predicted(s, name):  # (its masks' file is not the policy's: a change re-evaluates)
        key["masks"] = sha256(Path(s.mask_segmenter)) if Path(s.mask_segmenter).is_file() else "missing"
    return key


def eval_done(s: AgentsSettings, name: str, columns: Collection[str] | None = ()) -> bool:
    """The row is evaluated for its shipped file and tasks: its eval folder says so, or its shipped record
    holding the summary ``columns`` the caller reads (see :func:`shipped_eval_row`)."""
    return eval_folder_done(s, name) or shipped_eval_row(s, name, columns) is not None


def eval_folder_done(s: AgentsSettings, name: str) -> bool:
    """The row's eval folder (out of git) holds the evaluation of its shipped file and tasks."""
    marker = done_marker(s, name)
    return marker.is_file() and eval_summary(s, name) is not None and _read_json(marker) == eval_key(s, name)


def eval_record(s: AgentsSettings, name: str, summary: Path, command_line: str) -> str:
    """The shipped record of an evaluation just done (the JSON text of ship_dir/<row>.eval.json)."""
    row = {k: (None if isinstance(v, float) and math.isnan(v) else v)
           for k, v in pd.read_csv(summary).iloc[0].to_dict().items()}
    return json.dumps({"key": eval_key(s, name), "eval_command": command_line, "summary": row}, indent=1)


def shipped_eval_row(s: AgentsSettings, name: str, columns: Collection[str] | None = ()) -> dict | None:
    """The summary row of the shipped record when it is of the same policy file and tasks and serves a caller
    reading the summary ``columns`` (None: every column), else None. A record written by an evaluation holds
    every column; one marked ``partial`` (the agents table's columns only, not written by an evaluation) serves
    only callers whose columns it holds."""
    record = _read_json(shipped_eval(s, name))
    if not isinstance(record, dict) or record.get("key") != eval_key(s, name):
        return None
    if record.get("partial") and (columns is None or not set(columns) <= set(record["summary"])):
        return None
    return {k: (math.nan if v is None else v) for k, v in record["summary"].items()}


def eval_row(s: AgentsSettings, name: str) -> dict | None:
    """The row's evaluation summary (one row of summary.csv as a dict) of its shipped file and tasks: its eval
    folder's when that is of them, else the shipped record's (a fresh clone); None when not evaluated."""
    if not (shipped(s, name).is_file() or s.rows[name].policy):
        return None
    if eval_folder_done(s, name):
        return pd.read_csv(eval_summary(s, name)).iloc[0].to_dict()
    return shipped_eval_row(s, name)


# ---------------------------------------------------------------------------------- the commands that ran
def train_command(s: AgentsSettings, name: str, extra: list[str] = ()) -> str:
    """The command behind the row's shipped policy (its record), else the one this call would run: the table
    says what ran, not what the latest ``objdis agents``/``objdis experiment`` call was given."""
    record = _read_json(shipped_train(s, name))
    if shipped(s, name).is_file() and isinstance(record, dict) and record.get("train_command"):
        return record["train_command"]
    return command("train-policy", train_overrides(s, name), extra)


def eval_command(s: AgentsSettings, name: str, extra: list[str] = (), segmenter: str | None = None) -> str:
    """The command of the row's evaluation when its shipped record is of that evaluation (same file and tasks),
    else the one this call would run."""
    record = _read_json(shipped_eval(s, name))
    if isinstance(record, dict) and record.get("eval_command") and record.get("key") == eval_key(s, name):
        return record["eval_command"]
    return command("eval", eval_overrides(s, name, segmenter), extra)


def _read_json(path: Path):
    try:
        return json.loads(path.read_text())
    except (json.JSONDecodeError, FileNotFoundError):
        return None
