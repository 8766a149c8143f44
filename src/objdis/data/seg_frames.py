"""Rendering the segmentation frames (`objdis gen-dataset dataset=seg`): gripper-free head-camera frames
of the segmentation kitchens (ids 1001-1120, never a task kitchen) with the instance mask of every task
category in view. :mod:`objdis.perception.seg_data` reads them.

One kitchen is one job (one shard). Its frames come in ``layouts`` rounds; each round:

1. **Placements.** Every loose object (the 12 task objects and the clutter) is moved with probability
   ``move_share`` to a uniform spot of a receptacle its category may stand on (any receptacle, shelves
   included, front strip or not), drawn as the kitchen draws its own; a spot within the object's radius
   of another object on the same surface is skipped (the object stays). The robot is parked outside the
   room while 1 s of physics settles them: what falls over stays fallen.
2. **Views.** ``aimed_share`` of the frames look at a random task object from ``distance`` (0.6-3 m),
   the heading pointing at it +- ``aim_jitter_deg``; the rest from a random free spot with a random
   heading. The robot's base must fit there (``World.check_state``); the camera's pitch is the
   dataset's ``horizon`` (the env's 30 deg down).
3. **Look, per frame.** Each light's diffuse colour scaled by U(0.4, 1.4) per channel, its position
   moved +- 1 m; the headlight's ambient U(0.05, 0.45) and diffuse U(0.1, 0.5); every structure
   material's colour multiplied by U(0.6, 1.25) per channel and, with probability 0.3, its texture
   swapped for another of the kitchen's. Objects keep their own colours (a query must match them).

The frame is rendered without the robot (the segmenter's gripper-free view): RGB and one label per
pixel: 0 nothing, 1 + CATEGORIES.index(c) for task category c (one instance of each per kitchen); with
``depth`` (beyond the paper: a segmenter's fourth scene channel) also its planar depth in millimetres, from
the same pass (the frames are the same with it or without: rendering depth draws no random number).

Folder (format "objdis-seg", version 1): ``shards/<scene>.npz`` (``rgb`` (N, S, S, 3) uint8, ``labels``
(N, S, S) uint8, with ``depth`` also ``depth`` (N, S, S) uint16 mm; compressed), ``shards/<scene>.json``
(settings, fingerprint, per frame: pose, round, the pixel count of each category in view) and ``manifest.json``
(format, version, settings, the kitchens of each split, counts). A shard whose settings or kitchen changed is
remade; others are kept.
"""

from __future__ import annotations

import hashlib
import io
import json
import math
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import mujoco
import numpy as np
from tqdm import tqdm

from objdis.data import r5
from objdis.errors import FieldError, at_least, between, one_of
from objdis.parallel import run_jobs
from objdis.runs import atomic_write_bytes, atomic_write_text
from objdis.sim import objects as ob
from objdis.sim import robot as rb
from objdis.sim import scenes
from objdis.sim.kitchen import SIZES as KITCHEN_SIZES
from objdis.sim.kitchen.floorplan import ROBOT_RADIUS
from objdis.sim.kitchen.placement import DROP, draw_spot, receptacle_choices, receptacle_weights, yaw_quat
from objdis.sim.renderer import Renderer
from objdis.sim.scene import load_scene
from objdis.sim.world import World

FORMAT = "objdis-seg"
VERSION = 1
GENERATOR_REVISION = 1  # bump when a change here changes the frames (resume then remakes them)
FREE_RES = 0.05
PARK = 20.0
LEVEL_APART = 0.05  # two spots on surfaces this far apart in height never collide
CLUTTER_WEIGHTS = {"countertop": 2, "table": 1.5, "shelf": 2, "sink": 0.5, "stove": 0.3}


@dataclass(frozen=True)
class SegSettings:
    """Everything a shard depends on (stored in it; a shard made with other settings is remade)."""

    kitchen_size: str = "full"  # full | tiny (conf: ${env.kitchen_size})
    frames_per_kitchen: tuple[int, int, int] = (40, 10, 20)  # train, val, test kitchens (conf/dataset/seg.yaml's
    # are the paper's scale)
    layouts: int = 4  # placement rounds per kitchen (objects moved and settled again each round)
    size: int = 224  # px of a frame (the estimator's and the segmenter's 224)
    horizon: float = 30.0  # deg, camera pitch (the env's)
    move_share: float = 0.7  # share of the objects moved in each round
    aimed_share: float = 0.75  # share of frames looking at a random task object (the rest: random spot and heading)
    distance: tuple[float, float] = (0.6, 3.0)  # m, camera distance of an aimed frame to its object
    aim_jitter_deg: float = 25.0  # deg, heading error of an aimed frame
    settle_seconds: float = 1.0  # s of physics after each round's placements (what falls over stays fallen)
    seed: int = 0
    depth: bool = False  # also each frame's depth (mm): the data of a segmenter with segmenter.depth_input

    def __post_init__(self):
        one_of(self, "kitchen_size", KITCHEN_SIZES)
        at_least(self, 1, "layouts")
        at_least(self, 0, "seed", "settle_seconds", "aim_jitter_deg")
        if len(self.frames_per_kitchen) != 3 or min(self.frames_per_kitchen) < 0:
            raise FieldError("frames_per_kitchen",
                             f"must be [train, val, test] counts >= 0, got {list(self.frames_per_kitchen)}")
        if not 32 <= self.size <= 640 or self.size % 32:
            raise FieldError("size",
                             f"must be a multiple of 32 in 32..640 px (the segmenter's stride), got {self.size}")
        between(self, 0, 1, "move_share", "aimed_share")
        if not 0 < self.distance[0] <= self.distance[1]:
            raise FieldError("distance", f"must be [near, far] with 0 < near <= far, got {list(self.distance)}")

    def frames_for(self, scene_id: int) -> int:
        return self.frames_per_kitchen[scenes.SPLITS.index(scenes.scene_split(scene_id))]

    def to_dict(self) -> dict:
        d = asdict(self)
        d["frames_per_kitchen"], d["distance"] = list(self.frames_per_kitchen), list(self.distance)
        if not self.depth:  # the settings of shards made before the option: they stay current
            del d["depth"]
        return d


def shard_paths(root: str | Path, scene_id: int) -> tuple[Path, Path]:
    """(frames .npz, index .json) of a kitchen's shard."""
    base = Path(root) / "shards" / str(int(scene_id))
    return base.with_suffix(".npz"), base.with_suffix(".json")


def fingerprint(scene_id: int, settings: SegSettings) -> str:
    """sha256 of the kitchen's MJCF, the generator revision and the settings."""
    scene = load_scene(scene_id, settings.kitchen_size, offscreen=max(640, settings.size))
    h = hashlib.sha256(f"{FORMAT}:{GENERATOR_REVISION}\n".encode())
    h.update(scene.xml.encode())
    h.update(json.dumps(settings.to_dict(), sort_keys=True).encode())
    return h.hexdigest()


class SegKitchen:
    """One segmentation kitchen being photographed: placements, looks and views drawn from its own rng."""

    def __init__(self, scene_id: int, s: SegSettings):
        self.s, self.scene_id = s, scene_id
        self.scene = load_scene(scene_id, s.kitchen_size, offscreen=max(640, s.size))
        self.layout = self.scene.layout
        self.world = World(self.scene.fresh_model(), list(self.scene.object_names))
        self.world.reset()
        self.rng = np.random.default_rng([s.seed, scene_id, 5151])
        m = self.world.model
        self.label_of = np.zeros(len(self.scene.object_names) + 1, np.uint8)  # seg value -> label
        for i, name in enumerate(self.scene.object_names):
            cat = self.layout.object(name).category
            if cat in ob.CATEGORIES:
                self.label_of[i + 1] = 1 + ob.CATEGORIES.index(cat)
        self.structure_mats = [i for i in range(m.nmat) if m.mat(i).name.startswith("mat_")]
        self.structure_tex = sorted({int(t) for i in self.structure_mats if (t := m.mat_texid[i, 1]) >= 0})
        self.look0 = (m.light_diffuse.copy(), m.light_pos.copy(), m.mat_rgba.copy(), m.mat_texid.copy(),
                      m.vis.headlight.ambient.copy(), m.vis.headlight.diffuse.copy())
        free = self.layout.free_region(FREE_RES, ROBOT_RADIUS)
        ii, jj = np.nonzero(free)
        o = self.layout.room_bounds[0]
        self.free_xy = np.stack([o[0] + (jj + 0.5) * FREE_RES, o[1] + (ii + 0.5) * FREE_RES], 1)
        self.renderer = Renderer(m, s.size, s.size, self.scene.geom_instance)

    def close(self) -> None:
        self.renderer.close()

    # ------------------------------------------------------------------ placements
    def shuffle_objects(self) -> None:
        w, rng, lay = self.world, self.rng, self.layout
        (x0, y0), _ = lay.room_bounds
        w.set_robot(rb.RobotState(x0 - PARK, y0 - PARK, 0.0, rb.ARM_START_HEIGHT, rb.ARM_START_HAND, self.s.horizon))
        pos = w.object_positions()
        radius = []
        for name in self.scene.object_names:
            o = lay.object(name)
            radius.append(ob.instance(o.category, o.instance_index).radius)
        for i in rng.permutation(len(self.scene.object_names)):
            if rng.random() >= self.s.move_share:
                continue
            o = lay.object(self.scene.object_names[i])
            inst = ob.instance(o.category, o.instance_index)
            weights = receptacle_weights(o.category) if o.category in ob.CATEGORIES else CLUTTER_WEIGHTS
            recs, p = receptacle_choices(lay.receptacles, inst, weights, front_only=False)
            if not recs:
                continue
            rec, xy = draw_spot(rng, recs, p, inst, front_only=False)
            z = rec.center[2] + inst.bottom_offset + DROP
            others = np.delete(np.arange(len(pos)), i)
            gap = np.hypot(pos[others, 0] - xy[0], pos[others, 1] - xy[1]) - np.asarray(radius)[others] - inst.radius
            if ((gap < 0.01) & (np.abs(pos[others, 2] - z) < LEVEL_APART + 0.3)).any():
                continue
            w.place_object(o.name, (float(xy[0]), float(xy[1]), z), yaw_quat(float(rng.uniform(-math.pi, math.pi))))
            pos[i] = (xy[0], xy[1], z)
        w.data.qvel[:] = 0.0
        mujoco.mj_forward(w.model, w.data)
        w.settle(self.s.settle_seconds)

    # ------------------------------------------------------------------ looks and views
    def randomise_look(self) -> None:
        m, rng = self.world.model, self.rng
        diffuse, lpos, rgba, texid, amb, dif = self.look0
        m.light_diffuse[:] = diffuse * rng.uniform(0.4, 1.4, diffuse.shape)
        m.light_pos[:] = lpos + np.c_[rng.uniform(-1, 1, (len(lpos), 2)), np.zeros(len(lpos))]
        m.vis.headlight.ambient[:] = rng.uniform(0.05, 0.45)
        m.vis.headlight.diffuse[:] = rng.uniform(0.1, 0.5)
        m.mat_rgba[:] = rgba
        m.mat_texid[:] = texid
        for i in self.structure_mats:
            m.mat_rgba[i, :3] = np.clip(rgba[i, :3] * rng.uniform(0.6, 1.25, 3), 0, 1)
            if texid[i, 1] >= 0 and self.structure_tex and rng.random() < 0.3:
                m.mat_texid[i, 1] = self.structure_tex[int(rng.integers(len(self.structure_tex)))]

    def view_pose(self) -> rb.RobotState | None:
        rng, s, w = self.rng, self.s, self.world
        targets = [i for i, v in enumerate(self.label_of[1:]) if v]
        for _ in range(50):
            if rng.random() < s.aimed_share:
                p = w.object_positions()[targets[int(rng.integers(len(targets)))]]
                d = np.hypot(self.free_xy[:, 0] - p[0], self.free_xy[:, 1] - p[1])
                ok = np.flatnonzero((d >= s.distance[0]) & (d <= s.distance[1]))
                if not len(ok):
                    continue
                x, y = self.free_xy[ok[int(rng.integers(len(ok)))]]
                yaw = math.atan2(p[1] - y, p[0] - x) + math.radians(rng.uniform(-s.aim_jitter_deg, s.aim_jitter_deg))
            else:
                x, y = self.free_xy[int(rng.integers(len(self.free_xy)))]
                yaw = float(rng.uniform(-math.pi, math.pi))
            state = rb.RobotState(r5(x), r5(y), rb.wrap_yaw(yaw), rb.ARM_START_HEIGHT, rb.ARM_START_HAND, s.horizon)
            hits, _ = w.check_state(state)
            if not hits:
                return state
        return None

    def frames(self, n: int) -> tuple[np.ndarray, np.ndarray, list[dict]]:
        """n frames: rgb (n, S, S, 3), labels (n, S, S), and their index entries."""
        s = self.s
        rgb = np.zeros((n, s.size, s.size, 3), np.uint8)
        labels = np.zeros((n, s.size, s.size), np.uint8)
        depth = np.zeros((n, s.size, s.size) if s.depth else (0, s.size, s.size), np.uint16)
        index: list[dict] = []
        rounds = np.minimum(np.arange(n) * s.layouts // max(n, 1), s.layouts - 1)
        k = 0
        for r in range(s.layouts):
            todo = int((rounds == r).sum())
            if not todo:
                continue
            self.shuffle_objects()
            rest = self.world.data.qpos.copy()
            made = 0
            while made < todo:
                state = self.view_pose()
                if state is None:
                    break
                self.world.data.qpos[:] = rest
                self.world.set_robot(state)
                self.randomise_look()
                out = self.renderer.render_ego(self.world.data, self.world.camera_id, rgb=False, depth=False,
                                               segmentation=True, gripper_free=True, gripper_free_depth=s.depth)
                seg = np.clip(out["segmentation"], 0, len(self.label_of) - 1)
                lab = self.label_of[seg]
                rgb[k], labels[k] = out["rgb_gripper_free"], lab
                if s.depth:
                    depth[k] = depth_mm(out["depth_gripper_free"])
                counts = np.bincount(lab.ravel(), minlength=len(ob.CATEGORIES) + 1)
                index.append({"round": r, "pose": [r5(state.x), r5(state.y), r5(math.degrees(state.yaw)), s.horizon],
                              "pixels": {c: int(counts[j + 1]) for j, c in enumerate(ob.CATEGORIES) if counts[j + 1]}})
                k += 1
                made += 1
        return rgb[:k], labels[:k], depth[:k], index


def depth_mm(depth_m: np.ndarray) -> np.ndarray:
    """(H, W) float metres -> uint16 millimetres (65.5 m at most; the kitchens' far plane is 20 m)."""
    return np.clip(np.rint(depth_m * 1000.0), 0, np.iinfo(np.uint16).max).astype(np.uint16)


def shard_is_current(root: Path, scene_id: int, settings: SegSettings) -> bool:
    npz, meta = shard_paths(root, scene_id)
    if not (npz.is_file() and meta.is_file()):
        return False
    try:
        d = json.loads(meta.read_text())
    except (OSError, json.JSONDecodeError):
        return False
    return (d.get("format") == FORMAT and d.get("version") == VERSION and d.get("scene") == scene_id
            and d.get("settings") == settings.to_dict() and d.get("fingerprint") == fingerprint(scene_id, settings)
            and d.get("sha256") == hashlib.sha256(npz.read_bytes()).hexdigest())


def _shard_job(args: tuple[int, dict, str]) -> int:
    """Worker: photograph one kitchen and write its shard (the .npz first, then its index)."""
    scene_id, settings, out = args
    s = SegSettings(**{k: tuple(v) if isinstance(v, list) else v for k, v in settings.items()})
    kitchen = SegKitchen(scene_id, s)
    try:
        rgb, labels, depth, index = kitchen.frames(s.frames_for(scene_id))
    finally:
        kitchen.close()
    buf = io.BytesIO()
    np.savez_compressed(buf, rgb=rgb, labels=labels, **({"depth": depth} if s.depth else {}))
    data = buf.getvalue()
    npz, meta = shard_paths(out, scene_id)
    atomic_write_bytes(npz, data)
    doc = {"format": FORMAT, "version": VERSION, "scene": scene_id, "settings": s.to_dict(),
           "fingerprint": fingerprint(scene_id, s), "sha256": hashlib.sha256(data).hexdigest(),
           "categories": list(ob.CATEGORIES), "frames": index}
    atomic_write_text(meta, json.dumps(doc, sort_keys=True) + "\n")
    return scene_id


@dataclass
class SegReport:
    out: Path
    kitchens: list[int]
    generated: list[int]
    skipped: list[int]
    manifest: dict
    seconds: float


def generate_seg_dataset(out: str | Path, kitchens: list[int], settings: SegSettings, workers: int = 2,
                         progress: bool = True) -> SegReport:
    """Write (or bring up to date) the segmentation frames of ``kitchens`` at ``out``, then the manifest."""
    t0 = time.perf_counter()
    out = Path(out)
    kitchens = sorted(set(int(k) for k in kitchens))
    todo = [k for k in kitchens if not shard_is_current(out, k, settings)]
    skipped = [k for k in kitchens if k not in todo]
    jobs = [(k, settings.to_dict(), str(out)) for k in todo]
    bar = tqdm(total=len(kitchens), initial=len(skipped), desc="seg kitchens", unit="kitchen", disable=not progress)
    run_jobs(_shard_job, jobs, workers, lambda _: bar.update(1))
    bar.close()
    splits: dict[str, list[int]] = {sp: [] for sp in scenes.SPLITS}
    counts: dict = {sp: {"frames": 0, "masks": {c: 0 for c in ob.CATEGORIES}} for sp in scenes.SPLITS}
    files = {}
    for k in kitchens:
        sp = scenes.scene_split(k)
        splits[sp].append(k)
        npz, meta = shard_paths(out, k)
        d = json.loads(meta.read_text())
        files[f"shards/{k}.npz"] = d["sha256"]
        counts[sp]["frames"] += len(d["frames"])
        for f in d["frames"]:
            for c in f["pixels"]:
                counts[sp]["masks"][c] += 1
    manifest = {"format": FORMAT, "version": VERSION, "settings": settings.to_dict(), "splits": splits,
                "files": files, "counts": counts, "categories": list(ob.CATEGORIES)}
    atomic_write_text(out / "manifest.json", json.dumps(manifest, sort_keys=True, indent=1) + "\n")
    return SegReport(out, kitchens, todo, skipped, manifest, time.perf_counter() - t0)
