"""`objdis agents run|table [agents=cpu|tiny] [agents.only=[mvole-gt]] [other overrides]`: the main table's
agents trained, shipped, evaluated and tabulated (objdis.experiments.agents.pipeline). Overrides other than
``agents``/``agents.*`` go to every train-policy and eval the command runs (e.g. paths.tasks=...). This module
parses the command line and the rows' overrides, builds the settings, and hands the pipeline the train-policy
and eval commands it runs (:func:`steps`)."""

from __future__ import annotations

from collections.abc import Collection

import typer

from objdis.config import build, load_config
from objdis.errors import UserError
from objdis.experiments import agents as ag
from objdis.experiments.agents import pipeline


def agents_settings(cfg) -> ag.AgentsSettings:
    return build(ag.AgentsSettings, cfg.get("agents"), "agents")


PICKED = ("model", "mask", "trainer", "reward")  # the keys of agents.RowPicks


def row_picks(s: ag.AgentsSettings) -> dict[str, ag.RowPicks]:
    """Each row's model=, mask=, trainer= and reward=, as its overrides give them (agents.row_overrides: its
    recipe's, with its own winning, each key once): what the table and the charts name it by. The one place the
    rows' overrides are read; below the CLI they are only passed on."""
    picks = {}
    for name in s.rows:
        given = dict(o.partition("=")[::2] for o in ag.row_overrides(s, name))
        picks[name] = ag.RowPicks(**{k: given.get(k) for k in PICKED})
    return picks


def split_overrides(overrides: list[str]) -> tuple[list[str], list[str], list[str]]:
    """(the agents command's own overrides, those passed on to each step, those passed on to the evaluations:
    the steps' without out_dir, since a row's evaluation goes to agents.out/<row>)."""
    own = [o for o in overrides if o.split("=", 1)[0].lstrip("+~") == "agents"
           or o.split("=", 1)[0].lstrip("+~").startswith("agents.")]
    extra = [o for o in overrides if o not in own]
    return own, extra, [o for o in extra if o.split("=", 1)[0] != "out_dir"]


def train_settings(overrides: list[str], check: bool):
    """The train_policy settings of `objdis train-policy <overrides>`; ``check``: every setting and dataset
    checked (the row is about to train), else only read (for the table)."""
    from objdis.cli.settings import train_policy_settings
    from objdis.cli.shorthands import policy_shorthands

    cfg = load_config(policy_shorthands(overrides))
    return train_policy_settings(cfg)[1] if check else cfg.train_policy


def steps() -> pipeline.Steps:
    """The commands the pipeline runs: train-policy and eval, as the CLI runs them."""
    from objdis.cli.evaluate import run_eval
    from objdis.cli.train_policy import run_train_policy

    return pipeline.Steps(train=run_train_policy, evaluate=run_eval, train_settings=train_settings, say=typer.echo)


def run_agents(overrides: list[str], action: str, columns: Collection[str] | None = ()) -> None:
    """``columns``: the eval summary columns the caller reads (None: every column; empty: the agents table's,
    which every record holds); a row whose shipped record is partial, without them, is evaluated again (an
    experiment reading e.g. EpLen PU)."""
    overrides = list(overrides)
    _, extra, eval_extra = split_overrides(overrides)
    cfg = load_config(overrides)
    s = agents_settings(cfg)
    if action not in ("run", "table"):
        raise UserError(f"objdis agents {action}: unknown action; use run or table")
    pipeline.run_pipeline(s, action, extra, steps(), row_picks(s), columns, eval_extra=eval_extra)
