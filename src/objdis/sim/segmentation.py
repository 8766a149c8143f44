"""Segmentation ids: the value each geom of a compiled kitchen takes in a segmentation image.

| value          | what                                                         |
|----------------|--------------------------------------------------------------|
| i + 1          | loose object i (its body's geoms, in ``object_names`` order) |
| ``ROBOT_SEG_ID`` | every geom of the robot (drawn: the arm and gripper)       |
| 0              | structure, decor and the background                          |
"""

from __future__ import annotations

import mujoco
import numpy as np

from objdis.sim.renderer import ROBOT_SEG_ID


def segmentation_ids(model: mujoco.MjModel, object_names) -> np.ndarray:
    """(ngeom,) int32: the segmentation value of every geom of ``model`` (the renderer's table)."""
    body_value = np.zeros(model.nbody, dtype=np.int32)
    for i, name in enumerate(object_names):
        body_value[model.body(name).id] = i + 1
    body_value[model.body_rootid == model.body("robot_base").id] = ROBOT_SEG_ID
    return body_value[model.geom_bodyid]
