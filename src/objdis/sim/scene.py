"""A kitchen ready to simulate: layout + compiled MuJoCo model + segmentation table, cached per process;
and the kitchens one user keeps loaded (a World each, a Renderer once it renders).

Costs on a CPU (full kitchens): generating and compiling a kitchen ~0.07 s (once per process: the
`load_scene` cache holds every task kitchen), a World on a copy of its model ~5 ms, a Renderer's
MjrContext on the process's warm GL context ~0.01 s. `LoadedKitchens` keeps the last few Worlds and
Renderers, so going back to a kitchen costs neither.
"""

from __future__ import annotations

import copy
import functools
from collections import OrderedDict
from dataclasses import dataclass, field

import mujoco
import numpy as np

from objdis.sim import scenes
from objdis.sim.compile import ROBOT_FILE, compile_xml
from objdis.sim.kitchen import SIZES, KitchenLayout, generate_kitchen
from objdis.sim.kitchen_mjcf import kitchen_mjcf
from objdis.sim.renderer import Renderer
from objdis.sim.segmentation import segmentation_ids
from objdis.sim.world import MotionConfig, World

SCENES_CACHED = 32  # compiled kitchens kept per process (~5 MB each): all 30 task kitchens fit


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


@functools.lru_cache(maxsize=SCENES_CACHED)
def load_scene(scene_id: int, size: str = "full", offscreen: int = 640) -> Scene:
    """Generate and compile a kitchen (ValueError for an unknown id or size)."""
    scenes.check_scene_id(scene_id)
    if size not in SIZES:
        raise ValueError(f"unknown kitchen size {size!r}: use {' or '.join(SIZES)}")
    layout = generate_kitchen(scene_id, size=size)
    xml = kitchen_mjcf(layout, robot_file=ROBOT_FILE, offscreen=offscreen)
    model = compile_xml(xml)
    names = tuple(o.name for o in layout.objects)
    return Scene(scene_id, size, layout, xml, model, names, segmentation_ids(model, names))


@dataclass
class LoadedKitchen:
    """A kitchen in use: its scene, a World on a private model copy and, once asked for, a Renderer."""

    scene: Scene
    world: World
    width: int
    height: int
    _renderer: Renderer | None = field(default=None, repr=False)

    @property
    def renderer(self) -> Renderer:
        """Created on first use, in the process that renders (after any spawn)."""
        if self._renderer is None:
            self._renderer = Renderer(self.world.model, self.width, self.height, self.scene.geom_instance)
        return self._renderer

    def drop_renderer(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    def __getstate__(self) -> dict:
        # a copy (pickle, deepcopy) gets no renderer: GL state cannot be copied; it makes its own
        return {**self.__dict__, "_renderer": None}


class LoadedKitchens:
    """The last `keep` kitchens loaded (least recently used dropped first, its renderer closed)."""

    def __init__(self, size: str, motion: MotionConfig, width: int, height: int, keep: int = 8):
        if keep < 1:
            raise ValueError(f"keep must be >= 1, got {keep}")
        self.size, self.motion, self.width, self.height, self.keep = size, motion, int(width), int(height), int(keep)
        self._kitchens: OrderedDict[int, LoadedKitchen] = OrderedDict()

    def get(self, scene_id: int) -> LoadedKitchen:
        k = self._kitchens.get(scene_id)
        if k is None:
            scene = load_scene(scene_id, self.size)
            k = LoadedKitchen(scene, World(scene.fresh_model(), list(scene.object_names), self.motion),
                              self.width, self.height)
            self._kitchens[scene_id] = k
            while len(self._kitchens) > self.keep:
                _, old = self._kitchens.popitem(last=False)
                old.drop_renderer()
        self._kitchens.move_to_end(scene_id)
        return k

    def __len__(self) -> int:
        return len(self._kitchens)

    def close(self) -> None:
        """Close every renderer and forget the worlds."""
        for k in self._kitchens.values():
            k.drop_renderer()
        self._kitchens.clear()

    def __getstate__(self) -> dict:
        # only the most recent kitchen travels with a copy (pickle, deepcopy); the rest are reloaded on use
        state = self.__dict__.copy()
        state["_kitchens"] = OrderedDict(list(self._kitchens.items())[-1:])
        return state
