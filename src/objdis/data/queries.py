"""Rendering the query images: canonical crops of each task category's QUERY instances
(``objects.QUERY_INSTANCES``, never placed in task kitchens) in the training segmentation kitchens.
:class:`objdis.task.queries.QueryBank` reads them.

Crop k of a category shows its query instance ``QUERY_INSTANCES[k % 2]`` (:func:`query_instance`), so
a category's crops show both instances, half each. A crop: a kitchen of the seeded order gets, for
every task category, that query instance at its object's placement; after 1 s of physics
(the robot parked outside the room) a free ``MjvCamera`` looks at the object from ``distance``
(0.5-0.9 m) at ``elevation`` (20-45 deg), from the room side of its receptacle (+-60 deg about the
edge the robot works at), its fov set so the object spans ``coverage`` of the render. A view counts
when nothing but the object lies between the camera and 65 points inside the object's box and the
camera is not behind structure. The loose bounding box of the object's mask, grown by ``margin`` px
and squared, is cut out and resized to ``size`` x ``size`` (cv2, INTER_AREA).

The folder's format is described in :mod:`objdis.task.queries`.
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import cv2
import mujoco
import numpy as np
from tqdm import tqdm

from objdis.errors import FieldError, UserError, at_least, one_of
from objdis.runs import atomic_write_bytes, atomic_write_text
from objdis.sim import objects as ob
from objdis.sim import robot as rb
from objdis.sim.compile import ROBOT_FILE, compile_xml
from objdis.sim.kitchen import SIZES as KITCHEN_SIZES
from objdis.sim.kitchen import KitchenLayout, generate_kitchen
from objdis.sim.kitchen_mjcf import kitchen_mjcf
from objdis.sim.mjcf_common import GROUP_WORLD
from objdis.sim.renderer import Renderer
from objdis.sim.segmentation import segmentation_ids
from objdis.sim.world import World
from objdis.task.queries import FORMAT, VERSION

FRONT_SPREAD_DEG = 60.0  # camera azimuth: within this of the receptacle's working edge


@dataclass(frozen=True)
class QuerySettings:
    kitchen_size: str = "full"  # full | tiny (conf: ${env.kitchen_size})
    per_category: int = 8  # crops per category (an episode draws one per role, as the original)
    seed: int = 0  # kitchen order and camera draws
    size: int = 224  # px, side of a crop (the policy's query-image input, the original's 224)
    render: int = 448  # px, side of the render a crop is cut from (objects span about half of it)
    margin: int = 10  # px around the object's mask bounding box before squaring
    distance: tuple[float, float] = (0.5, 0.9)  # m, camera distance to the object
    elevation: tuple[float, float] = (20.0, 45.0)  # deg, camera elevation above the object
    coverage: float = 0.5  # share of the render's width the object's diameter spans (sets the fov)
    tries: int = 40  # camera draws per crop before moving on to the next kitchen

    def __post_init__(self):
        one_of(self, "kitchen_size", KITCHEN_SIZES)
        at_least(self, 1, "per_category", "size", "render", "tries")
        at_least(self, 0, "seed", "margin")
        if self.size > self.render:
            raise FieldError("size", f"the crop ({self.size} px) exceeds the render it is cut from ({self.render} px)")
        if not 0 < self.distance[0] <= self.distance[1]:
            raise FieldError("distance", f"must be [near, far] with 0 < near <= far, got {list(self.distance)}")
        if not 0 <= self.elevation[0] <= self.elevation[1] <= 90:
            raise FieldError("elevation",
                             f"must be [low, high] with 0 <= low <= high <= 90, got {list(self.elevation)}")
        if not 0 < self.coverage <= 1:
            raise FieldError("coverage", f"must be in (0, 1], got {self.coverage}")

    def to_dict(self) -> dict:
        d = asdict(self)
        d["distance"], d["elevation"] = list(self.distance), list(self.elevation)
        return d


# --------------------------------------------------------------------------- crops
def square_crop_box(mask: np.ndarray, margin: int) -> tuple[int, int, int, int] | None:
    """(x0, y0, x1, y1), exclusive ends: the mask's bounding box grown by ``margin`` and squared about
    its centre, shifted inside the image; None when the mask is empty, touches the border or the
    square does not fit."""
    ys, xs = np.nonzero(mask)
    if len(xs) == 0:
        return None
    h, w = mask.shape
    x0, x1, y0, y1 = int(xs.min()), int(xs.max()) + 1, int(ys.min()), int(ys.max()) + 1
    if x0 <= 0 or y0 <= 0 or x1 >= w or y1 >= h:
        return None  # cut by the image border: not the whole object
    side = max(x1 - x0, y1 - y0) + 2 * margin
    if side > min(h, w):
        return None
    cx, cy = (x0 + x1) / 2, (y0 + y1) / 2
    bx = int(round(min(max(cx - side / 2, 0), w - side)))
    by = int(round(min(max(cy - side / 2, 0), h - side)))
    return bx, by, bx + side, by + side


def crop(image: np.ndarray, box: tuple[int, int, int, int], size: int) -> np.ndarray:
    x0, y0, x1, y1 = box
    return cv2.resize(image[y0:y1, x0:x1], (size, size), interpolation=cv2.INTER_AREA)


# --------------------------------------------------------------------------- scenes
def query_instance(k: int) -> int:
    """The query instance crop ``k`` of a category shows: they take turns."""
    return ob.QUERY_INSTANCES[k % len(ob.QUERY_INSTANCES)]


def query_layout(layout: KitchenLayout, instance_index: int) -> KitchenLayout:
    """The layout with every task category's object swapped for its instance ``instance_index`` (same
    place and yaw, z kept on the same surface)."""
    if instance_index not in ob.QUERY_INSTANCES:
        raise ValueError(f"instance {instance_index} is not a query instance {ob.QUERY_INSTANCES}")
    objs = []
    for o in layout.objects:
        if o.category in ob.CATEGORIES:
            old, new = ob.instance(o.category, o.instance_index), ob.instance(o.category, instance_index)
            z = o.pos[2] - old.bottom_offset + new.bottom_offset
            o = replace(o, instance_index=instance_index, pos=(o.pos[0], o.pos[1], z))
        objs.append(o)
    return replace(layout, objects=objs)


@dataclass
class _QueryScene:
    layout: KitchenLayout
    world: World
    renderer: Renderer
    names: list[str]
    rest: dict[str, np.ndarray] = field(default_factory=dict)


def _build_scene(scene_id: int, instance_index: int, s: QuerySettings) -> _QueryScene:
    layout = query_layout(generate_kitchen(scene_id, s.kitchen_size), instance_index)
    model = compile_xml(kitchen_mjcf(layout, robot_file=ROBOT_FILE, offscreen=s.render))
    names = [o.name for o in layout.objects]
    world = World(model, names)
    world.reset()
    (x0, y0), _ = layout.room_bounds
    world.set_robot(rb.RobotState(x0 - 20.0, y0 - 20.0, 0.0, rb.ARM_START_HEIGHT, rb.ARM_START_HAND))
    world.settle(1.0)
    renderer = Renderer(model, s.render, s.render, segmentation_ids(model, names))
    return _QueryScene(layout, world, renderer, names)


def _clear_view(world: World, i: int, cam_pos: np.ndarray, centre: np.ndarray, quat: np.ndarray,
                half: np.ndarray) -> bool:
    """Nothing but object i between the camera and a 4 x 4 x 4 lattice of points inside its box (and its
    centre); the camera not behind structure."""
    m, d = world.model, world.data
    group = np.zeros(6, np.uint8)
    group[GROUP_WORLD] = 1
    gid = np.zeros(1, np.int32)
    body = world.object_body[i]
    vec = cam_pos - centre
    hit = mujoco.mj_ray(m, d, centre, vec, group, 1, body, gid)
    if 0 <= hit < 1.0:
        return False  # structure (or another object) between the object and the camera: camera behind it
    rot = np.empty(9)
    mujoco.mju_quat2Mat(rot, quat)
    rot = rot.reshape(3, 3)
    fractions = (-0.75, -0.25, 0.25, 0.75)
    lattice = [(0.0, 0.0, 0.0)] + [(a, b, c) for a in fractions for b in fractions for c in fractions]
    for sg in lattice:
        p = centre + rot @ (half * np.array(sg, float))
        v = p - cam_pos
        dist = mujoco.mj_ray(m, d, cam_pos, v, group, 1, -1, gid)
        if dist >= 0 and dist < 1.0 - 1e-3 and m.geom_bodyid[gid[0]] != body:
            return False
    return True


def _camera(rng: np.random.Generator, s: QuerySettings, centre: np.ndarray, front: tuple[float, float],
            diameter: float) -> tuple[mujoco.MjvCamera, np.ndarray, dict]:
    dist = float(rng.uniform(*s.distance))
    elev = float(rng.uniform(*s.elevation))
    base = math.atan2(front[1], front[0])
    az = base + math.radians(float(rng.uniform(-FRONT_SPREAD_DEG, FRONT_SPREAD_DEG)))  # object -> camera
    e = math.radians(elev)
    offset = dist * np.array([math.cos(e) * math.cos(az), math.cos(e) * math.sin(az), math.sin(e)])
    fovy = math.degrees(2 * math.atan(diameter / (2 * s.coverage * dist)))
    cam = mujoco.MjvCamera()
    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    cam.lookat[:] = centre
    cam.distance = dist
    cam.azimuth = math.degrees(az) + 180.0  # MuJoCo: the direction the camera looks along
    cam.elevation = -elev
    info = {"distance": round(dist, 4), "elevation": round(elev, 3),
            "azimuth": round(math.degrees(az) % 360, 3),
            "fovy": round(fovy, 3)}
    return cam, centre + offset, info


def _try_crop(qs: _QueryScene, category: str, rng: np.random.Generator, s: QuerySettings) -> tuple | None:
    w = qs.world
    i = w.object_index[category]
    o = qs.layout.object(category)
    inst = ob.instance(category, o.instance_index)
    centre = w.object_position(category)
    rest = np.array(o.pos)
    zaxis = w.data.xmat[w.object_body[i]].reshape(3, 3)[:, 2]
    if np.linalg.norm(centre[:2] - rest[:2]) > 0.02 or zaxis[2] < math.cos(math.radians(15)):
        return None  # the swapped instance did not rest where the kitchen put its object
    rec = qs.layout.receptacle(o.receptacle)
    fronts = rec.fronts or ((1.0, 0.0),)
    quat = w.data.xquat[w.object_body[i]].copy()
    half = np.array(inst.half_extents)
    diameter = 2 * max(inst.radius, inst.half_extents[2])
    polygon = np.array(qs.layout.polygon)
    for _ in range(s.tries):
        front = fronts[int(rng.integers(len(fronts)))]
        cam, cam_pos, info = _camera(rng, s, centre, front, diameter)
        if cam_pos[2] > qs.layout.wall_height - 0.1 or not _inside(polygon, cam_pos[:2], 0.1):
            continue
        if not _clear_view(w, i, cam_pos, centre, quat, half):
            continue
        m = w.model
        m.vis.global_.fovy = info["fovy"]
        seg = qs.renderer.render_segmentation(w.data, cam)
        mask = seg == i + 1
        box = square_crop_box(mask, s.margin)
        if box is None or mask.sum() < 200:
            continue
        rgb = qs.renderer.render_view(w.data, cam, s.render, s.render)
        image = crop(rgb, box, s.size)
        cmask = crop(mask.astype(np.uint8) * 255, box, s.size) > 127
        ys, xs = np.nonzero(cmask)
        info["object_bbox"] = [int(xs.min()), int(ys.min()), int(xs.max()) + 1, int(ys.max()) + 1]
        return image, info
    return None


def _inside(polygon: np.ndarray, p, margin: float) -> bool:
    """Point p inside the (counter-clockwise) room outline, at least ``margin`` from its edges."""
    x, y = p
    inside = False
    n = len(polygon)
    for k in range(n):
        (x1, y1), (x2, y2) = polygon[k], polygon[(k + 1) % n]
        if (y1 > y) != (y2 > y) and x < x1 + (y - y1) * (x2 - x1) / (y2 - y1):
            inside = not inside
        ab = np.array([x2 - x1, y2 - y1])
        t = np.clip(((x - x1) * ab[0] + (y - y1) * ab[1]) / max(ab @ ab, 1e-12), 0, 1)
        if math.hypot(x - (x1 + t * ab[0]), y - (y1 + t * ab[1])) < margin:
            return False
    return inside


# --------------------------------------------------------------------------- generation
@dataclass
class QueryReport:
    out: Path
    kitchens_used: list[int]
    manifest: dict
    seconds: float


def generate_queries(out: str | Path, kitchens: list[int], settings: QuerySettings, first: int | None = None,
                     progress: bool = True, categories: tuple[str, ...] = ob.CATEGORIES) -> QueryReport:
    """Render ``per_category`` crops of every category, kitchens taken in the given order (the first
    ``first`` of them, then more only where a category still lacks crops)."""
    t0 = time.perf_counter()
    out = Path(out)
    s = settings
    need = {c: s.per_category for c in categories}
    images: list[dict] = []
    used: list[int] = []
    bar = tqdm(total=s.per_category * len(categories), desc="query crops", unit="crop", disable=not progress)
    # crops of a category per kitchen
    per_kitchen = 1 if first is None else max(1, math.ceil(s.per_category / first))
    for scene_id in kitchens:
        todo = [c for c in categories if need[c] > 0]
        if not todo:
            break
        built: dict[int, _QueryScene] = {}  # the kitchen with each query instance its crops need
        try:
            made = False
            for c in todo:
                for _ in range(min(per_kitchen, need[c])):
                    k = s.per_category - need[c]
                    qi = query_instance(k)
                    if qi not in built:
                        built[qi] = _build_scene(scene_id, qi, s)
                    rng = np.random.default_rng([s.seed, scene_id, ob.CATEGORIES.index(c), k])
                    got = _try_crop(built[qi], c, rng, s)
                    if got is None:
                        break
                    image, info = got
                    rel = f"{c}/{k}.png"
                    ok, png = cv2.imencode(".png", np.ascontiguousarray(image[..., ::-1]))
                    if not ok:
                        raise RuntimeError(f"could not encode {rel}")
                    atomic_write_bytes(out / rel, png.tobytes())
                    images.append({"file": rel, "category": c, "scene": scene_id, "instance": qi, **info})
                    need[c] -= 1
                    made = True
                    bar.update(1)
            if made:
                used.append(scene_id)
        finally:
            for qs in built.values():
                qs.renderer.close()
    bar.close()
    short = {c: n for c, n in need.items() if n > 0}
    if short:
        raise UserError(f"could not make every query crop (missing {short}) from {len(kitchens)} kitchens: "
                        "give more kitchens (dataset.kitchens) or fewer crops (dataset.per_category)")
    images.sort(key=lambda d: (ob.CATEGORIES.index(d["category"]), d["file"]))
    manifest = {
        "format": FORMAT,
        "version": VERSION,
        "settings": s.to_dict(),
        "kitchens": used,
        "counts": {c: s.per_category for c in categories},
        "images": images,
    }
    atomic_write_text(out / "manifest.json", json.dumps(manifest, sort_keys=True, indent=1) + "\n")
    return QueryReport(out, used, manifest, time.perf_counter() - t0)
