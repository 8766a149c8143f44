"""The drawing board of one kitchen: the seeded stream every draw comes from, what has been drawn so
far (structures, receptacles, the footprints of wall items) and the box primitives, plus the room
itself (outline, walls, skirting: drawn when a :class:`Draft` is made). ``walls`` (with ``counters``)
and ``centre`` draw the rest onto it, in a fixed order: the kitchen of a seed depends on it.

Wall items are laid out along the room's wall segments in a segment frame (s along the wall from
its start, t from the wall into the room); every box ends up axis-aligned in the world.
"""

from __future__ import annotations

import math

import numpy as np

from objdis.sim.kitchen.layout import Box, Paint, Receptacle, Structure
from objdis.sim.kitchen.palette import draw_palette

WALL_T, WALL_H = 0.1, 2.5  # wall thickness and height
CH, CD, OH, SLAB = 0.9, 0.6, 0.025, 0.04  # counter height, depth, slab overhang, slab thickness
CDO = CD + OH  # counter depth from the wall to the slab's front edge
BODY_T = 0.56  # cabinet body depth; door fronts are drawn in front of it
TABLE_H = 0.75
SKIRTING_H = 0.08
DECIMALS = 5  # box centres and sizes are rounded to this many decimals


class Retry(Exception):
    """A drawn layout failed a check; the generator draws another."""


def overlaps(a, b, eps=1e-6) -> bool:
    """Do rectangles (x0, y0, x1, y1) a and b overlap by more than ``eps``?"""
    return a[0] < b[2] - eps and b[0] < a[2] - eps and a[1] < b[3] - eps and b[1] < a[3] - eps


def subtract(ivs, cuts):
    """Intervals ``ivs`` [(a, b), ...] minus the intervals ``cuts``."""
    for c0, c1 in cuts:
        ivs = [p for a, b in ivs for p in ((a, min(b, c0)), (max(a, c1), b)) if p[1] - p[0] > 1e-6]
    return ivs


class WallSegment:
    """A wall segment: s along it from p0, t from the wall into the room (n = inward normal)."""

    def __init__(self, a, b):
        self.p0 = np.array(a, float)
        v = np.array(b, float) - self.p0
        self.length = float(np.linalg.norm(v))
        self.d = v / self.length
        self.n = np.array([-self.d[1], self.d[0]])
        self.yaw = math.atan2(self.d[1], self.d[0])

    @property
    def normal(self) -> tuple[float, float]:
        return (float(self.n[0]), float(self.n[1]))

    def pt(self, s, t) -> np.ndarray:
        return self.p0 + self.d * s + self.n * t

    def rect(self, s0, s1, t0, t1) -> tuple[float, ...]:
        a, b = self.pt(s0, t0), self.pt(s1, t1)
        return (min(a[0], b[0]), min(a[1], b[1]), max(a[0], b[0]), max(a[1], b[1]))

    def proj(self, r) -> tuple[float, float]:
        s = [float((np.array(c) - self.p0) @ self.d) for c in ((r[0], r[1]), (r[2], r[3]))]
        return min(s), max(s)


class Draft:
    """A kitchen being drawn from ``rng`` (``tiny``: the ~3 x 3 m test rooms)."""

    def __init__(self, rng: np.random.Generator, tiny: bool):
        self.rng, self.tiny = rng, tiny
        self.structures: list[Structure] = []
        self.receptacles: list[Receptacle] = []
        self.items: list[tuple[tuple, float]] = []  # (rect, height) of everything against a wall
        self.centre_rects: list[tuple] = []  # rects of the table / island and their chairs
        self.wall_decor: list[tuple[int, float, float]] = []  # (segment, s0, s1) of windows and pictures
        self.palette: dict[str, Paint] = draw_palette(rng)
        self.block: tuple[float, float, float, float] | None = None  # the walled-off corner of an L
        self.area = 0.0  # free floor area (m2)
        self.bounds: tuple[tuple[float, float], tuple[float, float]] = ((0.0, 0.0), (0.0, 0.0))
        self.polygon: list[tuple[float, float]] = []
        self.segs: list[WallSegment] = []
        self._room()

    def _room(self) -> None:
        """The room: a rectangle (tiny: 3-3.4 m a side; full: 4-7 x 3.5-6 m), sometimes L-shaped (one
        corner walled off), its floor, walls and skirting; sets the bounds, outline and wall segments."""
        if self.tiny:
            w, dp = self.u(3.0, 3.4), self.u(3.0, 3.4)
        else:
            w, dp = self.u(4.0, 7.0), self.u(3.5, 6.0)
            if self.rng.random() < 0.5:
                w, dp = dp, w
        x0, y0, x1, y1 = -w / 2, -dp / 2, w / 2, dp / 2
        pts, self.block = [(x0, y0), (x1, y0), (x1, y1), (x0, y1)], None
        if not self.tiny and w * dp > 20 and self.rng.random() < 0.35:  # L-shaped: one corner walled off
            nw, nd = self.u(1.2, 0.4 * w), self.u(1.0, 0.4 * dp)
            pts = [(x0, y0), (x1, y0), (x1, y1 - nd), (x1 - nw, y1 - nd), (x1 - nw, y1), (x0, y1)]
            bl = (x1 - nw, y1 - nd, x1, y1)
            if self.rng.random() < 0.5:
                pts, bl = [(-x, y) for x, y in pts][::-1], (-bl[2], bl[1], -bl[0], bl[3])
            if self.rng.random() < 0.5:
                pts, bl = [(x, -y) for x, y in pts][::-1], (bl[0], -bl[3], bl[2], -bl[1])
            self.block = bl
        bl = self.block
        block_area = 0 if bl is None else (bl[2] - bl[0]) * (bl[3] - bl[1])
        self.area = w * dp - block_area
        self.bounds = ((round(x0, DECIMALS), round(y0, DECIMALS)), (round(x1, DECIMALS), round(y1, DECIMALS)))
        self.polygon = [(round(x, DECIMALS), round(y, DECIMALS)) for x, y in pts]
        self.segs = [WallSegment(pts[i], pts[(i + 1) % len(pts)]) for i in range(len(pts))]
        self.box(self.add("floor", "floor"), (x0, y0, x1, y1), -0.1, 0.0, "floor")
        walls, t = self.add("walls", "wall"), WALL_T
        sides = ((x0 - t, y0 - t, x1 + t, y0), (x0 - t, y1, x1 + t, y1 + t), (x0 - t, y0, x0, y1),
                 (x1, y0, x1 + t, y1))
        for r in sides:
            self.box(walls, r, 0.0, WALL_H, "wall")
        if self.block is not None:
            self.box(walls, self.block, 0.0, WALL_H, "wall")
            self.items.append((self.block, WALL_H))
        skirting = self.add("skirting", "decor")
        for seg in self.segs:
            self.sbox(skirting, seg, 0, seg.length, 0, 0.012, 0, SKIRTING_H, "frame", False)

    # ---- draws
    def u(self, a, b) -> float:
        return float(self.rng.uniform(a, b))

    def pick(self, seq):
        return seq[int(self.rng.integers(len(seq)))]

    # ---- boxes
    def box(self, st: Structure, r, z0, z1, mat, collide=True, shape="box") -> None:
        """An axis-aligned box over the world rect ``r`` (x0, y0, x1, y1) from z0 to z1."""
        n = DECIMALS
        c = (round((r[0] + r[2]) / 2, n), round((r[1] + r[3]) / 2, n), round((z0 + z1) / 2, n))
        h = (round((r[2] - r[0]) / 2, n), round((r[3] - r[1]) / 2, n), round((z1 - z0) / 2, n))
        st.boxes.append(Box(c, h, 0.0, self.palette[mat].rgba, mat, collide, shape))

    def sbox(self, st: Structure, seg: WallSegment, s0, s1, t0, t1, z0, z1, mat, collide=True) -> None:
        """A box over s0..s1 x t0..t1 of a wall segment's frame."""
        self.box(st, seg.rect(s0, s1, t0, t1), z0, z1, mat, collide)

    def add(self, name, kind, front=None) -> Structure:
        st = Structure(name, kind, [], None if front is None else (float(front[0]), float(front[1])))
        self.structures.append(st)
        return st

    def free(self, seg: WallSegment, t0, t1, gap=0.0, min_h=0.0):
        """Intervals of s where the strip t0..t1 in front of ``seg`` is clear of wall items (those
        higher than ``min_h``, grown by ``gap``)."""
        strip = seg.rect(0.0, seg.length, t0, t1)
        cuts = [seg.proj(r) for r, h in self.items if h > min_h and overlaps(r, strip)]
        return subtract([(0.0, seg.length)], [(a - gap, b + gap) for a, b in cuts])
