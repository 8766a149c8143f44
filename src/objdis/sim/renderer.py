"""Headless rendering of the head camera (and demo views) with MuJoCo's OpenGL renderer.

One OpenGL context per process, shared by every `Renderer` (each kitchen model gets its own
`MjrContext` on it: creating a GL context costs ~0.1 s on llvmpipe, a new MjrContext on a warm one
~0.01 s). RGB and depth come out of ONE render pass (colour and depth buffers read together);
instance segmentation is a second pass; the gripper-free RGB (for the segmenter, which must not see
the arm) a third, only when asked for. Shadows, reflections and the skybox are off: on a CPU
(llvmpipe) shadows cost ~10x. Scenes set `<quality offsamples="0"/>`: multisampling nearly doubles
the cost on a CPU and would blend segmentation id colours at object edges into wrong ids.

Forks: a process forked from one that has created a GL context deadlocks for good in
`mjr_makeContext` (llvmpipe's state is copied mid-use). Such a child gets a RuntimeError instead;
start render workers with the "spawn" context (`objdis.task.factory.vector_env` does).
"""

from __future__ import annotations

import atexit
import os

import mujoco
import numpy as np

from objdis.sim.mjcf_common import (
    GROUP_CEILING,
    GROUP_COLLISION,
    GROUP_ROBOT_ARM,
    GROUP_ROBOT_BODY,
    GROUP_WORLD,
)

ROBOT_SEG_ID = -1  # segmentation value of the robot's arm; 0 = background / structure; i+1 = object i

FORKED_GL_MESSAGE = (
    "cannot create an OpenGL context in process {pid}: it was forked from process {owner}, which has "
    "created one, and MuJoCo's context creation deadlocks in such a child. Create rendering envs in "
    "spawned processes: objdis.task.factory.vector_env(...), gymnasium.vector.AsyncVectorEnv(..., "
    "context='spawn') or multiprocessing.get_context('spawn')"
)


class _SharedGL:
    """The process's one GL context, created on first use, freed at exit by the process that made it."""

    owner_pid: int | None = None  # the process that created a GL context (inherited by forked children)
    context = None

    @classmethod
    def get(cls, width: int, height: int):
        pid = os.getpid()
        if cls.owner_pid is not None and cls.owner_pid != pid:
            raise RuntimeError(FORKED_GL_MESSAGE.format(pid=pid, owner=cls.owner_pid))
        if cls.context is None:
            cls.owner_pid = pid
            cls.context = _gl_context(width, height)
            atexit.register(cls.free)
        return cls.context

    @classmethod
    def free(cls) -> None:
        if cls.context is not None and cls.owner_pid == os.getpid():
            cls.context.free()
            cls.context = None


def _gl_context(width: int, height: int):
    """An offscreen GL context of the backend MUJOCO_GL names (egl by default), whatever was imported first."""
    backend = os.environ.get("MUJOCO_GL", "egl").lower()
    if backend == "egl":
        from mujoco.egl import GLContext
    elif backend == "osmesa":
        from mujoco.osmesa import GLContext
    else:
        GLContext = mujoco.GLContext
    return GLContext(width, height)


class Renderer:
    """Offscreen renderer for one MuJoCo model, on the process's shared GL context.

    `geom_instance` maps each model geom id to the value its pixels take in the segmentation image
    (`objdis.sim.segmentation.segmentation_ids`). Close it when done (its MjrContext holds ~8 MB of buffers
    and textures).
    """

    def __init__(self, model: mujoco.MjModel, width: int, height: int, geom_instance: np.ndarray):
        self.model = model
        self.width, self.height = int(width), int(height)
        buf_w, buf_h = model.vis.global_.offwidth, model.vis.global_.offheight
        if self.width > buf_w or self.height > buf_h:
            raise ValueError(f"render size {self.width}x{self.height} exceeds the model's offscreen buffer "
                             f"{buf_w}x{buf_h}")
        self._pid = os.getpid()
        self._gl = _SharedGL.get(buf_w, buf_h)
        self._gl.make_current()
        self._ctx = mujoco.MjrContext(model, mujoco.mjtFontScale.mjFONTSCALE_100)
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, self._ctx)
        self._ctx.readDepthMap = mujoco.mjtDepthMap.mjDEPTH_ZERONEAR
        self._scene = mujoco.MjvScene(model, maxgeom=max(1000, 2 * model.ngeom))
        self._cam = mujoco.MjvCamera()
        self._opt_ego = self._option(arm=True, body=False)
        self._opt_free = self._option(arm=False, body=False)
        self._opt_demo = self._option(arm=True, body=True, ceiling=False)  # cameras above the room
        self._geom_instance = np.asarray(geom_instance, dtype=np.int32)
        self._segmap: np.ndarray | None = None
        self._segmap_ngeom = -1
        self._rgb = np.empty((self.height, self.width, 3), np.uint8)
        self._depth = np.empty((self.height, self.width), np.float32)
        extent = model.stat.extent
        self._znear = float(model.vis.map.znear * extent)
        self._zfar = float(model.vis.map.zfar * extent)
        self.closed = False

    @staticmethod
    def _option(arm: bool, body: bool, ceiling: bool = True) -> mujoco.MjvOption:
        opt = mujoco.MjvOption()
        opt.geomgroup[:] = 0
        opt.geomgroup[GROUP_WORLD] = 1
        opt.geomgroup[GROUP_CEILING] = int(ceiling)
        opt.geomgroup[GROUP_ROBOT_ARM] = int(arm)
        opt.geomgroup[GROUP_ROBOT_BODY] = int(body)
        opt.geomgroup[GROUP_COLLISION] = 0
        opt.sitegroup[:] = 0
        return opt

    def _set_flags(self, segment: bool) -> None:
        f = self._scene.flags
        f[mujoco.mjtRndFlag.mjRND_SHADOW] = 0
        f[mujoco.mjtRndFlag.mjRND_REFLECTION] = 0
        f[mujoco.mjtRndFlag.mjRND_SKYBOX] = 0
        f[mujoco.mjtRndFlag.mjRND_FOG] = 0
        f[mujoco.mjtRndFlag.mjRND_HAZE] = 0
        f[mujoco.mjtRndFlag.mjRND_SEGMENT] = int(segment)
        f[mujoco.mjtRndFlag.mjRND_IDCOLOR] = int(segment)

    def _update(self, data: mujoco.MjData, camera: int | mujoco.MjvCamera, opt: mujoco.MjvOption) -> None:
        if isinstance(camera, mujoco.MjvCamera):
            cam = camera
        else:
            cam = self._cam
            cam.type = mujoco.mjtCamera.mjCAMERA_FIXED
            cam.fixedcamid = int(camera)
        mujoco.mjv_updateScene(self.model, data, opt, None, cam, mujoco.mjtCatBit.mjCAT_ALL, self._scene)

    def _activate(self) -> None:
        """Make the shared GL context current with this renderer's buffers bound (several renderers
        share the context, so every render call binds its own)."""
        if self.closed:
            raise RuntimeError("the renderer is closed")
        if os.getpid() != self._pid:
            raise RuntimeError(FORKED_GL_MESSAGE.format(pid=os.getpid(), owner=self._pid))
        self._gl.make_current()
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, self._ctx)

    def _rect(self, w: int, h: int) -> mujoco.MjrRect:
        return mujoco.MjrRect(0, 0, w, h)

    def _linear_depth(self, buf: np.ndarray) -> np.ndarray:
        """Window depth in [0, 1] (0 at the near plane) -> planar distance along the optical axis (m)."""
        n, f = self._znear, self._zfar
        z = (n * f) / (f - buf.astype(np.float64) * (f - n))
        return z.astype(np.float32)

    def render_ego(
        self,
        data: mujoco.MjData,
        camera: int | mujoco.MjvCamera,
        rgb: bool = True,
        depth: bool = True,
        segmentation: bool = True,
        gripper_free: bool = False,
        gripper_free_depth: bool = False,
    ) -> dict[str, np.ndarray]:
        """What a camera sees with the robot's body hidden (the head camera's id, or a free MjvCamera):
        rgb (H,W,3) uint8, depth (H,W) float32 m, segmentation (H,W) int32, rgb_gripper_free (H,W,3)
        uint8, depth_gripper_free (H,W) float32 m (the arm hidden too: read from the same pass as
        rgb_gripper_free). Each returned array is a fresh copy."""
        out: dict[str, np.ndarray] = {}
        rect = self._rect(self.width, self.height)
        self._activate()
        if rgb or depth:
            self._update(data, camera, self._opt_ego)
            self._set_flags(segment=False)
            mujoco.mjr_render(rect, self._scene, self._ctx)
            mujoco.mjr_readPixels(self._rgb if rgb else None, self._depth if depth else None, rect, self._ctx)
            if rgb:
                out["rgb"] = np.flipud(self._rgb).copy()
            if depth:
                out["depth"] = self._linear_depth(np.flipud(self._depth))
        if segmentation:
            if not (rgb or depth):
                self._update(data, camera, self._opt_ego)
            self._set_flags(segment=True)
            mujoco.mjr_render(rect, self._scene, self._ctx)
            mujoco.mjr_readPixels(self._rgb, None, rect, self._ctx)
            out["segmentation"] = self._decode_segmentation(np.flipud(self._rgb))
        if gripper_free or gripper_free_depth:
            self._update(data, camera, self._opt_free)
            self._set_flags(segment=False)
            mujoco.mjr_render(rect, self._scene, self._ctx)
            mujoco.mjr_readPixels(self._rgb, self._depth if gripper_free_depth else None, rect, self._ctx)
            if gripper_free:
                out["rgb_gripper_free"] = np.flipud(self._rgb).copy()
            if gripper_free_depth:
                out["depth_gripper_free"] = self._linear_depth(np.flipud(self._depth))
        return out

    def _decode_segmentation(self, img: np.ndarray) -> np.ndarray:
        scn = self._scene
        if self._segmap is None or self._segmap_ngeom != scn.ngeom:
            # segid colour = index of the geom in the scene + 1; map it to our instance values once
            # per scene layout (the layout only changes when the set of drawn geoms does).
            table = np.zeros(scn.ngeom + 2, dtype=np.int32)
            for k in range(scn.ngeom):
                g = scn.geoms[k]
                if g.objtype == mujoco.mjtObj.mjOBJ_GEOM and g.segid >= 0:
                    table[g.segid + 1] = self._geom_instance[g.objid]
            self._segmap, self._segmap_ngeom = table, scn.ngeom
        ids = img[..., 0].astype(np.int32) | (img[..., 1].astype(np.int32) << 8) | (img[..., 2].astype(np.int32) << 16)
        np.clip(ids, 0, len(self._segmap) - 1, out=ids)
        return self._segmap[ids]

    def render_view(self, data: mujoco.MjData, camera: int | mujoco.MjvCamera, width: int, height: int) -> np.ndarray:
        """A demo picture (robot body visible) from a fixed camera id or a free MjvCamera."""
        w = min(int(width), self.model.vis.global_.offwidth)
        h = min(int(height), self.model.vis.global_.offheight)
        self._activate()
        self._update(data, camera, self._opt_demo)
        self._set_flags(segment=False)
        rect = self._rect(w, h)
        mujoco.mjr_render(rect, self._scene, self._ctx)
        buf = np.empty((h, w, 3), np.uint8)
        mujoco.mjr_readPixels(buf, None, rect, self._ctx)
        return np.flipud(buf).copy()

    def render_segmentation(self, data: mujoco.MjData, camera: int | mujoco.MjvCamera) -> np.ndarray:
        """Instance segmentation (H, W) int32 from a fixed camera id or a free MjvCamera: the same pass
        (arm shown, robot body hidden) as render_ego's."""
        return self.render_ego(data, camera, rgb=False, depth=False, segmentation=True)["segmentation"]

    def close(self) -> None:
        """Free this renderer's MjrContext (the shared GL context stays for the next renderer). In a
        forked child the inherited buffers belong to the parent: they are dropped, not freed."""
        if self.closed:
            return
        self.closed = True
        ctx, self._ctx, self._gl = self._ctx, None, None
        if os.getpid() == self._pid and _SharedGL.context is not None:
            _SharedGL.context.make_current()
            ctx.free()

    def __del__(self):
        # Closing explicitly is the contract; this is a safety net for interactive use.
        if not getattr(self, "closed", True):
            try:
                self.close()
            except Exception:
                pass
