"""A :class:`~objdis.sim.kitchen.KitchenLayout` as a complete MJCF model string.

Besides writing out the layout's boxes, this adds what only the renderer cares about, seeded from the
layout's seed so a scene always looks the same: procedural textures per material slot (wood floors,
tile, plaster, granite, ...), visual dressing (cabinet doors and handles, burners and the oven door,
fridge door line and handles, the faucet), lights (2-3, no shadows) and the headlight.

Geom names: ``{structure}_{k}`` for every box of a structure, then its dressing; objects keep the
names :func:`objdis.sim.objects.object_body` gives them. Only objects are free bodies; everything
else sits directly in the worldbody.
"""

from __future__ import annotations

import math

import numpy as np

from objdis.sim import objects as ob
from objdis.sim.kitchen.draft import CH
from objdis.sim.kitchen.layout import Box, KitchenLayout, Paint, Structure
from objdis.sim.mjcf_common import DEFAULTS_XML, GROUP_CEILING, GROUP_COLLISION, num, vec

TOPDOWN_FOVY = 45.0
TEX_SIZE = 256

# metres covered by one texture repeat (a checker texture holds 2 x 2 cells), per finish
_REPEAT_M = {"wood": (0.3, 2.4), "butcher": (0.12, 0.9), "tile": (0.6, 0.6), "stone": (1.0, 1.0),
             "plaster": (1.5, 1.5), "granite": (0.6, 0.6)}


class _Look:
    """Textures and materials: one material per (slot, texture repeat), so tiles keep their size."""

    def __init__(self, palette: dict[str, Paint], rng):
        self.palette, self.rng = palette, rng
        self.assets: list[str] = []
        self.mats: dict[tuple, str] = {}
        self.tex: dict[str, str] = {}
        tile = float(rng.choice([0.5, 0.6, 0.8]))
        self.repeat_m = dict(_REPEAT_M, tile=(tile, tile))
        self.backsplash_m = (float(rng.choice([0.3, 0.4])), float(rng.choice([0.15, 0.2, 0.3])))

    def _texture(self, slot: str) -> str | None:
        if slot in self.tex:
            return self.tex[slot]
        p, name = self.palette[slot], f"tex_{slot}"
        rgb1, rgb2, dark = vec(p.rgb1), vec(p.rgb2), vec(tuple(c * 0.8 for c in p.rgb1))
        grout, shade = vec(tuple(c * 0.55 for c in p.rgb2)), vec(tuple(c * 0.93 for c in p.rgb1))
        spec = {
            "wood": f'builtin="checker" rgb1="{rgb1}" rgb2="{rgb2}" mark="random" random="0.03" '
                    f'markrgb="{dark}"',
            "tile": f'builtin="checker" rgb1="{rgb1}" rgb2="{rgb2}" mark="edge" markrgb="{grout}"',
            "stone": f'builtin="flat" rgb1="{rgb1}" mark="random" random="0.12" markrgb="{dark}"',
            "plaster": f'builtin="flat" rgb1="{rgb1}" mark="random" random="0.02" markrgb="{shade}"',
            "granite": f'builtin="flat" rgb1="{rgb1}" mark="random" random="0.25" markrgb="{rgb2}"',
            "gradient": f'builtin="gradient" rgb1="{rgb1}" rgb2="{rgb2}"',
        }.get("wood" if p.finish == "butcher" else p.finish)
        if spec is None:
            self.tex[slot] = None
            return None
        self.assets.append(f'<texture name="{name}" type="2d" {spec} width="{TEX_SIZE}" '
                           f'height="{TEX_SIZE}"/>')
        self.tex[slot] = name
        return name

    def material(self, b: Box) -> str:
        """The material for box ``b``, made on first use."""
        slot = b.material or "frame"
        p = self.palette[slot]
        tex = self._texture(slot)
        rep = (1.0, 1.0)
        if tex is not None and p.finish != "gradient":
            size = [2 * h for h in b.half_size]
            thin = int(np.argmin(size))
            a, c = [k for k in range(3) if k != thin]
            m = self.backsplash_m if slot == "backsplash" else self.repeat_m[p.finish]
            rep = (max(1.0, round(size[a] / m[0], 1)), max(1.0, round(size[c] / m[1], 1)))
        key = (slot, rep)
        if key in self.mats:
            return self.mats[key]
        first = not any(k[0] == slot for k in self.mats)
        name = f"mat_{slot}" if first else f"mat_{slot}_{len(self.mats)}"
        finish = p.finish
        spec, shine, emit = {"metal": (0.8, 0.8, 0.0), "glass": (0.9, 0.9, 0.0)}.get(finish, (0.15, 0.2, 0.0))
        if finish in ("tile", "granite"):
            spec, shine = 0.4, 0.5
        if slot == "glass":
            emit = 0.6
        attrs = f'texture="{tex}" texrepeat="{vec(rep)}"' if tex else f'rgba="{vec(p.rgba)}"'
        self.assets.append(f'<material name="{name}" {attrs} specular="{num(spec)}" shininess="{num(shine)}"'
                           + (f' emission="{num(emit)}"' if emit else "") + "/>")
        self.mats[key] = name
        return name


# --------------------------------------------------------------------------- visual dressing
def _decor(st: Structure, lo, hi, mat: str, rgba=None) -> Box:
    c = tuple((a + b) / 2 for a, b in zip(lo, hi, strict=True))
    h = tuple(abs(b - a) / 2 for a, b in zip(lo, hi, strict=True))
    return Box(c, h, 0.0, rgba or (0.5, 0.5, 0.5, 1.0), mat, False)


class _Face:
    """The face of an axis-aligned box that looks along ``front``: u along it, d outward from it."""

    def __init__(self, b: Box, front):
        self.a = 0 if abs(front[0]) > 0.5 else 1
        self.sign = 1.0 if front[self.a] > 0 else -1.0
        self.w = b.center[self.a] + self.sign * b.half_size[self.a]
        bb = 1 - self.a
        self.u0, self.u1 = b.center[bb] - b.half_size[bb], b.center[bb] + b.half_size[bb]
        self.z0, self.z1 = b.center[2] - b.half_size[2], b.center[2] + b.half_size[2]

    def panel(self, u0, u1, z0, z1, d0, d1, mat) -> Box:
        lo, hi = [0.0, 0.0, z0], [0.0, 0.0, z1]
        p, q = sorted((self.w + self.sign * d0, self.w + self.sign * d1))
        lo[self.a], hi[self.a] = p, q
        lo[1 - self.a], hi[1 - self.a] = u0, u1
        return _decor(None, lo, hi, mat)


def _doors(b: Box, front) -> list[Box]:
    f = _Face(b, front)
    out, width = [], f.u1 - f.u0
    if f.z1 - f.z0 < 0.3:  # the apron below a sink: one false drawer front
        return [f.panel(f.u0 + 0.005, f.u1 - 0.005, f.z0 + 0.015, f.z1 - 0.015, 0, 0.02, "door"),
                f.panel((f.u0 + f.u1) / 2 - 0.08, (f.u0 + f.u1) / 2 + 0.08, (f.z0 + f.z1) / 2 - 0.008,
                        (f.z0 + f.z1) / 2 + 0.008, 0.02, 0.04, "handle")]
    n = max(1, round(width / 0.5))
    drawers = f.z1 > 0.8
    top = f.z1 - 0.2 if drawers else f.z1 - 0.02
    for i in range(n):
        a, c = f.u0 + i * width / n + 0.003, f.u0 + (i + 1) * width / n - 0.003
        out.append(f.panel(a, c, 0.12, top, 0, 0.02, "door"))
        hu = c - 0.04 if i % 2 == 0 else a + 0.04
        out.append(f.panel(hu - 0.008, hu + 0.008, top - 0.2, top - 0.05, 0.02, 0.04, "handle"))
        if drawers:
            zm = f.z1 - 0.1
            out.append(f.panel(a, c, f.z1 - 0.18, f.z1 - 0.02, 0, 0.02, "door"))
            m = (a + c) / 2
            out.append(f.panel(m - 0.06, m + 0.06, zm - 0.008, zm + 0.008, 0.02, 0.04, "handle"))
    return out


def _dressing(st: Structure) -> list[Box]:
    out: list[Box] = []
    if st.kind in ("counter", "island") and st.front is not None:
        for b in st.boxes:
            if b.material == "cabinet" and b.collide:
                out += _doors(b, st.front)
    elif st.kind == "stove":
        body, top = st.boxes[0], st.boxes[1]
        f = _Face(body, st.front)
        out += [f.panel(f.u0 + 0.04, f.u1 - 0.04, 0.15, 0.66, 0, 0.01, "stovetop"),
                f.panel(f.u0 + 0.08, f.u1 - 0.08, 0.7, 0.72, 0.02, 0.045, "handle"),
                f.panel(f.u0 + 0.02, f.u1 - 0.02, 0.76, 0.86, 0, 0.006, "stovetop")]
        for k in range(4):
            u = f.u0 + (k + 0.5) * (f.u1 - f.u0) / 4
            out.append(f.panel(u - 0.015, u + 0.015, 0.795, 0.825, 0.006, 0.03, "handle"))
        zt = top.center[2] + top.half_size[2]
        bb = 1 - f.a
        for i, su in enumerate((-1, 1)):
            for j, sd in enumerate((-1, 1)):
                xy = [0.0, 0.0]
                xy[bb] = top.center[bb] + su * top.half_size[bb] * 0.5
                xy[f.a] = top.center[f.a] + sd * top.half_size[f.a] * 0.45
                r = 0.09 if (i + j) % 2 == 0 else 0.07
                out.append(Box((xy[0], xy[1], zt + 0.002), (r, r, 0.002), 0.0, (0.2, 0.2, 0.2, 1), "burner",
                               False, "cylinder"))
                out.append(Box((xy[0], xy[1], zt + 0.005), (r * 0.4, r * 0.4, 0.001), 0.0, (0.5, 0.5, 0.5, 1),
                               "handle", False, "cylinder"))
    elif st.kind == "fridge":
        b = st.boxes[0]
        f = _Face(b, st.front)
        out.append(f.panel(f.u0 + 0.01, f.u1 - 0.01, 1.245, 1.255, 0, 0.003, "burner"))
        hu = f.u1 - 0.06 if (b.center[0] + b.center[1]) * 100 % 2 < 1 else f.u0 + 0.06
        out += [f.panel(hu - 0.012, hu + 0.012, 1.32, 1.62, 0.005, 0.045, "handle"),
                f.panel(hu - 0.012, hu + 0.012, 0.75, 1.15, 0.005, 0.045, "handle")]
    elif st.kind == "sink":
        bottom = st.boxes[0]
        fx, fy = st.front
        behind = bottom.half_size[0] * abs(fx) + bottom.half_size[1] * abs(fy) + 0.045  # the faucet's base
        back = (bottom.center[0] - fx * behind, bottom.center[1] - fy * behind)
        out.append(Box((back[0], back[1], CH + 0.13), (0.018, 0.018, 0.13), 0.0, (0.7, 0.7, 0.7, 1), "steel",
                       False, "cylinder"))
        end = (back[0] + fx * 0.2, back[1] + fy * 0.2)
        lo = (min(back[0], end[0]) - 0.014, min(back[1], end[1]) - 0.014, CH + 0.23)
        hi = (max(back[0], end[0]) + 0.014, max(back[1], end[1]) + 0.014, CH + 0.26)
        out.append(_decor(st, lo, hi, "steel"))
    return out


# --------------------------------------------------------------------------- MJCF
CEILING_T = 0.05  # m, thickness of the ceiling slab on top of the walls


def _ceiling(layout: KitchenLayout) -> str:
    """A visual-only slab over the room at the walls' top (no black void above the walls in the robot's
    view). Its colour is the walls' paint, lighter; no random draw, so the rest of the look is unchanged."""
    (x0, y0), (x1, y1) = layout.room_bounds
    m = 0.2  # over the walls' thickness
    centre = ((x0 + x1) / 2, (y0 + y1) / 2, layout.wall_height + CEILING_T / 2)
    half = ((x1 - x0) / 2 + m, (y1 - y0) / 2 + m, CEILING_T / 2)
    rgb = tuple(min(1.0, 0.25 + 0.8 * c) for c in layout.palette["wall"].rgb1)
    return (f'<geom name="ceiling" type="box" pos="{vec(centre)}" size="{vec(half)}" contype="0" conaffinity="0" '
            f'group="{GROUP_CEILING}" rgba="{vec(rgb)} 1"/>')


def _geom(name: str, b: Box, look: _Look) -> str:
    cls = "structure" if b.collide else "decor"
    if b.shape == "cylinder":
        size = vec((b.half_size[0], b.half_size[2]))
    else:
        size = vec(b.half_size)
    yaw = f' euler="0 0 {num(b.yaw)}"' if abs(b.yaw) > 1e-9 else ""
    return (f'<geom name="{name}" class="{cls}" type="{b.shape}" pos="{vec(b.center)}" size="{size}"{yaw}'
            f' material="{look.material(b)}"/>')


_BOX_FACES = (  # (axis, sign): the 6 faces of a box
    (0, 1), (0, -1), (1, 1), (1, -1), (2, 1), (2, -1))


def _box_triangles(b: Box) -> tuple[np.ndarray, np.ndarray]:
    """24 vertices (4 per face, so faces shade flat) and 12 outward-facing triangles of box b."""
    c, s = math.cos(b.yaw), math.sin(b.yaw)
    rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    h = np.asarray(b.half_size, float)
    verts, faces = [], []
    for axis, sign in _BOX_FACES:
        u, v = (axis + 1) % 3, (axis + 2) % 3  # u x v = +axis: counter-clockwise seen from outside
        if sign < 0:
            u, v = v, u
        base = len(verts)
        for du, dv in ((-1, -1), (1, -1), (1, 1), (-1, 1)):
            p = np.zeros(3)
            p[axis], p[u], p[v] = sign * h[axis], du * h[u], dv * h[v]
            verts.append(rot @ p + np.asarray(b.center))
        faces += [(base, base + 1, base + 2), (base, base + 2, base + 3)]
    return np.array(verts), np.array(faces)


def _merged_meshes(entries: list[tuple[str, Box]], look: _Look) -> tuple[list[str], list[str]]:
    """One mesh per untextured material for the boxes in `entries` (visual only): a kitchen's ~150
    plain boxes become ~15 draw calls, which is what a CPU renderer pays for."""
    by_mat: dict[str, list[Box]] = {}
    for _, b in entries:
        by_mat.setdefault(look.material(b), []).append(b)
    assets, geoms = [], []
    for k, (mat, boxes) in enumerate(sorted(by_mat.items())):
        vs, fs = [], []
        for b in boxes:
            v, f = _box_triangles(b)
            fs.append(f + sum(len(x) for x in vs))
            vs.append(v)
        v, f = np.concatenate(vs), np.concatenate(fs)
        name = f"merged_{k}"
        faces = " ".join(map(str, f.ravel()))
        assets.append(f'<mesh name="{name}" vertex="{vec(v.ravel())}" face="{faces}"/>')
        geoms.append(f'<geom name="{name}_visual" class="decor" type="mesh" mesh="{name}" material="{mat}"/>')
    return assets, geoms


def _lights(layout: KitchenLayout, rng) -> list[str]:
    (x0, y0), (x1, y1) = layout.room_bounds
    n = 2 if layout.size == "tiny" else int(rng.integers(2, 4))
    warmth = rng.uniform(0, 1)  # one colour temperature per room, each lamp a little off it
    out = []
    for k in range(n):
        t = float(np.clip(warmth + rng.uniform(-0.15, 0.15), 0, 1))
        colour = np.array([1.0, 0.9, 0.76]) * (1 - t) + np.array([0.86, 0.93, 1.0]) * t
        inten = rng.uniform(0.28, 0.5) * (1.0 if n == 2 else 0.8)
        frac = (k + rng.uniform(0.25, 0.75)) / n  # lamps spread along the room's long axis
        if x1 - x0 >= y1 - y0:
            y = rng.uniform(y0 + 0.3 * (y1 - y0), y1 - 0.3 * (y1 - y0))
            pos = (x0 + frac * (x1 - x0), y, rng.uniform(2.2, 2.45))
        else:
            x = rng.uniform(x0 + 0.3 * (x1 - x0), x1 - 0.3 * (x1 - x0))
            pos = (x, y0 + frac * (y1 - y0), rng.uniform(2.2, 2.45))
        d = np.array([rng.uniform(-0.35, 0.35), rng.uniform(-0.35, 0.35), -1.0])
        d /= np.linalg.norm(d)
        out.append(f'<light name="light_{k}" type="spot" pos="{vec(pos)}" dir="{vec(d)}"'
                   f' diffuse="{vec(colour * inten)}"'
                   f' specular="{vec([rng.uniform(0.08, 0.2)] * 3)}" cutoff="{num(rng.uniform(65, 88))}"'
                   f' exponent="{num(rng.uniform(0.5, 2.5))}" castshadow="false"/>')
    return out


def kitchen_mjcf(layout: KitchenLayout, robot_file: str = "robot.xml", offscreen: int = 640,
                 merge_plain: bool = True) -> str:
    """The complete MJCF of ``layout``, with ``<include file=robot_file/>`` for the robot.
    merge_plain: draw untextured boxes as one mesh per material (same picture, far fewer draw calls)."""
    rng = np.random.default_rng([layout.seed, 2 if layout.size == "full" else 3])
    look = _Look(layout.palette, rng)
    lights = _lights(layout, rng)
    amb, dif = rng.uniform(0.18, 0.3), rng.uniform(0.22, 0.36)
    (x0, y0), (x1, y1) = layout.room_bounds
    cx, cy = layout.center
    half = max(x1 - x0, y1 - y0) / 2 + 0.15  # the wall tops, nearer the camera, must fit too
    cam_z = layout.wall_height + half / math.tan(math.radians(TOPDOWN_FOVY) / 2)

    body = [*lights, f'<camera name="topdown" pos="{vec((cx, cy, cam_z))}" fovy="{num(TOPDOWN_FOVY)}"/>']
    plain: list[tuple[str, Box]] = []
    for st in layout.structures:
        for k, b in enumerate(st.boxes + _dressing(st)):
            name = f"{st.name}_{k}"
            look.material(b)  # registers the slot's texture, if it has one
            slot = b.material or "frame"
            merge = (merge_plain and b.shape == "box" and look.tex.get(slot) is None
                     and layout.palette[slot].finish != "glass")  # transparent: keep MuJoCo's sorting
            if merge:
                plain.append((name, b))
            if merge and b.collide:  # the collision box stays, drawn by the merged mesh instead
                hidden = f'class="structure" group="{GROUP_COLLISION}"'
                body.append(_geom(name, b, look).replace('class="structure"', hidden))
            elif not merge:
                body.append(_geom(name, b, look))
    mesh_assets, mesh_geoms = _merged_meshes(plain, look)
    body += mesh_geoms
    body.append(_ceiling(layout))
    obj_assets: dict[str, str] = {}
    for o in layout.objects:
        inst = ob.instance(o.category, o.instance_index)
        obj_assets.setdefault(inst.key, ob.object_assets(inst))
        body.append(ob.object_body(inst, o.name, o.pos, o.quat).rstrip("\n"))

    tiny = "_tiny" if layout.size == "tiny" else ""
    head = f"""<mujoco model="objdis_kitchen_{layout.scene_id}{tiny}">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.005" integrator="implicitfast"/>
  <include file="{robot_file}"/>
  <statistic extent="1" center="{vec((cx, cy, 1.0))}"/>
  <visual>
    <global offwidth="{offscreen}" offheight="{offscreen}"/>
    <quality shadowsize="0" offsamples="0"/>
    <map znear="0.01" zfar="20"/>
    <headlight ambient="{vec([amb] * 3)}" diffuse="{vec([dif] * 3)}" specular="0.05 0.05 0.05"/>
  </visual>
{DEFAULTS_XML}"""
    assets = look.assets + mesh_assets + [a.rstrip("\n") for a in obj_assets.values()]
    return (head + "  <asset>\n    " + "\n    ".join(assets) + "\n  </asset>\n  <worldbody>\n    "
            + "\n    ".join(body) + "\n  </worldbody>\n</mujoco>\n")
