"""Layer 3: the render-speed measure (plain boxes merged into meshes) changes nothing a sensor sees."""

from __future__ import annotations

import math

import numpy as np

from objdis.sim import robot as rb
from objdis.sim.compile import compile_xml
from objdis.sim.kitchen import generate_kitchen
from objdis.sim.kitchen_mjcf import kitchen_mjcf
from objdis.sim.renderer import Renderer
from objdis.sim.world import World


def frames(layout, merge: bool):
    m = compile_xml(kitchen_mjcf(layout, merge_plain=merge))
    names = [o.name for o in layout.objects]
    w = World(m, names)
    w.reset()
    x, y, _ = layout.agent_spawn
    cx, cy = layout.center
    w.set_robot(rb.RobotState(x, y, math.atan2(cy - y, cx - x), rb.ARM_START_HEIGHT, rb.ARM_START_HAND, 30.0))
    table = np.zeros(m.ngeom, np.int32)
    for i, n in enumerate(names):
        table[m.geom_bodyid == m.body(n).id] = i + 1
    r = Renderer(m, 96, 96, table)
    try:
        return r.render_ego(w.data, w.camera_id), m.ngeom
    finally:
        r.close()


def test_merged_meshes_render_the_same_depth_and_segmentation():
    layout = generate_kitchen(12)
    a, n_sep = frames(layout, merge=False)
    b, n_merged = frames(layout, merge=True)
    assert n_merged < 0.8 * n_sep
    # the same surfaces at the same depth (a handful of edge pixels may rasterise differently)
    assert (np.abs(a["depth"] - b["depth"]) > 2e-3).mean() < 0.002
    assert (a["segmentation"] == b["segmentation"]).mean() > 0.999
    assert np.abs(a["rgb"].astype(int) - b["rgb"]).mean() < 6.0


def test_the_head_camera_sees_the_ceiling_and_the_top_down_camera_does_not():
    """Looking up in a kitchen: depth stops at the ceiling (2.5 m), never the void; the top-down
    camera above the room still sees the floor."""
    import mujoco

    from objdis.sim.scene import load_scene

    scene = load_scene(3, "tiny")
    w = World(scene.fresh_model(), list(scene.object_names))
    w.reset()
    r = Renderer(w.model, 64, 64, scene.geom_instance)
    try:
        cx, cy = scene.layout.center
        w.set_robot(rb.RobotState(cx, cy, 0.0, rb.ARM_START_HEIGHT, rb.ARM_START_HAND, horizon=-60.0))  # look up
        ego = r.render_ego(w.data, w.camera_id, rgb=True, depth=True, segmentation=False)
        assert float(ego["depth"].max()) < 3.0  # the ceiling is 1 m above the camera, the walls a few m away
        top = r.render_view(w.data, w.model.camera("topdown").id, 64, 64)
        ceiling_rgb = np.array(w.model.geom_rgba[w.model.geom("ceiling").id][:3] * 255)
        centre = top[24:40, 24:40].reshape(-1, 3).astype(float)
        assert np.abs(centre - ceiling_rgb).max(axis=1).min() > 3  # not a ceiling-coloured picture
        assert mujoco.mj_name2id(w.model, mujoco.mjtObj.mjOBJ_GEOM, "ceiling") >= 0
    finally:
        r.close()
