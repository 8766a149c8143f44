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
