"""What a kitchen is: structures made of boxes, receptacles (surfaces objects stand on), the placed
objects, the walkway and the colours (plain data; :mod:`objdis.sim.kitchen` draws one).

Frames: world z up, floor top at z=0, room interior centred on the origin. Every structure box is
axis-aligned in the world. A receptacle's own frame has yaw ``yaw``; for a counter or shelf its local
+y points out of the edge a robot stands at (``fronts`` holds those out-of-edge directions in world
xy, for every receptacle).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from objdis.sim.kitchen.floorplan import ROBOT_RADIUS, cell_of, flood, occupancy_grid

REACH_DEPTH = 0.4  # front strip depth for graspable task objects
NON_BLOCKING = ("floor", "decor")  # structure kinds that are no obstacle on the floor


@dataclass(frozen=True)
class Box:
    """One geom. shape "box": half_size = half extents; "cylinder": (radius, radius, half height)."""

    center: tuple[float, float, float]
    half_size: tuple[float, float, float]
    yaw: float = 0.0
    rgba: tuple[float, float, float, float] = (0.7, 0.7, 0.7, 1.0)
    material: str | None = None  # a key of KitchenLayout.palette
    collide: bool = True  # False: visual-only ("decor" class)
    shape: str = "box"


@dataclass
class Structure:
    name: str
    kind: str  # floor wall counter sink stove fridge shelf table chair island decor
    boxes: list[Box] = field(default_factory=list)
    front: tuple[float, float] | None = None  # world xy direction its working face looks to


@dataclass(frozen=True)
class Receptacle:
    name: str
    kind: str  # countertop sink stove table shelf
    center: tuple[float, float, float]  # z = top surface height
    half_size_xy: tuple[float, float]  # in the receptacle frame
    yaw: float
    reach_depth: float = REACH_DEPTH
    fronts: tuple[tuple[float, float], ...] = ()  # world xy unit vectors out of robot-side edges
    headroom: float = 1.0  # free height above the surface

    @property
    def front(self) -> tuple[float, float] | None:
        return self.fronts[0] if self.fronts else None

    def to_world(self, local_xy) -> np.ndarray:
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        x, y = local_xy
        return np.array([self.center[0] + c * x - s * y, self.center[1] + s * x + c * y])

    def to_local(self, world_xy) -> np.ndarray:
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        dx, dy = world_xy[0] - self.center[0], world_xy[1] - self.center[1]
        return np.array([c * dx + s * dy, -s * dx + c * dy])

    def local_front(self, f) -> tuple[int, int]:
        """(axis, sign) of a world front direction in the receptacle frame."""
        lf = self.to_local((self.center[0] + f[0], self.center[1] + f[1]))
        axis = int(abs(lf[1]) > abs(lf[0]))
        return axis, (1 if lf[axis] > 0 else -1)

    def front_edges(self) -> list[tuple[np.ndarray, np.ndarray]]:
        """World xy end points of every front edge."""
        out = []
        for f in self.fronts:
            axis, sign = self.local_front(f)
            h = self.half_size_xy
            if axis == 1:
                a, b = (-h[0], sign * h[1]), (h[0], sign * h[1])
            else:
                a, b = (sign * h[0], -h[1]), (sign * h[0], h[1])
            out.append((self.to_world(a), self.to_world(b)))
        return out

    def strip(self, margin: float, front=None) -> tuple[list[float], list[float]]:
        """Local (lo, hi) bounds of the surface shrunk by ``margin``; with a ``front`` (a world xy
        direction from ``fronts``), only the ``reach_depth`` strip along that working edge."""
        h = self.half_size_xy
        lo, hi = [-h[0] + margin, -h[1] + margin], [h[0] - margin, h[1] - margin]
        if front is not None:
            axis, sign = self.local_front(front)
            edge = h[axis] - min(self.reach_depth, 2 * h[axis])
            if sign > 0:
                lo[axis] = max(lo[axis], edge)
            else:
                hi[axis] = min(hi[axis], -edge)
        return lo, hi

    def contains(self, world_xy, radius: float = 0.0, margin: float = 0.0) -> bool:
        lx, ly = self.to_local(world_xy)
        m = radius + margin
        return abs(lx) <= self.half_size_xy[0] - m + 1e-9 and abs(ly) <= self.half_size_xy[1] - m + 1e-9


@dataclass(frozen=True)
class PlacedObject:
    name: str
    category: str
    instance_index: int
    pos: tuple[float, float, float]
    quat: tuple[float, float, float, float]
    receptacle: str


@dataclass(frozen=True)
class Paint:
    """The colour(s) of one material slot; ``finish`` tells kitchen_mjcf which texture to make."""

    rgb1: tuple[float, float, float]
    rgb2: tuple[float, float, float]
    finish: str  # wood butcher tile stone plaster granite gradient plain metal glass

    @property
    def rgba(self) -> tuple[float, float, float, float]:
        if self.finish in ("tile", "wood", "butcher"):
            mean = tuple(round((x + y) / 2, 4) for x, y in zip(self.rgb1, self.rgb2, strict=True))
            return mean + (1.0,)
        return tuple(self.rgb1) + (1.0,)


@dataclass
class KitchenLayout:
    scene_id: int
    size: str
    seed: int
    room_bounds: tuple[tuple[float, float], tuple[float, float]]  # interior floor ((x0, y0), (x1, y1))
    polygon: list[tuple[float, float]]  # interior outline, counter-clockwise
    wall_height: float
    structures: list[Structure]
    receptacles: list[Receptacle]
    objects: list[PlacedObject]
    agent_spawn: tuple[float, float, float]  # x, y, yaw
    palette: dict[str, Paint]  # material slot -> colours; Box.material names a slot

    def structure(self, name: str) -> Structure:
        return next(s for s in self.structures if s.name == name)

    def receptacle(self, name: str) -> Receptacle:
        return next(r for r in self.receptacles if r.name == name)

    def object(self, name: str) -> PlacedObject:
        return next(o for o in self.objects if o.name == name)

    @property
    def center(self) -> tuple[float, float]:
        (x0, y0), (x1, y1) = self.room_bounds
        return ((x0 + x1) / 2, (y0 + y1) / 2)

    def occupancy(
        self, resolution: float = 0.05, inflate: float = 0.0
    ) -> tuple[np.ndarray, tuple[float, float]]:
        """(grid[ny, nx] bool, origin_xy): True where a cell of the interior floor overlaps a structure
        footprint grown by ``inflate``. Cell (i, j) spans origin + (j, i) * resolution .. +resolution."""
        boxes = [b for s in self.structures if s.kind not in NON_BLOCKING for b in s.boxes if b.collide]
        return occupancy_grid(boxes, self.room_bounds, resolution, inflate), self.room_bounds[0]

    def free_region(self, resolution: float = 0.05, inflate: float = ROBOT_RADIUS) -> np.ndarray:
        """The cells a robot centre can reach from agent_spawn (robot footprint = disc of ``inflate``)."""
        grid, origin = self.occupancy(resolution, inflate)
        i, j = cell_of(self.agent_spawn[:2], origin, resolution)
        seed = np.zeros_like(grid)
        seed[i, j] = True
        return flood(~grid, seed)
