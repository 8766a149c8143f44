"""`objdis gen-dataset dataset=tasks|queries|seg`: the task dataset, the query images or the segmentation
frames (each resumable)."""

from __future__ import annotations

import time

from objdis import formats
from objdis.config import load_config


def run_gen_dataset(overrides: list[str], progress: bool = True) -> object:
    """Compose the config, generate ``cfg.dataset.name`` ("tasks" | "queries" | "seg"), print counts and time."""
    from objdis.cli.settings import dataset_settings, run_settings
    from objdis.data import jobs

    t0 = time.perf_counter()
    cfg = load_config(overrides)
    run_settings(cfg)
    parts = dataset_settings(cfg)  # every key typed and range-checked before any work
    if cfg.dataset.name == "tasks":
        report = jobs.generate_tasks(*parts, progress=progress)
        print(jobs.summary_tasks(report))
    elif cfg.dataset.name == "queries":
        report = jobs.generate_query_images(*parts, progress=progress)
        print(jobs.summary_queries(report))
    else:
        report = jobs.generate_seg_frames(*parts, progress=progress)
        print(jobs.summary_seg(report))
    print(f"done in {formats.seconds(time.perf_counter() - t0)}")
    return report
