"""Where objects go: which receptacles an object may stand on (by category preference x area), one
seeded spot on one of them, and the kitchen's own placement of its 12 task objects and distractors.

The dataset's placement pools (:mod:`objdis.data.placements`) draw their candidates with the same
:func:`receptacle_choices` and :func:`draw_spot`, so a pool placement is a spot a kitchen could have
put the object at.
"""

from __future__ import annotations

import math

import numpy as np

from objdis.sim import objects as ob
from objdis.sim.kitchen.draft import Retry
from objdis.sim.kitchen.layout import PlacedObject, Receptacle

PLACE_GAP = 0.02  # clearance between an object and the edge of its surface, and between objects
DROP = 0.002  # objects are placed this far above their surface
LEVEL_APART = 0.3  # objects on surfaces this far apart in height never crowd each other
MIN_HEADROOM = 0.03  # free height an object needs above its top
PLACE_TRIES = 100

_TASK_PREF = {  # receptacle-kind weights per task category
    "food": {"countertop": 2, "table": 2, "shelf": 1, "sink": 0.5, "stove": 0.3},
    "Pot": {"stove": 3, "countertop": 2, "table": 1, "shelf": 0.5},
    "Pan": {"stove": 3, "countertop": 2, "table": 0.5, "shelf": 0.5},
    "Mug": {"countertop": 2, "table": 2, "shelf": 1.5, "sink": 0.5},
    "Spatula": {"countertop": 2, "stove": 1, "table": 1},
    "SoapBottle": {"countertop": 3, "shelf": 1, "table": 0.5},
}
DISTRACTOR_WEIGHTS = {"countertop": 2, "table": 1.5, "shelf": 2, "sink": 0.5, "stove": 0.3}


def yaw_quat(yaw: float) -> tuple[float, float, float, float]:
    return (math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2))


def receptacle_weights(category: str) -> dict[str, float]:
    """Receptacle kind -> weight (times the surface's sqrt area) for a task object of ``category``."""
    if category in ("Mug", "Cup"):
        return _TASK_PREF["Mug"]
    return _TASK_PREF.get(category, _TASK_PREF["food"])


def receptacle_choices(receptacles, inst: ob.ObjectInstance, weights: dict[str, float], front_only: bool,
                       headroom: float = MIN_HEADROOM) -> tuple[list[Receptacle], np.ndarray]:
    """The receptacles ``inst`` may be put on and their draw probabilities: a kind of positive weight,
    ``headroom`` free above the object's top, room for it with PLACE_GAP to the edges and, with
    ``front_only``, a front edge a robot works at whose strip is deep enough for it. The drawn strip
    of each is never empty."""
    height = 2 * inst.half_extents[2]
    margin = inst.radius + PLACE_GAP
    recs = [r for r in receptacles
            if weights.get(r.kind, 0) > 0 and height + headroom <= r.headroom
            and min(r.half_size_xy) >= margin and (not front_only or (r.fronts and r.reach_depth >= margin))]
    w = np.array([weights[r.kind] * math.sqrt(4 * r.half_size_xy[0] * r.half_size_xy[1]) for r in recs])
    return recs, (w / w.sum() if len(w) else w)


def draw_spot(rng: np.random.Generator, recs: list[Receptacle], p: np.ndarray, inst: ob.ObjectInstance,
              front_only: bool) -> tuple[Receptacle, np.ndarray]:
    """A receptacle drawn with probabilities ``p`` and a uniform world xy of its surface (shrunk by the
    object's radius + PLACE_GAP); with ``front_only`` of one of its reachable front strips."""
    rec = recs[int(rng.choice(len(recs), p=p))]
    front = rec.fronts[int(rng.integers(len(rec.fronts)))] if front_only else None
    lo, hi = rec.strip(inst.radius + PLACE_GAP, front)
    return rec, rec.to_world(rng.uniform(lo, hi))


def place_objects(rng, receptacles, n_distractors: int, min_distractors: int = 0) -> list[PlacedObject]:
    """The 12 task objects in reachable front strips, then distractors anywhere; Retry on failure."""
    placed: list[tuple[PlacedObject, float, float]] = []  # (object, radius, surface z)

    def free(xy, r, z) -> bool:
        return all(
            abs(z - pz) > LEVEL_APART or math.hypot(xy[0] - o.pos[0], xy[1] - o.pos[1]) >= r + pr + PLACE_GAP
            for o, pr, pz in placed
        )

    def try_place(name, inst, weights, front_only) -> bool:
        recs, p = receptacle_choices(receptacles, inst, weights, front_only)
        if not recs:
            return False
        for _ in range(PLACE_TRIES):
            rec, xy = draw_spot(rng, recs, p, inst, front_only)
            if not free(xy, inst.radius, rec.center[2]):
                continue
            pos = (float(xy[0]), float(xy[1]), rec.center[2] + inst.bottom_offset + DROP)
            q = yaw_quat(float(rng.uniform(-math.pi, math.pi)))
            placed.append((PlacedObject(name, inst.category, inst.index, pos, q, rec.name), inst.radius,
                           rec.center[2]))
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
        inst = ob.instance(cat, int(rng.integers(ob.N_INSTANCES)))
        if try_place(f"{cat}_{k}", inst, DISTRACTOR_WEIGHTS, False):
            counts[cat] = k
    if sum(counts.values()) < min_distractors:
        raise Retry("no room for the distractors")
    return [p for p, _, _ in placed]
