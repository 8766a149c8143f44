"""What stands or hangs on the walls: the counter walls (drawn by :mod:`~objdis.sim.kitchen.counters`),
the fridge, open shelves, windows and pictures, in that draw order.
"""

from __future__ import annotations

from objdis.sim.kitchen.counters import draw_counters
from objdis.sim.kitchen.draft import CDO, CH, Draft, Retry, subtract
from objdis.sim.kitchen.layout import REACH_DEPTH, Receptacle

MIN_COUNTER_WALL = 1.6  # a wall next to the main counter wall this long gets counters too
MIN_RUN = 0.9  # shorter free stretches of a counter wall get no counter
FRIDGE_W, FRIDGE_D, FRIDGE_H = 0.75, 0.7, 1.8
FRIDGE_GAP = 0.02  # kept free around the fridge

SHELF_FOOTPRINT = 0.32  # depth from the wall the shelf occupies
SHELF_STAND = 0.8  # room in front of a shelf for the robot
SHELF_D = 0.3  # the boards' depth
SHELF_SIDE_T, SHELF_BACK_T, BOARD_T = 0.02, 0.01, 0.025
SHELF_PLINTH_H = 0.1
SHELF_TOP_SPARE = 0.06  # the sides rise this far above the top board
TOP_SHELF_HEADROOM = 0.6


def draw_wall_items(d: Draft) -> None:
    rng, segs, n = d.rng, d.segs, len(d.segs)
    main = max(range(n), key=lambda i: segs[i].length + d.u(0, 1.5))
    walls = [main]
    k = 1 if d.tiny else int(rng.choice([1, 2, 3], p=[0.3, 0.45, 0.25]))
    for step in (1, -1) if rng.random() < 0.5 else (-1, 1):
        j = (main + step) % n
        if len(walls) < k and segs[j].length >= MIN_COUNTER_WALL:
            walls.append(j)
    if not d.tiny:  # fridge: at an end of a counter wall or somewhere on another wall
        draw_fridge(d, main if rng.random() < 0.5 else d.pick(walls if rng.random() < 0.5 else range(n)))
    runs = []
    for w in walls:
        for a, b in d.free(segs[w], 0, CDO):
            if b - a >= MIN_RUN:
                runs.append((segs[w], a, b))
                d.items.append((segs[w].rect(a, b, 0, CDO), CH))
    for i in range(0 if d.tiny else 1 + int(rng.random() < 0.5)):
        draw_shelf(d, i, [j for j in range(n) if j not in walls] * 3 + list(range(n)))
    if not d.tiny and not any(s.kind == "shelf" for s in d.structures):
        raise Retry("no room for a shelf")
    draw_counters(d, runs)
    for j in range(int(rng.random() < 0.5) if d.tiny else 1 + int(rng.random() < 0.4)):
        draw_wall_decor(d, f"window_{j}", 1.3, 0.8, 1.6, 1.05)
    for j in range(int(rng.integers(0, 2 if d.tiny else 3))):
        draw_wall_decor(d, f"picture_{j}", 0.8, 0.35, 0.8, 0.0)


def draw_fridge(d: Draft, wall: int) -> None:
    seg = d.segs[wall]
    ivs = [iv for iv in d.free(seg, 0, FRIDGE_D, FRIDGE_GAP) if iv[1] - iv[0] >= 0.8]
    if not ivs:
        raise Retry("no room for the fridge")
    a, b = d.pick(ivs)
    f0 = d.pick((a, b - FRIDGE_W, d.u(a, b - FRIDGE_W)))
    fr = d.add("fridge", "fridge", seg.n)
    d.sbox(fr, seg, f0, f0 + FRIDGE_W, 0, FRIDGE_D, 0, FRIDGE_H, "fridge")
    footprint = seg.rect(f0 - FRIDGE_GAP, f0 + (FRIDGE_W + FRIDGE_GAP), 0, FRIDGE_D + FRIDGE_GAP)
    d.items.append((footprint, FRIDGE_H))


def draw_shelf(d: Draft, i: int, seg_choices: list[int]) -> None:
    """Open shelf ``shelf_{i}`` (2-3 boards, each a receptacle) on a free stretch of a wall (8 tries)."""
    for _ in range(8):
        seg = d.segs[d.pick(seg_choices)]
        ivs = [iv for iv in d.free(seg, 0, SHELF_FOOTPRINT + SHELF_STAND, 0.05) if iv[1] - iv[0] >= 0.7]
        if not ivs:
            continue
        a, b = d.pick(ivs)
        w = min(d.u(0.7, 1.2), b - a)
        s0 = d.u(a, b - w)
        nb = int(d.rng.integers(2, 4))
        gap = d.u(0.42, 0.52) if nb == 3 else d.u(0.45, 0.75)
        z0 = d.u(0.5, min(0.65, 1.6 - (nb - 1) * gap))
        zs = [z0 + k * gap for k in range(nb)]
        st = d.add(f"shelf_{i}", "shelf", seg.n)
        in0, in1 = s0 + SHELF_SIDE_T, s0 + w - SHELF_SIDE_T
        for p, q in ((s0, in0), (in1, s0 + w)):
            d.sbox(st, seg, p, q, 0, SHELF_D, 0, zs[-1] + SHELF_TOP_SPARE, "shelf")
        d.sbox(st, seg, in0, in1, 0, SHELF_D, 0, SHELF_PLINTH_H, "shelf")
        d.sbox(st, seg, in0, in1, 0, SHELF_BACK_T, SHELF_PLINTH_H, zs[-1], "shelf", False)
        for k, z in enumerate(zs):
            d.sbox(st, seg, in0, in1, SHELF_BACK_T, SHELF_D, z - BOARD_T, z, "shelf")
            centre = (*map(float, seg.pt(s0 + w / 2, (SHELF_BACK_T + SHELF_D) / 2)), z)
            half = (w / 2 - SHELF_SIDE_T, (SHELF_D - SHELF_BACK_T) / 2)
            headroom = (zs[k + 1] - BOARD_T - z) if k + 1 < nb else TOP_SHELF_HEADROOM
            d.receptacles.append(Receptacle(f"shelf_{i}_{k}", "shelf", centre, half, seg.yaw, REACH_DEPTH,
                                            (seg.normal,), headroom))
        d.items.append((seg.rect(s0, s0 + w, 0, SHELF_FOOTPRINT), zs[-1] + SHELF_TOP_SPARE))
        return


def draw_wall_decor(d: Draft, name: str, min_len: float, w_lo: float, w_hi: float, min_h: float) -> None:
    """A window (over anything lower than ``min_h``) or a picture (over bare wall) on a free stretch."""
    k = int(d.rng.integers(len(d.segs)))
    seg = d.segs[k]
    taken = [(a - 0.1, b + 0.1) for j, a, b in d.wall_decor if j == k]
    free = subtract(d.free(seg, 0, 0.8, 0.1, min_h), taken)
    ivs = [(a + 0.15, b - 0.15) for a, b in free if b - a >= min_len]
    if not ivs:
        return
    a, b = d.pick(ivs)
    w = d.u(w_lo, min(w_hi, b - a))
    s0 = d.u(a, b - w)
    d.wall_decor.append((k, s0, s0 + w))
    st = d.add(name, "decor")
    if name.startswith("window"):
        d.sbox(st, seg, s0, s0 + w, 0, 0.02, 1.15, 2.1, "frame", False)
        d.sbox(st, seg, s0 + 0.05, s0 + w - 0.05, 0, 0.025, 1.2, 2.05, "glass", False)
        d.sbox(st, seg, s0 + w / 2 - 0.015, s0 + w / 2 + 0.015, 0, 0.03, 1.2, 2.05, "frame", False)
    else:
        zc, h = d.u(1.45, 1.7), d.u(0.3, 0.6)
        frame = d.pick(("frame", "shelf", "handle"))
        d.sbox(st, seg, s0, s0 + w, 0, 0.02, zc - h / 2, zc + h / 2, frame, False)
        d.sbox(st, seg, s0 + 0.03, s0 + w - 0.03, 0, 0.025, zc - h / 2 + 0.03, zc + h / 2 - 0.03, "art",
               False)
