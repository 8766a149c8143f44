"""One kitchen's part of the task dataset: reachable agent poses, start poses and per-category
placement pools (APND-style). The file format is described in :mod:`objdis.task.dataset`.

1. **Reachable poses.** Points of a ``grid`` (0.25 m) world lattice inside the free region
   connected to ``layout.agent_spawn`` (flood fill over ``layout.occupancy(inflate=robot radius)``),
   each with the 8 headings k*45 deg, kept when the robot (arm in its start pose, the dataset's
   horizon) touches no fixed structure. Start poses are a seeded subset of those that are also not
   within 3 cm of a loose object at its kitchen placement.
2. **Placement pools.** For each of the 12 task categories, candidates for THAT kitchen's instance
   (the body named by the category), drawn as the kitchen draws its own placements
   (:func:`objdis.sim.kitchen.placement.draw_spot`: a receptacle by category preference x area, a
   uniform point of its reachable front strip), a uniform yaw, z = top + bottom_offset + 2 mm. Only
   receptacles with ``min_headroom`` (0.6 m) free above the object's top are used: room for the
   elbow-up arm to come down on it and to lift it. That rules out shelf levels (in a sample of 111
   test tasks the privileged expert failed 24 of the 38 with a shelf source or destination, 2 of the
   73 without). A candidate is kept when it passes, cheapest first:

   (a) no contact deeper than ``overlap_tol`` with another object or structure, the others where an
   episode starts them (their kitchen placement, 2 mm above the surface);
   (c) visible: its centre is inside the head camera's frustum (horizon 30, 100 deg, margin 10 %, not
   behind the arm's start pose) of a reachable pose within ``view_distance`` whose robot touches no
   object, and ``mj_ray`` from the camera to it (robot groups excluded) first hits one of its geoms
   (:mod:`objdis.data.head_camera`);
   (d) graspable: :func:`objdis.data.grasp.grasp_hint` finds a base pose within ``grasp_distance``
   and an arm configuration whose magnet touches it;
   (b) stable: after ``settle_seconds`` of physics it moved < ``max_move``, tilts < ``max_tilt_deg``,
   is still on that receptacle and pushed nothing else.

Every random draw comes from ``numpy.random.default_rng([seed, scene, size code, category])`` and
every stored number is rounded (5 decimals) before it is checked, so the files are byte-identical
from the same settings on any machine, whatever the number of workers.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import mujoco
import numpy as np

from objdis.data import r5
from objdis.data.grasp import HEADINGS_DEG, grasp_hint
from objdis.data.head_camera import HeadCamera
from objdis.errors import FieldError, at_least, one_of, positive
from objdis.sim import objects as ob
from objdis.sim import robot as rb
from objdis.sim.kitchen import SIZES as KITCHEN_SIZES
from objdis.sim.kitchen import KitchenLayout, Receptacle
from objdis.sim.kitchen.floorplan import ROBOT_RADIUS
from objdis.sim.kitchen.placement import (
    DROP,
    MIN_HEADROOM,
    draw_spot,
    receptacle_choices,
    receptacle_weights,
    yaw_quat,
)
from objdis.sim.scene import load_scene
from objdis.sim.world import World

SIZE_CODE = {"full": 0, "tiny": 1}
FREE_RES = 0.05  # resolution of the free-region grid (base positions of the grasp search)
START_STREAM = 100  # the random stream of the start poses (the pools use the category's index)
PARK_OFFSET = 20.0  # the robot is parked this far outside the room while objects settle
VIEW_CLEARANCE = 0.05  # a viewing pose keeps this much more than the robot's and object's reach to it
PUSH_TOL = 1e-3  # another object that moved more than this while a candidate settled was pushed


@dataclass(frozen=True)
class KitchenSettings:
    """Everything a kitchen file depends on (stored in it; a file whose settings differ is regenerated)."""

    kitchen_size: str = "full"  # full | tiny (conf: ${env.kitchen_size}: the env must load the same)
    placements_per_category: int = 400  # pool size per category and kitchen (~9 min for all 30 kitchens on 2 cores)
    start_poses: int = 130  # start poses kept per kitchen (the original's ~130 per scene)
    seed: int = 0  # every draw of the generator and of the fixed sets derives from it
    grid: float = 0.25  # m, lattice of reachable poses (the original's THOR grid)
    horizon: float = 30.0  # deg, camera pitch of start poses (the original's 30 down)
    max_tries_factor: int = 8  # candidates tried per category: factor x placements (crowded kitchens stop short)
    min_tries: int = 300  # ... but at least this many (small pools in tiny configs)
    settle_seconds: float = 1.0  # s of physics before the stability check (the original's 1 s after placing)
    max_move: float = 0.01  # m, a stable placement moves less than this while settling
    max_tilt_deg: float = 15.0  # deg, ... and stays this upright
    overlap_tol: float = 0.001  # m, deepest contact allowed with another object or structure when placed
    view_distance: float = 2.5  # m, a placement must be visible from a reachable pose this close
    grasp_distance: float = 1.0  # m, radius of base positions searched for a pose that can grasp the object
    min_headroom: float = 0.6  # m free above an object's top on its receptacle: room to reach down and lift
    # (rules out shelf levels, which the privileged expert mostly failed on)

    def __post_init__(self):
        one_of(self, "kitchen_size", KITCHEN_SIZES)
        at_least(self, 1, "placements_per_category", "start_poses", "max_tries_factor", "min_tries")
        at_least(self, 0, "seed", "settle_seconds", "overlap_tol", "min_headroom")
        positive(self, "grid", "max_move", "max_tilt_deg", "view_distance", "grasp_distance")
        if not -90 <= self.horizon <= 90:
            raise FieldError("horizon", f"must be within +-90 deg, got {self.horizon}")

    def to_dict(self) -> dict:
        return asdict(self)


class KitchenGenerator:
    """Computes the reachable poses and placement pools of one kitchen."""

    def __init__(self, scene_id: int, settings: KitchenSettings):
        self.s = settings
        self.scene_id = scene_id
        self.scene = load_scene(scene_id, settings.kitchen_size)
        self.layout: KitchenLayout = self.scene.layout
        self.world = World(self.scene.fresh_model(), list(self.scene.object_names))
        self.world.reset()
        self.camera = HeadCamera.from_world(self.world, settings.horizon)
        free = self.layout.free_region(FREE_RES, ROBOT_RADIUS)
        origin = self.layout.room_bounds[0]
        ii, jj = np.nonzero(free)
        self.free = free
        self.free_xy = np.stack([origin[0] + (jj + 0.5) * FREE_RES, origin[1] + (ii + 0.5) * FREE_RES], 1)

    def rng(self, stream: int) -> np.random.Generator:
        return np.random.default_rng([self.s.seed, self.scene_id, SIZE_CODE[self.s.kitchen_size], stream])

    def _start_state(self, x: float, y: float, yaw_deg: float) -> rb.RobotState:
        yaw = math.radians(yaw_deg)
        return rb.RobotState(x, y, yaw, rb.ARM_START_HEIGHT, rb.ARM_START_HAND, self.s.horizon)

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
        """Indices into ``poses`` of the start poses: a seeded subset of those with no object near."""
        ok = np.flatnonzero(~near)
        n = min(self.s.start_poses, len(ok))
        if not n:
            return ok[np.zeros(0, int)]
        return ok[np.sort(self.rng(START_STREAM).choice(len(ok), size=n, replace=False))]

    # ------------------------------------------------------------------ checks
    def _prepare_rest(self) -> None:
        """Robot parked far outside the room; object poses at an episode's start (the kitchen's
        placements, 2 mm above their surfaces) and at rest (after 1 s of physics)."""
        (x0, y0), _ = self.layout.room_bounds
        w = self.world
        self._obj_q = w.object_qpos_indices().ravel()
        w.reset()
        self.start_qpos = w.data.qpos.copy()
        w.set_robot(self._start_state(x0 - PARK_OFFSET, y0 - PARK_OFFSET, 0.0))
        w.settle(1.0)
        self.rest_qpos = w.data.qpos.copy()
        self.rest_xpos = w.object_positions()

    def _restore(self) -> None:
        d = self.world.data
        d.qpos[:] = self.rest_qpos
        d.qvel[:] = 0.0
        mujoco.mj_forward(self.world.model, d)

    def _overlaps(self, i: int) -> bool:
        """(a) Contact deeper than overlap_tol between object i and another object or structure."""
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

    def _stable(self, i: int, rec: Receptacle, p0: np.ndarray, bottom: float) -> bool:
        """(b) After settle_seconds of physics object i is still where it was put, upright, on ``rec``,
        and nothing else moved (then everything is put back at rest)."""
        w, s = self.world, self.s
        w.settle(s.settle_seconds)
        xpos = w.object_positions()
        p1 = xpos[i]
        zaxis = w.data.xmat[w.object_body[i]].reshape(3, 3)[:, 2]
        others = np.delete(np.arange(len(xpos)), i)
        pushed = len(others) > 0 and bool(np.abs(xpos[others] - self.rest_xpos[others]).max() > PUSH_TOL)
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

    def pool(self, category: str, poses: np.ndarray, near: np.ndarray, cams,
             stats: dict | None = None) -> list[dict]:
        """The placement pool of ``category``; ``stats`` gets how many candidates each check rejected."""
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
            min_dist = self.camera.reach + inst.radius + VIEW_CLEARANCE
            vis = self.camera.sees(w, i, p, cams, poses, ~near, min_dist, s.view_distance)
            if vis is None:
                st["visible"] += 1
                continue
            top = pos[2] - DROP + inst.half_extents[2]
            grasp = grasp_hint(w, self.free_xy, i, p, top, s.horizon, s.grasp_distance)
            if grasp is None:
                st["grasp"] += 1
                continue
            if not self._stable(i, rec, p, inst.bottom_offset):
                st["stable"] += 1
                continue
            out.append({"position": list(pos), "quat": list(quat), "receptacle": rec.name,
                        "visible_from": vis, "grasp": grasp})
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
        horizon = float(self.s.horizon)
        return {
            "reachable_poses": [[r5(x), r5(y), float(yaw)] for x, y, yaw in poses],
            "start_poses": [[r5(poses[k, 0]), r5(poses[k, 1]), float(poses[k, 2]), horizon] for k in start],
            "pools": pools,
        }
