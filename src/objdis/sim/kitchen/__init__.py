"""Procedural kitchens (pure Python + numpy): :func:`generate_kitchen` draws the kitchen of a scene id.

A layout is drawn from ``default_rng([scene_seed, 0 | 1])`` (full | tiny); a draw that fails a check
(no room for a table, an unreachable counter, cut-off floor, objects that do not fit) is dropped and
the next one drawn from the same stream, so a scene id always gives the same kitchen.

| module        | what                                                                        |
|---------------|-----------------------------------------------------------------------------|
| ``layout``    | what a kitchen is: boxes, structures, receptacles, placed objects, paints   |
| ``floorplan`` | the floor as a grid: occupancy, flood fill, components, edge reachability   |
| ``draft``     | the drawing board (seeded draws, box primitives) and the room's walls       |
| ``palette``   | the colours of the material slots                                           |
| ``walls``     | counter walls, fridge, shelves, windows, pictures                           |
| ``counters``  | counter runs, sink and stove                                                |
| ``centre``    | table / island with chairs                                                  |
| ``placement`` | which receptacles an object may stand on, a spot on one, the kitchen's objects |

:mod:`objdis.sim.kitchen_mjcf` turns a :class:`KitchenLayout` into MJCF (textures, lights, dressing).
"""

from __future__ import annotations

import math

import numpy as np

from objdis.sim.kitchen.centre import draw_centre
from objdis.sim.kitchen.counters import BASIN_INNER_FRONT
from objdis.sim.kitchen.draft import CDO, WALL_H, Draft, Retry
from objdis.sim.kitchen.floorplan import FRONT_REACH, ROBOT_RADIUS, components, edge_reachable, occupancy_grid
from objdis.sim.kitchen.layout import KitchenLayout, PlacedObject, Receptacle
from objdis.sim.kitchen.placement import place_objects
from objdis.sim.kitchen.walls import draw_wall_items
from objdis.sim.scenes import check_scene_id, scene_seed

__all__ = ["KitchenLayout", "PlacedObject", "Receptacle", "generate_kitchen", "occupancy_grid"]

SIZES = ("full", "tiny")
SPAWN_CLEARANCE = 0.35  # the robot starts at a cell this far from any structure
GRID_RES = 0.05  # floor grid of the checks
MAX_STRAY_M2 = 0.3  # free floor the robot cannot get to, at most
MAX_DRAWS = 60
DISTRACTORS = {"tiny": (2, 5), "full": (8, 20)}  # (min, max) distractor objects
ALL_FRONTS_REACHABLE = ("countertop", "shelf", "sink", "stove")  # a table needs one reachable side


def generate_kitchen(scene_id: int, size: str = "full") -> KitchenLayout:
    """The kitchen of ``scene_id``; ``size`` "full" (the real rooms) or "tiny" (~3x3 m, for fast tests)."""
    scene_id = check_scene_id(scene_id)
    if size not in SIZES:
        raise ValueError(f"unknown kitchen size {size!r}; use 'full' or 'tiny'")
    seed = scene_seed(scene_id)
    rng = np.random.default_rng([seed, 0 if size == "full" else 1])
    last = None
    for _ in range(MAX_DRAWS):
        try:
            return _draw(scene_id, size, seed, rng)
        except Retry as e:  # a layout that failed a check: draw another one from the same stream
            last = e
    raise RuntimeError(f"could not generate kitchen {scene_id} ({size}): {last}")


def _draw(scene_id: int, size: str, seed: int, rng) -> KitchenLayout:
    """One draw: the room and its furniture, the checks, the robot's spawn and the objects."""
    d = Draft(rng, tiny=size == "tiny")
    draw_wall_items(d)
    draw_centre(d)
    layout = KitchenLayout(
        scene_id=scene_id, size=size, seed=seed, room_bounds=d.bounds, polygon=d.polygon, wall_height=WALL_H,
        structures=d.structures, receptacles=[], objects=[], agent_spawn=(0.0, 0.0, 0.0), palette=d.palette,
    )
    res = GRID_RES
    grid, origin = layout.occupancy(res, ROBOT_RADIUS)
    comps = components(~grid)
    if not comps:
        raise Retry("no free floor")
    main = comps[0]
    stray = sum(int(c.sum()) for c in comps[1:]) * res * res
    if stray > MAX_STRAY_M2:  # free floor the robot could never get to
        raise Retry(f"{stray:.2f} m2 of free floor cut off")
    layout.receptacles = [_reachable(r, main, origin, res) for r in d.receptacles]
    spawn_ok = main & ~layout.occupancy(res, SPAWN_CLEARANCE)[0]
    cells = np.argwhere(spawn_ok)
    if len(cells) == 0:
        raise Retry("no spawn cell")
    i, j = cells[int(rng.integers(len(cells)))]
    layout.agent_spawn = (
        round(origin[0] + (j + 0.5) * res, 4), round(origin[1] + (i + 0.5) * res, 4),
        round(float(rng.uniform(-math.pi, math.pi)), 4),
    )
    lo, hi = DISTRACTORS[size]
    layout.objects = place_objects(rng, layout.receptacles, int(rng.integers(lo, hi + 1)), lo)
    return layout


def _reachable(r: Receptacle, main: np.ndarray, origin, res: float) -> Receptacle:
    """``r`` with only the fronts a robot in the ``main`` floor region can stand at; Retry when a wall
    receptacle loses one or a table all."""
    # the sink's basin starts behind the counter's edge
    dist = FRONT_REACH + (CDO - BASIN_INNER_FRONT if r.kind == "sink" else 0.0)
    ok = [f for f, (a, e) in zip(r.fronts, r.front_edges(), strict=True)
          if edge_reachable(main, origin, res, a, e, dist)]
    if r.kind in ALL_FRONTS_REACHABLE and len(ok) < len(r.fronts):
        raise Retry(f"{r.name} not reachable")
    if r.kind == "table" and not ok:
        raise Retry(f"{r.name} not reachable")
    return Receptacle(r.name, r.kind, r.center, r.half_size_xy, r.yaw, r.reach_depth, tuple(ok), r.headroom)
