"""Procedural kitchens (pure Python + numpy): room, counters, sink, stove, fridge, shelves, table/island,
chairs, receptacles, object placements, the walkway (occupancy grid, spawn) and a colour palette.
:mod:`objdis.sim.kitchen_mjcf` turns a :class:`KitchenLayout` into MJCF (textures, lights, dressing).

A layout is drawn from ``default_rng([scene_seed, 0 | 1])`` (full | tiny); a draw that fails a check
(no room for a table, an unreachable counter, cut-off floor, objects that do not fit) is dropped and
the next one drawn from the same stream, so a scene id always gives the same kitchen.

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
            return tuple(round((x + y) / 2, 4) for x, y in zip(self.rgb1, self.rgb2, strict=True)) + (1.0,)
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


def receptacle_weights(category: str) -> dict[str, float]:
    """Receptacle kind -> weight (times the surface's sqrt area) for placing a task object of ``category``."""
    if category in ("Mug", "Cup"):
        return _TASK_PREF["Mug"]
    return _TASK_PREF.get(category, _TASK_PREF["food"])


def place_objects(rng, receptacles, n_distractors: int, min_distractors: int = 0) -> list[PlacedObject]:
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
        for _ in range(100):
            rec = cands[int(rng.choice(len(cands), p=w / w.sum()))]
            front = rec.fronts[int(rng.integers(len(rec.fronts)))] if front_only else None
            lo, hi = rec.strip(m, front)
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

    insts = [ob.instance(cat, int(rng.choice(ob.SCENE_INSTANCES))) for cat in ob.CATEGORIES]
    for inst in sorted(insts, key=lambda i: -i.radius):  # big ones first: they have the fewest spots
        if not try_place(inst.category, inst, receptacle_weights(inst.category), True):
            raise Retry(f"cannot place {inst.category}")
    counts: dict[str, int] = {}
    for _ in range(3 * n_distractors):
        if sum(counts.values()) == n_distractors:
            break
        cat = ob.DISTRACTOR_CATEGORIES[int(rng.integers(len(ob.DISTRACTOR_CATEGORIES)))]
        k = counts.get(cat, 0) + 1
        if try_place(f"{cat}_{k}", ob.instance(cat, int(rng.integers(ob.N_INSTANCES))), _DISTRACTOR_PREF, False):
            counts[cat] = k
    if sum(counts.values()) < min_distractors:
        raise Retry("no room for the distractors")
    return [p for p, _, _ in placed]


# --------------------------------------------------------------------------- room building
WALL_T, WALL_H = 0.1, 2.5
CH, CD, OH, SLAB = 0.9, 0.6, 0.025, 0.04  # counter height, depth, slab overhang, slab thickness
CDO = CD + OH
BODY_T = 0.56  # cabinet body depth; door fronts are drawn in front of it
SINK_W, SINK_BOTTOM = 0.8, CH - 0.2
TABLE_H, CHAIR_CLEARANCE = 0.75, 0.6

_WOOD = [(0.62, 0.45, 0.28), (0.74, 0.58, 0.4), (0.45, 0.3, 0.18), (0.82, 0.7, 0.52), (0.36, 0.24, 0.15)]
_PLASTER = [(0.93, 0.92, 0.88), (0.95, 0.9, 0.77), (0.8, 0.82, 0.8), (0.7, 0.79, 0.68), (0.72, 0.8, 0.88),
            (0.95, 0.87, 0.6), (0.9, 0.77, 0.73), (0.84, 0.64, 0.5), (0.6, 0.62, 0.66), (0.55, 0.6, 0.5)]
_TILE = [((0.92, 0.92, 0.9), (0.15, 0.15, 0.16)), ((0.8, 0.75, 0.65), (0.68, 0.62, 0.53)),
         ((0.62, 0.64, 0.66), (0.5, 0.52, 0.55)), ((0.76, 0.5, 0.36), (0.68, 0.43, 0.3)),
         ((0.85, 0.85, 0.82), (0.6, 0.66, 0.72))]
_STONE = [(0.14, 0.14, 0.15), (0.52, 0.52, 0.54), (0.78, 0.71, 0.6), (0.93, 0.93, 0.91), (0.35, 0.3, 0.28)]
_CABINET = [(0.95, 0.95, 0.93), (0.9, 0.87, 0.78), (0.2, 0.27, 0.42), (0.5, 0.6, 0.5), (0.26, 0.27, 0.29),
            (0.62, 0.46, 0.3), (0.42, 0.28, 0.18), (0.7, 0.72, 0.75), (0.58, 0.22, 0.2), (0.55, 0.75, 0.78)]
_METAL = [(0.75, 0.76, 0.78), (0.78, 0.64, 0.32), (0.1, 0.1, 0.1)]
_FRIDGE = [(0.78, 0.8, 0.82), (0.94, 0.94, 0.93), (0.12, 0.12, 0.13), (0.6, 0.82, 0.75)]


def _overlaps(a, b, eps=1e-6) -> bool:
    return a[0] < b[2] - eps and b[0] < a[2] - eps and a[1] < b[3] - eps and b[1] < a[3] - eps


def _subtract(ivs, cuts):
    for c0, c1 in cuts:
        ivs = [p for a, b in ivs for p in ((a, min(b, c0)), (max(a, c1), b)) if p[1] - p[0] > 1e-6]
    return ivs


class Retry(Exception):
    """A drawn layout failed a check; the generator draws another."""


class _Seg:
    """A wall segment: s along it from p0, t from the wall into the room (n = inward normal)."""

    def __init__(self, a, b):
        self.p0 = np.array(a, float)
        v = np.array(b, float) - self.p0
        self.length = float(np.linalg.norm(v))
        self.d = v / self.length
        self.n = np.array([-self.d[1], self.d[0]])
        self.yaw = math.atan2(self.d[1], self.d[0])

    def pt(self, s, t) -> np.ndarray:
        return self.p0 + self.d * s + self.n * t

    def rect(self, s0, s1, t0, t1) -> tuple[float, ...]:
        a, b = self.pt(s0, t0), self.pt(s1, t1)
        return (min(a[0], b[0]), min(a[1], b[1]), max(a[0], b[0]), max(a[1], b[1]))

    def proj(self, r) -> tuple[float, float]:
        s = [float((np.array(c) - self.p0) @ self.d) for c in ((r[0], r[1]), (r[2], r[3]))]
        return min(s), max(s)


class _Builder:
    def __init__(self, rng, tiny: bool):
        self.rng, self.tiny = rng, tiny
        self.structures: list[Structure] = []
        self.receptacles: list[Receptacle] = []
        self.items: list[tuple[tuple, float]] = []  # (rect, height) of everything against a wall
        self.centre_rects: list[tuple] = []
        self.palette = self._palette()
        self._room()
        self._wall_items()
        self._centre()

    def u(self, a, b) -> float:
        return float(self.rng.uniform(a, b))

    def pick(self, seq):
        return seq[int(self.rng.integers(len(seq)))]

    def _palette(self) -> dict[str, Paint]:
        p, jit = self.pick, lambda c, k=0.04: tuple(float(np.clip(x + self.u(-k, k), 0, 1)) for x in c)
        fl = p(("wood", "wood", "tile", "tile", "stone"))
        floor = (Paint(jit(w := p(_WOOD), 0.02), tuple(x * 0.9 for x in w), "wood") if fl == "wood" else
                 Paint(*map(jit, p(_TILE)), "tile") if fl == "tile" else Paint(jit(c := p(_STONE)), jit(c), "stone"))
        cab = jit(p(_CABINET))
        top = p(("granite", "granite", "wood", "plain"))
        counter = Paint(jit(w := p(_WOOD)), tuple(x * 0.92 for x in w), "butcher") if top == "wood" else \
            Paint(jit(c := p(_STONE)), jit(tuple(0.5 + 0.5 * (0.5 - x) + 0.25 * x for x in c), 0.1), top)
        sp = p(_TILE)
        return {
            "floor": floor, "wall": Paint(jit(p(_PLASTER)), (0, 0, 0), "plaster"), "counter": counter,
            "cabinet": Paint(cab, cab, "plain"), "door": Paint(jit(cab, 0.05), cab, "plain"),
            "handle": Paint(p(_METAL), (0, 0, 0), "metal"), "steel": Paint((0.72, 0.73, 0.75), (0, 0, 0), "metal"),
            "stovetop": Paint((0.06, 0.06, 0.07), (0, 0, 0), "glass"), "burner": Paint((0.2, 0.2, 0.2), (0, 0, 0), "plain"),
            "fridge": Paint(p(_FRIDGE), (0, 0, 0), "metal"), "table": Paint(jit(p(_WOOD + _CABINET[:2])), (0, 0, 0), "plain"),
            "chair": Paint(jit(p(_WOOD + _CABINET)), (0, 0, 0), "plain"), "shelf": Paint(jit(p(_WOOD + _CABINET[:5])), (0, 0, 0), "plain"),
            "backsplash": Paint(sp[0], sp[1], "tile"), "glass": Paint((0.7, 0.85, 0.95), (0, 0, 0), "glass"),
            "frame": Paint((0.95, 0.95, 0.95), (0, 0, 0), "plain"),
            "rug": Paint(*map(jit, p(_TILE[1:] + [(p(_CABINET), p(_PLASTER))])), "tile"),
            "art": Paint(tuple(self.rng.uniform(0.1, 1, 3)), tuple(self.rng.uniform(0.1, 1, 3)), "gradient"),
        }

    # ---- boxes
    def box(self, st, r, z0, z1, mat, collide=True, shape="box"):
        c = (round((r[0] + r[2]) / 2, 5), round((r[1] + r[3]) / 2, 5), round((z0 + z1) / 2, 5))
        h = (round((r[2] - r[0]) / 2, 5), round((r[3] - r[1]) / 2, 5), round((z1 - z0) / 2, 5))
        st.boxes.append(Box(c, h, 0.0, self.palette[mat].rgba, mat, collide, shape))

    def sbox(self, st, seg, s0, s1, t0, t1, z0, z1, mat, collide=True):
        self.box(st, seg.rect(s0, s1, t0, t1), z0, z1, mat, collide)

    def add(self, name, kind, front=None) -> Structure:
        st = Structure(name, kind, [], None if front is None else (float(front[0]), float(front[1])))
        self.structures.append(st)
        return st

    # ---- room
    def _room(self):
        if self.tiny:
            w, d = self.u(3.0, 3.4), self.u(3.0, 3.4)
        else:
            w, d = self.u(4.0, 7.0), self.u(3.5, 6.0)
            if self.rng.random() < 0.5:
                w, d = d, w
        x0, y0, x1, y1 = -w / 2, -d / 2, w / 2, d / 2
        pts, self.block = [(x0, y0), (x1, y0), (x1, y1), (x0, y1)], None
        if not self.tiny and w * d > 20 and self.rng.random() < 0.35:  # L-shaped: one corner walled off
            nw, nd = self.u(1.2, 0.4 * w), self.u(1.0, 0.4 * d)
            pts = [(x0, y0), (x1, y0), (x1, y1 - nd), (x1 - nw, y1 - nd), (x1 - nw, y1), (x0, y1)]
            bl = (x1 - nw, y1 - nd, x1, y1)
            if self.rng.random() < 0.5:
                pts, bl = [(-x, y) for x, y in pts][::-1], (-bl[2], bl[1], -bl[0], bl[3])
            if self.rng.random() < 0.5:
                pts, bl = [(x, -y) for x, y in pts][::-1], (bl[0], -bl[3], bl[2], -bl[1])
            self.block = bl
        self.area = w * d - (0 if self.block is None else (self.block[2] - self.block[0]) * (self.block[3] - self.block[1]))
        self.bounds = ((round(x0, 5), round(y0, 5)), (round(x1, 5), round(y1, 5)))
        self.polygon = [(round(x, 5), round(y, 5)) for x, y in pts]
        self.segs = [_Seg(pts[i], pts[(i + 1) % len(pts)]) for i in range(len(pts))]
        self.box(self.add("floor", "floor"), (x0, y0, x1, y1), -0.1, 0.0, "floor")
        walls, t = self.add("walls", "wall"), WALL_T
        for r in ((x0 - t, y0 - t, x1 + t, y0), (x0 - t, y1, x1 + t, y1 + t), (x0 - t, y0, x0, y1), (x1, y0, x1 + t, y1)):
            self.box(walls, r, 0.0, WALL_H, "wall")
        if self.block is not None:
            self.box(walls, self.block, 0.0, WALL_H, "wall")
            self.items.append((self.block, WALL_H))
        skirting = self.add("skirting", "decor")
        for seg in self.segs:
            self.sbox(skirting, seg, 0, seg.length, 0, 0.012, 0, 0.08, "frame", False)
        self.wall_decor: list[tuple[int, float, float]] = []  # (segment, s0, s1) of windows and pictures

    def free(self, seg, t0, t1, gap=0.0, min_h=0.0):
        """Intervals of s where the strip t0..t1 in front of ``seg`` is clear of wall items."""
        strip = seg.rect(0.0, seg.length, t0, t1)
        cuts = [seg.proj(r) for r, h in self.items if h > min_h and _overlaps(r, strip)]
        return _subtract([(0.0, seg.length)], [(a - gap, b + gap) for a, b in cuts])

    # ---- counters, sink, stove, fridge, shelves, windows
    def _wall_items(self):
        rng, segs, n = self.rng, self.segs, len(self.segs)
        main = max(range(n), key=lambda i: segs[i].length + self.u(0, 1.5))
        walls = [main]
        k = 1 if self.tiny else int(rng.choice([1, 2, 3], p=[0.3, 0.45, 0.25]))
        for step in (1, -1) if rng.random() < 0.5 else (-1, 1):
            j = (main + step) % n
            if len(walls) < k and segs[j].length >= 1.6:
                walls.append(j)
        if not self.tiny:  # fridge: at an end of a counter wall or somewhere on another wall
            fw = main if rng.random() < 0.5 else self.pick(walls if rng.random() < 0.5 else range(n))
            ivs = [iv for iv in self.free(segs[fw], 0, 0.7, 0.02) if iv[1] - iv[0] >= 0.8]
            if not ivs:
                raise Retry("no room for the fridge")
            a, b = self.pick(ivs)
            f0 = self.pick((a, b - 0.75, self.u(a, b - 0.75)))
            seg = segs[fw]
            fr = self.add("fridge", "fridge", seg.n)
            self.sbox(fr, seg, f0, f0 + 0.75, 0, 0.7, 0, 1.8, "fridge")
            self.items.append((seg.rect(f0 - 0.02, f0 + 0.77, 0, 0.72), 1.8))
        runs = []
        for w in walls:
            for a, b in self.free(segs[w], 0, CDO):
                if b - a >= 0.9:
                    runs.append((segs[w], a, b))
                    self.items.append((segs[w].rect(a, b, 0, CDO), CH))
        for i in range(0 if self.tiny else 1 + int(rng.random() < 0.5)):
            self._shelf(i, [j for j in range(n) if j not in walls] * 3 + list(range(n)))
        if not self.tiny and not any(s.kind == "shelf" for s in self.structures):
            raise Retry("no room for a shelf")
        # sink and stove go where a robot can stand in front (the strip before the counter is clear)
        acc = [(ri, a + 0.1, b - 0.1) for ri, (seg, r0, r1) in enumerate(runs)
               for a, b in _subtract(self.free(seg, CDO, CDO + 0.6, 0.1), [(-1e9, r0), (r1, 1e9)]) if b - a > 0.3]
        fits = [x for x in acc if x[2] - x[1] >= SINK_W]
        if not fits:
            raise Retry("no room for the sink")
        ri, a, b = self.pick(fits)
        sink = (ri, (s0 := self.u(a, b - SINK_W)), s0 + SINK_W)
        sw = self.pick((0.6, 0.76))
        acc2 = [(rj, p, q) for rj, a, b in acc for p, q in (_subtract([(a, b)], [(s0 - 0.3, s0 + SINK_W + 0.3)])
                                                            if rj == ri else [(a, b)]) if q - p >= sw]
        if not acc2:
            raise Retry("no room for the stove")
        rj, a, b = self.pick(acc2)
        stove = (rj, (c0 := self.u(a, b - sw)), c0 + sw)
        for k, (seg, r0, r1) in enumerate(runs):
            self._counter(f"counter_{k}", seg, r0, r1, sink[1:] if sink[0] == k else None, stove[1:] if stove[0] == k else None)
            for i, (a, b) in enumerate(_subtract([p[1:] for p in acc if p[0] == k], [sink[1:], stove[1:]])):
                if b - a >= 0.3:
                    self.receptacles.append(Receptacle(
                        f"counter_{k}_top_{i}", "countertop", (*map(float, seg.pt((a + b) / 2, (CD + 0.02) / 2)), CH),
                        ((b - a) / 2, (CD - 0.02) / 2), seg.yaw, REACH_DEPTH, (tuple(map(float, seg.n)),), 1.2))
        for j in range(int(rng.random() < 0.5) if self.tiny else 1 + int(rng.random() < 0.4)):
            self._wall_decor(f"window_{j}", 1.3, 0.8, 1.6, 1.05)
        for j in range(int(rng.integers(0, 2 if self.tiny else 3))):
            self._wall_decor(f"picture_{j}", 0.8, 0.35, 0.8, 0.0)

    def _counter(self, name, seg, r0, r1, sink, stove):
        st, rcp = self.add(name, "counter", seg.n), self.receptacles
        front = (tuple(map(float, seg.n)),)
        plain = _subtract([(r0, r1)], [x for x in (sink, stove) if x])
        for a, b in plain:
            self.sbox(st, seg, a, b, 0, BODY_T, 0, CH - SLAB, "cabinet")
        for a, b in _subtract([(r0, r1)], [stove] if stove else []):
            if sink and a <= sink[0] and sink[1] <= b:
                sc = (sink[0] + sink[1]) / 2
                for s0, s1, t0, t1 in ((a, sc - 0.28, 0, CDO), (sc + 0.28, b, 0, CDO), (sc - 0.28, sc + 0.28, 0, 0.09),
                                       (sc - 0.28, sc + 0.28, 0.51, CDO)):
                    if s1 - s0 > 1e-6:
                        self.sbox(st, seg, s0, s1, t0, t1, CH - SLAB, CH, "counter")
            else:
                self.sbox(st, seg, a, b, 0, CDO, CH - SLAB, CH, "counter")
        self.sbox(st, seg, r0, r1, 0, 0.012, CH, CH + 0.2, "backsplash", False)
        if sink:
            sc = (sink[0] + sink[1]) / 2
            self.sbox(st, seg, sink[0], sink[1], 0, BODY_T, 0, SINK_BOTTOM - 0.04, "cabinet")
            self.sbox(st, seg, sink[0], sink[1], BODY_T - 0.04, BODY_T, SINK_BOTTOM - 0.04, CH - SLAB, "cabinet")
            sk = self.add("sink", "sink", seg.n)
            self.sbox(sk, seg, sc - 0.28, sc + 0.28, 0.09, 0.51, SINK_BOTTOM - 0.02, SINK_BOTTOM, "steel")
            for s0, s1, t0, t1 in ((sc - 0.28, sc - 0.26, 0.09, 0.51), (sc + 0.26, sc + 0.28, 0.09, 0.51),
                                   (sc - 0.26, sc + 0.26, 0.09, 0.11), (sc - 0.26, sc + 0.26, 0.49, 0.51)):
                self.sbox(sk, seg, s0, s1, t0, t1, SINK_BOTTOM, CH, "steel")
            rcp.append(Receptacle("sink", "sink", (*map(float, seg.pt(sc, 0.3)), SINK_BOTTOM), (0.26, 0.19), seg.yaw,
                                  0.38, front, 1.0))
        if stove:
            sv = self.add("stove", "stove", seg.n)
            self.sbox(sv, seg, stove[0], stove[1], 0, CD, 0, CH - 0.02, "steel")
            self.sbox(sv, seg, stove[0], stove[1], 0, CD, CH - 0.02, CH, "stovetop")
            rcp.append(Receptacle("stove", "stove", (*map(float, seg.pt(sum(stove) / 2, CD / 2)), CH),
                                  ((stove[1] - stove[0]) / 2 - 0.02, CD / 2 - 0.02), seg.yaw, REACH_DEPTH, front, 1.0))

    def _shelf(self, i, seg_choices):
        for _ in range(8):
            seg = self.segs[self.pick(seg_choices)]
            ivs = [iv for iv in self.free(seg, 0, 0.32 + 0.8, 0.05) if iv[1] - iv[0] >= 0.7]
            if not ivs:
                continue
            a, b = self.pick(ivs)
            w = min(self.u(0.7, 1.2), b - a)
            s0 = self.u(a, b - w)
            nb = int(self.rng.integers(2, 4))
            gap = self.u(0.42, 0.52) if nb == 3 else self.u(0.45, 0.75)
            z0 = self.u(0.5, min(0.65, 1.6 - (nb - 1) * gap))
            zs = [z0 + k * gap for k in range(nb)]
            st = self.add(f"shelf_{i}", "shelf", seg.n)
            for p, q in ((s0, s0 + 0.02), (s0 + w - 0.02, s0 + w)):
                self.sbox(st, seg, p, q, 0, 0.3, 0, zs[-1] + 0.06, "shelf")
            self.sbox(st, seg, s0 + 0.02, s0 + w - 0.02, 0, 0.3, 0, 0.1, "shelf")
            self.sbox(st, seg, s0 + 0.02, s0 + w - 0.02, 0, 0.01, 0.1, zs[-1], "shelf", False)
            for k, z in enumerate(zs):
                self.sbox(st, seg, s0 + 0.02, s0 + w - 0.02, 0.01, 0.3, z - 0.025, z, "shelf")
                self.receptacles.append(Receptacle(
                    f"shelf_{i}_{k}", "shelf", (*map(float, seg.pt(s0 + w / 2, 0.155)), z), (w / 2 - 0.02, 0.145),
                    seg.yaw, REACH_DEPTH, (tuple(map(float, seg.n)),), (zs[k + 1] - 0.025 - z) if k + 1 < nb else 0.6))
            self.items.append((seg.rect(s0, s0 + w, 0, 0.32), zs[-1] + 0.06))
            return

    def _wall_decor(self, name, min_len, w_lo, w_hi, min_h):
        """A window (over anything lower than ``min_h``) or a picture (over bare wall) on a free stretch."""
        k = int(self.rng.integers(len(self.segs)))
        seg = self.segs[k]
        taken = [(a - 0.1, b + 0.1) for j, a, b in self.wall_decor if j == k]
        ivs = [(a + 0.15, b - 0.15) for a, b in _subtract(self.free(seg, 0, 0.8, 0.1, min_h), taken) if b - a >= min_len]
        if not ivs:
            return
        a, b = self.pick(ivs)
        w = self.u(w_lo, min(w_hi, b - a))
        s0 = self.u(a, b - w)
        self.wall_decor.append((k, s0, s0 + w))
        st = self.add(name, "decor")
        if name.startswith("window"):
            self.sbox(st, seg, s0, s0 + w, 0, 0.02, 1.15, 2.1, "frame", False)
            self.sbox(st, seg, s0 + 0.05, s0 + w - 0.05, 0, 0.025, 1.2, 2.05, "glass", False)
            self.sbox(st, seg, s0 + w / 2 - 0.015, s0 + w / 2 + 0.015, 0, 0.03, 1.2, 2.05, "frame", False)
        else:
            zc, h = self.u(1.45, 1.7), self.u(0.3, 0.6)
            self.sbox(st, seg, s0, s0 + w, 0, 0.02, zc - h / 2, zc + h / 2, self.pick(("frame", "shelf", "handle")), False)
            self.sbox(st, seg, s0 + 0.03, s0 + w - 0.03, 0, 0.025, zc - h / 2 + 0.03, zc + h / 2 - 0.03, "art", False)

    # ---- table / island with chairs
    def _centre(self):
        kinds = ["table"] if self.tiny else ["island", "table"] if self.rng.random() < 0.45 else ["table", "island"]
        for n, kind in enumerate(kinds):
            if n == 1 and (self.area < 24 or self.rng.random() < 0.4):
                break
            if not any(self._place_centre(kind, f) for f in (1.0, 0.85, 0.7)) and n == 0:
                raise Retry("no room for a table")

    def _place_centre(self, kind, shrink) -> bool:
        rng, u = self.rng, self.u
        island = kind == "island"
        ln = (u(0.9, 1.1) if self.tiny else u(1.4, 2.2) if island else u(1.2, 1.8)) * shrink
        wd = u(0.65, 0.75) if self.tiny else u(0.9, 1.05) if island else u(0.8, 1.0)
        along_x = bool(rng.random() < 0.5)
        hl = (ln / 2, wd / 2)
        side_dirs = [(0, 1), (0, -1)] if along_x else [(1, 0), (-1, 0)]
        if self.tiny:  # chairs at the two ends
            seats = [((1, 0) if along_x else (0, 1), 0.0), ((-1, 0) if along_x else (0, -1), 0.0)]
        elif island:  # stools along one long side, under the top's overhang
            nst, sd = int(rng.integers(2, 4)), self.pick(side_dirs)
            seats = [(sd, o) for o in np.linspace(-ln / 2 + 0.35, ln / 2 - 0.35, nst)]
        else:
            nch, sd = int(rng.integers(2, 5)), self.pick(side_dirs)
            other = (-sd[0], -sd[1])
            pat = {2: [(sd, 0.0), (other, 0.0)] if rng.random() < 0.6 else [(sd, -ln / 4), (sd, ln / 4)],
                   3: [(sd, -ln / 4), (sd, ln / 4), (other, 0.0)], 4: [(sd, -ln / 4), (sd, ln / 4), (other, -ln / 4), (other, ln / 4)]}
            seats = pat[nch]
        hx, hy = hl if along_x else hl[::-1]
        top = (-hx, -hy, hx, hy)

        def seat_rect(f, off, out0=-0.09, out1=0.36, half=0.22):
            e = hy if f[1] else hx  # distance of that edge from the centre
            a, b = e + out0, e + out1
            if f[0]:
                return (a, off - half, b, off + half) if f[0] > 0 else (-b, off - half, -a, off + half)
            return (off - half, a, off + half, b) if f[1] > 0 else (off - half, -b, off + half, -a)

        chairs = [seat_rect(f, off + (u(-0.05, 0.05) if not island else 0.0)) for f, off in seats]
        (x0, y0), (x1, y1) = self.bounds
        cx, cy = np.meshgrid(np.arange(x0, x1, 0.1), np.arange(y0, y1, 0.1))
        cand = np.stack([cx.ravel(), cy.ravel()], 1)
        ok = np.ones(len(cand), bool)
        c_item = 0.9 if self.tiny else 1.0
        for rel, ci, cw in [(top, c_item, 0.6 if self.tiny else 0.7)] + [(r, CHAIR_CLEARANCE, CHAIR_CLEARANCE) for r in chairs]:
            rr = cand[:, [0, 1, 0, 1]] + np.array(rel)
            ok &= (rr[:, 0] >= x0 + cw) & (rr[:, 1] >= y0 + cw) & (rr[:, 2] <= x1 - cw) & (rr[:, 3] <= y1 - cw)
            for o, c in [(r, ci) for r, _ in self.items] + [(r, 1.0) for r in self.centre_rects]:
                dx = np.maximum(0, np.maximum(rr[:, 0] - o[2], o[0] - rr[:, 2]))
                dy = np.maximum(0, np.maximum(rr[:, 1] - o[3], o[1] - rr[:, 3]))
                ok &= np.hypot(dx, dy) >= c
        if not ok.any():
            return False
        px, py = map(float, cand[self.pick(np.flatnonzero(ok))])
        mv = lambda r: (r[0] + px, r[1] + py, r[2] + px, r[3] + py)  # noqa: E731
        name = kind
        blocked = {f for f, _ in seats}
        fronts = tuple(f for f in ((1.0, 0.0), (-1.0, 0.0), (0.0, 1.0), (0.0, -1.0)) if (int(f[0]), int(f[1])) not in blocked)
        zt = CH if island else TABLE_H
        st = self.add(name, "island" if island else "table")
        if island:
            self.box(st, mv(top), CH - SLAB, CH, "counter")
            f = seats[0][0]
            body = (-hx + 0.03 + 0.27 * (f[0] < 0), -hy + 0.03 + 0.27 * (f[1] < 0),
                    hx - 0.03 - 0.27 * (f[0] > 0), hy - 0.03 - 0.27 * (f[1] > 0))
            self.box(st, mv(body), 0, CH - SLAB, "cabinet")
            st.front = (-float(f[0]), -float(f[1]))
        else:
            self.box(st, mv(top), TABLE_H - 0.03, TABLE_H, "table")
            if rng.random() < 0.6:  # a rug under the table
                (bx0, by0), (bx1, by1) = self.bounds
                g = mv((-hx - 0.6, -hy - 0.6, hx + 0.6, hy + 0.6))
                rug = (max(g[0], bx0 + 0.05), max(g[1], by0 + 0.05), min(g[2], bx1 - 0.05), min(g[3], by1 - 0.05))
                self.box(self.add("rug", "decor"), rug, 0.0, 0.004, "rug", False)
            for sx in (-1, 1):
                for sy in (-1, 1):
                    lx, ly = sx * (hx - 0.06), sy * (hy - 0.06)
                    self.box(st, mv((lx - 0.025, ly - 0.025, lx + 0.025, ly + 0.025)), 0, TABLE_H - 0.03, "table")
        self.receptacles.append(Receptacle(name, "table", (px, py, zt), (hx, hy), 0.0, REACH_DEPTH, fronts, 1.2))
        zs = 0.65 if island else 0.46  # seat height
        for k, ((f, _), r) in enumerate(zip(seats, chairs, strict=True)):
            ch = self.add(f"{name}_chair_{k}", "chair", (-f[0], -f[1]))
            r = mv(r)
            self.box(ch, (r[0] + 0.01, r[1] + 0.01, r[2] - 0.01, r[3] - 0.01), zs - 0.03, zs, "chair")
            for lx in (r[0] + 0.03, r[2] - 0.03):
                for ly in (r[1] + 0.03, r[3] - 0.03):
                    self.box(ch, (lx - 0.015, ly - 0.015, lx + 0.015, ly + 0.015), 0, zs - 0.03, "chair")
            bk = (r[2] - 0.04, r[1] + 0.01, r[2] - 0.01, r[3] - 0.01) if f[0] > 0 else \
                (r[0] + 0.01, r[1] + 0.01, r[0] + 0.04, r[3] - 0.01) if f[0] < 0 else \
                (r[0] + 0.01, r[3] - 0.04, r[2] - 0.01, r[3] - 0.01) if f[1] > 0 else (r[0] + 0.01, r[1] + 0.01, r[2] - 0.01, r[1] + 0.04)
            self.box(ch, bk, zs, zs + (0.2 if island else 0.42), "chair")
        self.centre_rects += [mv(top)] + [mv(r) for r in chairs]
        return True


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
    b = _Builder(rng, tiny=size == "tiny")
    layout = KitchenLayout(
        scene_id=scene_id, size=size, seed=seed, room_bounds=b.bounds, polygon=b.polygon, wall_height=WALL_H,
        structures=b.structures, receptacles=[], objects=[], agent_spawn=(0.0, 0.0, 0.0), palette=b.palette,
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
        dist = FRONT_REACH + (CDO - 0.49 if r.kind == "sink" else 0.0)  # the basin starts behind the counter edge
        ok = [f for f, (a, e) in zip(r.fronts, r.front_edges(), strict=True) if edge_reachable(main, origin, res, a, e, dist)]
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
    lo, hi = (2, 5) if size == "tiny" else (8, 20)
    layout.objects = place_objects(rng, recs, int(rng.integers(lo, hi + 1)), lo)
    return layout
