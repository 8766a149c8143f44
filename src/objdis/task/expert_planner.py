"""The expert's base planner: occupancy grids of a kitchen and A* over the robot's own action lattice.

Poses are keyed on the planner's grid (x, y in grid cells, heading in eighths of a turn); the search
runs over MoveAhead / RotateLeft / RotateRight, so every plan is a sequence the robot can execute.
"""

from __future__ import annotations

import heapq
import math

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

    def goal_possible(self, start: rb.RobotState, target: np.ndarray) -> bool:
        """False only when no pose the search from ``start`` can pop has ``target`` within the arm's distance
        band, so that it would spend its whole budget to return None (a target no free floor is near, e.g. at the
        back of a deep counter: a stuck expert searched ~12,000 poses for it every few steps).

        The search's poses stand at the start's position or at a position a move reached, which `pose_ok` found in
        a base-free cell; their headings are the start's plus whole turns. The arm root is the position plus
        ARM_ROOT_FORWARD_M along the heading, so each free cell within range, shifted that way for each heading,
        bounds the arm root's distance to the target from below and above; a goal needs that span to meet
        [reach_min, reach_max] (the bearing and the hand are left out: a superset, so the plans stay the same)."""
        c, g = self.cfg, self.cfg.grid
        tx, ty = float(target[0]), float(target[1])
        reach = c.reach_max + rb.ARM_ROOT_FORWARD_M + 2 * g
        rows, cols = self.base_free.shape
        i0, i1 = max(int((ty - reach - self.origin[1]) // g), 0), min(int((ty + reach - self.origin[1]) // g) + 1, rows)
        j0, j1 = max(int((tx - reach - self.origin[0]) // g), 0), min(int((tx + reach - self.origin[0]) // g) + 1, cols)
        ii, jj = np.nonzero(self.base_free[i0:i1, j0:j1]) if i0 < i1 and j0 < j1 else (np.zeros(0, int),) * 2
        # squares of positions (lower corner, side): the free cells near the target, and the start as a point
        x_lo = np.append(self.origin[0] + (jj + j0) * g, start.x) - tx
        y_lo = np.append(self.origin[1] + (ii + i0) * g, start.y) - ty
        side = np.append(np.full(len(ii), g), 0.0)
        eps = 1e-6  # float slack: the search's poses are sums of steps and wrapped headings
        turn = math.radians(rb.ROTATE_DEG)
        for k in range(round(2 * math.pi / turn)):
            cy, sy = math.cos(start.yaw + k * turn), math.sin(start.yaw + k * turn)
            ax, ay = x_lo + rb.ARM_ROOT_FORWARD_M * cy, y_lo + rb.ARM_ROOT_FORWARD_M * sy
            bx, by = ax + side, ay + side
            near = np.hypot(np.maximum(np.maximum(ax, -bx), 0.0), np.maximum(np.maximum(ay, -by), 0.0))
            far = np.hypot(np.maximum(np.abs(ax), np.abs(bx)), np.maximum(np.abs(ay), np.abs(by)))
            if np.any((near <= c.reach_max + eps) & (far >= c.reach_min - eps)):
                return True
        return False

    # ------------------------------------------------------------------ search
    def plan(self, start: rb.RobotState, target: np.ndarray, blocked: set, bad_goals: set) -> list[int] | None:
        """Base actions to a pose with `target` in reach (not one of bad_goals, avoiding the blocked
        (pose, action) pairs), or None when the search budget runs out or no pose can have it in reach
        (`goal_possible`).

        The search moves only the base, so a node is (x, y, yaw) and the hand's offset is fixed: the poses, the
        grid look-ups and the reach test are the arithmetic of `rb.apply_action`, `pose_ok` and `in_reach` on
        plain floats, in the same order (the same plans, several times faster than on RobotState objects)."""
        if not self.goal_possible(start, target):
            return None
        c = self.cfg
        g_m = c.grid
        tx, ty = float(target[0]), float(target[1])
        ox, oy = float(self.origin[0]), float(self.origin[1])
        base_free, hand_free = self.base_free, self.hand_free
        rows, cols = base_free.shape
        hrows, hcols = hand_free.shape
        right = 0.0 + float(start.hand[0])  # hand_in_agent: the arm root's offset + the hand target
        fwd_hand = rb.ARM_ROOT_FORWARD_M + float(start.hand[2])
        step, turn = rb.MOVE_AHEAD_M, math.radians(rb.ROTATE_DEG)
        reach_min, reach_max, bearing_max = c.reach_min, c.reach_max, c.bearing_max_deg
        w, move, left_turn = c.heuristic_weight, A["MoveAhead"], A["RotateLeft"]

        def key(x, y, yaw):
            return round(x / g_m), round(y / g_m), round(math.degrees(yaw) / 45.0) % 8

        def pose_ok(x, y, yaw):
            i, j = int((y - oy) // g_m), int((x - ox) // g_m)
            if not (0 <= i < rows and 0 <= j < cols and base_free[i, j]):
                return False
            cy, sy = math.cos(yaw), math.sin(yaw)
            hx, hy = x + fwd_hand * cy + right * sy, y + fwd_hand * sy - right * cy
            i, j = int((hy - oy) // g_m), int((hx - ox) // g_m)
            return 0 <= i < hrows and 0 <= j < hcols and bool(hand_free[i, j])

        def in_reach(x, y, yaw):
            dx, dy = tx - x, ty - y
            cy, sy = math.cos(yaw), math.sin(yaw)
            side = -(-dx * sy + dy * cy)
            fwd = (dx * cy + dy * sy) - rb.ARM_ROOT_FORWARD_M
            d = math.hypot(side, fwd)
            bearing = math.degrees(math.atan2(abs(side), max(fwd, 1e-9)))
            return reach_min <= d <= reach_max and bearing <= bearing_max

        def h(x, y):
            return max(0.0, math.hypot(x - tx, y - ty) - reach_max) / step

        node = (start.x, start.y, start.yaw)
        start_key = key(*node)
        frontier = [(h(node[0], node[1]) * w, 0, 0, node)]
        parents: dict = {start_key: (None, None)}
        g_cost = {start_key: 0}
        tie = 0
        expansions = 0
        while frontier and expansions < c.max_expansions:
            _, _, g, node = heapq.heappop(frontier)
            x, y, yaw = node
            k = key(x, y, yaw)
            if g > g_cost.get(k, 1 << 30):
                continue
            expansions += 1
            if in_reach(x, y, yaw) and k not in bad_goals:
                actions = []
                while parents[k][0] is not None:
                    pk, a = parents[k]
                    actions.append(a)
                    k = pk
                return actions[::-1]
            for a in BASE_ACTIONS:
                if a == move:
                    nxt = (x + step * math.cos(yaw), y + step * math.sin(yaw), yaw)
                else:
                    sign = 1.0 if a == left_turn else -1.0
                    nxt = (x, y, rb.wrap_yaw(yaw + sign * turn))
                nk = key(*nxt)
                if (k, a) in blocked:
                    continue
                if a == move and not (pose_ok(*nxt) and pose_ok((x + nxt[0]) / 2, (y + nxt[1]) / 2, yaw)):
                    continue
                ng = g + 1
                if ng < g_cost.get(nk, 1 << 30):
                    g_cost[nk] = ng
                    parents[nk] = (k, a)
                    tie += 1
                    heapq.heappush(frontier, (ng + w * h(nxt[0], nxt[1]), tie, ng, nxt))
        return None
