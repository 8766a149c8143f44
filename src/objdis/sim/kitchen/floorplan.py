"""The kitchen floor as a grid: occupancy of structure footprints, flood fills, connected regions and
"can a robot stand near this edge" (pure numpy; cell (i, j) spans origin + (j, i) * res .. + res).
"""

from __future__ import annotations

import math

import numpy as np

ROBOT_RADIUS = 0.22  # the robot's footprint on the floor: a disc of this radius
FRONT_REACH = 0.35  # a reachable robot cell must be this close to a receptacle's front edge
OVERHEAD_Z = 1.9  # boxes whose bottom is above this height block nothing the robot has


def occupancy_grid(boxes, bounds, res, inflate) -> np.ndarray:
    """(ny, nx) bool over ``bounds`` ((x0, y0), (x1, y1)): True where a cell overlaps a box's footprint
    grown by ``inflate`` (boxes above OVERHEAD_Z ignored)."""
    (x0, y0), (x1, y1) = bounds
    nx, ny = int(math.ceil((x1 - x0) / res - 1e-9)), int(math.ceil((y1 - y0) / res - 1e-9))
    xs, ys = x0 + (np.arange(nx) + 0.5) * res, y0 + (np.arange(ny) + 0.5) * res
    grid = np.zeros((ny, nx), bool)
    for b in boxes:
        if b.center[2] - b.half_size[2] > OVERHEAD_Z:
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
    """(row, column) of the cell holding world point ``xy``."""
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
