"""The shapes of the object categories: each is a list of parts (procedural meshes from
:mod:`objdis.sim.meshes` and MuJoCo primitives) in nominal real-world metres, z up, resting on z = 0,
built from the instance's seeded stream (surface noise, small variations). :mod:`objdis.sim.objects`
scales, centres, colours and writes them out.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from objdis.sim import meshes

# --------------------------------------------------------------------------------------------
# Parts: the geoms of one object, in nominal (scale 1) coordinates, then scaled and centred.


@dataclass
class Part:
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


def _mesh(m: meshes.Mesh, **kw) -> Part:
    return Part("mesh", mesh=m, **kw)


def _box(half: Sequence[float], pos: Sequence[float], pitch: float = 0.0, **kw) -> Part:
    """A box, optionally pitched about y by ``pitch`` radians (positive lowers its +x end)."""
    quat = (float(np.cos(pitch / 2)), 0.0, float(np.sin(pitch / 2)), 0.0)
    return Part("box", size=tuple(half), pos=np.asarray(pos, float), quat=quat, **kw)


def _rod(kind: str, a: Sequence[float], b: Sequence[float], r: float, **kw) -> Part:
    return Part(kind, size=(r,), fromto=np.array([a, b], float), **kw)


def place_part(p: Part, scale: np.ndarray, shift: np.ndarray) -> Part:
    """Scale a part per axis about the origin, then translate it by ``shift``."""
    lateral = float(np.sqrt(scale[0] * scale[1]))
    out = Part(p.type, collide=p.collide, weight=p.weight, rgba=p.rgba, quat=p.quat)
    if p.type == "mesh":
        out.mesh = (p.mesh[0] * scale + shift, p.mesh[1])
    elif p.type == "box":
        out.size = tuple(float(v) for v in np.asarray(p.size) * scale)
        out.pos = p.pos * scale + shift
    else:
        out.size = (p.size[0] * lateral,)
        out.fromto = p.fromto * scale + shift
    return out


def part_corners(p: Part) -> np.ndarray:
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


def part_reach(p: Part) -> float:
    """An upper bound of the part's horizontal distance from the body's z axis."""
    if p.type in ("mesh", "box"):
        return float(np.linalg.norm(part_corners(p)[:, :2], axis=1).max())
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


def apple(rng: np.random.Generator) -> list[Part]:
    prof = [(0.02, 0), (0.031, 0.006), (0.038, 0.018), (0.0405, 0.033), (0.039, 0.049),
            (0.033, 0.063), (0.022, 0.071), (0.01, 0.073), (0.004, 0.069), (0, 0.067)]  # fmt: skip
    body = meshes.lathe(prof, 12, radial=meshes.harmonic_noise(rng, 0.02, 3, 2))
    tip = (rng.uniform(-0.004, 0.004), rng.uniform(-0.004, 0.004), 0.083)
    return [_mesh(body), _rod("cylinder", (0, 0, 0.064), tip, 0.0022, collide=False, rgba=_BROWN)]


def bread(rng: np.random.Generator) -> list[Part]:
    prof = [(0.93, 0), (0.98, 0.008), (1.0, 0.025), (1.0, 0.05), (0.97, 0.068), (0.88, 0.083),
            (0.7, 0.094), (0.4, 0.1), (0, 0.101)]  # fmt: skip
    noise = meshes.harmonic_noise(rng, 0.012, 3, 2)
    return [_mesh(meshes.lathe(prof, 16, axes=(0.125, 0.06), exponent=3.0, radial=noise))]


def tomato(rng: np.random.Generator) -> list[Part]:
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


def lettuce(rng: np.random.Generator) -> list[Part]:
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


def pot(rng: np.random.Generator) -> list[Part]:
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


def mug(rng: np.random.Generator) -> list[Part]:
    outer = [(0.036, 0), (0.039, 0.003), (0.04, 0.008), (0.04, 0.095)]
    handle = meshes.tube_arc((0.039, 0, 0.05), 0.026, (0.005, 0.0065), (-1.45, 1.45))
    return [_mesh(meshes.lathe(_vessel(outer, 0.0045, 0.007), 18), weight=0.9), _mesh(handle, weight=0.1)]


def potato(rng: np.random.Generator) -> list[Part]:
    phi = np.linspace(0, np.pi, 9)
    prof = [(float(np.sin(p)), float(-0.03 * np.cos(p))) for p in phi]
    v, f = meshes.lathe(prof, 12, axes=(0.05, 0.031), radial=meshes.harmonic_noise(rng, 0.06, 3, 2))
    v = v.copy()
    v[:, 2] = np.maximum(v[:, 2], -0.022)  # a flattened side to rest on
    return [_mesh((v, f))]


def pan(rng: np.random.Generator) -> list[Part]:
    outer = [(0.098, 0), (0.104, 0.003), (0.108, 0.008), (0.125, 0.045)]
    tilt = np.deg2rad(12)
    centre = np.array([0.118, 0, 0.035]) + 0.09 * np.array([np.cos(tilt), 0, np.sin(tilt)])
    return [_mesh(meshes.lathe(_vessel(outer, 0.004, 0.005), 20), weight=0.85),
            _box((0.09, 0.0125, 0.006), centre, pitch=-tilt, rgba=_BLACK, weight=0.15)]  # fmt: skip


def egg(rng: np.random.Generator) -> list[Part]:
    x = -np.cos(np.linspace(0, np.pi, 11))
    prof = [(float(0.0225 * np.sqrt(max(1 - u * u, 0)) * (1 - 0.08 * u)), float(0.03 * u)) for u in x]
    v, f = meshes.lathe(prof, 14)
    v = np.column_stack([v[:, 2], v[:, 1], -v[:, 0]])  # rotate the long axis onto x: lying down
    v[:, 2] = np.maximum(v[:, 2], -0.0205)
    return [_mesh((v, f))]


def spatula(rng: np.random.Generator) -> list[Part]:
    handle = (0.55, 0.36, 0.2) if rng.random() < 0.4 else _BLACK[:3]  # wood or black plastic
    blade = [(0.05, -0.026), (0.145, -0.037), (0.15, -0.032), (0.15, 0.032), (0.145, 0.037), (0.05, 0.026)]
    slots = [_box((0.03, 0.003, 0.0002), (0.1, y, 0.003), collide=False, rgba=(0.05, 0.05, 0.05, 1))
             for y in (-0.015, 0.0, 0.015)]  # fmt: skip
    return [_box((0.085, 0.0125, 0.008), (-0.065, 0, 0.008), rgba=(*handle, 1.0), weight=0.5),
            _box((0.02, 0.008, 0.0025), (0.035, 0, 0.0065), pitch=np.deg2rad(8.5), weight=0.1),
            _mesh(meshes.prism(blade, 0.0, 0.003), weight=0.4), *slots]  # fmt: skip


def cup(rng: np.random.Generator) -> list[Part]:
    outer = [(0.027, 0), (0.028, 0.003), (0.0365, 0.097), (0.0375, 0.099), (0.0375, 0.1)]
    return [_mesh(meshes.lathe(_vessel(outer, 0.003, 0.005), 18))]


def soap_bottle(rng: np.random.Generator) -> list[Part]:
    prof = [(0.03, 0), (0.034, 0.004), (0.035, 0.012), (0.035, 0.105), (0.032, 0.118),
            (0.022, 0.128), (0.013, 0.132), (0.013, 0.142)]  # fmt: skip
    pump = _WHITE if rng.random() < 0.5 else _BLACK
    return [_mesh(meshes.lathe(prof, 14, axes=(1.0, rng.uniform(0.8, 1.0))), weight=0.9),
            _rod("cylinder", (0, 0, 0.138), (0, 0, 0.15), 0.015, rgba=pump, weight=0.05),
            _rod("cylinder", (0, 0, 0.15), (0, 0, 0.168), 0.0045, rgba=pump, weight=0.02),
            _box((0.012, 0.009, 0.006), (0.004, 0, 0.173), rgba=pump, weight=0.03),
            _rod("capsule", (0.014, 0, 0.175), (0.03, 0, 0.172), 0.0035, collide=False,
                 rgba=pump)]  # fmt: skip


def plate(rng: np.random.Generator) -> list[Part]:
    outer = [(0.075, 0), (0.078, 0.003), (0.082, 0.006), (0.118, 0.018), (0.121, 0.021)]
    return [_mesh(meshes.lathe(_vessel(outer, 0.003, 0.007), 24))]


def bowl(rng: np.random.Generator) -> list[Part]:
    outer = [(0.035, 0), (0.037, 0.004), (0.05, 0.012), (0.066, 0.03), (0.074, 0.048), (0.076, 0.06)]
    return [_mesh(meshes.lathe(_vessel(outer, 0.004, 0.008), 20))]


def bottle(rng: np.random.Generator) -> list[Part]:
    prof = [(0.032, 0), (0.035, 0.004), (0.035, 0.16), (0.032, 0.182), (0.022, 0.2), (0.014, 0.212),
            (0.0135, 0.232)]  # fmt: skip
    cap = (0.75, 0.7, 0.2, 1.0) if rng.random() < 0.5 else _WHITE
    return [_mesh(meshes.lathe(prof, 14), weight=0.97),
            _rod("cylinder", (0, 0, 0.228), (0, 0, 0.25), 0.0155, rgba=cap, weight=0.03)]  # fmt: skip


def cereal_box(rng: np.random.Generator) -> list[Part]:
    return [_box((0.095, 0.035, 0.14), (0, 0, 0.14))]
