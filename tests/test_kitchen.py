"""Procedural kitchens: scene ids and splits, layouts (structure, receptacles, objects, walkway) and MJCF.

Every one of the 150 kitchens (30 task + 120 segmentation) and a few tiny ones is generated, compiled
and simulated for 1 s with a stand-in robot at the spawn point (about 0.15 s per kitchen).
"""

from __future__ import annotations

import functools
import hashlib
import math
import os
import subprocess
import sys
from collections import deque

import mujoco
import numpy as np
import pytest

from objdis.sim import objects as ob
from objdis.sim import scenes
from objdis.sim.kitchen import KitchenLayout, generate_kitchen
from objdis.sim.kitchen.draft import CH
from objdis.sim.kitchen_mjcf import kitchen_mjcf
from objdis.sim.world import mujoco_warnings

# The real robot lives in assets/robot.xml; these tests use a stand-in with the same three base joints.
STAND_IN_ROBOT = b"""<mujoco><worldbody>
  <body name="robot_base" pos="0 0 0">
    <joint name="base_x" type="slide" axis="1 0 0"/>
    <joint name="base_y" type="slide" axis="0 1 0"/>
    <joint name="base_yaw" type="hinge" axis="0 0 1"/>
    <geom name="robot_base_geom" type="cylinder" size="0.22 0.15" pos="0 0 0.17" contype="4" conaffinity="3"
          mass="30"/>
  </body>
</worldbody></mujoco>"""
ROBOT_RADIUS = 0.22
ALL_IDS = list(scenes.TASK_SCENES) + list(scenes.SEG_SCENES)
TINY_IDS = [1, 2, 21, 26, 1001, 1120]
CASES = [(i, "full") for i in ALL_IDS] + [(i, "tiny") for i in TINY_IDS]


@functools.cache
def layout_of(scene_id: int, size: str = "full") -> KitchenLayout:
    return generate_kitchen(scene_id, size)


def compile_layout(layout: KitchenLayout) -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_string(kitchen_mjcf(layout), {"robot.xml": STAND_IN_ROBOT})


# --------------------------------------------------------------------------- scene ids
def test_splits_are_the_papers():
    assert scenes.scenes_in("task", "train") == list(range(1, 21))
    assert scenes.scenes_in("task", "val") == list(range(21, 26))
    assert scenes.scenes_in("task", "test") == list(range(26, 31))
    assert scenes.scenes_in("seg", "train") == list(range(1001, 1081))
    assert scenes.scenes_in("seg", "val") == list(range(1081, 1101))
    assert scenes.scenes_in("seg", "test") == list(range(1101, 1121))
    splits = [scenes.scene_split(i) for i in (1, 20, 21, 25, 26, 30)]
    assert splits == ["train", "train", "val", "val", "test", "test"]
    assert [scenes.scene_kind(i) for i in (1, 30, 1001, 1120)] == ["task", "task", "seg", "seg"]
    assert len(scenes.TASK_SCENES) == 30 and len(scenes.SEG_SCENES) == 120


def test_seeds_fixed_and_disjoint():
    seeds = [scenes.scene_seed(i) for i in ALL_IDS]
    assert len(set(seeds)) == len(seeds)
    assert scenes.scene_seed(1) == 7_000_001 and scenes.scene_seed(1001) == 8_001_001
    held_out = {scenes.scene_seed(i) for i in ALL_IDS
                if scenes.scene_kind(i) == "task" and scenes.scene_split(i) != "train"}
    assert not held_out & {scenes.scene_seed(i) for i in scenes.SEG_SCENES}


@pytest.mark.parametrize("bad", [0, 31, 1000, 1121, -1, 1.5, "3", None, True])
def test_bad_scene_id_is_a_clear_value_error(bad):
    with pytest.raises(ValueError, match="valid ids: task: train 1-20") as e:
        scenes.check_scene_id(bad)
    assert "\n" not in str(e.value)
    with pytest.raises(ValueError):
        generate_kitchen(bad)
    with pytest.raises(ValueError):
        scenes.scene_split(bad)


def test_bad_size_or_split():
    with pytest.raises(ValueError, match="size"):
        generate_kitchen(1, "huge")
    with pytest.raises(ValueError):
        scenes.scenes_in("task", "dev")
    with pytest.raises(ValueError):
        scenes.scenes_in("kitchen", "train")


# --------------------------------------------------------------------------- compile + physics
@pytest.mark.parametrize("scene_id,size", CASES, ids=[f"{i}-{s}" for i, s in CASES])
def test_compiles_steps_and_objects_stay_put(scene_id, size):
    layout = layout_of(scene_id, size)
    model = compile_layout(layout)
    data = mujoco.MjData(model)
    for joint, value in zip(("base_x", "base_y", "base_yaw"), layout.agent_spawn, strict=True):
        data.qpos[model.jnt_qposadr[model.joint(joint).id]] = value
    mujoco.mj_forward(model, data)
    bodies = np.array([model.body(o.name).id for o in layout.objects])
    start = np.array([o.pos for o in layout.objects])
    half = None
    for _ in range(round(1.0 / model.opt.timestep)):
        mujoco.mj_step(model, data)
        if half is None and data.time >= 0.5 - 1e-9:
            half = data.xpos[bodies].copy()
    assert mujoco_warnings(data) == []
    end = data.xpos[bodies]
    late = np.linalg.norm(end - half, axis=1)
    total = np.linalg.norm(end - start, axis=1)
    names = [o.name for o in layout.objects]
    assert late.max() < 0.02, [(n, round(float(d), 3)) for n, d in zip(names, late, strict=True) if d >= 0.02]
    assert total.max() < 0.03, [(n, round(float(d), 3)) for n, d in zip(names, total, strict=True)
                                if d >= 0.03]
    # robot did not start inside anything: it has no contact with structure
    robot = model.body("robot_base").id
    for c in data.contact[: data.ncon]:
        assert robot not in (model.geom_bodyid[c.geom1], model.geom_bodyid[c.geom2])


def test_model_naming_and_static_structure():
    layout = layout_of(3)
    model = compile_layout(layout)
    for kind, n in (("geom", model.ngeom), ("body", model.nbody), ("joint", model.njnt),
                    ("light", model.nlight), ("camera", model.ncam)):
        obj = getattr(mujoco.mjtObj, f"mjOBJ_{kind.upper()}")
        names = [mujoco.mj_id2name(model, obj, i) for i in range(n)]
        assert all(names[1 if kind == "body" else 0:]), f"unnamed {kind}"
    robot = model.body("robot_base").id
    objects = {model.body(o.name).id for o in layout.objects}
    for b in range(1, model.nbody):  # only objects and the robot are bodies; structure sits in the world
        assert b in objects or model.body_rootid[b] == robot
    for o in layout.objects:
        j = model.body(o.name).jntadr[0]
        assert model.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE and model.joint(j).name == f"{o.name}_joint"
    structure_geoms = [model.geom(i).name for i in range(model.ngeom) if model.geom_bodyid[i] == 0]
    prefixes = {s.name for s in layout.structures}
    # every structure geom is named after its structure, except the merged visual meshes of plain boxes
    # and the ceiling
    assert all(g.rsplit("_", 1)[0] in prefixes or g.startswith("merged_") or g == "ceiling" for g in structure_geoms)
    assert any(g.startswith("merged_") for g in structure_geoms)
    assert 2 <= model.nlight <= 3 and not model.light_castshadow.any()
    assert model.vis.global_.offwidth == 640 and model.vis.quality.shadowsize == 0
    assert model.opt.timestep == 0.005 and model.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST


def test_topdown_camera_sees_the_whole_room():
    for sid in (1, 7, 1050):
        layout = layout_of(sid)
        model = compile_layout(layout)
        data = mujoco.MjData(model)
        mujoco.mj_forward(model, data)
        cam = model.camera("topdown").id
        pos, rot = data.cam_xpos[cam], data.cam_xmat[cam].reshape(3, 3)
        assert np.allclose(rot[:, 2], (0, 0, 1))  # looks straight down
        tan = math.tan(math.radians(model.cam_fovy[cam]) / 2)
        (x0, y0), (x1, y1) = layout.room_bounds
        for x in (x0 - 0.1, x1 + 0.1):
            for y in (y0 - 0.1, y1 + 0.1):
                for z in (0.0, layout.wall_height):
                    p = (np.array([x, y, z]) - pos) @ rot
                    assert abs(p[0]) / -p[2] <= tan and abs(p[1]) / -p[2] <= tan


# --------------------------------------------------------------------------- determinism
def test_same_id_same_xml_everywhere():
    xml = kitchen_mjcf(generate_kitchen(4))
    assert xml == kitchen_mjcf(generate_kitchen(4))
    code = ("import hashlib; from objdis.sim.kitchen import generate_kitchen; "
            "from objdis.sim.kitchen_mjcf import kitchen_mjcf; "
            "print(hashlib.sha256(kitchen_mjcf(generate_kitchen(4)).encode()).hexdigest())")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                         env={**os.environ, "PYTHONHASHSEED": "12345"}).stdout.strip()
    assert out == hashlib.sha256(xml.encode()).hexdigest()


def test_different_ids_different_kitchens():
    def body(sid, size="full"):
        return kitchen_mjcf(layout_of(sid, size)).split("\n", 1)[1]

    full = [body(i) for i in ALL_IDS]
    assert len(set(full)) == len(full)
    assert len({body(i, "tiny") for i in TINY_IDS}) == len(TINY_IDS)
    assert body(1, "tiny") != body(1)


# --------------------------------------------------------------------------- layout sanity
def _bfs(free: np.ndarray, start) -> np.ndarray:
    seen = np.zeros_like(free)
    q = deque([start])
    seen[start] = True
    while q:
        i, j = q.popleft()
        for a, b in ((i + 1, j), (i - 1, j), (i, j + 1), (i, j - 1)):
            if 0 <= a < free.shape[0] and 0 <= b < free.shape[1] and free[a, b] and not seen[a, b]:
                seen[a, b] = True
                q.append((a, b))
    return seen


def _seg_dist(p, a, b):
    ab = b - a
    u = np.clip(((p - a) @ ab) / (ab @ ab), 0, 1)
    return np.linalg.norm(p - (a + u[:, None] * ab), axis=1)


def _check_layout(layout: KitchenLayout):
    res = 0.05
    kinds = [s.kind for s in layout.structures]
    (x0, y0), (x1, y1) = layout.room_bounds
    w, d = x1 - x0, y1 - y0
    tiny = layout.size == "tiny"
    if tiny:
        assert 2.9 <= w <= 3.5 and 2.9 <= d <= 3.5
    else:
        assert 3.5 - 1e-9 <= min(w, d) and max(w, d) <= 7.0 + 1e-9 and w * d >= 14
        assert kinds.count("fridge") == 1 and 1 <= kinds.count("shelf") <= 2
        assert 1 <= kinds.count("table") + kinds.count("island") <= 2
    assert 1 <= kinds.count("counter") and kinds.count("sink") == 1 and kinds.count("stove") == 1
    n_chairs = kinds.count("chair")
    assert 2 <= n_chairs <= (2 if tiny else 7)
    # counters are 0.9 m high, 0.6 m deep (+ overhang); the sink is a real basin
    for s in layout.structures:
        if s.kind == "counter":
            tops = [b for b in s.boxes if b.material == "counter"]
            assert tops and all(abs(b.center[2] + b.half_size[2] - CH) < 1e-6 for b in tops)
        if s.kind == "sink":
            assert len([b for b in s.boxes if b.collide]) == 5
            top = max(b.center[2] + b.half_size[2] for b in s.boxes)
            assert abs(top - CH) < 1e-6
    recs = {r.name: r for r in layout.receptacles}
    wanted = {"countertop", "sink", "stove", "table"} | (set() if tiny else {"shelf"})
    assert {r.kind for r in recs.values()} >= wanted
    for r in recs.values():
        if r.kind in ("countertop", "stove"):
            assert abs(r.center[2] - CH) < 1e-6
        if r.kind == "sink":
            assert 0.15 <= CH - r.center[2] <= 0.25 and 0.45 <= 2 * r.half_size_xy[0] <= 0.6
        if r.kind == "shelf":
            assert 0.5 - 1e-6 <= r.center[2] <= 1.6 + 1e-6
    # objects: 12 task categories once each, distractors, all on receptacles, upright, not overlapping
    names = [o.name for o in layout.objects]
    assert len(set(names)) == len(names)
    task = [o for o in layout.objects if o.category in ob.CATEGORIES]
    assert sorted(o.name for o in task) == sorted(ob.CATEGORIES)
    assert all(o.name == o.category and o.instance_index in ob.SCENE_INSTANCES for o in task)
    distractors = [o for o in layout.objects if o.category not in ob.CATEGORIES]
    assert all(o.category in ob.DISTRACTOR_CATEGORIES and o.name.startswith(o.category + "_")
               for o in distractors)
    assert (2 <= len(distractors) <= 5) if tiny else (8 <= len(distractors) <= 20)
    info = []
    for o in layout.objects:
        inst = ob.instance(o.category, o.instance_index)
        r = recs[o.receptacle]
        assert r.contains(o.pos[:2], inst.radius), o.name
        assert abs(o.pos[2] - (r.center[2] + inst.bottom_offset + 0.002)) < 1e-6, o.name
        assert abs(o.quat[1]) < 1e-9 and abs(o.quat[2]) < 1e-9 and abs(np.linalg.norm(o.quat) - 1) < 1e-9
        assert 2 * inst.half_extents[2] < r.headroom, o.name
        if o.category in ob.CATEGORIES:  # graspable: in the front strip of a reachable edge
            p = np.array([o.pos[:2]])
            assert min(_seg_dist(p, a, b)[0] for a, b in r.front_edges()) <= r.reach_depth + 1e-9, o.name
        info.append((np.array(o.pos[:2]), inst.radius, r.center[2]))
    for i in range(len(info)):
        for j in range(i):
            if abs(info[i][2] - info[j][2]) < 0.3:
                assert np.linalg.norm(info[i][0] - info[j][0]) >= info[i][1] + info[j][1] + 0.02 - 1e-9
    # spawn: free by 0.35 m; every counter / table / shelf front reachable by the robot from there
    grid, origin = layout.occupancy(res, 0.35)
    x, y, yaw = layout.agent_spawn
    cell = (int((y - origin[1]) // res), int((x - origin[0]) // res))
    assert not grid[cell] and -math.pi <= yaw <= math.pi
    free = ~layout.occupancy(res, ROBOT_RADIUS)[0]
    reach = _bfs(free, cell)
    assert reach.sum() >= 0.95 * free.sum()  # one walkway: almost no free floor is cut off
    ii, jj = np.nonzero(reach)
    pts = np.stack([origin[0] + (jj + 0.5) * res, origin[1] + (ii + 0.5) * res], 1)
    for r in recs.values():
        assert r.fronts, r.name
        if r.kind in ("countertop", "table", "shelf"):
            for a, b in r.front_edges():
                assert _seg_dist(pts, a, b).min() <= 0.35, (layout.scene_id, r.name)


@pytest.mark.parametrize("size", ["full", "tiny"])
def test_layout_sanity(size):
    for sid in ALL_IDS if size == "full" else TINY_IDS:
        _check_layout(layout_of(sid, size))


def test_kitchens_vary():
    layouts = [layout_of(i) for i in ALL_IDS]
    areas = [(lo[1][0] - lo[0][0]) * (lo[1][1] - lo[0][1]) for lo in (lay.room_bounds for lay in layouts)]
    assert min(areas) < 20 and max(areas) > 34
    assert sum(len(lay.polygon) == 6 for lay in layouts) >= 10  # L-shaped rooms
    assert len({sum(s.kind == "counter" for s in lay.structures) for lay in layouts}) >= 3
    assert sum(any(s.kind == "island" for s in lay.structures) for lay in layouts) >= 20
    assert sum(any(s.kind == "table" for s in lay.structures) for lay in layouts) >= 20
    for slot in ("floor", "wall", "counter", "cabinet"):
        assert len({lay.palette[slot].rgb1 for lay in layouts}) >= 50
    assert len({lay.palette["floor"].finish for lay in layouts}) >= 3
    xml_lights = [kitchen_mjcf(layout_of(i)).count("<light ") for i in range(1, 31)]
    assert set(xml_lights) == {2, 3}


def test_occupancy_marks_structure():
    layout = layout_of(2)
    grid, origin = layout.occupancy(0.05)
    grown, _ = layout.occupancy(0.05, inflate=0.3)
    assert grid.shape == grown.shape and (grown >= grid).all() and grown.sum() > grid.sum()
    fridge = layout.structure("fridge").boxes[0]
    i, j = int((fridge.center[1] - origin[1]) // 0.05), int((fridge.center[0] - origin[0]) // 0.05)
    assert grid[i, j]
    (x0, y0), (x1, y1) = layout.room_bounds
    assert grid.shape == (math.ceil((y1 - y0) / 0.05 - 1e-9), math.ceil((x1 - x0) / 0.05 - 1e-9))
    assert not grid[grid.shape[0] // 2].all()  # a free walkway crosses the room


def test_topdown_render_smoke():
    layout = layout_of(1, "tiny")
    model = compile_layout(layout)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    try:
        renderer = mujoco.Renderer(model, 96, 96)
    except Exception as e:  # no GL on this machine
        pytest.skip(f"no offscreen rendering: {e}")
    renderer.update_scene(data, "topdown")
    img = renderer.render()
    renderer.close()
    assert img.std() > 10  # walls, floor, counters and objects, not a blank frame


def test_the_ceiling_closes_the_room_for_the_robot_only():
    """A visual-only slab on the walls' top: in the robot's group set, not in the top-down camera's."""
    from objdis.sim.mjcf_common import GROUP_CEILING

    layout = layout_of(3)
    model = compile_layout(layout)
    g = model.geom("ceiling")
    assert model.geom_contype[g.id] == 0 and model.geom_conaffinity[g.id] == 0
    assert model.geom_group[g.id] == GROUP_CEILING
    (x0, y0), (x1, y1) = layout.room_bounds
    bottom = model.geom_pos[g.id][2] - model.geom_size[g.id][2]
    assert abs(bottom - layout.wall_height) < 1e-6
    assert model.geom_size[g.id][0] * 2 > x1 - x0 and model.geom_size[g.id][1] * 2 > y1 - y0
