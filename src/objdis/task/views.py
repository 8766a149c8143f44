"""Read-only views of a running episode for privileged consumers that must not hold the env.

The expert (a teacher that reads the simulator's ground truth) gets an `ExpertView`: the world it
plans in, the task and the kitchen's layout, nothing else of the env (no renderer, no sensors, no
reward). `ObjDisEnv.expert_view()` makes one; it stays valid for the whole episode (the world is
updated in place by every step).
"""

from __future__ import annotations

from dataclasses import dataclass

from objdis.sim.kitchen import KitchenLayout
from objdis.sim.world import World
from objdis.task.spec import Task


@dataclass(frozen=True)
class ExpertView:
    """What the expert may read. By contract it only reads: `world.check_state` probes a configuration
    and restores the state; nothing here may be changed by its reader."""

    world: World
    task: Task
    layout: KitchenLayout
