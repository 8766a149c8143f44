"""A kitchen ready to simulate: layout + compiled MuJoCo model + segmentation table, cached per process."""

from __future__ import annotations

import copy
import functools
from dataclasses import dataclass

import mujoco
import numpy as np

from objdis.sim import scenes
from objdis.sim.compile import ROBOT_FILE, compile_xml
from objdis.sim.kitchen import KitchenLayout, generate_kitchen
from objdis.sim.kitchen_mjcf import kitchen_mjcf
from objdis.sim.segmentation import segmentation_ids


@dataclass(frozen=True)
class Scene:
    """One kitchen: its layout, the MJCF that describes it and the compiled model."""

    scene_id: int
    size: str
    layout: KitchenLayout
    xml: str
    model: mujoco.MjModel
    object_names: tuple[str, ...]  # every loose object, in segmentation order (value i+1)
    geom_instance: np.ndarray  # model geom id -> segmentation value

    def fresh_model(self) -> mujoco.MjModel:
        """A private copy of the model (worlds change collision bits of held objects)."""
        return copy.copy(self.model)


@functools.lru_cache(maxsize=8)
def load_scene(scene_id: int, size: str = "full", offscreen: int = 640) -> Scene:
    """Generate and compile a kitchen (ValueError for an unknown id or size)."""
    scenes.check_scene_id(scene_id)
    if size not in ("full", "tiny"):
        raise ValueError(f"unknown kitchen size {size!r}: use 'full' or 'tiny'")
    layout = generate_kitchen(scene_id, size=size)
    xml = kitchen_mjcf(layout, robot_file=ROBOT_FILE, offscreen=offscreen)
    model = compile_xml(xml)
    names = tuple(o.name for o in layout.objects)
    return Scene(scene_id, size, layout, xml, model, names, segmentation_ids(model, names))
