"""Generating the task dataset: the kitchen files (:mod:`objdis.data.placements`, in parallel, each
kept when it is up to date), then the fixed val/test sets and the manifest. The file format is
described in :mod:`objdis.task.dataset`; this module only writes it.
"""

from __future__ import annotations

import hashlib
import json
import time
from dataclasses import asdict, dataclass
from pathlib import Path

from tqdm import tqdm

from objdis.data.placements import KitchenGenerator, KitchenSettings
from objdis.errors import at_least
from objdis.hashing import sha256_file
from objdis.parallel import run_jobs
from objdis.runs import atomic_write_text
from objdis.sim.compile import ROBOT_FILE, robot_xml
from objdis.sim.kitchen import generate_kitchen
from objdis.sim.kitchen_mjcf import kitchen_mjcf
from objdis.task import dataset as ds

__all__ = ["GenerationReport", "KitchenSettings", "TaskSetSettings", "generate_task_dataset"]

GENERATOR_REVISION = 2  # bump when a change here changes the kitchen files (resume then remakes them)
FINGERPRINT_TAG = "objdis.task.generate"  # the generator's name in the fingerprint (kept: files stay current)


@dataclass(frozen=True)
class TaskSetSettings:
    """What the fixed val/test sets (and the sampler's defaults) depend on."""

    seed: int = 0  # the fixed sets' draws (with KitchenSettings.seed: one dataset.seed)
    min_distance: float = 1.0  # m, horizontal source-destination distance of a task (the original's > 1.0 m)
    start_clearance: float = 0.6  # m, start pose to source and destination: the robot never starts inside one
    per_pair: int = 2  # fixed val/test tasks per ordered category pair and kitchen (the original's 2)
    rare_per_pair: int = 1  # ... and 1 where Egg or Spatula is involved (5 x (90*2 + 42) = 1110 per split)

    def __post_init__(self):
        at_least(self, 0, "seed", "min_distance", "start_clearance", "rare_per_pair")
        at_least(self, 1, "per_pair")

    def to_dict(self) -> dict:
        return asdict(self)


def scene_fingerprint(scene_id: int, kitchen_size: str) -> str:
    """sha256 of the kitchen's MJCF, the robot's and the generator revision: a kitchen file made from
    another kitchen, robot or generator is out of date even with the same settings."""
    xml = kitchen_mjcf(generate_kitchen(scene_id, kitchen_size), robot_file=ROBOT_FILE)
    h = hashlib.sha256(f"{FINGERPRINT_TAG}:{GENERATOR_REVISION}\n".encode())
    h.update(xml.encode())
    h.update(robot_xml())
    return h.hexdigest()


def kitchen_document(scene_id: int, settings: KitchenSettings) -> str:
    """The text of kitchens/<scene_id>.json."""
    body = KitchenGenerator(scene_id, settings).run()
    fingerprint = scene_fingerprint(scene_id, settings.kitchen_size)
    doc = {"format": ds.KITCHEN_FORMAT, "version": ds.VERSION, "scene": int(scene_id),
           "settings": settings.to_dict(), "fingerprint": fingerprint, **body}
    return ds.dumps(doc) + "\n"


def kitchen_is_current(path: Path, scene_id: int, settings: KitchenSettings) -> bool:
    """Does ``path`` hold kitchen ``scene_id`` made with exactly these settings, from the same kitchen,
    robot and generator (resume)?"""
    if not path.is_file():
        return False
    try:
        d = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError):
        return False
    return (d.get("format") == ds.KITCHEN_FORMAT and d.get("version") == ds.VERSION
            and d.get("scene") == scene_id and d.get("settings") == settings.to_dict()
            and d.get("fingerprint") == scene_fingerprint(scene_id, settings.kitchen_size))


def _kitchen_job(args: tuple[int, dict, str]) -> int:
    """Worker: generate one kitchen and write its file atomically (top level: picklable for spawn)."""
    scene_id, settings, out = args
    text = kitchen_document(scene_id, KitchenSettings(**settings))
    atomic_write_text(ds.kitchen_path(out, scene_id), text)
    return scene_id


@dataclass
class GenerationReport:
    out: Path
    kitchens: list[int]
    generated: list[int]
    skipped: list[int]
    manifest: dict
    seconds: float


def _write_kitchens(out: Path, todo: list[int], skipped: list[int], settings: KitchenSettings, workers: int,
                    progress: bool) -> None:
    """The kitchen files of ``todo``, over ``workers`` spawned processes (in-process for one)."""
    jobs = [(k, settings.to_dict(), str(out)) for k in todo]
    bar = tqdm(total=len(todo) + len(skipped), initial=len(skipped), desc="kitchens", unit="kitchen",
               disable=not progress)
    run_jobs(_kitchen_job, jobs, workers, lambda _: bar.update(1))
    bar.close()


def generate_task_dataset(out: str | Path, kitchens: list[int], settings: KitchenSettings,
                          task_settings: TaskSetSettings, workers: int = 2,
                          progress: bool = True) -> GenerationReport:
    """Write (or bring up to date) the dataset at ``out``: kitchen files in parallel over ``workers``
    processes (spawned; an up-to-date file is kept), then val/test and the manifest."""
    t0 = time.perf_counter()
    out = Path(out)
    kitchens = sorted(set(int(k) for k in kitchens))
    todo = [k for k in kitchens if not kitchen_is_current(ds.kitchen_path(out, k), k, settings)]
    skipped = [k for k in kitchens if k not in todo]
    _write_kitchens(out, todo, skipped, settings, workers, progress)

    data = {}
    for k in kitchens:
        path = ds.kitchen_path(out, k)
        doc = json.loads(path.read_text())
        data[k] = ds.KitchenData.from_dict(doc)
    files = {f"kitchens/{k}.json": sha256_file(ds.kitchen_path(out, k)) for k in kitchens}
    counts: dict = {"kitchens": {}}
    for k, kd in data.items():
        counts["kitchens"][str(k)] = {
            "reachable_poses": len(kd.reachable_poses),
            "start_poses": len(kd.start_poses),
            "pools": {c: len(p) for c, p in kd.pools.items()},
        }
    ts = task_settings
    for split in ds.FIXED_SPLITS:
        tasks = ds.fixed_tasks(data, split, ts.seed, ts.min_distance, ts.start_clearance, ts.per_pair,
                               ts.rare_per_pair)
        text = "".join(ds.dumps(t.to_dict()) + "\n" for t in tasks)
        atomic_write_text(out / f"{split}.jsonl", text)
        files[f"{split}.jsonl"] = sha256_file(out / f"{split}.jsonl")
        counts[split] = len(tasks)
    manifest = {
        "format": ds.FORMAT,
        "version": ds.VERSION,
        "settings": {"kitchen": settings.to_dict(), "tasks": ts.to_dict()},
        "kitchens": kitchens,
        "files": files,
        "counts": counts,
    }
    atomic_write_text(out / "manifest.json", json.dumps(manifest, sort_keys=True, indent=1) + "\n")
    return GenerationReport(out, kitchens, todo, skipped, manifest, time.perf_counter() - t0)
