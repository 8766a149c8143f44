"""Catalog of displaceable object categories: deterministic instances and their MJCF.

Objects are built from MuJoCo primitives and procedural meshes (:mod:`objdis.sim.meshes`) at
real-world sizes. Nominal dimensions (scale 1; width x depth x height in cm) and masses:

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
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from objdis.sim import meshes

CATEGORIES = ("Apple", "Bread", "Tomato", "Lettuce", "Pot", "Mug",
              "Potato", "Pan", "Egg", "Spatula", "Cup", "SoapBottle")  # fmt: skip
TRAIN_OBJECTS = CATEGORIES[:6]
NOVEL_OBJECTS = CATEGORIES[6:]
DISTRACTOR_CATEGORIES = ("Plate", "Bowl", "Bottle", "Box")
ALL_CATEGORIES = CATEGORIES + DISTRACTOR_CATEGORIES

N_INSTANCES = 6
SCENE_INSTANCES = (0, 1, 2, 3)  # placed in task kitchens
QUERY_INSTANCES = (4, 5)  # reserved for canonical query images, never in task kitchens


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
# Parts: the geoms of one object, in nominal (scale 1) coordinates, then scaled and centred.


@dataclass
class _Part:
    """One geom: a mesh (vertices in the body frame) or a primitive (box, capsule, cylinder)."""

    type: str
    mesh: meshes.Mesh | None = None
    size: tuple[float, ...] = ()  # box half sizes, or (radius,) for capsule / cylinder
    pos: np.ndarray = field(default_factory=lambda: np.zeros(3))
    quat: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0)
    fromto: np.ndarray | None = None  # capsule / cylinder end points, shape (2, 3)
    collide: bool = True
    weight: float = 1.0  # share of the body mass among the colliding parts
    rgba: tuple[float, ...] | None = None  # None: the instance material; else an accent colour


def _mesh(m: meshes.Mesh, **kw) -> _Part:
    return _Part("mesh", mesh=m, **kw)


def _box(half: Sequence[float], pos: Sequence[float], pitch: float = 0.0, **kw) -> _Part:
    """A box, optionally pitched about y by ``pitch`` radians (positive lowers its +x end)."""
    quat = (float(np.cos(pitch / 2)), 0.0, float(np.sin(pitch / 2)), 0.0)
    return _Part("box", size=tuple(half), pos=np.asarray(pos, float), quat=quat, **kw)


def _rod(kind: str, a: Sequence[float], b: Sequence[float], r: float, **kw) -> _Part:
    return _Part(kind, size=(r,), fromto=np.array([a, b], float), **kw)


def _transform(p: _Part, scale: np.ndarray, shift: np.ndarray) -> _Part:
    """Scale a part per axis about the origin, then translate it by ``shift``."""
    lateral = float(np.sqrt(scale[0] * scale[1]))
    out = _Part(p.type, collide=p.collide, weight=p.weight, rgba=p.rgba, quat=p.quat)
    if p.type == "mesh":
        out.mesh = (p.mesh[0] * scale + shift, p.mesh[1])
    elif p.type == "box":
        out.size = tuple(float(v) for v in np.asarray(p.size) * scale)
        out.pos = p.pos * scale + shift
    else:
        out.size = (p.size[0] * lateral,)
        out.fromto = p.fromto * scale + shift
    return out


def _corners(p: _Part) -> np.ndarray:
    """Points whose bounding box is the part's (exact for meshes, boxes and rods)."""
    if p.type == "mesh":
        return p.mesh[0]
    if p.type == "box":
        w, x, y, z = p.quat
        rot = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])  # fmt: skip
        signs = np.array([[i, j, k] for i in (-1, 1) for j in (-1, 1) for k in (-1, 1)], float)
        return p.pos + (signs * np.asarray(p.size)) @ rot.T
    r = p.size[0]
    axis = p.fromto[1] - p.fromto[0]
    axis = axis / np.linalg.norm(axis)
    reach = np.full(3, r) if p.type == "capsule" else r * np.sqrt(np.clip(1 - axis**2, 0, 1))
    return np.vstack([p.fromto - reach, p.fromto + reach])


def _reach(p: _Part) -> float:
    """An upper bound of the part's horizontal distance from the body's z axis."""
    if p.type in ("mesh", "box"):
        return float(np.linalg.norm(_corners(p)[:, :2], axis=1).max())
    return float(np.linalg.norm(p.fromto[:, :2], axis=1).max() + p.size[0])


# --------------------------------------------------------------------------------------------
# Category builders: nominal geometry in metres, z up, resting on z = 0.

_BROWN = (0.35, 0.22, 0.1, 1.0)
_LEAF = (0.2, 0.45, 0.12, 1.0)
_BLACK = (0.08, 0.08, 0.09, 1.0)
_WHITE = (0.93, 0.93, 0.92, 1.0)


def _vessel(outer: Sequence[tuple[float, float]], wall: float, floor: float) -> list[tuple[float, float]]:
    """Closed lathe profile of an open vessel: outer wall up, flat rim, inner wall down to the floor."""
    zs = [z for _, z in outer]
    r_floor = float(np.interp(floor, zs, [r for r, _ in outer]))
    inner = [(r_floor - wall, floor)] + [(r - wall, z) for r, z in outer if z > floor]
    return [(0.0, outer[0][1]), *outer, *reversed(inner), (0.0, floor)]


def _apple(rng: np.random.Generator) -> list[_Part]:
    prof = [(0.02, 0), (0.031, 0.006), (0.038, 0.018), (0.0405, 0.033), (0.039, 0.049),
            (0.033, 0.063), (0.022, 0.071), (0.01, 0.073), (0.004, 0.069), (0, 0.067)]  # fmt: skip
    body = meshes.lathe(prof, 12, radial=meshes.harmonic_noise(rng, 0.02, 3, 2))
    tip = (rng.uniform(-0.004, 0.004), rng.uniform(-0.004, 0.004), 0.083)
    return [_mesh(body), _rod("cylinder", (0, 0, 0.064), tip, 0.0022, collide=False, rgba=_BROWN)]


def _bread(rng: np.random.Generator) -> list[_Part]:
    prof = [(0.93, 0), (0.98, 0.008), (1.0, 0.025), (1.0, 0.05), (0.97, 0.068), (0.88, 0.083),
            (0.7, 0.094), (0.4, 0.1), (0, 0.101)]  # fmt: skip
    noise = meshes.harmonic_noise(rng, 0.012, 3, 2)
    return [_mesh(meshes.lathe(prof, 16, axes=(0.125, 0.06), exponent=3.0, radial=noise))]


def _tomato(rng: np.random.Generator) -> list[_Part]:
    prof = [(0.016, 0), (0.027, 0.005), (0.034, 0.016), (0.0355, 0.027), (0.033, 0.039),
            (0.025, 0.047), (0.013, 0.051), (0.004, 0.0505), (0, 0.05)]  # fmt: skip
    noise = meshes.harmonic_noise(rng, 0.012, 3, 1)

    def lobes(theta: np.ndarray, t: float) -> np.ndarray:
        return noise(theta, t) * (1 + 0.04 * np.cos(5 * theta) * np.sin(np.pi * t))

    ang = np.arange(10) * np.pi / 5 + rng.uniform(0, np.pi)
    rad = np.where(np.arange(10) % 2 == 0, 0.017, 0.005)
    star = np.column_stack([rad * np.cos(ang), rad * np.sin(ang)])
    return [_mesh(meshes.lathe(prof, 15, radial=lobes)),
            _mesh(meshes.prism(star, 0.0495, 0.0525), collide=False, rgba=_LEAF),
            _rod("cylinder", (0, 0, 0.05), (0, 0, 0.058), 0.002, collide=False, rgba=_LEAF)]  # fmt: skip


def _lettuce(rng: np.random.Generator) -> list[_Part]:
    prof = [(0.045, 0), (0.065, 0.012), (0.077, 0.03), (0.081, 0.055), (0.078, 0.08),
            (0.068, 0.103), (0.05, 0.121), (0.027, 0.132), (0, 0.135)]  # fmt: skip
    parts = [_mesh(meshes.lathe(prof, 12, radial=meshes.harmonic_noise(rng, 0.04, 6, 3)))]
    # Outer leaves: thin cap shells around the head's centre, stopping above the base.
    for k in range(5):
        psi = 2 * np.pi / 5 * k + rng.uniform(-0.3, 0.3)
        beta = rng.uniform(-0.15, 0.05)  # cap pole slightly below or above the equator
        d = (np.cos(psi) * np.cos(beta), np.sin(psi) * np.cos(beta), -np.sin(beta))
        leaf = meshes.cap_shell(rng.uniform(0.085, 0.089), 0.003, np.deg2rad(40), 6, 3)
        rot = meshes.rotation_between((0, 0, -1), d)
        parts.append(_mesh(meshes.transform(leaf, rot, (0, 0, 0.066)), collide=False))
    return parts


def _pot(rng: np.random.Generator) -> list[_Part]:
    outer = [(0.1, 0), (0.108, 0.004), (0.11, 0.012), (0.11, 0.114), (0.114, 0.117), (0.114, 0.121)]
    parts = [_mesh(meshes.lathe(_vessel(outer, 0.004, 0.006), 20), weight=0.88)]
    for sx in (-1, 1):
        kw = dict(rgba=_BLACK, weight=0.02)
        for sy in (-1, 1):
            parts.append(
                _rod("capsule", (sx * 0.106, sy * 0.03, 0.1), (sx * 0.136, sy * 0.03, 0.1), 0.0055, **kw)
            )
        parts.append(_rod("capsule", (sx * 0.136, -0.03, 0.1), (sx * 0.136, 0.03, 0.1), 0.0055, **kw))
    return parts


def _mug(rng: np.random.Generator) -> list[_Part]:
    outer = [(0.036, 0), (0.039, 0.003), (0.04, 0.008), (0.04, 0.095)]
    handle = meshes.tube_arc((0.039, 0, 0.05), 0.026, (0.005, 0.0065), (-1.45, 1.45))
    return [_mesh(meshes.lathe(_vessel(outer, 0.0045, 0.007), 18), weight=0.9), _mesh(handle, weight=0.1)]


def _potato(rng: np.random.Generator) -> list[_Part]:
    phi = np.linspace(0, np.pi, 9)
    prof = [(float(np.sin(p)), float(-0.03 * np.cos(p))) for p in phi]
    v, f = meshes.lathe(prof, 12, axes=(0.05, 0.031), radial=meshes.harmonic_noise(rng, 0.06, 3, 2))
    v = v.copy()
    v[:, 2] = np.maximum(v[:, 2], -0.022)  # a flattened side to rest on
    return [_mesh((v, f))]


def _pan(rng: np.random.Generator) -> list[_Part]:
    outer = [(0.098, 0), (0.104, 0.003), (0.108, 0.008), (0.125, 0.045)]
    tilt = np.deg2rad(12)
    centre = np.array([0.118, 0, 0.035]) + 0.09 * np.array([np.cos(tilt), 0, np.sin(tilt)])
    return [_mesh(meshes.lathe(_vessel(outer, 0.004, 0.005), 20), weight=0.85),
            _box((0.09, 0.0125, 0.006), centre, pitch=-tilt, rgba=_BLACK, weight=0.15)]  # fmt: skip


def _egg(rng: np.random.Generator) -> list[_Part]:
    x = -np.cos(np.linspace(0, np.pi, 11))
    prof = [(float(0.0225 * np.sqrt(max(1 - u * u, 0)) * (1 - 0.08 * u)), float(0.03 * u)) for u in x]
    v, f = meshes.lathe(prof, 14)
    v = np.column_stack([v[:, 2], v[:, 1], -v[:, 0]])  # rotate the long axis onto x: lying down
    v[:, 2] = np.maximum(v[:, 2], -0.0205)
    return [_mesh((v, f))]


def _spatula(rng: np.random.Generator) -> list[_Part]:
    handle = (0.55, 0.36, 0.2) if rng.random() < 0.4 else _BLACK[:3]  # wood or black plastic
    blade = [(0.05, -0.026), (0.145, -0.037), (0.15, -0.032), (0.15, 0.032), (0.145, 0.037), (0.05, 0.026)]
    slots = [_box((0.03, 0.003, 0.0002), (0.1, y, 0.003), collide=False, rgba=(0.05, 0.05, 0.05, 1))
             for y in (-0.015, 0.0, 0.015)]  # fmt: skip
    return [_box((0.085, 0.0125, 0.008), (-0.065, 0, 0.008), rgba=(*handle, 1.0), weight=0.5),
            _box((0.02, 0.008, 0.0025), (0.035, 0, 0.0065), pitch=np.deg2rad(8.5), weight=0.1),
            _mesh(meshes.prism(blade, 0.0, 0.003), weight=0.4), *slots]  # fmt: skip


def _cup(rng: np.random.Generator) -> list[_Part]:
    outer = [(0.027, 0), (0.028, 0.003), (0.0365, 0.097), (0.0375, 0.099), (0.0375, 0.1)]
    return [_mesh(meshes.lathe(_vessel(outer, 0.003, 0.005), 18))]


def _soap_bottle(rng: np.random.Generator) -> list[_Part]:
    prof = [(0.03, 0), (0.034, 0.004), (0.035, 0.012), (0.035, 0.105), (0.032, 0.118),
            (0.022, 0.128), (0.013, 0.132), (0.013, 0.142)]  # fmt: skip
    pump = _WHITE if rng.random() < 0.5 else _BLACK
    return [_mesh(meshes.lathe(prof, 14, axes=(1.0, rng.uniform(0.8, 1.0))), weight=0.9),
            _rod("cylinder", (0, 0, 0.138), (0, 0, 0.15), 0.015, rgba=pump, weight=0.05),
            _rod("cylinder", (0, 0, 0.15), (0, 0, 0.168), 0.0045, rgba=pump, weight=0.02),
            _box((0.012, 0.009, 0.006), (0.004, 0, 0.173), rgba=pump, weight=0.03),
            _rod("capsule", (0.014, 0, 0.175), (0.03, 0, 0.172), 0.0035, collide=False, rgba=pump)]  # fmt: skip


def _plate(rng: np.random.Generator) -> list[_Part]:
    outer = [(0.075, 0), (0.078, 0.003), (0.082, 0.006), (0.118, 0.018), (0.121, 0.021)]
    return [_mesh(meshes.lathe(_vessel(outer, 0.003, 0.007), 24))]


def _bowl(rng: np.random.Generator) -> list[_Part]:
    outer = [(0.035, 0), (0.037, 0.004), (0.05, 0.012), (0.066, 0.03), (0.074, 0.048), (0.076, 0.06)]
    return [_mesh(meshes.lathe(_vessel(outer, 0.004, 0.008), 20))]


def _bottle(rng: np.random.Generator) -> list[_Part]:
    prof = [(0.032, 0), (0.035, 0.004), (0.035, 0.16), (0.032, 0.182), (0.022, 0.2), (0.014, 0.212),
            (0.0135, 0.232)]  # fmt: skip
    cap = (0.75, 0.7, 0.2, 1.0) if rng.random() < 0.5 else _WHITE
    return [_mesh(meshes.lathe(prof, 14), weight=0.97),
            _rod("cylinder", (0, 0, 0.228), (0, 0, 0.25), 0.0155, rgba=cap, weight=0.03)]  # fmt: skip


def _cereal_box(rng: np.random.Generator) -> list[_Part]:
    return [_box((0.095, 0.035, 0.14), (0, 0, 0.14))]


# --------------------------------------------------------------------------------------------
# Per-category appearance and mass.


@dataclass(frozen=True)
class _Spec:
    build: Callable[[np.random.Generator], list[_Part]]
    mass: float  # kg at scale 1
    palette: tuple[tuple[str, str], ...]  # (main, secondary) colours as hex
    textures: tuple[str, ...]  # drawn from: "speckle", "gradient", "checker"
    specular: float = 0.3
    shininess: float = 0.3


_SPECS: dict[str, _Spec] = {
    "Apple": _Spec(_apple, 0.2, (("b3121d", "f0c040"), ("7fbf2a", "d8e060"), ("e8c832", "c8d048"),
                                  ("8c0f1a", "d04030"), ("c83c22", "f4d060"), ("5ea02a", "b8d048")),
                   ("speckle", "gradient"), 0.5, 0.5),
    "Bread": _Spec(_bread, 0.45, (("c08040", "f0dcb0"), ("a86430", "e8c890"), ("d8a060", "f4e4c4"),
                                   ("8a5028", "c89060")), ("speckle", "gradient"), 0.1, 0.1),
    "Tomato": _Spec(_tomato, 0.12, (("d42a1c", "f06040"), ("e84a20", "f8a040"), ("b01a18", "e04030"),
                                     ("f07a18", "f8c040")), ("speckle", "gradient"), 0.6, 0.6),
    "Lettuce": _Spec(_lettuce, 0.55, (("7cbf3a", "d8f0a0"), ("5a9e2c", "b8e080"), ("98c850", "e8f8c0"),
                                       ("4a8a30", "a0d070")), ("speckle", "gradient"), 0.2, 0.2),
    "Pot": _Spec(_pot, 1.5, (("b8bcc0", "d8dce0"), ("2a2a2e", "505058"), ("b02424", "d05050"),
                              ("2a4a8a", "5070b0"), ("d0d4d8", "a0a4a8")), ("speckle", "gradient"), 0.8, 0.7),
    "Mug": _Spec(_mug, 0.33, (("f0eee8", "3060a0"), ("2050a0", "f0f0f0"), ("c02828", "f0e0d0"),
                               ("f0c020", "303030"), ("30a060", "f0f0e0"), ("303030", "c0c0c0")),
                 ("checker", "gradient", "speckle"), 0.6, 0.6),
    "Potato": _Spec(_potato, 0.2, (("a0784a", "604020"), ("c8a060", "806030"), ("8a3a30", "502018"),
                                    ("d0b070", "907040")), ("speckle",), 0.1, 0.1),
    "Pan": _Spec(_pan, 1.0, (("303034", "58585e"), ("1c1c1e", "404044"), ("b8bcc0", "e0e4e8"),
                              ("8a3020", "b05040")), ("speckle", "gradient"), 0.7, 0.6),
    "Egg": _Spec(_egg, 0.06, (("f4efe4", "ece4d8"), ("c89060", "b07850"), ("e8d0b0", "dcc0a0"),
                               ("d8a878", "c89468")), ("speckle", "gradient"), 0.3, 0.4),
    "Spatula": _Spec(_spatula, 0.08, (("202022", "404044"), ("c02020", "e05050"), ("808488", "b0b4b8"),
                                       ("2060b0", "4080d0"), ("c89058", "a07040")), ("speckle", "gradient")),
    "Cup": _Spec(_cup, 0.15, (("f4f4f0", "d04040"), ("e8c080", "f8f0e0"), ("4080c0", "f0f0f0"),
                               ("60b070", "f0f0f0"), ("e06060", "f8e0e0")), ("checker", "gradient", "speckle"),
                 0.6, 0.6),
    "SoapBottle": _Spec(_soap_bottle, 0.35, (("f08cb0", "ffd0e0"), ("60a0e0", "c0e0ff"),
                                             ("80c878", "d0f0c8"), ("e8b040", "f8e0a0"), ("b080d0", "e8d0f8"),
                                             ("f0f0f0", "c0c0c0")), ("gradient", "speckle"), 0.7, 0.7),
    "Plate": _Spec(_plate, 0.5, (("f6f6f2", "3060a0"), ("e8e0d0", "b08050"), ("4070a0", "f0f0f0"),
                                  ("f0f0f0", "d0d0d0")), ("checker", "gradient", "speckle"), 0.6, 0.6),
    "Bowl": _Spec(_bowl, 0.35, (("f4f4f0", "4070b0"), ("d08040", "f0d0a0"), ("305080", "80a0d0"),
                                 ("c03030", "f0f0f0")), ("checker", "gradient", "speckle"), 0.6, 0.6),
    "Bottle": _Spec(_bottle, 0.9, (("1e5a2a", "3c8a48"), ("6a3a10", "a06020"), ("a8c8d8", "e0f0f8"),
                                    ("2a60c0", "80b0f0")), ("gradient", "speckle"), 0.8, 0.8),
    "Box": _Spec(_cereal_box, 0.45, (("e8c030", "d03020"), ("3070c0", "f0f0f0"), ("d04020", "f0d040"),
                                      ("40a050", "f0f0a0"), ("f0f0e8", "2050a0")), ("checker", "gradient"),
                 0.2, 0.2),
}  # fmt: skip


def _hex(h: str) -> np.ndarray:
    return np.array([int(h[i : i + 2], 16) / 255.0 for i in (0, 2, 4)])


def _f(v: float) -> str:
    return f"{float(v):.6g}"


def _v(vs: Sequence[float]) -> str:
    return " ".join(_f(v) for v in vs)


@dataclass(frozen=True)
class _Built:
    inst: ObjectInstance
    parts: tuple[_Part, ...]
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

    scaled = [_transform(p, scale, np.zeros(3)) for p in nominal]
    pts = np.vstack([_corners(p) for p in scaled])
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    parts = tuple(_transform(p, np.ones(3), -(lo + hi) / 2) for p in scaled)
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
        radius=round(max(_reach(p) for p in parts), 6),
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
    rgb1, rgb2 = (_v(c) for c in b.colours)
    tex = {
        "speckle": f'builtin="flat" rgb1="{rgb1}" rgb2="{rgb1}" mark="random" markrgb="{rgb2}" random="0.04"',
        "gradient": f'builtin="gradient" rgb1="{rgb1}" rgb2="{rgb2}"',
        "checker": f'builtin="checker" rgb1="{rgb1}" rgb2="{rgb2}"',
    }[b.texture]
    lines = [
        f'<texture name="{key}_tex" type="2d" {tex} width="64" height="64"/>',
        f'<material name="{key}_mat" texture="{key}_tex" texrepeat="{"3 3" if b.texture == "checker" else "1 1"}"'
        f' specular="{_f(spec.specular)}" shininess="{_f(spec.shininess)}"/>',
    ]
    lines += [meshes.mesh_xml(f"{key}_m{k}", *p.mesh) for k, p in enumerate(b.parts) if p.type == "mesh"]
    return "\n".join(lines) + "\n"


def object_body(inst: ObjectInstance, name: str, pos, quat=(1, 0, 0, 0)) -> str:
    """One free ``<body>`` of the instance: geoms ``{name}_g0..``, joint ``{name}_joint``, site ``{name}_center``.

    Colliding geoms use class ``object`` with explicit masses summing to ``inst.mass``; visual
    details use class ``object_visual``. Needs :func:`object_assets` of the same instance.
    """
    b = _build(inst.category, inst.index)
    total = sum(p.weight for p in b.parts if p.collide)
    lines = [f'<body name="{name}" pos="{_v(pos)}" quat="{_v(quat)}">', f'  <freejoint name="{name}_joint"/>']
    for k, p in enumerate(b.parts):
        attrs = [
            f'name="{name}_g{k}"',
            f'class="{"object" if p.collide else "object_visual"}"',
            f'type="{p.type}"',
        ]
        if p.type == "mesh":
            attrs.append(f'mesh="{inst.key}_m{k}"')
        elif p.type == "box":
            attrs += [f'size="{_v(p.size)}"', f'pos="{_v(p.pos)}"', f'quat="{_v(p.quat)}"']
        else:
            attrs += [f'size="{_f(p.size[0])}"', f'fromto="{_v(p.fromto.ravel())}"']
        attrs.append(f'material="{inst.key}_mat"' if p.rgba is None else f'rgba="{_v(p.rgba)}"')
        if p.collide:
            attrs.append(f'mass="{_f(inst.mass * p.weight / total)}"')
        lines.append(f"  <geom {' '.join(attrs)}/>")
    lines.append(f'  <site name="{name}_center" pos="0 0 0" size="0.01" group="3"/>')
    lines.append("</body>")
    return "\n".join(lines) + "\n"
