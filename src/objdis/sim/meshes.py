"""Procedural triangle meshes for the object catalog: lathes, tubes, prisms, and their MJCF text.

Every generator returns ``(vertices, faces)``: a float array of shape (V, 3) in metres and an int
array of shape (F, 3) whose triangles are counter-clockwise seen from outside (outward normals, a
positive signed volume), which is what MuJoCo's mesh compiler expects. Meshes are closed
(watertight) so MuJoCo's exact inertia computation applies; collision uses their convex hull.

Generators:

- :func:`lathe` -- surface of revolution of a 2D profile ``(r, z)``, optionally with a
  superelliptic or elliptic cross-section and a seeded radial perturbation (organic shapes).
  Hollow vessels (mugs, pots) are a single closed profile: outer wall up, rim, inner wall down.
- :func:`tube_arc` -- a tube swept along a circular arc, with end caps (mug handles).
- :func:`prism` -- a star-shaped 2D polygon extruded between two heights (spatula blade, calyx).
- :func:`cap_shell` -- a thin spherical-cap shell (outer lettuce leaves).
- :func:`transform` / :func:`rotation_between` -- place a mesh in the body frame.
- :func:`harmonic_noise` -- a smooth, periodic random field on (theta, t) for lumpy surfaces.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

Mesh = tuple[np.ndarray, np.ndarray]


def signed_volume(verts: np.ndarray, faces: np.ndarray) -> float:
    """Signed volume of a closed triangle mesh (positive when the faces point outwards)."""
    a, b, c = verts[faces[:, 0]], verts[faces[:, 1]], verts[faces[:, 2]]
    return float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0)


def orient_outward(verts: np.ndarray, faces: np.ndarray) -> Mesh:
    """Flip every face when the mesh's signed volume is negative (consistently inverted winding)."""
    if signed_volume(verts, faces) < 0:
        faces = faces[:, ::-1].copy()
    return verts, faces


def lathe(
    profile: Sequence[tuple[float, float]],
    segments: int,
    *,
    axes: tuple[float, float] = (1.0, 1.0),
    exponent: float = 2.0,
    radial: Callable[[np.ndarray, float], np.ndarray] | None = None,
    phase: float = 0.0,
) -> Mesh:
    """Revolve a profile polyline around the z axis.

    profile: ``(r, z)`` points from the bottom pole to the top pole. Points with ``r == 0`` become
        a single pole vertex; if the first or last point has ``r > 0`` a pole at the same height is
        added, so the surface is always closed. Traverse it with the material on the left going
        up the outside (outer wall upwards, inner wall downwards for hollow vessels).
    segments: vertices per ring. Low counts (10-14) leave facets a round object can rest on.
    axes: x and y multipliers of the radius (an elliptic or superelliptic cross-section).
    exponent: superellipse exponent of the cross-section (2 = ellipse, larger = boxier).
    radial: ``f(theta, t) -> factor`` multiplying the radius of a ring at normalised profile
        position ``t`` in [0, 1] (vectorised over theta); use it for lumps and lobes.
    phase: rotation of the seam around z (radians).
    """
    pts = [(float(r), float(z)) for r, z in profile]
    if pts[0][0] > 0:
        pts.insert(0, (0.0, pts[0][1]))
    if pts[-1][0] > 0:
        pts.append((0.0, pts[-1][1]))
    theta = phase + 2.0 * np.pi * np.arange(segments) / segments
    c, s = np.cos(theta), np.sin(theta)
    p = 2.0 / exponent
    cx = np.sign(c) * np.abs(c) ** p * axes[0]
    cy = np.sign(s) * np.abs(s) ** p * axes[1]

    verts: list[np.ndarray] = []
    rings: list[int | np.ndarray] = []  # a pole's vertex index, or a ring's index array
    n = 0
    for k, (r, z) in enumerate(pts):
        if r <= 0.0:
            verts.append(np.array([[0.0, 0.0, z]]))
            rings.append(n)
            n += 1
            continue
        rr = np.full(segments, r)
        if radial is not None:
            rr = rr * radial(theta, k / (len(pts) - 1))
        verts.append(np.stack([rr * cx, rr * cy, np.full(segments, z)], axis=1))
        rings.append(np.arange(n, n + segments))
        n += segments

    faces: list[tuple[int, int, int]] = []
    for lo, hi in zip(rings[:-1], rings[1:], strict=True):
        for j in range(segments):
            jn = (j + 1) % segments
            a = lo if isinstance(lo, int) else lo[j]
            b = lo if isinstance(lo, int) else lo[jn]
            cc = hi if isinstance(hi, int) else hi[jn]
            d = hi if isinstance(hi, int) else hi[j]
            if a != b:
                faces.append((a, b, cc))
            if cc != d:
                faces.append((a, cc, d))
    return orient_outward(np.concatenate(verts), np.array(faces, dtype=np.int64))


def tube_arc(
    center: Sequence[float],
    major: float,
    minor: tuple[float, float],
    angles: tuple[float, float],
    n_major: int = 8,
    n_minor: int = 6,
) -> Mesh:
    """A capped tube swept along a circular arc in the xz-plane (a mug or cup handle).

    center: centre of the arc; major: its radius; minor: the tube's half sizes (in the arc's plane,
    across it); angles: start and end of the arc in radians, measured from +x towards +z.
    """
    cx, cy, cz = (float(v) for v in center)
    us = np.linspace(angles[0], angles[1], n_major + 1)
    vs = 2.0 * np.pi * np.arange(n_minor) / n_minor
    verts = []
    for u in us:
        radial = np.array([np.cos(u), 0.0, np.sin(u)])
        for v in vs:
            off = radial * (major + minor[0] * np.cos(v)) + np.array([0.0, minor[1] * np.sin(v), 0.0])
            verts.append([cx + off[0], cy + off[1], cz + off[2]])
    faces = []
    for i in range(n_major):
        for j in range(n_minor):
            jn = (j + 1) % n_minor
            a, b = i * n_minor + j, i * n_minor + jn
            c, d = (i + 1) * n_minor + jn, (i + 1) * n_minor + j
            faces += [(a, b, c), (a, c, d)]
    side_edges = {(f[k], f[(k + 1) % 3]) for f in faces for k in range(3)}
    for i in (0, n_major):
        ring = [i * n_minor + j for j in range(n_minor)]
        centre_idx = len(verts)
        verts.append(np.mean([verts[k] for k in ring], axis=0).tolist())
        # The cap must traverse each rim edge opposite to the side triangle that shares it.
        forward = (ring[0], ring[1]) not in side_edges
        for j in range(n_minor):
            a, b = ring[j], ring[(j + 1) % n_minor]
            faces.append((centre_idx, a, b) if forward else (centre_idx, b, a))
    return orient_outward(np.array(verts), np.array(faces, dtype=np.int64))


def prism(polygon: Sequence[tuple[float, float]], z0: float, z1: float) -> Mesh:
    """Extrude a star-shaped (seen from its centroid) 2D polygon between heights z0 < z1."""
    poly = np.asarray(polygon, dtype=float)
    n = len(poly)
    centre = poly.mean(axis=0)
    bottom = np.column_stack([poly, np.full(n, z0)])
    top = np.column_stack([poly, np.full(n, z1)])
    verts = np.vstack([bottom, top, [[*centre, z0]], [[*centre, z1]]])
    cb, ct = 2 * n, 2 * n + 1
    faces = []
    for j in range(n):
        jn = (j + 1) % n
        faces += [(j, jn, n + jn), (j, n + jn, n + j)]  # side quad
        faces += [(cb, jn, j), (ct, n + j, n + jn)]  # bottom and top fans
    verts, faces = np.asarray(verts), np.array(faces, dtype=np.int64)
    # A clockwise polygon inverts everything at once; orient_outward repairs that.
    return orient_outward(verts, faces)


def cap_shell(radius: float, thickness: float, half_angle: float, segments: int = 6, n_arc: int = 3) -> Mesh:
    """A thin spherical-cap shell around the origin, its pole at ``(0, 0, -radius)`` (an outer leaf).

    The shell spans polar angles ``0..half_angle`` between radii ``radius - thickness`` and
    ``radius``; rotate it with :func:`transform` to point the pole elsewhere.
    """
    phi = np.linspace(0.0, half_angle, n_arc + 1)[1:]
    outer = [(radius * np.sin(p), -radius * np.cos(p)) for p in phi]
    ri = radius - thickness
    inner = [(ri * np.sin(p), -ri * np.cos(p)) for p in phi[::-1]]
    return lathe([(0.0, -radius), *outer, *inner, (0.0, -ri)], segments)


def rotation_between(a: Sequence[float], b: Sequence[float]) -> np.ndarray:
    """The smallest rotation matrix taking direction ``a`` onto direction ``b``."""
    a = np.asarray(a, float) / np.linalg.norm(a)
    b = np.asarray(b, float) / np.linalg.norm(b)
    v, c = np.cross(a, b), float(np.dot(a, b))
    if c < -1 + 1e-9:  # opposite: half a turn about any axis normal to a
        n = np.cross(a, [1.0, 0.0, 0.0] if abs(a[0]) < 0.9 else [0.0, 1.0, 0.0])
        n /= np.linalg.norm(n)
        return 2 * np.outer(n, n) - np.eye(3)
    k = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
    return np.eye(3) + k + k @ k / (1 + c)


def transform(mesh: Mesh, rot: np.ndarray, offset: Sequence[float] = (0.0, 0.0, 0.0)) -> Mesh:
    """Rotate (a proper rotation, so the winding stays outward) then translate a mesh."""
    verts, faces = mesh
    return verts @ np.asarray(rot).T + np.asarray(offset, float), faces


def harmonic_noise(
    rng: np.random.Generator, amplitude: float, k_max: int = 4, m_max: int = 3
) -> Callable[[np.ndarray, float], np.ndarray]:
    """A smooth random radial factor ``1 + noise(theta, t)``, periodic in theta, for :func:`lathe`.

    A sum of ``cos(k theta + a) cos(m pi t + b)`` terms (``1 <= k <= k_max``, ``0 <= m <= m_max``)
    with random phases and amplitudes falling off with frequency, scaled so that the RMS relative
    deviation is ``amplitude`` and clipped at three times that. The draws come from ``rng``, so the
    shape is fixed by the caller's seed.
    """
    terms = [
        (k, m, rng.uniform(0.5, 1.0) / (k + m), rng.uniform(0, 2 * np.pi), rng.uniform(0, 2 * np.pi))
        for k in range(1, k_max + 1)
        for m in range(m_max + 1)
    ]
    rms = np.sqrt(sum(w * w for _, _, w, _, _ in terms) / 4.0)

    def factor(theta: np.ndarray, t: float) -> np.ndarray:
        total = sum(w * np.cos(k * theta + a) * np.cos(m * np.pi * t + b) for k, m, w, a, b in terms)
        return 1.0 + np.clip(amplitude * total / rms, -3 * amplitude, 3 * amplitude)

    return factor


def mesh_xml(name: str, verts: np.ndarray, faces: np.ndarray) -> str:
    """One ``<mesh>`` asset element with inline vertex and face lists (0.01 mm resolution)."""
    v = " ".join(f"{x:.5f}" for x in verts.ravel())
    f = " ".join(str(int(i)) for i in faces.ravel())
    return f'<mesh name="{name}" inertia="exact" vertex="{v}" face="{f}"/>'
