"""Counter runs along the walls: where the sink and the stove go, the cabinets, the slab (cut out
around the sink's basin), the backsplash, the basin and the stove, and the receptacles they give
(counter tops between sink and stove, the basin's floor, the stove top).

All in a run's wall-segment frame (s along the wall, t from the wall into the room).
"""

from __future__ import annotations

from objdis.sim.kitchen.draft import BODY_T, CD, CDO, CH, SLAB, Draft, Retry, WallSegment, subtract
from objdis.sim.kitchen.layout import REACH_DEPTH, Receptacle

STAND_DEPTH = 0.6  # sink and stove go where this strip in front of the counter is clear (robot room)
STAND_GAP = 0.1  # ... grown by this along the wall
MIN_TOP = 0.3  # shorter free stretches of a counter are no counter-top receptacle
STOVE_WIDTHS = (0.6, 0.76)
SINK_CLEARANCE = 0.3  # the stove keeps this far from the sink along the wall
BACKSPLASH_T, BACKSPLASH_H = 0.012, 0.2
COUNTERTOP_BACK = 0.02  # the counter-top receptacle starts this far from the wall
COUNTERTOP_HEADROOM = 1.2

# The sink: a steel basin sunk into a cut-out of the slab, above a shortened cabinet.
SINK_W = 0.8  # the sink cabinet's width along the wall
SINK_BOTTOM = CH - 0.2  # top of the basin's floor
BASIN_HALF_W = 0.28  # half width of the basin along the wall (outer faces of its side walls)
BASIN_BACK, BASIN_FRONT = 0.09, 0.51  # t of the basin's outer back and front faces (the cut-out)
BASIN_WALL = 0.02  # thickness of the basin's walls and floor
BASIN_INNER_HALF_W = BASIN_HALF_W - BASIN_WALL
BASIN_INNER_BACK, BASIN_INNER_FRONT = BASIN_BACK + BASIN_WALL, BASIN_FRONT - BASIN_WALL
SINK_CABINET_TOP = SINK_BOTTOM - 0.04  # the cabinet under the basin stops 2 cm below its floor
SINK_PANEL_T = 0.04  # the sink cabinet's front panel, from its top up to the slab
APPLIANCE_HEADROOM = 1.0  # free height above the basin's floor and the stove top

STOVE_TOP_T = 0.02  # the glass top
STOVE_RIM = 0.02  # the stove-top receptacle stops this short of the stove's edges


def draw_counters(d: Draft, runs: list[tuple[WallSegment, float, float]]) -> None:
    """Pick the sink's and the stove's spots on the counter ``runs`` (segment, s0, s1), then draw every
    run and its counter-top receptacles."""
    # sink and stove go where a robot can stand in front (the strip before the counter is clear)
    acc = [(ri, a + STAND_GAP, b - STAND_GAP) for ri, (seg, r0, r1) in enumerate(runs)
           for a, b in subtract(d.free(seg, CDO, CDO + STAND_DEPTH, STAND_GAP), [(-1e9, r0), (r1, 1e9)])
           if b - a > MIN_TOP]
    fits = [x for x in acc if x[2] - x[1] >= SINK_W]
    if not fits:
        raise Retry("no room for the sink")
    ri, a, b = d.pick(fits)
    sink = (ri, (s0 := d.u(a, b - SINK_W)), s0 + SINK_W)
    sw = d.pick(STOVE_WIDTHS)
    near_sink = [(s0 - SINK_CLEARANCE, s0 + SINK_W + SINK_CLEARANCE)]
    acc2 = [(rj, p, q) for rj, a, b in acc
            for p, q in (subtract([(a, b)], near_sink) if rj == ri else [(a, b)]) if q - p >= sw]
    if not acc2:
        raise Retry("no room for the stove")
    rj, a, b = d.pick(acc2)
    stove = (rj, (c0 := d.u(a, b - sw)), c0 + sw)
    for k, (seg, r0, r1) in enumerate(runs):
        draw_counter(d, f"counter_{k}", seg, r0, r1, sink[1:] if sink[0] == k else None,
                     stove[1:] if stove[0] == k else None)
        for i, (a, b) in enumerate(subtract([p[1:] for p in acc if p[0] == k], [sink[1:], stove[1:]])):
            if b - a >= MIN_TOP:
                centre = (*map(float, seg.pt((a + b) / 2, (CD + COUNTERTOP_BACK) / 2)), CH)
                d.receptacles.append(Receptacle(
                    f"counter_{k}_top_{i}", "countertop", centre, ((b - a) / 2, (CD - COUNTERTOP_BACK) / 2),
                    seg.yaw, REACH_DEPTH, (seg.normal,), COUNTERTOP_HEADROOM))


def draw_counter(d: Draft, name: str, seg: WallSegment, r0: float, r1: float, sink, stove) -> None:
    """One counter run s = r0..r1, with the sink's and the stove's (s0, s1) spans if it holds them."""
    st, rcp = d.add(name, "counter", seg.n), d.receptacles
    front = (seg.normal,)
    for a, b in subtract([(r0, r1)], [x for x in (sink, stove) if x]):
        d.sbox(st, seg, a, b, 0, BODY_T, 0, CH - SLAB, "cabinet")
    for a, b in subtract([(r0, r1)], [stove] if stove else []):
        if sink and a <= sink[0] and sink[1] <= b:  # the slab around the basin's cut-out
            sc = (sink[0] + sink[1]) / 2
            lo, hi = sc - BASIN_HALF_W, sc + BASIN_HALF_W
            pieces = ((a, lo, 0, CDO), (hi, b, 0, CDO), (lo, hi, 0, BASIN_BACK), (lo, hi, BASIN_FRONT, CDO))
            for s0, s1, t0, t1 in pieces:
                if s1 - s0 > 1e-6:
                    d.sbox(st, seg, s0, s1, t0, t1, CH - SLAB, CH, "counter")
        else:
            d.sbox(st, seg, a, b, 0, CDO, CH - SLAB, CH, "counter")
    d.sbox(st, seg, r0, r1, 0, BACKSPLASH_T, CH, CH + BACKSPLASH_H, "backsplash", False)
    if sink:
        draw_sink(d, st, seg, sink, front)
    if stove:
        sv = d.add("stove", "stove", seg.n)
        d.sbox(sv, seg, stove[0], stove[1], 0, CD, 0, CH - STOVE_TOP_T, "steel")
        d.sbox(sv, seg, stove[0], stove[1], 0, CD, CH - STOVE_TOP_T, CH, "stovetop")
        half = ((stove[1] - stove[0]) / 2 - STOVE_RIM, CD / 2 - STOVE_RIM)
        centre = (*map(float, seg.pt(sum(stove) / 2, CD / 2)), CH)
        rcp.append(Receptacle("stove", "stove", centre, half, seg.yaw, REACH_DEPTH, front,
                              APPLIANCE_HEADROOM))


def draw_sink(d: Draft, counter, seg: WallSegment, sink, front) -> None:
    """The sink cabinet (part of the counter structure), the basin and its receptacle (the basin's floor)."""
    sc = (sink[0] + sink[1]) / 2
    d.sbox(counter, seg, sink[0], sink[1], 0, BODY_T, 0, SINK_CABINET_TOP, "cabinet")
    d.sbox(counter, seg, sink[0], sink[1], BODY_T - SINK_PANEL_T, BODY_T, SINK_CABINET_TOP, CH - SLAB,
           "cabinet")
    sk = d.add("sink", "sink", seg.n)
    lo, hi = sc - BASIN_HALF_W, sc + BASIN_HALF_W
    ilo, ihi = sc - BASIN_INNER_HALF_W, sc + BASIN_INNER_HALF_W
    d.sbox(sk, seg, lo, hi, BASIN_BACK, BASIN_FRONT, SINK_BOTTOM - BASIN_WALL, SINK_BOTTOM, "steel")
    walls = ((lo, ilo, BASIN_BACK, BASIN_FRONT), (ihi, hi, BASIN_BACK, BASIN_FRONT),
             (ilo, ihi, BASIN_BACK, BASIN_INNER_BACK), (ilo, ihi, BASIN_INNER_FRONT, BASIN_FRONT))
    for s0, s1, t0, t1 in walls:
        d.sbox(sk, seg, s0, s1, t0, t1, SINK_BOTTOM, CH, "steel")
    centre = (*map(float, seg.pt(sc, (BASIN_BACK + BASIN_FRONT) / 2)), SINK_BOTTOM)
    half = (BASIN_INNER_HALF_W, (BASIN_INNER_FRONT - BASIN_INNER_BACK) / 2)
    rcp = Receptacle("sink", "sink", centre, half, seg.yaw, BASIN_INNER_FRONT - BASIN_INNER_BACK, front,
                     APPLIANCE_HEADROOM)
    d.receptacles.append(rcp)
