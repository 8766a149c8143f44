"""`objdis eval policy=random|expert split=val|test`: the fixed task set, per-episode and summary CSVs
and a summary picture (objdis.experiments.evaluation)."""

from __future__ import annotations

import typer

from objdis.config import load_config
from objdis.runs import run_folder


def run_eval(overrides: list[str], progress: bool = True) -> None:
    from objdis.cli.settings import eval_settings
    from objdis.experiments.evaluation import evaluate_policy
    from objdis.task.dataset import load_tasks

    cfg = load_config(overrides)
    run_cfg, ev, env_cfg = eval_settings(cfg)  # every key checked, the dataset's manifest against the env
    tasks = load_tasks(ev.dataset_dir, ev.split)[: ev.episodes]
    with run_folder(cfg, f"eval-{ev.policy}-{ev.split}") as run:
        report = evaluate_policy(env_cfg, ev.policy, ev.split, tasks, run, seed=run_cfg.seed,
                                 workers=ev.workers, progress=progress, random_prefix=ev.random_prefix)
    typer.echo(report.line())
    typer.echo(f"wrote {', '.join(str(f) for f in report.files)}")
