"""Where a row's files lie: what is shipped beside its policy in ship_dir (kept in git) and its evaluation
folder under agents.out (out of git)."""

from __future__ import annotations

from pathlib import Path

from objdis.experiments.agents.settings import AgentsSettings


def shipped(s: AgentsSettings, name: str) -> Path:
    return Path(s.ship_dir) / f"{name}.pt"


def shipped_metrics(s: AgentsSettings, name: str) -> Path:
    return Path(s.ship_dir) / f"{name}.metrics.csv"


def shipped_train(s: AgentsSettings, name: str) -> Path:
    """ship_dir/<row>.train.json: the command that trained the shipped policy, written beside it when shipped."""
    return Path(s.ship_dir) / f"{name}.train.json"


def shipped_eval(s: AgentsSettings, name: str) -> Path:
    """ship_dir/<row>.eval.json: the key of the row's evaluation and its summary row, kept beside the policy."""
    return Path(s.ship_dir) / f"{name}.eval.json"


def done_marker(s: AgentsSettings, name: str) -> Path:
    """<out>/<row>/done.json: the key of the evaluation the row's eval folder holds."""
    return Path(s.out) / name / "done.json"


def eval_summary(s: AgentsSettings, name: str) -> Path | None:
    return latest_eval_file(Path(s.out), name, s.eval.split, "summary.csv")


def latest_eval_file(out: Path, name: str, split: str, filename: str) -> Path | None:
    """``filename`` of the row's latest evaluation on ``split`` under ``out`` (<out>/<row>/eval-*-<split>/latest/)."""
    found = sorted((out / name).glob(f"eval-*-{split}/latest/{filename}"))
    return found[-1] if found else None
