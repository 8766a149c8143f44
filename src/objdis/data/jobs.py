"""What `objdis gen-dataset` runs: the ``dataset`` node's job keys (where, which kitchens, how many
processes), the kitchens each generator takes (the seeded order of the query kitchens included), the
generator call and its summary for the console.

The ``dataset`` node is flat: one node feeds the job and the generator's settings
(:func:`objdis.config.build_parts`), so ``dataset.placements_per_category=6`` keeps working.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from objdis import formats
from objdis.errors import FieldError, UserError, at_least
from objdis.sim import scenes

QUERY_ORDER_STREAM = 77  # the query kitchens' order is drawn from default_rng([seed, 77])


def _check_ids(job, kind: str, split: str | None) -> None:
    ids = job.kitchens
    if ids is None:
        return
    if isinstance(ids, int):
        ids = (ids,)
    if not ids:
        raise FieldError("kitchens", "is empty (null = all)")
    for sid in ids:
        try:
            scenes.check_scene_id(sid)
        except ValueError:
            raise FieldError("kitchens", f"{sid!r} is not a scene id ({_ranges(kind)})") from None
        if scenes.scene_kind(sid) != kind or (split is not None and scenes.scene_split(sid) != split):
            want = f"{kind} kitchens" + (f" of the {split} split" if split else "")
            raise FieldError("kitchens", f"{sid} is not one of the {want} ({_ranges(kind)})")


def _ranges(kind: str) -> str:
    return ", ".join(f"{s} {a[0]}-{a[-1]}" for s in scenes.SPLITS if (a := scenes.scenes_in(kind, s)))


def _id_list(kitchens: int | tuple[int, ...] | None) -> list[int] | None:
    if kitchens is None:
        return None
    return sorted({kitchens} if isinstance(kitchens, int) else set(kitchens))


def _split_ids(kind: str, kitchens: int | tuple[int, ...] | None, per_split: int | None) -> list[int]:
    """The given ``kind`` kitchen ids (ascending), else the first ``per_split`` of each split (all: None)."""
    ids = _id_list(kitchens)
    if ids is not None:
        return ids
    return [k for s in scenes.SPLITS for k in scenes.scenes_in(kind, s)[: per_split or None]]


@dataclass(frozen=True)
class TasksJob:
    """The job keys of ``dataset=tasks``."""

    out: str  # the dataset folder (conf: ${paths.tasks})
    name: str = "tasks"  # which generator runs (tasks | queries | seg: the dataset group's option)
    kitchens: int | tuple[int, ...] | None = None  # task kitchen ids (1-30); None = all 30: train 1-20, val 21-25,
    # test 26-30
    kitchens_per_split: int | None = None  # or the first N kitchens of each split (profile=tiny: 1 -> kitchens 1,
    # 21, 26)
    workers: int = 2  # processes, one kitchen at a time each (a 2-core machine)

    def __post_init__(self):
        _check_ids(self, "task", None)
        at_least(self, 1, "kitchens_per_split", "workers")

    def kitchen_ids(self) -> list[int]:
        """The task kitchens to generate, ascending."""
        return _split_ids("task", self.kitchens, self.kitchens_per_split)


@dataclass(frozen=True)
class QueriesJob:
    """The job keys of ``dataset=queries``."""

    out: str  # the query image folder (conf: ${paths.queries})
    name: str = "queries"  # which generator runs (tasks | queries | seg)
    kitchens: int | tuple[int, ...] | None = None  # training segmentation kitchens (1001-1080); None = all, seeded
    # order
    kitchens_per_split: int | None = None  # crops come from the first N of that order (more if needed)

    def __post_init__(self):
        _check_ids(self, "seg", "train")
        at_least(self, 1, "kitchens_per_split")


@dataclass(frozen=True)
class SegJob:
    """The job keys of ``dataset=seg``."""

    out: str  # the frames folder (conf: ${paths.seg})
    name: str = "seg"  # which generator runs (tasks | queries | seg)
    kitchens: int | tuple[int, ...] | None = None  # segmentation kitchen ids (train 1001-1080, val 1081-1100, test
    # 1101-1120); None = all 120
    kitchens_per_split: int | None = None  # or the first N kitchens of each split
    workers: int = 2  # processes, one kitchen at a time each

    def __post_init__(self):
        _check_ids(self, "seg", None)
        at_least(self, 1, "kitchens_per_split", "workers")

    def kitchen_ids(self) -> list[int]:
        """The segmentation kitchens to photograph, ascending."""
        return _split_ids("seg", self.kitchens, self.kitchens_per_split)


def query_kitchen_order(seed: int) -> list[int]:
    """The training segmentation kitchens in the seeded order query crops are made in."""
    ids = scenes.scenes_in("seg", "train")
    order = np.random.default_rng([int(seed), QUERY_ORDER_STREAM]).permutation(len(ids))
    return [ids[i] for i in order]


def query_kitchens(job: QueriesJob, seed: int) -> list[int]:
    """The job's kitchens: the given ids (ascending), else all in the seeded order."""
    ids = _id_list(job.kitchens)
    return ids if ids is not None else query_kitchen_order(seed)


def check_out(out: str, key: str = "dataset.out") -> Path:
    """``out`` as a Path, UserError when it exists and is not a folder."""
    path = Path(out)
    if path.exists() and not path.is_dir():
        raise UserError(f"{key}: {path} is a file, not a dataset folder")
    if path.is_symlink() and not path.exists():
        raise UserError(f"{key}: {path} is a link to {path.readlink()}, which does not exist: "
                        "create it or remove the link")
    return path


def generate_tasks(job: TasksJob, kitchen_settings, task_settings, progress: bool = True):
    """Write (or bring up to date) the task dataset the job describes; the generator's report."""
    from objdis.data.tasks import generate_task_dataset

    out = check_out(job.out)
    return generate_task_dataset(out, job.kitchen_ids(), kitchen_settings, task_settings, workers=job.workers,
                                 progress=progress)


def generate_query_images(job: QueriesJob, query_settings, progress: bool = True):
    """Render the query crops the job describes; the generator's report."""
    from objdis.data.queries import generate_queries

    out = check_out(job.out)
    return generate_queries(out, query_kitchens(job, query_settings.seed), query_settings,
                            first=job.kitchens_per_split, progress=progress)


def generate_seg_frames(job: SegJob, seg_settings, progress: bool = True):
    """Render the segmentation frames the job describes; the generator's report."""
    from objdis.data.seg_frames import generate_seg_dataset

    out = check_out(job.out)
    return generate_seg_dataset(out, job.kitchen_ids(), seg_settings, workers=job.workers, progress=progress)


def summary_seg(report) -> str:
    """Counts of a segmentation frames report, for the console."""
    c = report.manifest["counts"]
    parts = [f"{sp} {c[sp]['frames']} frames / {sum(c[sp]['masks'].values())} masks" for sp in scenes.SPLITS]
    return (f"segmentation frames at {report.out}: {len(report.kitchens)} kitchens ({len(report.generated)} generated, "
            f"{len(report.skipped)} up to date) in {formats.seconds(report.seconds)}\n  " + "; ".join(parts))


def summary_tasks(report) -> str:
    """Counts of a task dataset report, for the console."""
    m = report.manifest
    per = m["counts"]["kitchens"]
    starts = [v["start_poses"] for v in per.values()]
    poses = [v["reachable_poses"] for v in per.values()]
    pools = np.array([[v["pools"][c] for c in sorted(v["pools"])] for v in per.values()])
    cats = sorted(next(iter(per.values()))["pools"]) if per else []
    lines = [
        f"tasks dataset at {report.out}: {len(report.kitchens)} kitchens ({len(report.generated)} generated, "
        f"{len(report.skipped)} up to date) in {formats.seconds(report.seconds)}",
        f"  start poses per kitchen: min {min(starts)} max {max(starts)}; "
        f"reachable poses: min {min(poses)} max {max(poses)}",
        "  placements per category (min / mean / max over kitchens):",
    ]
    for j, c in enumerate(cats):
        lines.append(f"    {c:<11s} {pools[:, j].min():4d} / {formats.fixed(pools[:, j].mean(), 1):>6s} / "
                     f"{pools[:, j].max():4d}")
    lines.append(f"  val: {m['counts']['val']} tasks, test: {m['counts']['test']} tasks")
    return "\n".join(lines)


def summary_queries(report) -> str:
    """Counts of a query image report, for the console."""
    counts = report.manifest["counts"]
    return (f"query images at {report.out}: {sum(counts.values())} crops "
            f"({', '.join(f'{c} {n}' for c, n in counts.items())}) from {len(report.kitchens_used)} kitchens "
            f"in {formats.seconds(report.seconds)}")
