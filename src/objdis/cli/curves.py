"""`objdis curves curves.runs=[a,b] curves.labels=[A,B]`: the runs' snapshots evaluated (objdis.experiments.curves)."""

from __future__ import annotations

from pathlib import Path

import typer

from objdis.config import load_config
from objdis.errors import UserError
from objdis.runs import atomic_write_text, run_folder


def run_curves(overrides: list[str]) -> None:
    from objdis.cli.settings import eval_settings, trained_policy_stack
    from objdis.experiments.curves import curves_picture, evaluate_snapshots, snapshots
    from objdis.media import write_png
    from objdis.task.dataset import load_tasks, task_subset

    cfg = load_config(overrides)
    _, ev, env_cfg = eval_settings(cfg)
    c = cfg.curves
    runs_list = [Path(str(r)) for r in (c.runs or [])]
    if not runs_list:
        raise UserError("curves.runs: list the run folders, "
                        "e.g. curves.runs=[outputs/train-policy/tiny/mvole-gt-dagger]")
    labels = [str(x) for x in (c.labels or [r.name for r in runs_list])]
    if len(labels) != len(runs_list):
        raise UserError(f"curves.labels: {len(labels)} labels for {len(runs_list)} runs")
    for r in runs_list:
        if not (r / "metrics.csv").is_file() or not snapshots(r):
            raise UserError(f"curves.runs: {r} is not a train-policy run folder with policy.pt or snapshots/")
    runs = dict(zip(labels, runs_list, strict=True))
    tasks = task_subset(load_tasks(ev.dataset_dir, str(c.split)), int(c.episodes), ev.subset_seed)

    def stack_for(header):
        return trained_policy_stack(cfg, overrides, header, env_cfg)

    with run_folder(cfg, "curves") as run:
        table = evaluate_snapshots(stack_for, runs, tasks, int(cfg.seed), ev.workers,
                                   on_done=lambda r: typer.echo(f"{r['run']} @ {r['frames']:,} frames: "
                                                                f"PU {r['PU_mean']:.1f}%  SR {r['SR_mean']:.1f}%"))
        atomic_write_text(run / "curves.csv", table.to_csv(index=False))
        write_png(run / "curves.png", curves_picture(table, runs, str(c.title)))
    typer.echo(f"wrote {run / 'curves.csv'}, {run / 'curves.png'}")
