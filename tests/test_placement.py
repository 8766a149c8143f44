"""Layer 1: where objects go. The receptacle choice and spot draw that the kitchen and the dataset's
placement pools share, and the sink's receptacle against the basin it is drawn as."""

from __future__ import annotations

import math

import numpy as np
import pytest

from objdis.sim import objects as ob
from objdis.sim.kitchen import generate_kitchen
from objdis.sim.kitchen.counters import BASIN_INNER_HALF_W, SINK_BOTTOM
from objdis.sim.kitchen.placement import (
    DISTRACTOR_WEIGHTS,
    MIN_HEADROOM,
    PLACE_GAP,
    draw_spot,
    receptacle_choices,
    receptacle_weights,
)

KITCHENS = [(1, "tiny"), (21, "tiny"), (3, "full"), (12, "full"), (27, "full")]


def _edge_distance(p, a, b) -> float:
    ab = b - a
    u = float(np.clip((p - a) @ ab / (ab @ ab), 0, 1))
    return float(np.linalg.norm(p - (a + u * ab)))


@pytest.mark.parametrize("scene_id,size", KITCHENS)
def test_spots_lie_in_a_front_strip_with_room_for_the_object(scene_id, size):
    layout = generate_kitchen(scene_id, size)
    rng = np.random.default_rng(0)
    for category in ob.CATEGORIES:
        inst = ob.instance(category, 0)
        weights = receptacle_weights(category)
        recs, p = receptacle_choices(layout.receptacles, inst, weights, True, 0.6)
        assert recs and p.sum() == pytest.approx(1.0)
        area = np.array([weights[r.kind] * math.sqrt(4 * r.half_size_xy[0] * r.half_size_xy[1])
                         for r in recs])
        np.testing.assert_allclose(p, area / area.sum())
        for r in recs:  # headroom for the object plus 0.6 m, a reachable edge, room to the edges
            assert r.fronts and 2 * inst.half_extents[2] + 0.6 <= r.headroom
            assert min(r.half_size_xy) >= inst.radius + PLACE_GAP
        for _ in range(50):
            rec, xy = draw_spot(rng, recs, p, inst, front_only=True)
            assert rec.contains(xy, inst.radius, PLACE_GAP), (category, rec.name, xy)
            assert min(_edge_distance(xy, a, b) for a, b in rec.front_edges()) <= rec.reach_depth + 1e-9


def test_receptacles_too_low_or_too_small_are_not_chosen():
    layout = generate_kitchen(3, "full")
    mug = ob.instance("Mug", 0)
    tall = receptacle_choices(layout.receptacles, mug, receptacle_weights("Mug"), True, MIN_HEADROOM)[0]
    roomy = receptacle_choices(layout.receptacles, mug, receptacle_weights("Mug"), True, 0.6)[0]
    assert {r.name for r in roomy} < {r.name for r in tall}  # the shelf levels drop out
    assert any(r.kind == "shelf" for r in tall) and not any(r.kind == "shelf" for r in roomy)
    plate = ob.instance("Plate", 0)
    anywhere = receptacle_choices(layout.receptacles, plate, DISTRACTOR_WEIGHTS, False)[0]
    assert anywhere and all(min(r.half_size_xy) >= plate.radius + PLACE_GAP for r in anywhere)
    recs, p = receptacle_choices([], mug, receptacle_weights("Mug"), True)
    assert recs == [] and len(p) == 0


@pytest.mark.parametrize("scene_id,size", KITCHENS)
def test_sink_receptacle_is_the_basin_floor(scene_id, size):
    layout = generate_kitchen(scene_id, size)
    sink = layout.receptacle("sink")
    boxes = [b for b in layout.structure("sink").boxes if b.collide]
    floor = min(boxes, key=lambda b: b.center[2])
    assert sink.center[2] == pytest.approx(SINK_BOTTOM)
    assert floor.center[2] + floor.half_size[2] == pytest.approx(SINK_BOTTOM)
    assert sink.half_size_xy[0] == pytest.approx(BASIN_INNER_HALF_W)
    # the receptacle's corners (1 mm in) lie on the floor box and inside the four walls
    c, s = math.cos(sink.yaw), math.sin(sink.yaw)
    for sx in (-1, 1):
        for sy in (-1, 1):
            lx, ly = sx * (sink.half_size_xy[0] - 1e-3), sy * (sink.half_size_xy[1] - 1e-3)
            x, y = sink.center[0] + c * lx - s * ly, sink.center[1] + s * lx + c * ly
            assert abs(x - floor.center[0]) <= floor.half_size[0] + 1e-4
            assert abs(y - floor.center[1]) <= floor.half_size[1] + 1e-4
            for wall in boxes:
                if wall is not floor:
                    inside = (abs(x - wall.center[0]) < wall.half_size[0] - 1e-4
                              and abs(y - wall.center[1]) < wall.half_size[1] - 1e-4)  # boxes: 5 decimals
                    assert not inside
