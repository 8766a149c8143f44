"""The head camera as geometry: its pose in the base frame (read from the compiled robot), the image
region the arm covers in its start pose, its world frames for many base poses at once, and the
visibility check of a placement (frustum, not behind the arm, first ray hit on the object).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from objdis.sim import robot as rb
from objdis.sim.mjcf_common import GROUP_ROBOT_ARM, GROUP_WORLD
from objdis.sim.world import World

ARM_MARGIN = 0.01  # the arm's geoms grown by this much in the image
FRUSTUM_MARGIN = 0.9  # a visible point lies within this share of the half-fov on both axes
MIN_DEPTH = 0.1  # ... and at least this far in front of the camera
RAYS_PER_POINT = 60  # nearest candidate poses whose line of sight is cast


def geom_points(m: mujoco.MjModel, d: mujoco.MjData, g: int) -> tuple[list[np.ndarray], float]:
    """World points and a radius whose spheres cover geom g: capsule / cylinder ends, box corners, or the
    centre and bounding radius of anything else."""
    size, kind = m.geom_size[g], int(m.geom_type[g])
    if kind in (int(mujoco.mjtGeom.mjGEOM_CAPSULE), int(mujoco.mjtGeom.mjGEOM_CYLINDER)):
        local, r = [(0, 0, -size[1]), (0, 0, size[1])], float(size[0])
    elif kind == int(mujoco.mjtGeom.mjGEOM_BOX):
        local = [(a * size[0], b * size[1], c * size[2]) for a in (-1, 1) for b in (-1, 1) for c in (-1, 1)]
        r = 0.0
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

    @property
    def tan_half(self) -> float:
        return math.tan(math.radians(rb.CAMERA_FOVY_DEG) / 2)

    @classmethod
    def from_world(cls, world: World, horizon: float) -> HeadCamera:
        """Measured in ``world`` with the robot in its start pose at the origin (the world is reset after)."""
        m, d = world.model, world.data
        world.set_robot(rb.RobotState(0.0, 0.0, 0.0, rb.ARM_START_HEIGHT, rb.ARM_START_HAND, horizon))
        pos = d.cam_xpos[world.camera_id].copy()
        rot = d.cam_xmat[world.camera_id].reshape(3, 3).copy()
        tan_half = math.tan(math.radians(rb.CAMERA_FOVY_DEG) / 2)
        robot = [g for g in range(m.ngeom) if m.body_rootid[m.geom_bodyid[g]] == world.robot_root]
        # every drawn arm geom of the start pose, as spheres along it, each grown by 1 cm in the image
        xs, ys = [], []
        for g in (g for g in robot if m.geom_group[g] == GROUP_ROBOT_ARM):
            pts, r = geom_points(m, d, g)
            for p in pts:
                c = rot.T @ (p - pos)  # camera frame: x right, y up, -z forward
                depth = -c[2]
                if depth <= 0.02:
                    continue
                for sx, sy in ((-1, -1), (-1, 1), (1, -1), (1, 1)):
                    xs.append((c[0] + sx * (r + ARM_MARGIN)) / depth / tan_half)
                    ys.append((c[1] + sy * (r + ARM_MARGIN)) / depth / tan_half)
        box = (min(xs), min(ys), max(xs), max(ys)) if xs else (0.0, 0.0, 0.0, 0.0)
        body = [g for g in robot if m.geom_contype[g]]
        covers = [geom_points(m, d, g) for g in body]
        reach = max(float(np.hypot(*p[:2])) + r for pts, r in covers for p in pts)
        world.reset()
        return cls(pos, rot, box, reach)

    def frames(self, poses: np.ndarray) -> tuple[np.ndarray, ...]:
        """World camera position, forward, right and up axes (each (n, 3)) for base poses
        (n, 3: x, y, yaw deg)."""
        yaw = np.radians(poses[:, 2])
        c, s = np.cos(yaw), np.sin(yaw)
        zero, one = np.zeros_like(c), np.ones_like(c)
        rows = (np.stack([c, -s, zero], -1), np.stack([s, c, zero], -1), np.stack([zero, zero, one], -1))
        R = np.stack(rows, 1)
        base = np.stack([poses[:, 0], poses[:, 1], zero], 1)
        pos = base + R @ self.pos
        right, up, back = (R @ self.rot[:, k] for k in range(3))
        return pos, -back, right, up

    def sees(self, world: World, i: int, p: np.ndarray, cams: tuple[np.ndarray, ...], poses: np.ndarray,
             clear: np.ndarray, min_dist: float, max_dist: float) -> int | None:
        """Index of a pose (of ``poses``, with camera frames ``cams``) whose camera sees point p of object i:
        inside the frustum, not behind the arm's start pose, and the first thing ``mj_ray`` from the camera
        hits (robot groups excluded) is one of the object's geoms. Only poses in ``clear`` (no object near
        the robot) ``min_dist``..``max_dist`` from p; the nearest first."""
        horiz = np.hypot(poses[:, 0] - p[0], poses[:, 1] - p[1])
        pos, fwd, right, up = cams
        d = p[None, :] - pos
        f = np.einsum("ij,ij->i", d, fwd)
        x = np.einsum("ij,ij->i", d, right) / np.maximum(f, 1e-9) / self.tan_half
        y = np.einsum("ij,ij->i", d, up) / np.maximum(f, 1e-9) / self.tan_half
        ok = clear & (horiz >= min_dist) & (horiz <= max_dist) & (f > MIN_DEPTH)
        ok &= (np.abs(x) <= FRUSTUM_MARGIN) & (np.abs(y) <= FRUSTUM_MARGIN)
        ax0, ay0, ax1, ay1 = self.arm_box
        ok &= ~((x >= ax0) & (x <= ax1) & (y >= ay0) & (y <= ay1))  # hidden behind the arm's start pose
        cand = np.flatnonzero(ok)
        if len(cand) == 0:
            return None
        cand = cand[np.argsort(horiz[cand], kind="stable")]
        body = world.object_body[i]
        m, dd = world.model, world.data
        groups = np.zeros(6, np.uint8)
        groups[GROUP_WORLD] = 1  # rays see structure, decor and objects, never the robot
        hit = np.zeros(1, np.int32)
        for k in cand[:RAYS_PER_POINT]:
            mujoco.mj_ray(m, dd, pos[k], p - pos[k], groups, 1, -1, hit)
            gid = int(hit[0])
            if gid >= 0 and m.geom_bodyid[gid] == body:
                return int(k)
        return None
