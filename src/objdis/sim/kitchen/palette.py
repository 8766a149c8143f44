"""A kitchen's colours: one seeded draw of a paint per material slot (floor, walls, counter top,
cabinets, appliances, furniture, dressing) from hand-picked real-world finishes, each jittered a little.
"""

from __future__ import annotations

import numpy as np

from objdis.sim.kitchen.layout import Paint

WOOD = [(0.62, 0.45, 0.28), (0.74, 0.58, 0.4), (0.45, 0.3, 0.18), (0.82, 0.7, 0.52), (0.36, 0.24, 0.15)]
PLASTER = [(0.93, 0.92, 0.88), (0.95, 0.9, 0.77), (0.8, 0.82, 0.8), (0.7, 0.79, 0.68), (0.72, 0.8, 0.88),
           (0.95, 0.87, 0.6), (0.9, 0.77, 0.73), (0.84, 0.64, 0.5), (0.6, 0.62, 0.66), (0.55, 0.6, 0.5)]
TILE = [((0.92, 0.92, 0.9), (0.15, 0.15, 0.16)), ((0.8, 0.75, 0.65), (0.68, 0.62, 0.53)),
        ((0.62, 0.64, 0.66), (0.5, 0.52, 0.55)), ((0.76, 0.5, 0.36), (0.68, 0.43, 0.3)),
        ((0.85, 0.85, 0.82), (0.6, 0.66, 0.72))]
STONE = [(0.14, 0.14, 0.15), (0.52, 0.52, 0.54), (0.78, 0.71, 0.6), (0.93, 0.93, 0.91), (0.35, 0.3, 0.28)]
CABINET = [(0.95, 0.95, 0.93), (0.9, 0.87, 0.78), (0.2, 0.27, 0.42), (0.5, 0.6, 0.5), (0.26, 0.27, 0.29),
           (0.62, 0.46, 0.3), (0.42, 0.28, 0.18), (0.7, 0.72, 0.75), (0.58, 0.22, 0.2), (0.55, 0.75, 0.78)]
METAL = [(0.75, 0.76, 0.78), (0.78, 0.64, 0.32), (0.1, 0.1, 0.1)]
FRIDGE = [(0.78, 0.8, 0.82), (0.94, 0.94, 0.93), (0.12, 0.12, 0.13), (0.6, 0.82, 0.75)]
BLACK = (0, 0, 0)  # rgb2 of the single-colour finishes


def draw_palette(rng: np.random.Generator) -> dict[str, Paint]:
    """Material slot -> Paint (the draws happen in this order: the kitchen's stream depends on it)."""

    def p(seq):
        return seq[int(rng.integers(len(seq)))]

    def jit(c, k=0.04):
        return tuple(float(np.clip(x + float(rng.uniform(-k, k)), 0, 1)) for x in c)

    fl = p(("wood", "wood", "tile", "tile", "stone"))
    if fl == "wood":
        floor = Paint(jit(w := p(WOOD), 0.02), tuple(x * 0.9 for x in w), "wood")
    elif fl == "tile":
        floor = Paint(*map(jit, p(TILE)), "tile")
    else:
        floor = Paint(jit(c := p(STONE)), jit(c), "stone")
    cab = jit(p(CABINET))
    top = p(("granite", "granite", "wood", "plain"))
    if top == "wood":
        counter = Paint(jit(w := p(WOOD)), tuple(x * 0.92 for x in w), "butcher")
    else:  # a stone top with a contrasting speckle
        counter = Paint(jit(c := p(STONE)), jit(tuple(0.5 + 0.5 * (0.5 - x) + 0.25 * x for x in c), 0.1), top)
    sp = p(TILE)
    return {
        "floor": floor,
        "wall": Paint(jit(p(PLASTER)), BLACK, "plaster"),
        "counter": counter,
        "cabinet": Paint(cab, cab, "plain"),
        "door": Paint(jit(cab, 0.05), cab, "plain"),
        "handle": Paint(p(METAL), BLACK, "metal"),
        "steel": Paint((0.72, 0.73, 0.75), BLACK, "metal"),
        "stovetop": Paint((0.06, 0.06, 0.07), BLACK, "glass"),
        "burner": Paint((0.2, 0.2, 0.2), BLACK, "plain"),
        "fridge": Paint(p(FRIDGE), BLACK, "metal"),
        "table": Paint(jit(p(WOOD + CABINET[:2])), BLACK, "plain"),
        "chair": Paint(jit(p(WOOD + CABINET)), BLACK, "plain"),
        "shelf": Paint(jit(p(WOOD + CABINET[:5])), BLACK, "plain"),
        "backsplash": Paint(sp[0], sp[1], "tile"),
        "glass": Paint((0.7, 0.85, 0.95), BLACK, "glass"),
        "frame": Paint((0.95, 0.95, 0.95), BLACK, "plain"),
        "rug": Paint(*map(jit, p(TILE[1:] + [(p(CABINET), p(PLASTER))])), "tile"),
        "art": Paint(tuple(rng.uniform(0.1, 1, 3)), tuple(rng.uniform(0.1, 1, 3)), "gradient"),
    }
