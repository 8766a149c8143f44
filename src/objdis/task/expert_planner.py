"""The expert's base planner: occupancy grids of a kitchen and A* over the robot's own action lattice.

Poses are keyed on the planner's grid (x, y in grid cells, heading in eighths of a turn); the search
runs over MoveAhead / RotateLeft / RotateRight, so every plan is a sequence the robot can execute.
"""

from __future__ import annotations

import heapq
import math
from dataclasses import replace

import numpy as np

from objdis.sim import robot as rb
from objdis.sim.kitchen import occupancy_grid

A = rb.ACTION_INDEX
BASE_ACTIONS = (A["MoveAhead"], A["RotateLeft"], A["RotateRight"])
HAND_CLEAR_HEIGHT_M = 0.93  # structures taller than this are in the way of a tucked hand


class BasePlanner:
    """Grids of one kitchen (base footprint, tucked hand) and the A* search to a pose within reach."""

    def __init__(self, layout, cfg):
        self.cfg = cfg
        c = cfg
        self.origin = np.array(layout.room_bounds[0])
        grid, _ = layout.occupancy(resolution=c.grid, inflate=rb.BASE_RADIUS_M + c.base_clearance)
        self.base_free = ~grid
        boxes = [b for s in layout.structures if s.kind not in ("floor", "decor") for b in s.boxes if b.collide]
        tall = [b for b in boxes if b.center[2] + b.half_size[2] > HAND_CLEAR_HEIGHT_M]
        self.hand_free = ~occupancy_grid(tall, layout.room_bounds, c.grid, 0.06)

    # ------------------------------------------------------------------ geometry
    def key(self, st: rb.RobotState) -> tuple[int, int, int]:
        """A pose on the planner's lattice: grid x, grid y, heading in eighths of a turn."""
        g = self.cfg.grid
        return round(st.x / g), round(st.y / g), round(math.degrees(st.yaw) / 45.0) % 8

    def cell(self, x: float, y: float) -> tuple[int, int]:
        return int((y - self.origin[1]) // self.cfg.grid), int((x - self.origin[0]) // self.cfg.grid)

    def free(self, grid: np.ndarray, x: float, y: float) -> bool:
        i, j = self.cell(x, y)
        return 0 <= i < grid.shape[0] and 0 <= j < grid.shape[1] and bool(grid[i, j])

    @staticmethod
    def hand_world(st: rb.RobotState) -> np.ndarray:
        return rb.agent_to_world(st, rb.hand_in_agent(st))

    def pose_ok(self, st: rb.RobotState) -> bool:
        if not self.free(self.base_free, st.x, st.y):
            return False
        h = self.hand_world(st)
        return self.free(self.hand_free, h[0], h[1])

    def in_reach(self, st: rb.RobotState, target: np.ndarray) -> bool:
        """The target within the arm's horizontal reach band, in front of the robot."""
        p = rb.world_to_agent(st.x, st.y, st.yaw, target)
        fwd = p[2] - rb.ARM_ROOT_FORWARD_M
        d = math.hypot(p[0], fwd)
        bearing = math.degrees(math.atan2(abs(p[0]), max(fwd, 1e-9)))
        return self.cfg.reach_min <= d <= self.cfg.reach_max and bearing <= self.cfg.bearing_max_deg

    # ------------------------------------------------------------------ search
    def plan(self, start: rb.RobotState, target: np.ndarray, blocked: set, bad_goals: set) -> list[int] | None:
        """Base actions to a pose with `target` in reach (not one of bad_goals, avoiding the blocked
        (pose, action) pairs), or None when the search budget runs out."""
        c = self.cfg
        tx, ty = float(target[0]), float(target[1])

        def h(st):
            return max(0.0, math.hypot(st.x - tx, st.y - ty) - c.reach_max) / rb.MOVE_AHEAD_M

        start_key = self.key(start)
        frontier = [(h(start) * c.heuristic_weight, 0, 0, start)]
        parents: dict = {start_key: (None, None)}
        g_cost = {start_key: 0}
        tie = 0
        expansions = 0
        while frontier and expansions < c.max_expansions:
            _, _, g, st = heapq.heappop(frontier)
            k = self.key(st)
            if g > g_cost.get(k, 1 << 30):
                continue
            expansions += 1
            if self.in_reach(st, target) and k not in bad_goals:
                actions = []
                while parents[k][0] is not None:
                    pk, a = parents[k]
                    actions.append(a)
                    k = pk
                return actions[::-1]
            for a in BASE_ACTIONS:
                nxt = rb.apply_action(st, a)
                nk = self.key(nxt)
                if (k, a) in blocked:
                    continue
                if a == A["MoveAhead"]:
                    mid = replace(st, x=(st.x + nxt.x) / 2, y=(st.y + nxt.y) / 2)
                    if not (self.pose_ok(nxt) and self.pose_ok(mid)):
                        continue
                ng = g + 1
                if ng < g_cost.get(nk, 1 << 30):
                    g_cost[nk] = ng
                    parents[nk] = (k, a)
                    tie += 1
                    heapq.heappush(frontier, (ng + c.heuristic_weight * h(nxt), tie, ng, nxt))
        return None
