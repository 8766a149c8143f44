"""The task dataset on disk (APND-style): its format, the readers, the training-task sampler and the
fixed val/test sets. :mod:`objdis.data.tasks` computes and writes it.

README section (the text to paste under "## Datasets"):

    objdis gen-dataset dataset=tasks          # data/tasks/: ~9 min on 2 cores (30 kitchens, 400 placements each)
    objdis gen-dataset dataset=tasks profile=tiny   # data/tasks-tiny/: 3 tiny kitchens, seconds
    objdis gen-dataset dataset=queries        # data/queries/: 8 query crops per category, ~15 s

    Like the original APND dataset, every task kitchen gets the agent poses it can stand in and, for
    each of the 12 categories, a pool of placements of its object that are free of other objects,
    stable under physics, visible from a reachable pose and graspable by the arm. Training tasks are
    drawn on the fly (`TaskSampler(dir, "train").sample(rng)`): a kitchen, two categories, placements
    more than 1 m apart, a start pose. Val and test are fixed sets (`load_tasks(dir, "test")`):
    2 tasks per ordered category pair and kitchen, 1 where Egg or Spatula is involved, i.e.
    5 x (90 x 2 + 42) = 1110 tasks each. Placements need 0.6 m free above the object (room for the
    arm to reach down and lift), so shelf levels are all but excluded. Generation is seeded,
    byte-identical on any machine, parallel over kitchens (dataset.workers) and resumable (a kitchen
    file made with the same settings, kitchen, robot and generator is kept). Query images
    (`QueryBank("data/queries").sample(category, rng)`, objdis.task.queries) are crops of each
    category's two query instances, which no task kitchen contains.

Folder layout (format "objdis-tasks", version 1):

| file                | contents                                                                        |
|---------------------|---------------------------------------------------------------------------------|
| manifest.json       | format, version, settings (kitchen + task-set), kitchens (ids), files (relative |
|                     | path -> sha256), counts (per kitchen: poses and pool sizes; val/test tasks)     |
| kitchens/<id>.json  | one kitchen (format "objdis-tasks-kitchen"), fields below                       |
| val.jsonl           | the fixed val set: one `Task.to_dict()` per line                                |
| test.jsonl          | the fixed test set, same shape; ids `<split>-<kitchen:02d>-<k:04d>`               |

A kitchen file (compact JSON, keys sorted, numbers rounded to 5 decimals):

| key                                   | meaning                                                         |
|---------------------------------------|-----------------------------------------------------------------|
| format, version, scene, settings,     | header: what made it; a file with other settings or another     |
| fingerprint                           | fingerprint (sha256 of kitchen MJCF + robot + generator) is     |
|                                       | remade by the next run, an up-to-date one is kept               |
| reachable_poses                       | [[x, y, yaw deg]]: every collision-free pose of the 0.25 m grid  |
|                                       | (8 headings, arm in its start pose, horizon 30), in grid order  |
| start_poses                           | [[x, y, yaw deg, horizon]]: ~130 of them, touching no object    |
| pools.<Category>.object / .instance   | the body (named by the category) and its instance index         |
| pools.<Category>.placements[]         | {position [x,y,z], quat [w,x,y,z], receptacle, visible_from     |
|                                       | (index into reachable_poses), grasp [x, y, yaw deg, arm height, |
|                                       | hand x, y, z in the arm-root frame]: a base pose and arm        |
|                                       | configuration that puts the magnet on the object}               |

Sampled and fixed tasks keep every other object at its kitchen placement; the start pose is at least
``start_clearance`` (0.6 m) from both placements so the robot never starts inside a moved object.
"""

from __future__ import annotations

import functools
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from objdis.errors import DataError, UserError
from objdis.hashing import sha256_file
from objdis.sim import scenes
from objdis.sim.objects import CATEGORIES
from objdis.task.spec import AgentPose, Placement, Task

FORMAT = "objdis-tasks"
KITCHEN_FORMAT = "objdis-tasks-kitchen"
VERSION = 1
COMMAND = "objdis gen-dataset dataset=tasks"
FIXED_SPLITS = ("val", "test")
RARE_CATEGORIES = ("Egg", "Spatula")  # pairs involving them get 1 fixed task instead of 2 (the original)


def dumps(obj) -> str:
    """The one JSON text of ``obj``: sorted keys, no spaces (stable bytes)."""
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), allow_nan=False)


def kitchen_path(root: str | Path, scene: int) -> Path:
    return Path(root) / "kitchens" / f"{int(scene)}.json"


def check_header(d: dict, path: Path, fmt: str, root: Path) -> None:
    """DataError unless ``d`` is of format ``fmt`` and this version."""
    if not isinstance(d, dict) or d.get("format") != fmt:
        got = d.get("format") if isinstance(d, dict) else type(d).__name__
        raise DataError(f"{path} is not an {fmt!r} file (format {got!r}): regenerate with {COMMAND}")
    if d.get("version") != VERSION:
        raise DataError(f"dataset at {root} is version {d.get('version')}, this objdis reads {VERSION}: "
                        f"regenerate with {COMMAND}")


def _read_json(path: Path, root: Path) -> dict:
    if not path.is_file():
        raise DataError(f"no task dataset at {root}: {path} is missing; create it with {COMMAND}")
    try:
        return json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
        raise DataError(f"{path} is not valid JSON ({e}): regenerate with {COMMAND}") from None


def _field(d: dict, dotted: str, ok, want: str, path: Path):
    """The value at ``dotted`` (``settings.kitchen.kitchen_size``) of ``d``, DataError naming the file
    and the field unless ``ok(value)``."""
    v = d
    for part in dotted.split("."):
        if not isinstance(v, dict) or part not in v:
            raise DataError(f"{path}: field {dotted!r} is missing (hand-edited?): regenerate with {COMMAND}")
        v = v[part]
    if not ok(v):
        raise DataError(f"{path}: field {dotted!r} must be {want}, got {v!r} (hand-edited?): regenerate with {COMMAND}")
    return v


def _is_number(v) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool) and np.isfinite(v)


def _is_count(v) -> bool:
    return isinstance(v, int) and not isinstance(v, bool) and v >= 0


def _is_task_scene(v) -> bool:
    return isinstance(v, int) and not isinstance(v, bool) and v in scenes.TASK_SCENES


def check_manifest(d: dict, path: Path) -> None:
    """DataError naming ``path`` and the field unless every field the readers use has its type."""
    _field(d, "kitchens", lambda v: isinstance(v, list) and v and all(map(_is_task_scene, v))
           and v == sorted(set(v)), "a sorted list of task kitchen ids (1-30)", path)
    _field(d, "files", lambda v: isinstance(v, dict) and all(isinstance(k, str) and isinstance(h, str)
                                                              for k, h in v.items()),
           "a mapping of relative paths to sha256 digests", path)
    _field(d, "settings.kitchen.kitchen_size", lambda v: v in ("full", "tiny"), "'full' or 'tiny'", path)
    for key in ("min_distance", "start_clearance"):
        _field(d, f"settings.tasks.{key}", _is_number, "a number", path)
    _field(d, "counts.kitchens", lambda v: isinstance(v, dict), "a mapping of kitchens to counts", path)
    for split in FIXED_SPLITS:
        _field(d, f"counts.{split}", _is_count, "a count", path)


def read_manifest(root: str | Path) -> dict:
    """The checked manifest of the dataset at ``root`` (DataError when missing, foreign, outdated or
    with a field of the wrong type)."""
    root = Path(root)
    path = root / "manifest.json"
    d = _read_json(path, root)
    check_header(d, path, FORMAT, root)
    check_manifest(d, path)
    return d


def dataset_kitchen_size(manifest: dict, root: str | Path) -> str:
    """"full" or "tiny": the kitchens the dataset at ``root`` was made for (an env must load the same)."""
    return _field(manifest, "settings.kitchen.kitchen_size", lambda v: v in ("full", "tiny"), "'full' or 'tiny'",
                  Path(root) / "manifest.json")


def _verify(root: Path, manifest: dict, rel: str) -> Path:
    path = root / rel
    want = manifest.get("files", {}).get(rel)
    if not path.is_file():
        raise DataError(f"no task dataset at {root}: {path} is missing; create it with {COMMAND}")
    if want is None:
        raise DataError(f"{root / 'manifest.json'}: field 'files' has no entry for {rel} (hand-edited?): "
                        f"regenerate with {COMMAND}")
    if sha256_file(path) != want:
        raise DataError(f"{path} does not match the manifest's sha256 (modified or half-written): "
                        f"regenerate with {COMMAND}")
    return path


# --------------------------------------------------------------------------- kitchen data
@dataclass(frozen=True)
class PoolPlacement:
    """One valid placement of a kitchen's object of some category."""

    position: tuple[float, float, float]
    quat: tuple[float, float, float, float]
    receptacle: str
    visible_from: int  # index into KitchenData.reachable_poses
    grasp: tuple[float, ...]  # x, y, yaw deg, arm height, hand x, y, z (arm-root frame)

    @property
    def placement(self) -> Placement:
        return Placement(self.position, self.quat)


@dataclass(frozen=True)
class KitchenData:
    """One kitchen of the dataset: its poses and placement pools."""

    scene: int
    settings: dict
    reachable_poses: np.ndarray  # (n, 3) x, y, yaw deg
    start_poses: np.ndarray  # (m, 4) x, y, yaw deg, horizon
    instances: dict[str, int]  # category -> instance index of this kitchen's object
    pools: dict[str, tuple[PoolPlacement, ...]]

    @functools.cached_property
    def _positions(self) -> dict[str, np.ndarray]:
        return {c: np.array([p.position for p in ps], float).reshape(-1, 3) for c, ps in self.pools.items()}

    def positions(self, category: str) -> np.ndarray:
        """(k, 3) positions of the pool of ``category``."""
        return self._positions[category]

    def start_pose(self, k: int) -> AgentPose:
        x, y, yaw, horizon = (float(v) for v in self.start_poses[k])
        return AgentPose(x, y, yaw, horizon)

    @classmethod
    def from_dict(cls, d: dict) -> KitchenData:
        pools = {
            cat: tuple(PoolPlacement(tuple(p["position"]), tuple(p["quat"]), p["receptacle"], int(p["visible_from"]),
                                     tuple(p["grasp"])) for p in pool["placements"])
            for cat, pool in d["pools"].items()
        }
        return cls(
            scene=int(d["scene"]),
            settings=d["settings"],
            reachable_poses=np.array(d["reachable_poses"], float).reshape(-1, 3),
            start_poses=np.array(d["start_poses"], float).reshape(-1, 4),
            instances={cat: int(pool["instance"]) for cat, pool in d["pools"].items()},
            pools=pools,
        )


def load_kitchen(root: str | Path, scene: int, manifest: dict | None = None) -> KitchenData:
    """The data of kitchen ``scene`` (DataError when it is not in the dataset or its file is bad)."""
    root = Path(root)
    manifest = manifest or read_manifest(root)
    if int(scene) not in manifest["kitchens"]:
        raise DataError(f"kitchen {scene} is not in the dataset at {root} (kitchens {manifest['kitchens']}): "
                         f"generate it with {COMMAND} dataset.kitchens=[...]")
    rel = f"kitchens/{int(scene)}.json"
    path = _verify(root, manifest, rel)
    d = _read_json(path, root)
    check_header(d, path, KITCHEN_FORMAT, root)
    try:
        return KitchenData.from_dict(d)
    except (KeyError, TypeError, ValueError) as e:  # a field missing or of the wrong shape
        raise DataError(f"{path}: a kitchen file with a bad field ({type(e).__name__}: {e}): "
                        f"regenerate with {COMMAND}") from None


def load_tasks(root: str | Path, split: str) -> list[Task]:
    """The fixed tasks of ``split`` ("val" or "test"), in their stable order."""
    if split not in FIXED_SPLITS:
        raise ValueError(f"split {split!r} has no fixed task set (val, test); training tasks are sampled: "
                         "use TaskSampler(dir, 'train')")
    root = Path(root)
    manifest = read_manifest(root)
    path = _verify(root, manifest, f"{split}.jsonl")
    tasks = []
    for n, line in enumerate(path.read_text().splitlines(), 1):
        if line.strip():
            try:
                tasks.append(Task.from_dict(json.loads(line)))
            except (json.JSONDecodeError, KeyError, TypeError, ValueError) as e:
                raise DataError(f"{path}:{n}: not a task ({type(e).__name__}: {e}): "
                                f"regenerate with {COMMAND}") from None
    return tasks


def task_subset(tasks: list[Task], n: int | None, seed: int | None = None) -> list[Task]:
    """``n`` of ``tasks``: the first n (``seed`` None), or n drawn without replacement by ``seed``, kept in the
    split's order. The fixed test set is stored kitchen by kitchen, so its first 300 tasks hold only two of the
    five test kitchens; a seeded subset spreads over all of them and is the same for every policy evaluated."""
    if n is None or n >= len(tasks):
        return list(tasks)
    if seed is None:
        return list(tasks[:n])
    keep = np.sort(np.random.default_rng(int(seed)).permutation(len(tasks))[:n])
    return [tasks[i] for i in keep]


# --------------------------------------------------------------------------- task drawing
class NoTaskError(ValueError):
    """A kitchen's pools hold no source / destination / start combination that meets the distances."""


def draw_task(kd: KitchenData, source: str, destination: str, rng: np.random.Generator,
              min_distance: float, start_clearance: float, task_id: str = "", attempts: int = 200) -> Task:
    """A task in kitchen ``kd``: a source placement, a destination placement more than ``min_distance``
    (horizontal) from it, a start pose at least ``start_clearance`` from both (NoTaskError if none)."""
    src, dst = kd.positions(source), kd.positions(destination)
    starts = kd.start_poses
    if len(src) and len(dst) and len(starts):
        for _ in range(attempts):
            a = int(rng.integers(len(src)))
            far = np.flatnonzero(np.hypot(dst[:, 0] - src[a, 0], dst[:, 1] - src[a, 1]) > min_distance)
            if len(far) == 0:
                continue
            b = int(far[rng.integers(len(far))])
            clear = np.flatnonzero(
                (np.hypot(starts[:, 0] - src[a, 0], starts[:, 1] - src[a, 1]) >= start_clearance)
                & (np.hypot(starts[:, 0] - dst[b, 0], starts[:, 1] - dst[b, 1]) >= start_clearance)
            )
            if len(clear) == 0:
                continue
            k = int(clear[rng.integers(len(clear))])
            return Task(kd.scene, source, destination, kd.pools[source][a].placement,
                        kd.pools[destination][b].placement, kd.start_pose(k), task_id)
    raise NoTaskError(f"kitchen {kd.scene}: no {source} and {destination} placements more than {min_distance} m apart "
                      f"with a start pose {start_clearance} m from both (pools {len(src)} / {len(dst)}); "
                      f"generate more placements (dataset.placements_per_category) or relax dataset.min_distance / "
                      f"dataset.start_clearance")


def pair_count(source: str, destination: str, per_pair: int = 2, rare_per_pair: int = 1) -> int:
    """Fixed tasks per ordered pair: 1 where Egg or Spatula is involved, else 2 (the original)."""
    return rare_per_pair if (source in RARE_CATEGORIES or destination in RARE_CATEGORIES) else per_pair


def fixed_tasks(kitchens: dict[int, KitchenData], split: str, seed: int, min_distance: float,
                start_clearance: float, per_pair: int = 2, rare_per_pair: int = 1,
                categories: tuple[str, ...] = CATEGORIES) -> list[Task]:
    """The fixed set of ``split``: for each of its kitchens (ascending) and each ordered category pair
    (source, destination in category order), ``pair_count`` tasks with ids ``<split>-<kk>-<nnnn>``.
    Each pair draws from its own generator ([seed, 1000 + kitchen, source index, destination index])."""
    out = []
    for scene in sorted(k for k in kitchens if scenes.scene_split(k) == split):
        kd, n = kitchens[scene], 0
        for s in categories:
            for d in categories:
                if s == d:
                    continue
                rng = np.random.default_rng([seed, 1000 + scene, CATEGORIES.index(s), CATEGORIES.index(d)])
                for _ in range(pair_count(s, d, per_pair, rare_per_pair)):
                    try:
                        task = draw_task(kd, s, d, rng, min_distance, start_clearance, f"{split}-{scene:02d}-{n:04d}")
                    except NoTaskError as e:  # the settings leave too few placements: the user's to change
                        raise UserError(f"the fixed {split} set: {e}") from None
                    out.append(task)
                    n += 1
    return out


class TaskSampler:
    """Training tasks drawn on the fly, like the original: a random kitchen of ``split``, two distinct
    categories, a random source placement, a destination placement more than ``min_distance`` from it
    and a random start pose. Kitchens are read on first use."""

    def __init__(self, dataset_dir: str | Path, split: str = "train", categories: tuple[str, ...] | None = None,
                 min_distance: float | None = None, start_clearance: float | None = None):
        self.root = Path(dataset_dir)
        self.manifest = read_manifest(self.root)
        if split not in scenes.SPLITS:
            raise ValueError(f"unknown split {split!r}; use train, val or test")
        self.split = split
        self.kitchens = [k for k in self.manifest["kitchens"] if scenes.scene_split(k) == split]
        if not self.kitchens:
            raise DataError(f"the dataset at {self.root} has no {split} kitchens "
                            f"(kitchens {self.manifest['kitchens']}): generate them with {COMMAND}")
        self.categories = tuple(categories) if categories is not None else CATEGORIES
        bad = [c for c in self.categories if c not in CATEGORIES]
        if bad or len(set(self.categories)) < 2:
            raise ValueError(f"categories must be >= 2 distinct task categories, got {list(self.categories)}; "
                             f"valid: {', '.join(CATEGORIES)}")
        ts = self.manifest["settings"]["tasks"]
        self.min_distance = float(ts["min_distance"] if min_distance is None else min_distance)
        self.start_clearance = float(ts["start_clearance"] if start_clearance is None else start_clearance)
        self._data: dict[int, KitchenData] = {}

    @property
    def kitchen_size(self) -> str:
        """"full" or "tiny": the env must load kitchens of this size."""
        return str(self.manifest["settings"]["kitchen"]["kitchen_size"])

    def kitchen(self, scene: int) -> KitchenData:
        if scene not in self._data:
            self._data[scene] = load_kitchen(self.root, scene, self.manifest)
        return self._data[scene]

    def sample(self, rng: np.random.Generator) -> Task:
        last: NoTaskError | None = None
        for _ in range(20):
            scene = self.kitchens[int(rng.integers(len(self.kitchens)))]
            a, b = rng.choice(len(self.categories), size=2, replace=False)
            try:
                return draw_task(self.kitchen(scene), self.categories[a], self.categories[b], rng,
                                 self.min_distance, self.start_clearance, attempts=50)
            except NoTaskError as e:  # a pair with no valid combination in that kitchen: draw again
                last = e
        raise DataError(f"could not sample a {self.split} task from the dataset at {self.root} in 20 draws: {last}")
