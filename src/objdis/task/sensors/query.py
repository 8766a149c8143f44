"""The query images: one crop of an instance of each role's category, drawn once per episode (the
original's canonical query crops; no task kitchen contains these instances)."""

from __future__ import annotations

import functools

import numpy as np
from gymnasium import spaces

from objdis.task.sensors.base import Sensor, StepView, register
from objdis.task.spec import Task


@functools.lru_cache(maxsize=4)
def query_bank(root: str):
    """The query images at `root`, read once per process (objdis gen-dataset dataset=queries)."""
    from objdis.task.queries import QueryBank

    return QueryBank(root)


class _Query(Sensor):
    role: str  # "source" | "destination"

    def __init__(self, cfg):
        super().__init__(cfg)
        if cfg.queries_dir is None:
            raise ValueError(f"sensor {self.name!r} needs env.queries_dir: the query images "
                             "(objdis gen-dataset dataset=queries)")
        self.image: np.ndarray | None = None
        self.row: int | None = None  # the drawn crop's row in the bank (ObjDisEnv.query_rows)

    def space(self) -> spaces.Box:
        q = self.cfg.query_size
        return spaces.Box(0, 255, (q, q, 3), np.uint8)

    def reset(self, task: Task, rng: np.random.Generator) -> None:
        bank = query_bank(str(self.cfg.queries_dir))
        category = getattr(task, self.role)
        k = bank.sample_index(category, rng)
        self.row = bank.row(category, k)
        im = bank.image(category, k)
        if im.shape[0] != self.cfg.query_size:
            import cv2

            im = cv2.resize(im, (self.cfg.query_size, self.cfg.query_size), interpolation=cv2.INTER_AREA)
        self.image = im

    def read(self, view: StepView) -> np.ndarray:
        return self.image.copy()


@register
class QuerySource(_Query):
    """uint8 (Q, Q, 3): a query crop of the source's category (Q = query_size), fixed for the episode."""

    name = "query_source"
    role = "source"


@register
class QueryDestination(_Query):
    """uint8 (Q, Q, 3): a query crop of the destination's category, fixed for the episode."""

    name = "query_destination"
    role = "destination"


QUERY_SENSORS = (QuerySource.name, QueryDestination.name)
