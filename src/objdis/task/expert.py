"""The privileged expert: a scripted planner that reads the simulator's ground truth.

It is a teacher (action labels for imitation / DAgger) and a check that the tasks are solvable,
not a baseline. It acts only through the 11 actions:

1. tuck the hand in (so driving never sweeps it over a counter);
2. plan the base on the kitchen's occupancy grid (A* over MoveAhead / RotateLeft / RotateRight,
   the robot's own lattice) to a pose with the source within arm's reach, in front;
3. reach: raise the hand above everything near its path, move over the source, descend until the
   magnet picks it up (so the arm never sweeps through other objects);
4. raise the source clear of the furniture, tuck in, plan to the destination the same way;
5. raise above the destination's neighbours, move over it, lower the source into the 0.20 m box.

A refused action (the simulator's check) marks what was tried as blocked and the plan is redone.
"""

from __future__ import annotations

import heapq
import math
from dataclasses import dataclass, replace

import numpy as np

from objdis.sim import robot as rb
from objdis.sim.kitchen import occupancy_grid
from objdis.sim.objects import instance
from objdis.task.views import ExpertView

A = rb.ACTION_INDEX
ARM_ACTIONS = [A[n] for n in rb.ACTIONS if n.startswith("MoveArm")]
BASE_ACTIONS = (A["MoveAhead"], A["RotateLeft"], A["RotateRight"])


@dataclass(frozen=True)
class ExpertConfig:
    grid: float = 0.05  # occupancy resolution (m)
    base_clearance: float = 0.02  # extra margin around the base radius in the planner (m)
    reach_min: float = 0.28  # horizontal arm-root -> object distance band of a good base pose (m)
    reach_max: float = 0.60
    bearing_max_deg: float = 30.0  # the object within this angle of the heading
    tuck_hand: tuple[float, float, float] = (0.0, 0.0, 0.10)  # hand while driving: over the base edge
    clearance: float = 0.07  # hand above neighbouring objects' tops while moving over them (m)
    carry_bottom: float = 1.02  # held object's bottom while driving (m), above counters and tables
    place_gap: float = 0.02  # between the held object's bottom and the destination's top (m)
    max_expansions: int = 12000  # A* budget; a failed search is not repeated for replan_wait steps
    replan_wait: int = 4
    heuristic_weight: float = 1.5  # weighted A* (fast, near-optimal)


class Expert:
    """`reset(view)` at the start of an episode, then `act(view) -> action` every step; `resync(view)`
    when someone else acted. `view` is the env's `expert_view()` (objdis.task.views.ExpertView)."""

    def __init__(self, cfg: ExpertConfig | None = None):
        self.cfg = cfg or ExpertConfig()

    # ------------------------------------------------------------------ episode
    def reset(self, view: ExpertView) -> None:
        self.view = view
        layout = view.layout
        c = self.cfg
        self.origin = np.array(layout.room_bounds[0])
        grid, _ = layout.occupancy(resolution=c.grid, inflate=rb.BASE_RADIUS_M + c.base_clearance)
        self.base_free = ~grid
        boxes = [b for s in layout.structures if s.kind not in ("floor", "decor") for b in s.boxes if b.collide]
        tall = [b for b in boxes if b.center[2] + b.half_size[2] > 0.93]
        self.hand_free = ~occupancy_grid(tall, layout.room_bounds, c.grid, 0.06)
        self.half_h = {}
        for o in layout.objects:
            self.half_h[o.name] = instance(o.category, o.instance_index).half_extents[2]
        self.blocked: set = set()
        self.bad_goals: set = set()
        self.plan: list[int] = []
        self.plan_target: str | None = None
        self.wait = 0
        self.phase = "tuck"

    def resync(self, view: ExpertView | None = None) -> None:
        """Someone else acted (DAgger): forget the plan and pick the phase from the state."""
        self.view = self.view if view is None else view
        self.plan = []
        self.blocked.clear()
        held = self.view.world.held_name == self.view.task.source
        self.phase = "carry_up" if held else "tuck"

    # ------------------------------------------------------------------ geometry helpers
    def _cell(self, x: float, y: float) -> tuple[int, int]:
        return int((y - self.origin[1]) // self.cfg.grid), int((x - self.origin[0]) // self.cfg.grid)

    def _free(self, grid: np.ndarray, x: float, y: float) -> bool:
        i, j = self._cell(x, y)
        return 0 <= i < grid.shape[0] and 0 <= j < grid.shape[1] and bool(grid[i, j])

    def _hand_world(self, st: rb.RobotState) -> np.ndarray:
        return rb.agent_to_world(st, rb.hand_in_agent(st))

    def _pose_ok(self, st: rb.RobotState) -> bool:
        if not self._free(self.base_free, st.x, st.y):
            return False
        h = self._hand_world(st)
        return self._free(self.hand_free, h[0], h[1])

    def _in_reach(self, st: rb.RobotState, target: np.ndarray) -> bool:
        p = rb.world_to_agent(st.x, st.y, st.yaw, target)
        fwd = p[2] - rb.ARM_ROOT_FORWARD_M
        d = math.hypot(p[0], fwd)
        bearing = math.degrees(math.atan2(abs(p[0]), max(fwd, 1e-9)))
        return self.cfg.reach_min <= d <= self.cfg.reach_max and bearing <= self.cfg.bearing_max_deg

    # ------------------------------------------------------------------ base planning
    def _plan_base(self, start: rb.RobotState, target: np.ndarray) -> list[int] | None:
        c = self.cfg
        tx, ty = float(target[0]), float(target[1])

        def h(st):
            return max(0.0, math.hypot(st.x - tx, st.y - ty) - c.reach_max) / rb.MOVE_AHEAD_M

        def key(st):
            return (round(st.x / c.grid), round(st.y / c.grid), round(math.degrees(st.yaw) / 45.0) % 8)

        start_key = key(start)
        frontier = [(h(start) * c.heuristic_weight, 0, 0, start, None)]
        parents: dict = {start_key: (None, None)}
        g_cost = {start_key: 0}
        tie = 0
        expansions = 0
        while frontier and expansions < c.max_expansions:
            _, _, g, st, _ = heapq.heappop(frontier)
            k = key(st)
            if g > g_cost.get(k, 1 << 30):
                continue
            expansions += 1
            if self._in_reach(st, target) and k not in self.bad_goals:
                actions = []
                while parents[k][0] is not None:
                    pk, a = parents[k]
                    actions.append(a)
                    k = pk
                return actions[::-1]
            for a in BASE_ACTIONS:
                nxt = rb.apply_action(st, a)
                nk = key(nxt)
                if (k, a) in self.blocked:
                    continue
                if a == A["MoveAhead"]:
                    mid = replace(st, x=(st.x + nxt.x) / 2, y=(st.y + nxt.y) / 2)
                    if not (self._pose_ok(nxt) and self._pose_ok(mid)):
                        continue
                ng = g + 1
                if ng < g_cost.get(nk, 1 << 30):
                    g_cost[nk] = ng
                    parents[nk] = (k, a)
                    tie += 1
                    heapq.heappush(frontier, (ng + c.heuristic_weight * h(nxt), tie, ng, nxt, a))
        return None

    # ------------------------------------------------------------------ arm control
    def _neighbour_top(self, a: np.ndarray, b: np.ndarray, exclude: tuple[str, ...]) -> float:
        """Highest object top within 0.25 m of the horizontal segment a-b (objects not excluded)."""
        w = self.view.world
        pos = w.object_positions()
        top = 0.0
        ab = b[:2] - a[:2]
        for i, n in enumerate(w.object_names):
            if n in exclude:
                continue
            p = pos[i, :2]
            u = np.clip(np.dot(p - a[:2], ab) / max(float(ab @ ab), 1e-9), 0.0, 1.0)
            if np.linalg.norm(p - (a[:2] + u * ab)) < 0.25:
                top = max(top, pos[i, 2] + self.half_h[n])
        return top

    def _arm_step(self, goal: np.ndarray, axes: str, point_offset: np.ndarray | None = None) -> int | None:
        """The arm action that best moves the controlled point towards `goal`, along `axes`
        ("z": height only, "xy": horizontal only, "xyz"); None when no action improves it.
        The controlled point is the hand, or the hand + point_offset (the held object)."""
        w = self.view.world
        st = w.state
        off = np.zeros(3) if point_offset is None else point_offset
        sel = {"z": [2], "xy": [0, 1], "xyz": [0, 1, 2]}[axes]

        def cost(s):
            p = self._hand_world(s) + off
            return float(np.linalg.norm((p - goal)[sel]))

        cur = cost(st)
        task = self.view.task
        allowed = {task.source, task.destination}
        options = []
        for a in ARM_ACTIONS:
            nxt = rb.apply_action(st, a)
            if nxt is None:
                continue
            if axes == "xy":
                dz = self._hand_world(nxt)[2] - self._hand_world(st)[2]
                if abs(dz) > 1e-6:
                    continue
            c = cost(nxt)
            if c < cur - 1e-4:
                options.append((c, a, nxt))
        grazing = None  # the best move that brushes another object: only if nothing else helps
        for _, a, nxt in sorted(options, key=lambda t: t[0]):
            key = ("arm", round(st.x, 3), round(st.y, 3), round(st.yaw, 3), st.height, st.hand, a)
            if key in self.blocked:
                continue
            hits, near = w.check_state(nxt)
            if hits:
                self.blocked.add(key)
                continue
            if near - allowed:
                grazing = a if grazing is None else grazing
                continue
            return a
        return grazing

    # ------------------------------------------------------------------ the policy
    def act(self, view: ExpertView | None = None) -> int:
        self.view = self.view if view is None else view
        for _ in range(12):  # phases may hand over to the next one within a step
            a = self._act_phase()
            if a is not None:
                self._last = a
                return a
        return A["RotateLeft"]  # nothing applies: turn to change what is reachable

    def _retreat(self) -> int | None:
        """After a failure at a goal pose, drive elsewhere."""
        st = self.view.world.state
        self.bad_goals.add((round(st.x / self.cfg.grid), round(st.y / self.cfg.grid),
                            round(math.degrees(st.yaw) / 45.0) % 8))
        self.plan = []
        return None

    def _act_phase(self) -> int | None:
        view, w, c = self.view, self.view.world, self.cfg
        st = w.state
        task = view.task
        held = w.held_name == task.source
        src, dst = w.object_position(task.source), w.object_position(task.destination)
        hand = w.hand_position()

        if self.phase == "tuck":
            a = self._arm_toward_hand(c.tuck_hand)
            if a is not None:
                return a
            self.phase = "drive"
            return None

        if self.phase == "drive":
            target_name = task.destination if held else task.source
            target = dst if held else src
            if self._in_reach(st, target):
                self.phase = "place_up" if held else "reach_up"
                self.plan = []
                return None
            if not self.plan or self.plan_target != target_name:
                if self.wait > 0:  # the last search failed: turn a little before searching again
                    self.wait -= 1
                    return A["RotateLeft"]
                plan = self._plan_base(st, target)
                if plan is None and (self.blocked or self.bad_goals):
                    self.blocked.clear()
                    self.bad_goals.clear()
                    plan = self._plan_base(st, target)
                if not plan:
                    self.wait = c.replan_wait
                    return A["RotateLeft"]
                self.plan, self.plan_target = plan, target_name
            a = self.plan.pop(0)
            nxt = rb.apply_action(st, a)
            if a == A["MoveAhead"] and w.check_state(nxt)[0]:
                self.blocked.add(((round(st.x / c.grid), round(st.y / c.grid), round(math.degrees(st.yaw) / 45.0) % 8), a))
                self.plan = []
                return None
            return a

        if self.phase == "reach_up":
            safe = max(self._neighbour_top(hand, src, (task.source,)), src[2] + self.half_h[task.source]) + c.clearance
            if hand[2] < safe:
                a = self._arm_step(np.array([0, 0, safe + 0.03]), "z")
                if a is not None:
                    return a
                if hand[2] < safe - 0.02:
                    self.phase = "drive"
                    return self._retreat()
            self.phase = "reach_over"
            return None

        if self.phase == "reach_over":
            a = self._arm_step(src, "xy")
            if a is not None:
                return a
            self.phase = "reach_down"
            return None

        if self.phase == "reach_down":
            if held:
                self.phase = "carry_up"
                return None
            goal = src.copy()
            goal[2] += self.half_h[task.source] + 0.02
            a = self._arm_step(goal, "xyz")
            if a is not None:
                return a
            # cannot get closer: try from another base pose
            self.phase = "tuck_then_drive"
            return self._retreat()

        if self.phase == "tuck_then_drive":
            self.phase = "tuck"
            return None

        if self.phase == "carry_up":
            off = src - hand
            bottom = src[2] - self.half_h[task.source]
            # clear the counters, and anything standing near what the tucking arm sweeps over
            tucked = rb.agent_to_world(replace(st, hand=c.tuck_hand), rb.hand_in_agent(replace(st, hand=c.tuck_hand)))
            carry = max(c.carry_bottom, self._neighbour_top(src, tucked, (task.source,)) + 0.04)
            if bottom < carry:
                a = self._arm_step(np.array([0, 0, carry + self.half_h[task.source] + 0.01]), "z", off)
                if a is not None:
                    return a
            self.phase = "carry_tuck"
            return None

        if self.phase == "carry_tuck":
            a = self._arm_toward_hand(c.tuck_hand, keep_height=True)
            if a is not None:
                return a
            self.phase = "drive"
            return None

        if self.phase == "place_up":
            off = src - hand
            hs, hd = self.half_h[task.source], self.half_h[task.destination]
            above = dst[2] + hd + c.place_gap + hs
            safe = max(self._neighbour_top(src, dst, (task.source, task.destination)) + hs + c.clearance, above)
            if src[2] < safe - 0.01:
                a = self._arm_step(np.array([0, 0, safe + 0.02]), "z", off)
                if a is not None:
                    return a
            self.phase = "place_over"
            return None

        if self.phase == "place_over":
            off = src - hand
            a = self._arm_step(dst, "xy", off)
            if a is not None:
                return a
            self.phase = "place_down"
            return None

        if self.phase == "place_down":
            off = src - hand
            hs, hd = self.half_h[task.source], self.half_h[task.destination]
            goal = dst.copy()  # only as low as the 0.20 m success box needs: less to brush against
            goal[2] += min(max(hd + c.place_gap + hs, 0.12), 0.18)
            a = self._arm_step(goal, "xyz", off)
            if a is not None:
                return a
            self.phase = "carry_up"
            return self._retreat()
        raise RuntimeError(f"unknown expert phase {self.phase}")

    def _arm_toward_hand(self, hand_target: tuple[float, float, float], keep_height: bool = False) -> int | None:
        """Wrist actions moving the hand offset (arm-root frame) towards hand_target (x and z only
        when keep_height), checked against the simulator."""
        w = self.view.world
        st = w.state
        goal = np.array(hand_target, float)
        sel = [0, 2] if keep_height else [0, 1, 2]
        cur = float(np.linalg.norm((np.array(st.hand) - goal)[sel]))
        best = None
        for a in ARM_ACTIONS:
            name = rb.ACTIONS[a]
            if name.startswith("MoveArmHeight") or (keep_height and name.startswith("MoveArmY")):
                continue
            nxt = rb.apply_action(st, a)
            if nxt is None:
                continue
            cst = float(np.linalg.norm((np.array(nxt.hand) - goal)[sel]))
            if cst < cur - 1e-4 and (best is None or cst < best[0]) and not w.check_state(nxt)[0]:
                best = (cst, a)
        return None if best is None else best[1]
