"""The commands of a row: its train-policy and eval override lists, and the shell command a user types."""

from __future__ import annotations

from pathlib import Path

from objdis.experiments.agents.files import shipped
from objdis.experiments.agents.settings import AgentsSettings


def predicted(s: AgentsSettings, name: str) -> bool:
    """The row's policy reads predicted masks (mask=pred)."""
    return "mask=pred" in row_overrides(s, name)


def train_overrides(s: AgentsSettings, name: str) -> list[str]:
    """The row's train-policy overrides: the profile, its own, its start, where its query features and masks come
    from (agents.query_table, else agents.segmenter; mask_segmenter for a predicted-mask row's masks)."""
    table = ["policy.query_extractor=table", f"policy.query_table={s.query_table}"] if s.query_table else []
    seg = [f"segmenter.checkpoint={s.segmenter}"] if s.segmenter and not table else []
    if s.mask_segmenter and predicted(s, name):
        seg = [f"segmenter.checkpoint={s.mask_segmenter}",
               *([] if table else [f"policy.query_segmenter={s.segmenter}"])]
    start = [f"init_from={shipped(s, after)}"] if (after := s.rows[name].after) else []
    return [f"profile={s.profile}", *row_overrides(s, name), *start, *seg, *table, "resume=true"]


def row_overrides(s: AgentsSettings, name: str) -> list[str]:
    """The row's own train-policy overrides: its recipe's, then its train; where both set a key, the row's value
    stands in the recipe's place (one key=value each, as the last given would win anyway)."""
    row = s.rows[name]
    merged: dict[str, str] = {}
    for override in (*(s.recipes[row.recipe] if row.recipe else ()), *row.train):
        merged[override.partition("=")[0]] = override
    return list(merged.values())


def eval_overrides(s: AgentsSettings, name: str, segmenter: str | None = None) -> list[str]:
    """The row's eval overrides; ``segmenter``: the segmenter file of a predicted-mask row, given explicitly
    (its default path follows out_dir, which the eval's own out_dir would move)."""
    row = s.rows[name]
    who = f"policy={row.policy}" if row.policy else f"checkpoint={shipped(s, name)}"
    segmenter = s.mask_segmenter or segmenter
    seg = [f"segmenter.checkpoint={segmenter}"] if segmenter and predicted(s, name) else []
    return [f"profile={s.profile}", who, *s.eval.overrides(), *seg, f"out_dir={Path(s.out) / name}"]


def command(verb: str, overrides: list[str], extra: list[str] = ()) -> str:
    """The shell command a user types for the step (the extra overrides passed to `objdis agents`)."""
    return " ".join(["objdis", verb, *overrides, *extra])
