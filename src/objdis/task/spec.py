"""What one ObjDis episode is: a kitchen, a source and a destination object, placements and a start pose."""

from __future__ import annotations

from dataclasses import asdict, dataclass

from objdis.sim import scenes
from objdis.sim.objects import CATEGORIES


@dataclass(frozen=True)
class Placement:
    """A world pose of an object's body origin (position m, quaternion w x y z)."""

    position: tuple[float, float, float]
    quat: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0)


@dataclass(frozen=True)
class AgentPose:
    """The agent's start: base position (m, world), heading (deg, 0 = +x, counter-clockwise) and
    camera horizon (deg, + = looking down)."""

    x: float
    y: float
    yaw: float
    horizon: float = 30.0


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
            if cat not in CATEGORIES:
                raise ValueError(f"unknown {role} category {cat!r}; valid categories: {', '.join(CATEGORIES)}")
        if self.source == self.destination:
            raise ValueError(f"source and destination must differ (both are {self.source!r})")

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> Task:
        d = dict(d)
        unknown = set(d) - {f for f in cls.__dataclass_fields__}
        if unknown:
            raise ValueError(f"unknown task field(s) {sorted(unknown)}; valid: {sorted(cls.__dataclass_fields__)}")
        for key in ("source_placement", "destination_placement"):
            if d.get(key) is not None and not isinstance(d[key], Placement):
                p = d[key]
                d[key] = Placement(tuple(float(v) for v in p["position"]), tuple(float(v) for v in p.get("quat", (1, 0, 0, 0))))
        if d.get("agent") is not None and not isinstance(d["agent"], AgentPose):
            d["agent"] = AgentPose(**{k: float(v) for k, v in d["agent"].items()})
        d["scene"] = int(d["scene"])
        return cls(**d)
