"""Procedural kitchens (pure Python + numpy): room, counters, sink, stove, fridge, shelves, table/island,
chairs, receptacles, object placements, materials and lights. :mod:`objdis.sim.kitchen_mjcf` turns a
:class:`KitchenLayout` into MJCF.

Frames: world z up, floor top at z=0, room interior centred on the origin. Wall items (counters,
fridge, shelves) are laid out along the room's wall segments in a segment frame (s along the wall,
t from the wall into the room); every structure box ends up axis-aligned in the world. A
receptacle's own frame has yaw ``yaw``; for a counter or shelf its local +y points out of the edge a
robot stands at (``fronts`` holds those out-of-edge directions in world xy, for every receptacle).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from objdis.sim import objects as ob
from objdis.sim.scenes import check_scene_id, scene_seed

ROBOT_RADIUS = 0.22
SPAWN_CLEARANCE = 0.35
REACH_DEPTH = 0.4  # front strip depth for graspable task objects
FRONT_REACH = 0.35  # a reachable robot cell must be this close to a front edge
PLACE_GAP = 0.02
DROP = 0.002
NON_BLOCKING = ("floor", "decor")


@dataclass(frozen=True)
class Box:
    """One geom. shape "box": half_size = half extents; "cylinder": (radius, radius, half height)."""

    center: tuple[float, float, float]
    half_size: tuple[float, float, float]
    yaw: float = 0.0
    rgba: tuple[float, float, float, float] = (0.7, 0.7, 0.7, 1.0)
    material: str | None = None  # a key of KitchenLayout.materials
    collide: bool = True  # False: visual-only ("decor" class)
    shape: str = "box"


@dataclass
class Structure:
    name: str
    kind: str  # floor wall counter sink stove fridge shelf table chair island decor
    boxes: list[Box] = field(default_factory=list)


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
    finish: str  # wood tile stone plaster granite plain metal glass

    @property
    def rgba(self) -> tuple[float, float, float, float]:
        if self.finish in ("tile", "wood"):
            return tuple(round((x + y) / 2, 4) for x, y in zip(self.rgb1, self.rgb2)) + (1.0,)
        return tuple(self.rgb1) + (1.0,)


@dataclass
class KitchenLayout:
    scene_id: int
    size: str
    seed: int
    room_bounds: tuple[tuple[float, float], tuple[float, float]]  # interior floor ((xmin, ymin), (xmax, ymax))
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

    def occupancy(self, resolution: float = 0.05, inflate: float = 0.0) -> tuple[np.ndarray, tuple[float, float]]:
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


def occupancy_grid(boxes, bounds, res, inflate) -> np.ndarray:
    (x0, y0), (x1, y1) = bounds
    nx, ny = int(math.ceil((x1 - x0) / res - 1e-9)), int(math.ceil((y1 - y0) / res - 1e-9))
    xs, ys = x0 + (np.arange(nx) + 0.5) * res, y0 + (np.arange(ny) + 0.5) * res
    grid = np.zeros((ny, nx), bool)
    for b in boxes:
        if b.center[2] - b.half_size[2] > 1.9:  # above anything the robot has
            continue
        c, s = math.cos(b.yaw), math.sin(b.yaw)
        hx, hy = b.half_size[0] + res / 2, b.half_size[1] + res / 2  # any overlap with the cell counts
        ex = abs(c) * hx + abs(s) * hy + inflate
        ey = abs(s) * hx + abs(c) * hy + inflate
        j0, j1 = np.searchsorted(xs, [b.center[0] - ex, b.center[0] + ex])
        i0, i1 = np.searchsorted(ys, [b.center[1] - ey, b.center[1] + ey])
        if j0 >= j1 or i0 >= i1:
            continue
        dx = xs[None, j0:j1] - b.center[0]
        dy = ys[i0:i1, None] - b.center[1]
        lx, ly = np.abs(c * dx + s * dy), np.abs(-s * dx + c * dy)
        d2 = np.maximum(lx - hx, 0) ** 2 + np.maximum(ly - hy, 0) ** 2
        grid[i0:i1, j0:j1] |= d2 <= inflate**2 + 1e-12
    return grid


def cell_of(xy, origin, res) -> tuple[int, int]:
    return int((xy[1] - origin[1]) // res), int((xy[0] - origin[0]) // res)


def flood(free: np.ndarray, seed: np.ndarray) -> np.ndarray:
    """4-connected flood fill of ``free`` from ``seed``."""
    reach = seed & free
    count = int(reach.sum())
    while True:
        n = reach.copy()
        n[1:] |= reach[:-1]
        n[:-1] |= reach[1:]
        n[:, 1:] |= reach[:, :-1]
        n[:, :-1] |= reach[:, 1:]
        n &= free
        c = int(n.sum())
        if c == count:
            return n
        reach, count = n, c


def components(free: np.ndarray) -> list[np.ndarray]:
    """Connected components of ``free``, biggest first."""
    left, out = free.copy(), []
    while left.any():
        i, j = np.argwhere(left)[0]
        seed = np.zeros_like(left)
        seed[i, j] = True
        comp = flood(left, seed)
        out.append(comp)
        left &= ~comp
    return sorted(out, key=lambda c: -int(c.sum()))


def edge_reachable(reach: np.ndarray, origin, res, a, b, dist: float = FRONT_REACH) -> bool:
    """Is a reachable cell centre within ``dist`` of the segment a-b?"""
    ii, jj = np.nonzero(reach)
    p = np.stack([origin[0] + (jj + 0.5) * res, origin[1] + (ii + 0.5) * res], 1)
    ab = np.asarray(b) - np.asarray(a)
    u = np.clip(((p - a) @ ab) / max(ab @ ab, 1e-12), 0, 1)
    d = np.linalg.norm(p - (np.asarray(a) + u[:, None] * ab), axis=1)
    return bool((d <= dist).any())


def yaw_quat(yaw: float) -> tuple[float, float, float, float]:
    return (math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2))


# --------------------------------------------------------------------------- objects
_TASK_PREF = {  # receptacle-kind weights per task category
    "food": {"countertop": 2, "table": 2, "shelf": 1, "sink": 0.5, "stove": 0.3},
    "Pot": {"stove": 3, "countertop": 2, "table": 1, "shelf": 0.5},
    "Pan": {"stove": 3, "countertop": 2, "table": 0.5, "shelf": 0.5},
    "Mug": {"countertop": 2, "table": 2, "shelf": 1.5, "sink": 0.5},
    "Spatula": {"countertop": 2, "stove": 1, "table": 1},
    "SoapBottle": {"countertop": 3, "shelf": 1, "table": 0.5},
}
_DISTRACTOR_PREF = {"countertop": 2, "table": 1.5, "shelf": 2, "sink": 0.5, "stove": 0.3}


def _pref(category: str) -> dict[str, float]:
    if category in ("Mug", "Cup"):
        return _TASK_PREF["Mug"]
    return _TASK_PREF.get(category, _TASK_PREF["food"])


def place_objects(rng, receptacles, n_distractors: int) -> list[PlacedObject]:
    """The 12 task objects in reachable front strips, then distractors anywhere; raises on failure."""
    placed: list[tuple[PlacedObject, float, float]] = []  # (object, radius, surface z)

    def free(xy, r, z) -> bool:
        return all(
            abs(z - pz) > 0.3 or math.hypot(xy[0] - o.pos[0], xy[1] - o.pos[1]) >= r + pr + PLACE_GAP
            for o, pr, pz in placed
        )

    def try_place(name, inst, prefs, front_only) -> bool:
        height = 2 * inst.half_extents[2]
        cands = [r for r in receptacles if prefs.get(r.kind, 0) > 0 and height + 0.03 <= r.headroom]
        cands = [r for r in cands if min(r.half_size_xy) >= inst.radius + PLACE_GAP]
        if front_only:
            cands = [r for r in cands if r.fronts]
        if not cands:
            return False
        w = np.array([prefs[r.kind] * math.sqrt(4 * r.half_size_xy[0] * r.half_size_xy[1]) for r in cands])
        m = inst.radius + PLACE_GAP
        for _ in range(60):
            rec = cands[int(rng.choice(len(cands), p=w / w.sum()))]
            h = rec.half_size_xy
            lo, hi = [-h[0] + m, -h[1] + m], [h[0] - m, h[1] - m]
            if front_only:
                axis, sign = rec.local_front(rec.fronts[int(rng.integers(len(rec.fronts)))])
                edge = h[axis] - min(rec.reach_depth, 2 * h[axis])
                if sign > 0:
                    lo[axis] = max(lo[axis], edge)
                else:
                    hi[axis] = min(hi[axis], -edge)
            if lo[0] > hi[0] or lo[1] > hi[1]:
                continue
            xy = rec.to_world(rng.uniform(lo, hi))
            if not free(xy, inst.radius, rec.center[2]):
                continue
            pos = (float(xy[0]), float(xy[1]), rec.center[2] + inst.bottom_offset + DROP)
            q = yaw_quat(float(rng.uniform(-math.pi, math.pi)))
            po = PlacedObject(name, inst.category, inst.index, pos, q, rec.name)
            placed.append((po, inst.radius, rec.center[2]))
            return True
        return False

    for cat in ob.CATEGORIES:
        inst = ob.instance(cat, int(rng.choice(ob.SCENE_INSTANCES)))
        if not try_place(cat, inst, _pref(cat), True):
            raise Retry(f"cannot place {cat}")
    counts: dict[str, int] = {}
    for _ in range(n_distractors):
        cat = ob.DISTRACTOR_CATEGORIES[int(rng.integers(len(ob.DISTRACTOR_CATEGORIES)))]
        k = counts.get(cat, 0) + 1
        if try_place(f"{cat}_{k}", ob.instance(cat, int(rng.integers(ob.N_INSTANCES))), _DISTRACTOR_PREF, False):
            counts[cat] = k
    return [p for p, _, _ in placed]


# --------------------------------------------------------------------------- generation
def generate_kitchen(scene_id: int, size: str = "full") -> KitchenLayout:
    """The kitchen of ``scene_id``; ``size`` "full" (the real rooms) or "tiny" (~3x3 m, for fast tests)."""
    scene_id = check_scene_id(scene_id)
    if size not in ("full", "tiny"):
        raise ValueError(f"unknown kitchen size {size!r}; use 'full' or 'tiny'")
    seed = scene_seed(scene_id)
    rng = np.random.default_rng([seed, 0 if size == "full" else 1])
    last = None
    for _ in range(60):
        try:
            return _build(scene_id, size, seed, rng)
        except Retry as e:  # a layout that failed a check: draw another one from the same stream
            last = e
    raise RuntimeError(f"could not generate kitchen {scene_id} ({size}): {last}")


def _build(scene_id: int, size: str, seed: int, rng) -> KitchenLayout:
    b = kp.RoomBuilder(rng, tiny=size == "tiny")
    b.build()
    layout = KitchenLayout(
        scene_id=scene_id, size=size, seed=seed, room_bounds=b.bounds, polygon=b.polygon,
        wall_height=kp.WALL_H, structures=b.structures, receptacles=[], objects=[], agent_spawn=(0.0, 0.0, 0.0),
        materials=b.materials, lights=b.lights, headlight=b.headlight,
    )
    res = 0.05
    grid, origin = layout.occupancy(res, ROBOT_RADIUS)
    comps = components(~grid)
    if not comps:
        raise Retry("no free floor")
    main = comps[0]
    stray = sum(int(c.sum()) for c in comps[1:]) * res * res
    if stray > 0.3:  # free floor the robot could never get to
        raise Retry(f"{stray:.2f} m2 of free floor cut off")
    recs = []
    for r in b.receptacles:
        ok = [f for f, (a, e) in zip(r.fronts, r.front_edges()) if edge_reachable(main, origin, res, a, e)]
        if r.kind in ("countertop", "shelf", "sink", "stove") and len(ok) < len(r.fronts):
            raise Retry(f"{r.name} not reachable")
        if r.kind == "table" and not ok:
            raise Retry(f"{r.name} not reachable")
        recs.append(Receptacle(r.name, r.kind, r.center, r.half_size_xy, r.yaw, r.reach_depth, tuple(ok), r.headroom))
    spawn_ok = main & ~layout.occupancy(res, SPAWN_CLEARANCE)[0]
    cells = np.argwhere(spawn_ok)
    if len(cells) == 0:
        raise Retry("no spawn cell")
    i, j = cells[int(rng.integers(len(cells)))]
    layout.agent_spawn = (
        round(origin[0] + (j + 0.5) * res, 4), round(origin[1] + (i + 0.5) * res, 4),
        round(float(rng.uniform(-math.pi, math.pi)), 4),
    )
    layout.receptacles = recs
    n_distractors = int(rng.integers(3, 6)) if size == "tiny" else int(rng.integers(8, 21))
    layout.objects = place_objects(rng, recs, n_distractors)
    return layout
