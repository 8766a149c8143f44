"""The middle of the room: a table (tiny and full kitchens) and/or a kitchen island (full ones), each
with chairs or stools, placed where they leave room to walk around them and to the wall items.
"""

from __future__ import annotations

import numpy as np

from objdis.sim.kitchen.draft import CH, SLAB, TABLE_H, Draft, Retry
from objdis.sim.kitchen.layout import REACH_DEPTH, Receptacle

CHAIR_CLEARANCE = 0.6  # free floor a chair keeps to the walls and to wall items
SHRINKS = (1.0, 0.85, 0.7)  # a table that does not fit is tried shorter
TOP_T = 0.03  # the table top's thickness
LEG_INSET, LEG_HALF = 0.06, 0.025
BODY_INSET, OVERHANG = 0.03, 0.27  # the island's cabinet body: inset from its top, overhang for stools
RUG_MARGIN, RUG_WALL_GAP = 0.6, 0.05
TABLE_HEADROOM = 1.2
SEAT_H = {"island": 0.65, "table": 0.46}
BACK_H = {"island": 0.2, "table": 0.42}
SPOT_GRID = 0.1  # candidate centres of the table / island


def draw_centre(d: Draft) -> None:
    """A table (tiny), or a table and/or an island in either order (full; the second only in big rooms)."""
    kinds = ["table"] if d.tiny else ["island", "table"] if d.rng.random() < 0.45 else ["table", "island"]
    for n, kind in enumerate(kinds):
        if n == 1 and (d.area < 24 or d.rng.random() < 0.4):
            break
        if not any(place_centre(d, kind, f) for f in SHRINKS) and n == 0:
            raise Retry("no room for a table")


def _seats(d: Draft, island: bool, ln: float, along_x: bool) -> list[tuple[tuple[int, int], float]]:
    """(side the chair stands at as a unit direction, offset along that side) of every chair."""
    rng = d.rng
    side_dirs = [(0, 1), (0, -1)] if along_x else [(1, 0), (-1, 0)]
    if d.tiny:  # chairs at the two ends
        return [((1, 0) if along_x else (0, 1), 0.0), ((-1, 0) if along_x else (0, -1), 0.0)]
    if island:  # stools along one long side, under the top's overhang
        nst, sd = int(rng.integers(2, 4)), d.pick(side_dirs)
        return [(sd, o) for o in np.linspace(-ln / 2 + 0.35, ln / 2 - 0.35, nst)]
    nch, sd = int(rng.integers(2, 5)), d.pick(side_dirs)
    other = (-sd[0], -sd[1])
    pat = {2: [(sd, 0.0), (other, 0.0)] if rng.random() < 0.6 else [(sd, -ln / 4), (sd, ln / 4)],
           3: [(sd, -ln / 4), (sd, ln / 4), (other, 0.0)],
           4: [(sd, -ln / 4), (sd, ln / 4), (other, -ln / 4), (other, ln / 4)]}
    return pat[nch]


def _seat_rect(hx, hy, f, off, out0=-0.09, out1=0.36, half=0.22) -> tuple[float, float, float, float]:
    """The footprint of a chair at side ``f`` of a top of half sizes (hx, hy), ``off`` along that side."""
    e = hy if f[1] else hx  # distance of that edge from the centre
    a, b = e + out0, e + out1
    if f[0]:
        return (a, off - half, b, off + half) if f[0] > 0 else (-b, off - half, -a, off + half)
    return (off - half, a, off + half, b) if f[1] > 0 else (off - half, -b, off + half, -a)


def _spot(d: Draft, top, chairs) -> tuple[float, float] | None:
    """A random centre on the SPOT_GRID where the top and the chairs (rects relative to the centre)
    keep their clearances to the walls, the wall items and what is already in the middle."""
    (x0, y0), (x1, y1) = d.bounds
    cx, cy = np.meshgrid(np.arange(x0, x1, SPOT_GRID), np.arange(y0, y1, SPOT_GRID))
    cand = np.stack([cx.ravel(), cy.ravel()], 1)
    ok = np.ones(len(cand), bool)
    c_item = 0.9 if d.tiny else 1.0
    rects = [(top, c_item, 0.6 if d.tiny else 0.7)] + [(r, CHAIR_CLEARANCE, CHAIR_CLEARANCE) for r in chairs]
    for rel, ci, cw in rects:
        rr = cand[:, [0, 1, 0, 1]] + np.array(rel)
        ok &= (rr[:, 0] >= x0 + cw) & (rr[:, 1] >= y0 + cw) & (rr[:, 2] <= x1 - cw) & (rr[:, 3] <= y1 - cw)
        for o, c in [(r, ci) for r, _ in d.items] + [(r, 1.0) for r in d.centre_rects]:
            dx = np.maximum(0, np.maximum(rr[:, 0] - o[2], o[0] - rr[:, 2]))
            dy = np.maximum(0, np.maximum(rr[:, 1] - o[3], o[1] - rr[:, 3]))
            ok &= np.hypot(dx, dy) >= c
    if not ok.any():
        return None
    px, py = map(float, cand[d.pick(np.flatnonzero(ok))])
    return px, py


def place_centre(d: Draft, kind: str, shrink: float) -> bool:
    """Draw a table or island (``kind``), its length scaled by ``shrink``; False when it finds no spot."""
    u = d.u
    island = kind == "island"
    ln = (u(0.9, 1.1) if d.tiny else u(1.4, 2.2) if island else u(1.2, 1.8)) * shrink
    wd = u(0.65, 0.75) if d.tiny else u(0.9, 1.05) if island else u(0.8, 1.0)
    along_x = bool(d.rng.random() < 0.5)
    hl = (ln / 2, wd / 2)
    seats = _seats(d, island, ln, along_x)
    hx, hy = hl if along_x else hl[::-1]
    top = (-hx, -hy, hx, hy)
    chairs = [_seat_rect(hx, hy, f, off + (u(-0.05, 0.05) if not island else 0.0)) for f, off in seats]
    spot = _spot(d, top, chairs)
    if spot is None:
        return False
    px, py = spot

    def mv(r):
        return (r[0] + px, r[1] + py, r[2] + px, r[3] + py)

    name = kind
    blocked = {f for f, _ in seats}
    fronts = tuple(f for f in ((1.0, 0.0), (-1.0, 0.0), (0.0, 1.0), (0.0, -1.0))
                   if (int(f[0]), int(f[1])) not in blocked)
    st = d.add(name, "island" if island else "table")
    if island:
        d.box(st, mv(top), CH - SLAB, CH, "counter")
        f = seats[0][0]
        body = (-hx + BODY_INSET + OVERHANG * (f[0] < 0), -hy + BODY_INSET + OVERHANG * (f[1] < 0),
                hx - BODY_INSET - OVERHANG * (f[0] > 0), hy - BODY_INSET - OVERHANG * (f[1] > 0))
        d.box(st, mv(body), 0, CH - SLAB, "cabinet")
        st.front = (-float(f[0]), -float(f[1]))
    else:
        d.box(st, mv(top), TABLE_H - TOP_T, TABLE_H, "table")
        if d.rng.random() < 0.6:  # a rug under the table
            (bx0, by0), (bx1, by1) = d.bounds
            g = mv((-hx - RUG_MARGIN, -hy - RUG_MARGIN, hx + RUG_MARGIN, hy + RUG_MARGIN))
            rug = (max(g[0], bx0 + RUG_WALL_GAP), max(g[1], by0 + RUG_WALL_GAP),
                   min(g[2], bx1 - RUG_WALL_GAP), min(g[3], by1 - RUG_WALL_GAP))
            d.box(d.add("rug", "decor"), rug, 0.0, 0.004, "rug", False)
        for sx in (-1, 1):
            for sy in (-1, 1):
                lx, ly = sx * (hx - LEG_INSET), sy * (hy - LEG_INSET)
                leg = (lx - LEG_HALF, ly - LEG_HALF, lx + LEG_HALF, ly + LEG_HALF)
                d.box(st, mv(leg), 0, TABLE_H - TOP_T, "table")
    zt = CH if island else TABLE_H
    d.receptacles.append(Receptacle(name, "table", (px, py, zt), (hx, hy), 0.0, REACH_DEPTH, fronts,
                                    TABLE_HEADROOM))
    for k, ((f, _), r) in enumerate(zip(seats, chairs, strict=True)):
        draw_chair(d, f"{name}_chair_{k}", f, mv(r), SEAT_H[kind], BACK_H[kind])
    d.centre_rects += [mv(top)] + [mv(r) for r in chairs]
    return True


def draw_chair(d: Draft, name: str, f, r, zs: float, back_h: float) -> None:
    """A chair (or stool) over world rect ``r`` at side ``f`` of its table: seat at ``zs``, four legs,
    a back ``back_h`` high on the side away from the table."""
    ch = d.add(name, "chair", (-f[0], -f[1]))
    d.box(ch, (r[0] + 0.01, r[1] + 0.01, r[2] - 0.01, r[3] - 0.01), zs - 0.03, zs, "chair")
    for lx in (r[0] + 0.03, r[2] - 0.03):
        for ly in (r[1] + 0.03, r[3] - 0.03):
            d.box(ch, (lx - 0.015, ly - 0.015, lx + 0.015, ly + 0.015), 0, zs - 0.03, "chair")
    if f[0] > 0:
        bk = (r[2] - 0.04, r[1] + 0.01, r[2] - 0.01, r[3] - 0.01)
    elif f[0] < 0:
        bk = (r[0] + 0.01, r[1] + 0.01, r[0] + 0.04, r[3] - 0.01)
    elif f[1] > 0:
        bk = (r[0] + 0.01, r[3] - 0.04, r[2] - 0.01, r[3] - 0.01)
    else:
        bk = (r[0] + 0.01, r[1] + 0.01, r[2] - 0.01, r[1] + 0.04)
    d.box(ch, bk, zs, zs + back_h, "chair")
