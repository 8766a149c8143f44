"""`objdis gen-dataset dataset=tasks|queries`: the task dataset or the query images (resumable)."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
from omegaconf import DictConfig, OmegaConf

from objdis.config import load_config
from objdis.errors import UserError
from objdis.sim import scenes

DATASETS = ("tasks", "queries")


def _ids(value, kind: str, split: str | None, key: str) -> list[int] | None:
    """An explicit id list from the config, checked to be of ``kind`` (and ``split``)."""
    if value is None:
        return None
    ids = list(value) if not isinstance(value, int | str) else [value]
    out = []
    for v in ids:
        try:
            sid = scenes.check_scene_id(int(v))
        except (TypeError, ValueError):
            raise UserError(f"dataset.{key}: {v!r} is not a scene id") from None
        if scenes.scene_kind(sid) != kind or (split is not None and scenes.scene_split(sid) != split):
            want = f"{kind} kitchens" + (f" of the {split} split" if split else "")
            ranges = ", ".join(f"{s} {a[0]}-{a[-1]}" for s in scenes.SPLITS if (a := scenes.scenes_in(kind, s)))
            raise UserError(f"dataset.{key}: {sid} is not one of the {want} ({ranges})")
        out.append(sid)
    if not out:
        raise UserError(f"dataset.{key} is empty")
    return sorted(set(out))


def _per_split(cfg: DictConfig) -> int | None:
    n = cfg.dataset.get("kitchens_per_split")
    if n is None:
        return None
    if int(n) < 1:
        raise UserError(f"dataset.kitchens_per_split must be >= 1 or null, got {n}")
    return int(n)


def task_kitchens(cfg: DictConfig) -> list[int]:
    ids = _ids(cfg.dataset.kitchens, "task", None, "kitchens")
    if ids is not None:
        return ids
    n = _per_split(cfg)
    return [k for s in scenes.SPLITS for k in scenes.scenes_in("task", s)[: n or None]]


def _positive(cfg: DictConfig, *keys: str) -> None:
    for k in keys:
        if int(cfg.dataset[k]) < 1:
            raise UserError(f"dataset.{k} must be >= 1, got {cfg.dataset[k]}")


def run_tasks(cfg: DictConfig, progress: bool = True):
    from objdis.data.tasks import KitchenSettings, TaskSetSettings, generate_task_dataset

    d = cfg.dataset
    _positive(cfg, "placements_per_category", "start_poses", "workers")
    if str(d.kitchen_size) not in ("full", "tiny"):
        raise UserError(f"dataset.kitchen_size must be full or tiny, got {d.kitchen_size!r}")
    values = OmegaConf.to_container(d, resolve=True)
    ks = KitchenSettings.from_dict(values)
    ts = TaskSetSettings(seed=int(d.seed), min_distance=float(d.min_distance), start_clearance=float(d.start_clearance),
                         per_pair=int(d.per_pair), rare_per_pair=int(d.rare_per_pair))
    try:
        return generate_task_dataset(Path(d.out), task_kitchens(cfg), ks, ts, workers=int(d.workers), progress=progress)
    except ValueError as e:
        raise UserError(str(e)) from None


def query_kitchens(cfg: DictConfig) -> list[int]:
    """Training segmentation kitchens in the seeded order crops are made in."""
    ids = _ids(cfg.dataset.kitchens, "seg", "train", "kitchens")
    if ids is not None:
        return ids
    ids = scenes.scenes_in("seg", "train")
    order = np.random.default_rng([int(cfg.dataset.seed), 77]).permutation(len(ids))
    return [ids[i] for i in order]


def run_queries(cfg: DictConfig, progress: bool = True):
    from objdis.data.queries import QuerySettings, generate_queries

    d = cfg.dataset
    _positive(cfg, "per_category", "size", "render")
    values = OmegaConf.to_container(d, resolve=True)
    try:
        qs = QuerySettings.from_dict(values)
        return generate_queries(Path(d.out), query_kitchens(cfg), qs, first=_per_split(cfg), progress=progress)
    except ValueError as e:
        raise UserError(str(e)) from None


def _summary_tasks(report) -> str:
    m = report.manifest
    per = m["counts"]["kitchens"]
    starts = [v["start_poses"] for v in per.values()]
    poses = [v["reachable_poses"] for v in per.values()]
    pools = np.array([[v["pools"][c] for c in sorted(v["pools"])] for v in per.values()])
    cats = sorted(next(iter(per.values()))["pools"]) if per else []
    lines = [
        f"tasks dataset at {report.out}: {len(report.kitchens)} kitchens ({len(report.generated)} generated, "
        f"{len(report.skipped)} up to date) in {report.seconds:.1f} s",
        f"  start poses per kitchen: min {min(starts)} max {max(starts)}; reachable poses: min {min(poses)} max {max(poses)}",
        "  placements per category (min / mean / max over kitchens):",
    ]
    for j, c in enumerate(cats):
        lines.append(f"    {c:<11s} {pools[:, j].min():4d} / {pools[:, j].mean():6.1f} / {pools[:, j].max():4d}")
    lines.append(f"  val: {m['counts']['val']} tasks, test: {m['counts']['test']} tasks")
    return "\n".join(lines)


def _summary_queries(report) -> str:
    counts = report.manifest["counts"]
    return (f"query images at {report.out}: {sum(counts.values())} crops "
            f"({', '.join(f'{c} {n}' for c, n in counts.items())}) from {len(report.kitchens_used)} kitchens "
            f"in {report.seconds:.1f} s")


def run_gen_dataset(overrides: list[str], progress: bool = True) -> object:
    """Compose the config, generate ``cfg.dataset.name`` ("tasks" | "queries"), print counts and time."""
    t0 = time.perf_counter()
    cfg = load_config(overrides)
    if "dataset" not in cfg or cfg.dataset.get("name") not in DATASETS:
        name = cfg.dataset.get("name") if "dataset" in cfg else None
        raise UserError(f"unknown dataset {name!r}; use dataset=tasks or dataset=queries")
    if cfg.dataset.name == "tasks":
        report = run_tasks(cfg, progress)
        print(_summary_tasks(report))
    else:
        report = run_queries(cfg, progress)
        print(_summary_queries(report))
    print(f"done in {time.perf_counter() - t0:.1f} s")
    return report
