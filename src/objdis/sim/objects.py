"""Catalog of displaceable object categories: deterministic instances and their MJCF.

Objects are built from MuJoCo primitives and procedural meshes (their shapes:
:mod:`objdis.sim.object_shapes`) at real-world sizes. Nominal dimensions (scale 1; width x depth x
height in cm) and masses:

| category   | role    | shape                                         | size (cm)      | mass (kg) |
|------------|---------|-----------------------------------------------|----------------|-----------|
| Apple      | train   | 12-sided lathe, flat base, dimple, stem       | 8 x 8 x 8.3    | 0.20      |
| Bread      | train   | boxy loaf with a domed top                    | 25 x 12 x 10   | 0.45      |
| Tomato     | train   | oblate, 5 lobes, green calyx and stem         | 7 x 7 x 5.8    | 0.12      |
| Lettuce    | train   | lumpy head + 5 outer leaves, flattened base   | 17 x 17 x 13.5 | 0.55      |
| Pot        | train   | hollow vessel, rim lip, two loop handles      | 29 x 22 x 12   | 1.50      |
| Mug        | train   | hollow cylinder + D handle                    | 11 x 8 x 9.5   | 0.33      |
| Potato     | novel   | lumpy ellipsoid, flattened base               | 10 x 6 x 5.5   | 0.20      |
| Pan        | novel   | flared shallow dish + 18 cm handle            | 43 x 25 x 7    | 1.00      |
| Egg        | novel   | egg profile lying on its side                 | 6 x 4.5 x 4.4  | 0.06      |
| Spatula    | novel   | handle + neck + slotted blade, lying flat     | 30 x 7.4 x 1.6 | 0.08      |
| Cup        | novel   | tapered hollow cup                            | 7.5 x 7.5 x 10 | 0.15      |
| SoapBottle | novel   | round bottle + pump head with nozzle          | 7 x 7 x 18     | 0.35      |
| Plate      | clutter | shallow dish with foot ring                   | 24 x 24 x 2.1  | 0.50      |
| Bowl       | clutter | hollow bowl with foot                         | 15 x 15 x 6    | 0.35      |
| Bottle     | clutter | bottle with shoulder, neck and cap            | 7 x 7 x 25     | 0.90      |
| Box        | clutter | cereal box                                    | 19 x 7 x 28    | 0.45      |

Every category has ``N_INSTANCES`` instances, fully determined by (category, index) through a
seeded ``numpy.random.default_rng``: an overall scale in [0.85, 1.15] with +-5 % per axis (mass
scales with volume), a colour pair from a per-category palette, a builtin texture (speckle,
gradient or checker) and, for organic shapes, the seeded surface noise. The body origin is the
centre of the object's axis-aligned bounding box, in its natural upright resting pose.

Collision: MuJoCo collides a mesh by its convex hull, so hollow vessels (pot, mug, cup, pan,
plate, bowl) behave as solids of their outer shape; round shapes are low-poly lathes with a flat
base, so their hull has a facet to rest on. Small details (stems, calyx, leaves, nozzle, blade
slots) are visual only (class ``object_visual``).
"""

from __future__ import annotations

import functools
import zlib
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from objdis.sim import meshes
from objdis.sim import object_shapes as sh
from objdis.sim.mjcf_common import num, vec

CATEGORIES = ("Apple", "Bread", "Tomato", "Lettuce", "Pot", "Mug",
              "Potato", "Pan", "Egg", "Spatula", "Cup", "SoapBottle")  # fmt: skip
TRAIN_OBJECTS = CATEGORIES[:6]
NOVEL_OBJECTS = CATEGORIES[6:]
DISTRACTOR_CATEGORIES = ("Plate", "Bowl", "Bottle", "Box")
ALL_CATEGORIES = CATEGORIES + DISTRACTOR_CATEGORIES

N_INSTANCES = 6
SCENE_INSTANCES = (0, 1, 2, 3)  # placed in task kitchens
QUERY_INSTANCES = (4, 5)  # reserved for canonical query images, never in task kitchens
SNAP = 0.0  # the MJCF of an object writes even tiny numbers as they are (kitchens snap them to 0)


@dataclass(frozen=True)
class ObjectInstance:
    """One concrete object: a category, an instance index and its derived physical properties."""

    category: str
    index: int
    key: str  # unique asset prefix, e.g. "Apple_3"
    scale: tuple[float, float, float]
    rgba: tuple[float, float, float, float]
    mass: float  # kg
    half_extents: tuple[float, float, float]  # AABB half sizes in the body frame (m), upright
    bottom_offset: float  # body origin to lowest point: body z = surface_z + bottom_offset
    radius: float  # horizontal bounding radius around the body origin


# --------------------------------------------------------------------------------------------
# Per-category appearance and mass.


@dataclass(frozen=True)
class _Spec:
    build: Callable[[np.random.Generator], list[sh.Part]]
    mass: float  # kg at scale 1
    palette: tuple[tuple[str, str], ...]  # (main, secondary) colours as hex
    textures: tuple[str, ...]  # drawn from: "speckle", "gradient", "checker"
    specular: float = 0.3
    shininess: float = 0.3


_SPECS: dict[str, _Spec] = {
    "Apple": _Spec(sh.apple, 0.2,
                   (("b3121d", "f0c040"), ("7fbf2a", "d8e060"), ("e8c832", "c8d048"), ("8c0f1a", "d04030"),
                    ("c83c22", "f4d060"), ("5ea02a", "b8d048")),
                   ("speckle", "gradient"), 0.5, 0.5),
    "Bread": _Spec(sh.bread, 0.45,
                   (("c08040", "f0dcb0"), ("a86430", "e8c890"), ("d8a060", "f4e4c4"), ("8a5028", "c89060")),
                   ("speckle", "gradient"), 0.1, 0.1),
    "Tomato": _Spec(sh.tomato, 0.12,
                    (("d42a1c", "f06040"), ("e84a20", "f8a040"), ("b01a18", "e04030"), ("f07a18", "f8c040")),
                    ("speckle", "gradient"), 0.6, 0.6),
    "Lettuce": _Spec(sh.lettuce, 0.55,
                     (("7cbf3a", "d8f0a0"), ("5a9e2c", "b8e080"), ("98c850", "e8f8c0"), ("4a8a30", "a0d070")),
                     ("speckle", "gradient"), 0.2, 0.2),
    "Pot": _Spec(sh.pot, 1.5,
                 (("b8bcc0", "d8dce0"), ("2a2a2e", "505058"), ("b02424", "d05050"), ("2a4a8a", "5070b0"),
                  ("d0d4d8", "a0a4a8")),
                 ("speckle", "gradient"), 0.8, 0.7),
    "Mug": _Spec(sh.mug, 0.33,
                 (("f0eee8", "3060a0"), ("2050a0", "f0f0f0"), ("c02828", "f0e0d0"), ("f0c020", "303030"),
                  ("30a060", "f0f0e0"), ("303030", "c0c0c0")),
                 ("checker", "gradient", "speckle"), 0.6, 0.6),
    "Potato": _Spec(sh.potato, 0.2,
                    (("a0784a", "604020"), ("c8a060", "806030"), ("8a3a30", "502018"), ("d0b070", "907040")),
                    ("speckle",), 0.1, 0.1),
    "Pan": _Spec(sh.pan, 1.0,
                 (("303034", "58585e"), ("1c1c1e", "404044"), ("b8bcc0", "e0e4e8"), ("8a3020", "b05040")),
                 ("speckle", "gradient"), 0.7, 0.6),
    "Egg": _Spec(sh.egg, 0.06,
                 (("f4efe4", "ece4d8"), ("c89060", "b07850"), ("e8d0b0", "dcc0a0"), ("d8a878", "c89468")),
                 ("speckle", "gradient"), 0.3, 0.4),
    "Spatula": _Spec(sh.spatula, 0.08,
                     (("202022", "404044"), ("c02020", "e05050"), ("808488", "b0b4b8"), ("2060b0", "4080d0"),
                      ("c89058", "a07040")),
                     ("speckle", "gradient")),
    "Cup": _Spec(sh.cup, 0.15,
                 (("f4f4f0", "d04040"), ("e8c080", "f8f0e0"), ("4080c0", "f0f0f0"), ("60b070", "f0f0f0"),
                  ("e06060", "f8e0e0")),
                 ("checker", "gradient", "speckle"), 0.6, 0.6),
    "SoapBottle": _Spec(sh.soap_bottle, 0.35,
                        (("f08cb0", "ffd0e0"), ("60a0e0", "c0e0ff"), ("80c878", "d0f0c8"),
                         ("e8b040", "f8e0a0"), ("b080d0", "e8d0f8"), ("f0f0f0", "c0c0c0")),
                        ("gradient", "speckle"), 0.7, 0.7),
    "Plate": _Spec(sh.plate, 0.5,
                   (("f6f6f2", "3060a0"), ("e8e0d0", "b08050"), ("4070a0", "f0f0f0"), ("f0f0f0", "d0d0d0")),
                   ("checker", "gradient", "speckle"), 0.6, 0.6),
    "Bowl": _Spec(sh.bowl, 0.35,
                  (("f4f4f0", "4070b0"), ("d08040", "f0d0a0"), ("305080", "80a0d0"), ("c03030", "f0f0f0")),
                  ("checker", "gradient", "speckle"), 0.6, 0.6),
    "Bottle": _Spec(sh.bottle, 0.9,
                    (("1e5a2a", "3c8a48"), ("6a3a10", "a06020"), ("a8c8d8", "e0f0f8"), ("2a60c0", "80b0f0")),
                    ("gradient", "speckle"), 0.8, 0.8),
    "Box": _Spec(sh.cereal_box, 0.45,
                 (("e8c030", "d03020"), ("3070c0", "f0f0f0"), ("d04020", "f0d040"), ("40a050", "f0f0a0"),
                  ("f0f0e8", "2050a0")),
                 ("checker", "gradient"), 0.2, 0.2),
}  # fmt: skip


def _hex(h: str) -> np.ndarray:
    return np.array([int(h[i : i + 2], 16) / 255.0 for i in (0, 2, 4)])


@dataclass(frozen=True)
class _Built:
    inst: ObjectInstance
    parts: tuple[sh.Part, ...]
    colours: tuple[np.ndarray, np.ndarray]  # texture rgb1, rgb2
    texture: str


def _seed(category: str, index: int) -> int:
    """A stable seed for (category, index): CRC32 of the key, independent of PYTHONHASHSEED."""
    return zlib.crc32(f"objdis.objects:{category}:{index}".encode())


@functools.cache
def _build(category: str, index: int) -> _Built:
    if category not in _SPECS:
        raise ValueError(
            f"unknown object category {category!r}; valid categories: {', '.join(ALL_CATEGORIES)}"
        )
    if not isinstance(index, int | np.integer) or not 0 <= index < N_INSTANCES:
        raise ValueError(f"instance index must be an int in 0..{N_INSTANCES - 1}, got {index!r}")
    index = int(index)
    spec = _SPECS[category]
    rng = np.random.default_rng(_seed(category, index))
    scale = rng.uniform(0.85, 1.15) * rng.uniform(0.95, 1.05, size=3)
    # Colours cycle through a per-category permutation of the palette so instances differ.
    order = np.random.default_rng(_seed(category, -1)).permutation(len(spec.palette))
    main, second = (_hex(h) for h in spec.palette[order[index % len(order)]])
    jitter = rng.uniform(0.92, 1.05)
    main, second = np.clip(main * jitter, 0, 1), np.clip(second * jitter, 0, 1)
    texture = spec.textures[int(rng.integers(len(spec.textures)))]
    nominal = spec.build(rng)

    scaled = [sh.place_part(p, scale, np.zeros(3)) for p in nominal]
    pts = np.vstack([sh.part_corners(p) for p in scaled])
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    parts = tuple(sh.place_part(p, np.ones(3), -(lo + hi) / 2) for p in scaled)
    half = (hi - lo) / 2
    inst = ObjectInstance(
        category=category,
        index=index,
        key=f"{category}_{index}",
        scale=tuple(round(float(s), 6) for s in scale),
        rgba=(*(round(float(c), 4) for c in main), 1.0),
        mass=round(spec.mass * float(np.prod(scale)), 6),
        half_extents=tuple(round(float(h), 6) for h in half),
        bottom_offset=round(float(half[2]), 6),
        radius=round(max(sh.part_reach(p) for p in parts), 6),
    )
    return _Built(inst, parts, (main, second), texture)


def instance(category: str, index: int) -> ObjectInstance:
    """The instance ``index`` (0..N_INSTANCES-1) of ``category``; ValueError for unknown ones."""
    return _build(category, index).inst


def all_instances() -> list[ObjectInstance]:
    """Every instance of every category, task categories first, then distractors."""
    return [instance(c, i) for c in ALL_CATEGORIES for i in range(N_INSTANCES)]


def object_assets(inst: ObjectInstance) -> str:
    """MJCF ``<asset>`` children (meshes, texture, material) of one instance, named ``{key}_*``.

    The geometry is regenerated from ``(inst.category, inst.index)``.
    """
    b = _build(inst.category, inst.index)
    spec = _SPECS[inst.category]
    key = inst.key
    rgb1, rgb2 = (vec(c, SNAP) for c in b.colours)
    repeat = "3 3" if b.texture == "checker" else "1 1"
    tex = {
        "speckle": f'builtin="flat" rgb1="{rgb1}" rgb2="{rgb1}" mark="random" markrgb="{rgb2}" random="0.04"',
        "gradient": f'builtin="gradient" rgb1="{rgb1}" rgb2="{rgb2}"',
        "checker": f'builtin="checker" rgb1="{rgb1}" rgb2="{rgb2}"',
    }[b.texture]
    lines = [
        f'<texture name="{key}_tex" type="2d" {tex} width="64" height="64"/>',
        f'<material name="{key}_mat" texture="{key}_tex" texrepeat="{repeat}"'
        f' specular="{num(spec.specular, SNAP)}" shininess="{num(spec.shininess, SNAP)}"/>',
    ]
    lines += [meshes.mesh_xml(f"{key}_m{k}", *p.mesh) for k, p in enumerate(b.parts) if p.type == "mesh"]
    return "\n".join(lines) + "\n"


def object_body(inst: ObjectInstance, name: str, pos, quat=(1, 0, 0, 0)) -> str:
    """One free ``<body>`` of the instance: geoms ``{name}_g0..``, joint ``{name}_joint``, site
    ``{name}_center``.

    Colliding geoms use class ``object`` with explicit masses summing to ``inst.mass``; visual
    details use class ``object_visual``. Needs :func:`object_assets` of the same instance.
    """
    b = _build(inst.category, inst.index)
    total = sum(p.weight for p in b.parts if p.collide)
    lines = [f'<body name="{name}" pos="{vec(pos, SNAP)}" quat="{vec(quat, SNAP)}">',
             f'  <freejoint name="{name}_joint"/>']
    for k, p in enumerate(b.parts):
        attrs = [
            f'name="{name}_g{k}"',
            f'class="{"object" if p.collide else "object_visual"}"',
            f'type="{p.type}"',
        ]
        if p.type == "mesh":
            attrs.append(f'mesh="{inst.key}_m{k}"')
        elif p.type == "box":
            attrs += [f'size="{vec(p.size, SNAP)}"', f'pos="{vec(p.pos, SNAP)}"',
                      f'quat="{vec(p.quat, SNAP)}"']
        else:
            attrs += [f'size="{num(p.size[0], SNAP)}"', f'fromto="{vec(p.fromto.ravel(), SNAP)}"']
        attrs.append(f'material="{inst.key}_mat"' if p.rgba is None else f'rgba="{vec(p.rgba, SNAP)}"')
        if p.collide:
            attrs.append(f'mass="{num(inst.mass * p.weight / total, SNAP)}"')
        lines.append(f"  <geom {' '.join(attrs)}/>")
    lines.append(f'  <site name="{name}_center" pos="0 0 0" size="0.01" group="3"/>')
    lines.append("</body>")
    return "\n".join(lines) + "\n"
