"""Generating the task dataset (APND-style): reachable agent poses and per-category placement pools
of each kitchen, then the fixed val/test sets. The file format is described in
:mod:`objdis.task.dataset`; this module only computes and writes it.

One kitchen, in order:

1. **Reachable poses.** Points of a ``grid`` (0.25 m) world lattice inside the free region
   connected to ``layout.agent_spawn`` (flood fill over ``layout.occupancy(inflate=robot radius)``),
   each with the 8 headings k*45 deg, kept when the robot (arm in its start pose, the dataset's
   horizon) touches no fixed structure. Start poses are a seeded subset of those that are also not
   within 3 cm of a loose object at its kitchen placement.
2. **Placement pools.** For each of the 12 task categories, candidates for THAT kitchen's instance
   (the body named by the category): a receptacle drawn by category preference x area, a uniform
   point of its reachable front strip (as :func:`objdis.sim.kitchen.place_objects` draws them), a
   uniform yaw, z = top + bottom_offset + 2 mm. Only receptacles with ``min_headroom`` (0.6 m) free
   above the object's top are used: room for the elbow-up arm to come down on it and to lift it.
   That rules out shelf levels (in a sample of 111 test tasks the privileged expert failed 24 of the
   38 with a shelf source or destination, 2 of the 73 without). A candidate is kept when it passes,
   cheapest first:

   (a) no contact deeper than ``overlap_tol`` with another object or structure, the others where an
   episode starts them (their kitchen placement, 2 mm above the surface);
   (c) visible: its centre is inside the head camera's frustum (horizon 30, 100 deg, margin 10 %, not
   behind the arm's start pose) of a reachable pose within ``view_distance`` whose robot touches no
   object, and ``mj_ray`` from the camera to it (robot groups excluded) first hits one of its geoms;
   (d) graspable: from a free-region base position within ``grasp_distance``, a heading k*45 deg,
   the object 0.28-0.56 m ahead of the arm root and within 30 deg of straight ahead, the magnet
   touches it with the hand 2-3 cm above its top (arm height on the 0.05 lattice of the MoveArmHeight
   actions, 4 cm of reach to spare), and that arm configuration, the same 6 cm higher and the
   retracted arm at that height are all clear of structure;
   (b) stable: after ``settle_seconds`` of physics it moved < ``max_move``, tilts < ``max_tilt_deg``,
   is still on that receptacle and pushed nothing else.

Every random draw comes from ``numpy.random.default_rng([seed, scene, size code, category])`` and
every stored number is rounded (5 decimals) before it is checked, so the files are byte-identical
from the same settings on any machine, whatever the number of workers.
"""

from __future__ import annotations

import hashlib
import json
import math
import multiprocessing
import time
from dataclasses import asdict, dataclass, fields
from pathlib import Path

import mujoco
import numpy as np
from tqdm import tqdm

from objdis.runs import atomic_write_text
from objdis.sim import objects as ob
from objdis.sim import robot as rb
from objdis.sim.compile import ROBOT_FILE, robot_xml
from objdis.sim.kitchen import KitchenLayout, Receptacle, generate_kitchen
from objdis.sim.kitchen.floorplan import ROBOT_RADIUS
from objdis.sim.kitchen.placement import (
    DROP,
    MIN_HEADROOM,
    draw_spot,
    receptacle_choices,
    receptacle_weights,
    yaw_quat,
)
from objdis.sim.kitchen_mjcf import kitchen_mjcf
from objdis.sim.mjcf_common import GROUP_ROBOT_ARM, GROUP_WORLD
from objdis.sim.scene import load_scene
from objdis.sim.world import World
from objdis.task import dataset as ds

GENERATOR_REVISION = 1  # bump when a change here changes the kitchen files (resume then remakes them)
HEADINGS_DEG = tuple(45 * k for k in range(8))
SIZE_CODE = {"full": 0, "tiny": 1}
FREE_RES = 0.05  # resolution of the free-region grid (base positions of the grasp search)
GRASP_ABOVE = (0.03, 0.02)  # hand targets tried above the object's top (m); the magnet (6 cm) must touch it
APPROACH_ABOVE = 0.06  # the approach configuration: this much higher than the grasp one
REACH_SPARE = 0.04  # the grasp must leave this much reach (base placement slack for the expert)
REACH_BAND = (0.28, 0.56)  # horizontal arm root -> object distance of a grasp pose (m)
BEARING_MAX_DEG = 30.0  # the object this close to straight ahead of the arm root
HEIGHT_LATTICE = np.round(np.arange(0, 21) * rb.HEIGHT_STEP, 6)  # arm heights the actions reach from 0.4


def r5(x) -> float:
    """A float rounded to 5 decimals, -0.0 folded to 0.0 (stable JSON text)."""
    return round(float(x), 5) + 0.0


@dataclass(frozen=True)
class KitchenSettings:
    """Everything a kitchen file depends on (stored in it; a file whose settings differ is regenerated)."""

    kitchen_size: str = "full"
    placements_per_category: int = 400
    start_poses: int = 130
    seed: int = 0
    grid: float = 0.25
    horizon: float = 30.0
    max_tries_factor: int = 8
    min_tries: int = 300
    settle_seconds: float = 1.0
    max_move: float = 0.01
    max_tilt_deg: float = 15.0
    overlap_tol: float = 0.001
    view_distance: float = 2.5
    grasp_distance: float = 1.0
    min_headroom: float = 0.6

    @classmethod
    def from_dict(cls, d: dict) -> KitchenSettings:
        names = {f.name for f in fields(cls)}
        return cls(**{k: v for k, v in d.items() if k in names})

    def to_dict(self) -> dict:
        return asdict(self)


# --------------------------------------------------------------------------- camera geometry
def _geom_points(m: mujoco.MjModel, d: mujoco.MjData, g: int) -> tuple[list[np.ndarray], float]:
    """World points and a radius whose spheres cover geom g: capsule / cylinder ends, box corners, or the
    centre and bounding radius of anything else."""
    size, kind = m.geom_size[g], int(m.geom_type[g])
    if kind in (int(mujoco.mjtGeom.mjGEOM_CAPSULE), int(mujoco.mjtGeom.mjGEOM_CYLINDER)):
        local, r = [(0, 0, -size[1]), (0, 0, size[1])], float(size[0])
    elif kind == int(mujoco.mjtGeom.mjGEOM_BOX):
        local, r = [(a * size[0], b * size[1], c * size[2]) for a in (-1, 1) for b in (-1, 1) for c in (-1, 1)], 0.0
    else:
        local, r = [(0, 0, 0)], float(m.geom_rbound[g])
    rot = d.geom_xmat[g].reshape(3, 3)
    return [d.geom_xpos[g] + rot @ np.array(q, float) for q in local], r


@dataclass(frozen=True)
class HeadCamera:
    """The head camera in the base frame (read from the compiled robot, so it follows robot.xml), and
    the image region the arm covers in its start pose (normalised: x, y in units of tan(fov / 2))."""

    pos: np.ndarray  # (3,) camera position, base at the origin facing +x
    rot: np.ndarray  # (3, 3) columns: right, up, backward (MuJoCo / OpenGL camera axes)
    arm_box: tuple[float, float, float, float]  # x0, y0, x1, y1 covered by the start arm (+ margin)
    reach: float  # horizontal extent of the start-pose robot's collision geoms from the base centre (m)

    @classmethod
    def from_world(cls, world: World, horizon: float) -> HeadCamera:
        m, d = world.model, world.data
        world.set_robot(rb.RobotState(0.0, 0.0, 0.0, rb.ARM_START_HEIGHT, rb.ARM_START_HAND, horizon))
        pos = d.cam_xpos[world.camera_id].copy()
        rot = d.cam_xmat[world.camera_id].reshape(3, 3).copy()
        tan_half = math.tan(math.radians(rb.CAMERA_FOVY_DEG) / 2)
        # every drawn arm geom of the start pose, as spheres along it, each grown by 1 cm in the image
        arm = [g for g in range(m.ngeom) if m.body_rootid[m.geom_bodyid[g]] == world.robot_root
               and m.geom_group[g] == GROUP_ROBOT_ARM]
        xs, ys = [], []
        for g in arm:
            pts, r = _geom_points(m, d, g)
            for p in pts:
                c = rot.T @ (p - pos)  # camera frame: x right, y up, -z forward
                depth = -c[2]
                if depth <= 0.02:
                    continue
                for sx, sy in ((-1, -1), (-1, 1), (1, -1), (1, 1)):
                    xs.append((c[0] + sx * (r + 0.01)) / depth / tan_half)
                    ys.append((c[1] + sy * (r + 0.01)) / depth / tan_half)
        box = (min(xs), min(ys), max(xs), max(ys)) if xs else (0.0, 0.0, 0.0, 0.0)
        body = [g for g in range(m.ngeom) if m.body_rootid[m.geom_bodyid[g]] == world.robot_root and m.geom_contype[g]]
        reach = max(float(np.hypot(*p[:2])) + r for g in body for pts, r in [_geom_points(m, d, g)] for p in pts)
        world.reset()
        return cls(pos, rot, box, reach)

    def frames(self, poses: np.ndarray) -> tuple[np.ndarray, ...]:
        """World camera position, forward, right and up axes (each (n, 3)) for base poses (n, 3: x, y, yaw deg)."""
        yaw = np.radians(poses[:, 2])
        c, s = np.cos(yaw), np.sin(yaw)
        zero, one = np.zeros_like(c), np.ones_like(c)
        R = np.stack([np.stack([c, -s, zero], -1), np.stack([s, c, zero], -1), np.stack([zero, zero, one], -1)], 1)
        base = np.stack([poses[:, 0], poses[:, 1], zero], 1)
        pos = base + R @ self.pos
        right, up, back = (R @ self.rot[:, k] for k in range(3))
        return pos, -back, right, up


# --------------------------------------------------------------------------- kitchen generator
class KitchenGenerator:
    """Computes the reachable poses and placement pools of one kitchen."""

    def __init__(self, scene_id: int, settings: KitchenSettings):
        self.s = settings
        self.scene_id = scene_id
        self.scene = load_scene(scene_id, settings.kitchen_size)
        self.layout: KitchenLayout = self.scene.layout
        self.world = World(self.scene.fresh_model(), list(self.scene.object_names))
        self.world.reset()
        m = self.world.model
        self._geom_group = np.zeros(6, np.uint8)
        self._geom_group[GROUP_WORLD] = 1  # rays see structure, decor and objects, never the robot
        self._ray_geom = np.zeros(1, np.int32)
        self._geom_body = m.geom_bodyid.copy()
        self.tan_half = math.tan(math.radians(rb.CAMERA_FOVY_DEG) / 2)
        self.camera = HeadCamera.from_world(self.world, settings.horizon)

        free = self.layout.free_region(FREE_RES, ROBOT_RADIUS)
        origin = self.layout.room_bounds[0]
        ii, jj = np.nonzero(free)
        self.free = free
        self.free_xy = np.stack([origin[0] + (jj + 0.5) * FREE_RES, origin[1] + (ii + 0.5) * FREE_RES], 1)

    def rng(self, stream: int) -> np.random.Generator:
        return np.random.default_rng([self.s.seed, self.scene_id, SIZE_CODE[self.s.kitchen_size], stream])

    def _start_state(self, x: float, y: float, yaw_deg: float) -> rb.RobotState:
        return rb.RobotState(x, y, math.radians(yaw_deg), rb.ARM_START_HEIGHT, rb.ARM_START_HAND, self.s.horizon)

    # ------------------------------------------------------------------ poses
    def reachable_poses(self) -> tuple[np.ndarray, np.ndarray]:
        """(poses (n, 3): x, y, yaw deg; near (n,) bool: a loose object within 3 cm), grid order."""
        g = self.s.grid
        (x0, y0), (x1, y1) = self.layout.room_bounds
        origin = self.layout.room_bounds[0]
        xs = [k * g for k in range(math.ceil(x0 / g), math.floor(x1 / g) + 1)]
        ys = [k * g for k in range(math.ceil(y0 / g), math.floor(y1 / g) + 1)]
        poses, near = [], []
        for y in ys:
            for x in xs:
                i, j = int((y - origin[1]) // FREE_RES), int((x - origin[0]) // FREE_RES)
                if not (0 <= i < self.free.shape[0] and 0 <= j < self.free.shape[1]) or not self.free[i, j]:
                    continue
                for yaw in HEADINGS_DEG:
                    hits, close = self.world.check_state(self._start_state(x, y, yaw))
                    if not hits:
                        poses.append((r5(x), r5(y), float(yaw)))
                        near.append(bool(close))
        return np.array(poses, float).reshape(-1, 3), np.array(near, bool)

    def start_poses(self, poses: np.ndarray, near: np.ndarray) -> np.ndarray:
        ok = np.flatnonzero(~near)
        n = min(self.s.start_poses, len(ok))
        pick = np.sort(self.rng(100).choice(len(ok), size=n, replace=False)) if n else np.zeros(0, int)
        return ok[pick]

    # ------------------------------------------------------------------ checks
    def _prepare_rest(self) -> None:
        """Robot parked far outside the room; object poses at an episode's start (the kitchen's
        placements, 2 mm above their surfaces) and at rest (after 1 s of physics)."""
        (x0, y0), _ = self.layout.room_bounds
        self._obj_q = self.world.object_qpos_indices().ravel()
        self.world.reset()
        self.start_qpos = self.world.data.qpos.copy()
        self.world.set_robot(rb.RobotState(x0 - 20.0, y0 - 20.0, 0.0, rb.ARM_START_HEIGHT, rb.ARM_START_HAND, self.s.horizon))
        self.world.settle(1.0)
        self.rest_qpos = self.world.data.qpos.copy()
        self.rest_xpos = self.world.object_positions()

    def _restore(self) -> None:
        d = self.world.data
        d.qpos[:] = self.rest_qpos
        d.qvel[:] = 0.0
        mujoco.mj_forward(self.world.model, d)

    def _overlaps(self, i: int) -> bool:
        """Contact deeper than overlap_tol between object i and another object or structure."""
        d, role = self.world.data, self.world.geom_role
        n = d.ncon
        if n == 0:
            return False
        g = d.contact.geom[:n]
        dist = d.contact.dist[:n]
        r1, r2 = role[g[:, 0]], role[g[:, 1]]
        mine = (r1 == i) | (r2 == i)
        other = np.where(r1 == i, r2, r1)
        bad = mine & ((other >= 0) | (other == -1)) & (other != i) & (dist < -self.s.overlap_tol)
        return bool(bad.any())

    def visible_from(self, i: int, p: np.ndarray, cams: tuple[np.ndarray, ...], poses: np.ndarray,
                     clear: np.ndarray, min_dist: float) -> int | None:
        """Index of a reachable pose whose camera sees point p of object i (frustum + first ray hit);
        only poses in ``clear`` (no object near the robot) at least ``min_dist`` from p."""
        s = self.s
        horiz = np.hypot(poses[:, 0] - p[0], poses[:, 1] - p[1])
        pos, fwd, right, up = cams
        d = p[None, :] - pos
        f = np.einsum("ij,ij->i", d, fwd)
        x = np.einsum("ij,ij->i", d, right) / np.maximum(f, 1e-9) / self.tan_half
        y = np.einsum("ij,ij->i", d, up) / np.maximum(f, 1e-9) / self.tan_half
        ok = clear & (horiz >= min_dist) & (horiz <= s.view_distance) & (f > 0.1) & (np.abs(x) <= 0.9) & (np.abs(y) <= 0.9)
        ax0, ay0, ax1, ay1 = self.camera.arm_box
        ok &= ~((x >= ax0) & (x <= ax1) & (y >= ay0) & (y <= ay1))  # hidden behind the arm's start pose
        cand = np.flatnonzero(ok)
        if len(cand) == 0:
            return None
        cand = cand[np.argsort(horiz[cand], kind="stable")]
        body = self.world.object_body[i]
        m, dd = self.world.model, self.world.data
        for k in cand[:60]:
            vec = p - pos[k]
            mujoco.mj_ray(m, dd, pos[k], vec, self._geom_group, 1, -1, self._ray_geom)
            gid = int(self._ray_geom[0])
            if gid >= 0 and self._geom_body[gid] == body:
                return int(k)
        return None

    def grasp_hint(self, i: int, p: np.ndarray, top: float) -> list[float] | None:
        """[x, y, yaw deg, arm height, hand x, y, z (arm-root frame)] of a base pose and arm configuration
        that puts the magnet on object i, its hand 2-3 cm above the object's top."""
        s = self.s
        near = self.free_xy[np.hypot(self.free_xy[:, 0] - p[0], self.free_xy[:, 1] - p[1]) <= s.grasp_distance]
        if len(near) == 0 or top + GRASP_ABOVE[0] > rb.LIFT_MAX_M + 0.1:
            return None
        yaws = np.radians(np.array(HEADINGS_DEG, float))
        bx = np.repeat(near[:, 0], 8)
        by = np.repeat(near[:, 1], 8)
        yw = np.tile(yaws, len(near))
        dx, dy = p[0] - bx, p[1] - by
        c, sn = np.cos(yw), np.sin(yw)
        fwd = dx * c + dy * sn
        right = dx * sn - dy * c
        hz = fwd - rb.ARM_ROOT_FORWARD_M
        lifts = rb.LIFT_MIN_M + HEIGHT_LATTICE * (rb.LIFT_MAX_M - rb.LIFT_MIN_M)
        k_hi = int(np.searchsorted(lifts, top + GRASP_ABOVE[0] - 1e-9))  # lowest lift at or above the target
        options = [k for k in (k_hi, k_hi - 1) if 0 <= k < len(lifts)]
        if not options:
            return None
        dist = np.sqrt(right**2 + hz**2 + (top + GRASP_ABOVE[0] - lifts[options[0]]) ** 2)
        horiz = np.hypot(right, hz)
        bearing = np.abs(np.arctan2(right, hz))
        ok = ((horiz >= REACH_BAND[0]) & (horiz <= REACH_BAND[1]) & (bearing <= math.radians(BEARING_MAX_DEG))
              & (dist <= rb.REACH_MAX_M - REACH_SPARE))
        idx = np.flatnonzero(ok)
        if len(idx) == 0:
            return None
        score = np.abs(horiz[idx] - sum(REACH_BAND) / 2) + 0.2 * bearing[idx]
        idx = idx[np.argsort(score, kind="stable")]
        tried: list[tuple[float, float, float]] = []
        w = self.world
        for k in idx:
            if len(tried) >= 12:
                break
            if any(t[2] == yw[k] and math.hypot(t[0] - bx[k], t[1] - by[k]) < 0.08 for t in tried):
                continue
            tried.append((bx[k], by[k], yw[k]))
            x, y, yaw = r5(bx[k]), r5(by[k]), float(round(math.degrees(yw[k])))
            for kh in options:
                h = float(HEIGHT_LATTICE[kh])
                for above in GRASP_ABOVE:
                    hand = (r5(right[k]), r5(top + above - lifts[kh]), r5(hz[k]))
                    high = (hand[0], hand[1] + APPROACH_ABOVE, hand[2])
                    if math.sqrt(sum(v * v for v in hand)) > rb.REACH_MAX_M - REACH_SPARE:
                        continue
                    if rb.arm_ik(hand) is None or rb.arm_ik(high) is None:
                        continue
                    states = [rb.RobotState(x, y, math.radians(yaw), h, hd, s.horizon) for hd in (hand, high, rb.ARM_START_HAND)]
                    if any(rb.hand_hits_own_body(st) for st in states):
                        continue
                    if any(w.check_state(st)[0] for st in states):
                        continue
                    if w.magnet_touches(i, states[0]):
                        return [x, y, yaw, h, *hand]
        return None

    def _stable(self, i: int, rec: Receptacle, p0: np.ndarray, bottom: float) -> bool:
        w, s = self.world, self.s
        w.settle(s.settle_seconds)
        xpos = w.object_positions()
        p1 = xpos[i]
        zaxis = w.data.xmat[w.object_body[i]].reshape(3, 3)[:, 2]
        others = np.delete(np.arange(len(xpos)), i)
        pushed = bool(np.abs(xpos[others] - self.rest_xpos[others]).max() > 1e-3) if len(others) else False
        if pushed:
            self._restore()
        return (
            not pushed
            and float(np.linalg.norm(p1 - p0)) < s.max_move
            and float(zaxis[2]) >= math.cos(math.radians(s.max_tilt_deg))
            and rec.contains(p1[:2])
            and abs(p1[2] - (rec.center[2] + bottom)) < s.max_move
        )

    # ------------------------------------------------------------------ pools
    def receptacles_for(self, inst: ob.ObjectInstance) -> tuple[list[Receptacle], np.ndarray]:
        """The receptacles with a reachable front a candidate may be drawn on, and their probabilities."""
        return receptacle_choices(self.layout.receptacles, inst, receptacle_weights(inst.category), True,
                                  max(self.s.min_headroom, MIN_HEADROOM))

    def candidate(self, rng: np.random.Generator, recs, weights, inst) -> tuple[Receptacle, tuple, tuple]:
        """A random point of a receptacle's front strip (as the kitchen places objects), a random yaw."""
        rec, xy = draw_spot(rng, recs, weights, inst, front_only=True)
        yaw = float(rng.uniform(-math.pi, math.pi))
        pos = (r5(xy[0]), r5(xy[1]), r5(rec.center[2] + inst.bottom_offset + DROP))
        quat = tuple(r5(q) for q in yaw_quat(yaw))
        return rec, pos, quat

    def pool(self, category: str, poses: np.ndarray, near: np.ndarray, cams, stats: dict | None = None) -> list[dict]:
        s, w = self.s, self.world
        obj = self.layout.object(category)
        inst = ob.instance(category, obj.instance_index)
        i = w.object_index[category]
        recs, weights = self.receptacles_for(inst)
        rng = self.rng(ob.CATEGORIES.index(category))
        out: list[dict] = []
        tries = max(s.min_tries, s.max_tries_factor * s.placements_per_category)
        st = {"tried": 0, "overlap": 0, "visible": 0, "grasp": 0, "stable": 0}
        if not recs:
            return out
        for _ in range(tries):
            if len(out) >= s.placements_per_category:
                break
            rec, pos, quat = self.candidate(rng, recs, weights, inst)
            st["tried"] += 1
            # (a) against the others where an episode starts them (their kitchen placement, 2 mm up)
            w.data.qpos[self._obj_q] = self.start_qpos[self._obj_q]
            w.place_object(category, pos, quat)
            mujoco.mj_forward(w.model, w.data)
            overlap = self._overlaps(i)
            w.data.qpos[self._obj_q] = self.rest_qpos[self._obj_q]  # the other checks: everything at rest
            w.place_object(category, pos, quat)
            mujoco.mj_forward(w.model, w.data)
            if overlap:
                st["overlap"] += 1
                continue
            p = np.array(pos)
            vis = self.visible_from(i, p, cams, poses, ~near, self.camera.reach + inst.radius + 0.05)
            if vis is None:
                st["visible"] += 1
                continue
            grasp = self.grasp_hint(i, p, pos[2] - DROP + inst.half_extents[2])
            if grasp is None:
                st["grasp"] += 1
                continue
            if not self._stable(i, rec, p, inst.bottom_offset):
                st["stable"] += 1
                continue
            out.append({"position": list(pos), "quat": list(quat), "receptacle": rec.name, "visible_from": vis,
                        "grasp": grasp})
        q = w.object_qpos_indices()[i]
        w.place_object(category, self.rest_qpos[q[:3]], self.rest_qpos[q[3:]])
        mujoco.mj_forward(w.model, w.data)
        if stats is not None:
            stats[category] = st
        return out

    def run(self, stats: dict | None = None) -> dict:
        """The kitchen's data (the body of kitchens/<id>.json, without the header)."""
        poses, near = self.reachable_poses()
        start = self.start_poses(poses, near)
        self._prepare_rest()
        cams = self.camera.frames(poses)
        pools = {}
        for cat in ob.CATEGORIES:
            pools[cat] = {
                "object": cat,
                "instance": int(self.layout.object(cat).instance_index),
                "placements": self.pool(cat, poses, near, cams, stats),
            }
        return {
            "reachable_poses": [[r5(x), r5(y), float(yaw)] for x, y, yaw in poses],
            "start_poses": [[r5(poses[k, 0]), r5(poses[k, 1]), float(poses[k, 2]), float(self.s.horizon)] for k in start],
            "pools": pools,
        }


# --------------------------------------------------------------------------- the dataset
@dataclass(frozen=True)
class TaskSetSettings:
    """What the fixed val/test sets (and the sampler's defaults) depend on."""

    seed: int = 0
    min_distance: float = 1.0
    start_clearance: float = 0.6
    per_pair: int = 2
    rare_per_pair: int = 1

    def to_dict(self) -> dict:
        return asdict(self)


def scene_fingerprint(scene_id: int, kitchen_size: str) -> str:
    """sha256 of the kitchen's MJCF, the robot's and the generator revision: a kitchen file made from
    another kitchen, robot or generator is out of date even with the same settings."""
    xml = kitchen_mjcf(generate_kitchen(scene_id, kitchen_size), robot_file=ROBOT_FILE)
    h = hashlib.sha256(f"objdis.task.generate:{GENERATOR_REVISION}\n".encode())
    h.update(xml.encode())
    h.update(robot_xml())
    return h.hexdigest()


def kitchen_document(scene_id: int, settings: KitchenSettings) -> str:
    """The text of kitchens/<scene_id>.json."""
    body = KitchenGenerator(scene_id, settings).run()
    doc = {"format": ds.KITCHEN_FORMAT, "version": ds.VERSION, "scene": int(scene_id), "settings": settings.to_dict(),
           "fingerprint": scene_fingerprint(scene_id, settings.kitchen_size), **body}
    return ds.dumps(doc) + "\n"


def kitchen_is_current(path: Path, scene_id: int, settings: KitchenSettings) -> bool:
    """Does ``path`` hold kitchen ``scene_id`` made with exactly these settings, from the same kitchen,
    robot and generator (resume)?"""
    if not path.is_file():
        return False
    try:
        d = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError):
        return False
    return (d.get("format") == ds.KITCHEN_FORMAT and d.get("version") == ds.VERSION
            and d.get("scene") == scene_id and d.get("settings") == settings.to_dict()
            and d.get("fingerprint") == scene_fingerprint(scene_id, settings.kitchen_size))


def _kitchen_job(args: tuple[int, dict, str]) -> int:
    """Worker: generate one kitchen and write its file atomically (top level: picklable for spawn)."""
    scene_id, settings, out = args
    text = kitchen_document(scene_id, KitchenSettings(**settings))
    atomic_write_text(ds.kitchen_path(out, scene_id), text)
    return scene_id


@dataclass
class GenerationReport:
    out: Path
    kitchens: list[int]
    generated: list[int]
    skipped: list[int]
    manifest: dict
    seconds: float


def generate_task_dataset(out: str | Path, kitchens: list[int], settings: KitchenSettings,
                          task_settings: TaskSetSettings, workers: int = 2, progress: bool = True) -> GenerationReport:
    """Write (or bring up to date) the dataset at ``out``: kitchen files in parallel over ``workers``
    processes (spawned; an up-to-date file is kept), then val/test and the manifest."""
    t0 = time.perf_counter()
    out = Path(out)
    kitchens = sorted(set(int(k) for k in kitchens))
    todo = [k for k in kitchens if not kitchen_is_current(ds.kitchen_path(out, k), k, settings)]
    skipped = [k for k in kitchens if k not in todo]
    jobs = [(k, settings.to_dict(), str(out)) for k in todo]
    bar = tqdm(total=len(kitchens), initial=len(skipped), desc="kitchens", unit="kitchen", disable=not progress)
    if jobs and workers > 1:
        ctx = multiprocessing.get_context("spawn")
        with ctx.Pool(min(workers, len(jobs))) as pool:
            for _ in pool.imap_unordered(_kitchen_job, jobs):
                bar.update(1)
    else:
        for job in jobs:
            _kitchen_job(job)
            bar.update(1)
    bar.close()

    data = {}
    for k in kitchens:
        path = ds.kitchen_path(out, k)
        doc = json.loads(path.read_text())
        data[k] = ds.KitchenData.from_dict(doc)
    files = {f"kitchens/{k}.json": ds.sha256_file(ds.kitchen_path(out, k)) for k in kitchens}
    counts: dict = {"kitchens": {}}
    for k, kd in data.items():
        counts["kitchens"][str(k)] = {
            "reachable_poses": len(kd.reachable_poses),
            "start_poses": len(kd.start_poses),
            "pools": {c: len(p) for c, p in kd.pools.items()},
        }
    ts = task_settings
    for split in ds.FIXED_SPLITS:
        tasks = ds.fixed_tasks(data, split, ts.seed, ts.min_distance, ts.start_clearance, ts.per_pair, ts.rare_per_pair)
        text = "".join(ds.dumps(t.to_dict()) + "\n" for t in tasks)
        atomic_write_text(out / f"{split}.jsonl", text)
        files[f"{split}.jsonl"] = ds.sha256_file(out / f"{split}.jsonl")
        counts[split] = len(tasks)
    manifest = {
        "format": ds.FORMAT,
        "version": ds.VERSION,
        "settings": {"kitchen": settings.to_dict(), "tasks": ts.to_dict()},
        "kitchens": kitchens,
        "files": files,
        "counts": counts,
    }
    atomic_write_text(out / "manifest.json", json.dumps(manifest, sort_keys=True, indent=1) + "\n")
    return GenerationReport(out, kitchens, todo, skipped, manifest, time.perf_counter() - t0)
