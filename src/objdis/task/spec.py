"""What one ObjDis episode is: a kitchen, a source and a destination object, placements and a start pose.

Every field is checked where it is made (finite numbers, a scene that exists, known categories), so a
task from a hand-written dict fails with one ValueError naming the field; `check_in_kitchen` adds the
checks that need the kitchen (inside the room, above the floor).
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Mapping
from dataclasses import asdict, dataclass, fields

from objdis.sim import robot as rb
from objdis.sim import scenes
from objdis.sim.objects import CATEGORIES

HORIZON_RANGE_DEG = (-90.0, 90.0)  # camera pitch of a start pose (+ = looking down)


def _check_numbers(value, n: int, what: str) -> None:
    ok = (not isinstance(value, str | bytes | Mapping)) and hasattr(value, "__len__") and len(value) == n
    ok = ok and all(isinstance(v, numbers.Real) and not isinstance(v, bool) for v in value)
    if not ok:
        raise ValueError(f"{what} must be {n} numbers, got {value!r}")
    if not all(math.isfinite(float(v)) for v in value):
        raise ValueError(f"{what} must be finite, got {value!r}")


@dataclass(frozen=True)
class Placement:
    """A world pose of an object's body origin (position m, quaternion w x y z)."""

    position: tuple[float, float, float]
    quat: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0)

    def __post_init__(self):
        _check_numbers(self.position, 3, "a placement's position")
        _check_numbers(self.quat, 4, "a placement's quat")
        if math.fsum(float(q) ** 2 for q in self.quat) < 1e-6:
            raise ValueError(f"a placement's quat must be a rotation (non-zero), got {self.quat!r}")


@dataclass(frozen=True)
class AgentPose:
    """The agent's start: base position (m, world), heading (deg, 0 = +x, counter-clockwise) and
    camera horizon (deg, + = looking down)."""

    x: float
    y: float
    yaw: float
    horizon: float = 30.0

    def __post_init__(self):
        _check_numbers((self.x, self.y, self.yaw, self.horizon), 4, "an agent pose's x, y, yaw, horizon")
        lo, hi = HORIZON_RANGE_DEG
        if not lo <= self.horizon <= hi:
            raise ValueError(f"an agent pose's horizon must be in [{lo}, {hi}] deg, got {self.horizon}")


@dataclass(frozen=True)
class Task:
    """One episode. Placements left None keep the kitchen's own placement of that object."""

    scene: int
    source: str
    destination: str
    source_placement: Placement | None = None
    destination_placement: Placement | None = None
    agent: AgentPose | None = None
    task_id: str = ""

    def __post_init__(self):
        scenes.check_scene_id(self.scene)
        for role, cat in (("source", self.source), ("destination", self.destination)):
            if not isinstance(cat, str) or cat not in CATEGORIES:
                raise ValueError(f"unknown {role} category {cat!r}; valid categories: {', '.join(CATEGORIES)}")
        if self.source == self.destination:
            raise ValueError(f"source and destination must differ (both are {self.source!r})")
        for key in ("source_placement", "destination_placement"):
            if not isinstance(getattr(self, key), Placement | None):
                raise ValueError(f"{key} must be a Placement or None, got {getattr(self, key)!r}")
        if not isinstance(self.agent, AgentPose | None):
            raise ValueError(f"agent must be an AgentPose or None, got {self.agent!r}")
        if not isinstance(self.task_id, str):
            raise ValueError(f"task_id must be a string, got {self.task_id!r}")

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, d) -> Task:
        """A task from `to_dict()`'s shape (JSON): one ValueError naming what is wrong otherwise."""
        names = [f.name for f in fields(cls)]
        if isinstance(d, Task):
            return d
        if not isinstance(d, Mapping):
            raise ValueError(f"a task must be a Task or a dict with keys {names}, got {type(d).__name__} {d!r}")
        unknown = sorted(set(d) - set(names), key=str)
        missing = [k for k in ("scene", "source", "destination") if k not in d]
        if unknown or missing:
            raise ValueError(f"task dict: unknown field(s) {unknown}, missing field(s) {missing}; valid: {names}")
        try:
            d = dict(d)
            for key in ("source_placement", "destination_placement"):
                d[key] = _from_mapping(Placement, d.get(key), key, required=("position",))
            d["agent"] = _from_mapping(AgentPose, d.get("agent"), "agent", required=("x", "y", "yaw"))
            return cls(**d)
        except (TypeError, ValueError) as e:
            where = f" {d['task_id']}" if d.get("task_id") else ""
            raise ValueError(f"bad task{where}: {e}") from None


def _from_mapping(cls, value, what: str, required: tuple[str, ...]):
    if value is None or isinstance(value, cls):
        return value
    names = [f.name for f in fields(cls)]
    if not isinstance(value, Mapping):
        raise ValueError(f"{what} must be a dict with keys {names} or null, got {value!r}")
    unknown = sorted(set(value) - set(names), key=str)
    missing = [k for k in required if k not in value]
    if unknown or missing:
        raise ValueError(f"{what}: unknown key(s) {unknown}, missing key(s) {missing}; valid: {names}")
    if cls is Placement:  # JSON lists -> tuples of floats (ints too: the bytes of to_dict() stay the same)
        parts = {k: value[k] for k in names if k in value}
        for k, n in (("position", 3), ("quat", 4)):
            if k in parts:
                _check_numbers(parts[k], n, f"{what}.{k}")
                parts[k] = tuple(float(v) for v in parts[k])
        return Placement(**parts)
    for k, v in value.items():
        if not isinstance(v, numbers.Real) or isinstance(v, bool):
            raise ValueError(f"{what}.{k} must be a number, got {v!r}")
    return AgentPose(**{k: float(v) for k, v in value.items()})


def _inside(x: float, y: float, polygon) -> bool:
    """Point in polygon (even-odd rule)."""
    inside = False
    n = len(polygon)
    for k in range(n):
        (x0, y0), (x1, y1) = polygon[k], polygon[(k + 1) % n]
        if (y0 > y) != (y1 > y) and x < x0 + (y - y0) * (x1 - x0) / (y1 - y0):
            inside = not inside
    return inside


def _edge_distance(x: float, y: float, polygon) -> float:
    best = math.inf
    n = len(polygon)
    for k in range(n):
        (x0, y0), (x1, y1) = polygon[k], polygon[(k + 1) % n]
        dx, dy = x1 - x0, y1 - y0
        u = min(max(((x - x0) * dx + (y - y0) * dy) / max(dx * dx + dy * dy, 1e-12), 0.0), 1.0)
        best = min(best, math.hypot(x - (x0 + u * dx), y - (y0 + u * dy)))
    return best


def check_in_kitchen(task: Task, layout) -> None:
    """ValueError unless the task fits its kitchen (`layout`: objdis.sim.kitchen.KitchenLayout): the
    agent's base inside the room, the placements inside the room, above the floor, below the walls' top."""
    poly = layout.polygon
    name = task.task_id or f"scene {task.scene} {task.source} -> {task.destination}"
    if task.agent is not None:
        a = task.agent
        if not _inside(a.x, a.y, poly) or _edge_distance(a.x, a.y, poly) < rb.BASE_RADIUS_M:
            raise ValueError(f"task {name}: the agent's start ({a.x:.3f}, {a.y:.3f}) is not inside the room "
                             f"(the base, radius {rb.BASE_RADIUS_M} m, must fit in {layout.room_bounds})")
    for role, p in (("source", task.source_placement), ("destination", task.destination_placement)):
        if p is None:
            continue
        x, y, z = (float(v) for v in p.position)
        if not _inside(x, y, poly) or not 0.0 < z < layout.wall_height:
            raise ValueError(f"task {name}: the {role} placement {tuple(p.position)} is not in the room "
                             f"(inside {layout.room_bounds}, 0 < z < {layout.wall_height} m)")
