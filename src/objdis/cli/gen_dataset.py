"""`objdis gen-dataset dataset=tasks|queries`: the task dataset or the query images (resumable)."""

from __future__ import annotations

import time

from objdis import formats
from objdis.config import build_parts, load_config
from objdis.errors import UserError

DATASETS = ("tasks", "queries")


def run_gen_dataset(overrides: list[str], progress: bool = True) -> object:
    """Compose the config, generate ``cfg.dataset.name`` ("tasks" | "queries"), print counts and time."""
    from objdis.task import dataset_jobs as jobs

    t0 = time.perf_counter()
    cfg = load_config(overrides)
    name = cfg.dataset.get("name") if "dataset" in cfg else None
    if name not in DATASETS:
        raise UserError(f"unknown dataset {name!r}; use dataset=tasks or dataset=queries")
    if name == "tasks":
        from objdis.task.generate import KitchenSettings, TaskSetSettings

        job, kitchen, task_set = build_parts(cfg.dataset, "dataset", jobs.TasksJob, KitchenSettings, TaskSetSettings)
        report = jobs.generate_tasks(job, kitchen, task_set, progress)
        print(jobs.summary_tasks(report))
    else:
        from objdis.task.queries import QuerySettings

        job, queries = build_parts(cfg.dataset, "dataset", jobs.QueriesJob, QuerySettings)
        report = jobs.generate_query_images(job, queries, progress)
        print(jobs.summary_queries(report))
    print(f"done in {formats.seconds(time.perf_counter() - t0)}")
    return report
