"""The privileged expert: a scripted planner that reads the simulator's ground truth.

It is a teacher (action labels for imitation / DAgger) and a check that the tasks are solvable,
not a baseline. It acts only through the 11 actions, in phases:

| phase           | what it does                                                             | next                |
|-----------------|--------------------------------------------------------------------------|---------------------|
| tuck            | hand in over the base edge (so driving never sweeps it over a counter)   | drive               |
| drive           | A* on the occupancy grid over the robot's own lattice to a pose with the | reach_up / place_up |
|                 | target within arm's reach, in front (`objdis.task.expert_planner`)       |                     |
| reach_up        | hand above everything near its path to the source                        | reach_over          |
| reach_over      | hand over the source, height kept                                        | reach_down          |
| reach_down      | descend until the magnet picks the source up                             | carry_up            |
| carry_up        | the source clear of the furniture                                        | carry_tuck          |
| carry_tuck      | hand in, height kept                                                     | drive               |
| place_up / over | above the destination's neighbours, then over the destination            | place_down          |
| place_down      | lower the source into the 0.20 m success box                             | (success)           |

A refused action (the simulator's check) marks what was tried as blocked and the plan is redone; a
reach or place that cannot go on marks the base pose as a bad goal and drives elsewhere.

The expert sees the world through `ExpertView` (world, task, kitchen layout): it reads poses and
asks the world to check configurations (`World.check_state`, which changes nothing), never the env.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from objdis.sim import robot as rb
from objdis.sim.objects import instance
from objdis.task.expert_planner import A, BasePlanner
from objdis.task.views import ExpertView

ARM_ACTIONS = [A[n] for n in rb.ACTIONS if n.startswith("MoveArm")]
REACH_PHASES = ("reach_up", "reach_over", "reach_down")
PLACE_PHASES = ("place_up", "place_over", "place_down")
OVER_M = 0.04  # horizontally "over" a target: within the best a 5 cm wrist step can get (half its diagonal)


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
    max_tuck_lifts: int = 4  # arm-height raises a stuck tuck may use to lift the wrist clear (~27 cm)
    resume_arm_phase: bool = True  # after another policy's action (DAgger), an arm phase goes on from the state
    # (False: it restarts from tucking the arm, so a state near the source is labelled "reach" in the expert's own
    # episodes and "go home" after a deviation; 25% random actions: SR 13% against 63%, docs/training.md)


class Expert:
    """`reset(view)` at the start of an episode, then `act()` every step; `resync()` when another
    policy acted (DAgger), or `label_after(action taken)` every step, which resyncs when needed."""

    def __init__(self, cfg: ExpertConfig | None = None):
        self.cfg = cfg or ExpertConfig()
        self.phases = {
            "tuck": self._tuck, "drive": self._drive,
            "reach_up": self._reach_up, "reach_over": self._reach_over, "reach_down": self._reach_down,
            "tuck_then_drive": self._tuck_then_drive,
            "carry_up": self._carry_up, "carry_tuck": self._carry_tuck,
            "place_up": self._place_up, "place_over": self._place_over, "place_down": self._place_down,
        }

    # ------------------------------------------------------------------ episode
    def reset(self, view: ExpertView) -> None:
        self.view = view
        self.planner = BasePlanner(view.layout, self.cfg)
        self.half_h = {o.name: instance(o.category, o.instance_index).half_extents[2] for o in view.layout.objects}
        self.blocked: set = set()
        self.bad_goals: set = set()
        self.plan: list[int] = []
        self.plan_target: str | None = None
        self.wait = 0
        self.lifts = 0
        self.phase = "tuck"
        self.last_label: int | None = None

    def label_after(self, taken: int | None, view: ExpertView | None = None) -> int:
        """The label for the state after the action ``taken`` was executed (None: the episode's first state),
        re-planning first (`resync`) when ``taken`` was not the last label: DAgger's labels and a noisy expert
        both come from here."""
        if taken is not None and int(taken) != self.last_label:
            self.resync(view)
        self.last_label = self.act(view)
        return self.last_label

    def resync(self, view: ExpertView | None = None) -> None:
        """Someone else acted (DAgger): forget the plan and pick the phase from the state."""
        if view is not None:
            self.view = view
        self.plan = []
        self.blocked.clear()
        self.lifts = 0
        self.phase = self._resumed_phase()

    def _resumed_phase(self) -> str:
        """After another policy's action: an arm phase at a base pose still in reach goes on from where the
        hand is (over the target: down; else up, which hands over to over once high enough), so one wrong
        wrist step is corrected, not answered by sending the arm home; anything else starts again from
        tucking the arm (or lifting what it holds), as every resync did without ``resume_arm_phase``."""
        held = self._held()
        src, dst, hand = self._positions()
        target = dst if held else src
        st = self.world.state
        in_reach = (self.cfg.resume_arm_phase and self.planner.in_reach(st, target)
                    and self.planner.key(st) not in self.bad_goals)
        if not held:
            if self.phase in REACH_PHASES and in_reach:
                return "reach_down" if np.hypot(*(hand - src)[:2]) <= OVER_M else "reach_up"
            return "tuck"
        if self.phase in PLACE_PHASES and in_reach:
            return "place_down" if np.hypot(*(src - dst)[:2]) <= OVER_M else "place_up"
        return "carry_up"

    def act(self, view: ExpertView | None = None) -> int:
        """The expert's action for the current state (always one of the 11)."""
        if view is not None:
            self.view = view
        for _ in range(12):  # phases may hand over to the next one within a step
            a = self.phases[self.phase]()
            if a is not None:
                return a
        return A["RotateLeft"]  # nothing applies: turn to change what is reachable

    # ------------------------------------------------------------------ reading the state
    @property
    def world(self):
        return self.view.world

    @property
    def task(self):
        return self.view.task

    def _held(self) -> bool:
        return self.world.held_name == self.task.source

    def _positions(self):
        w = self.world
        return w.object_position(self.task.source), w.object_position(self.task.destination), w.hand_position()

    def _neighbour_top(self, a: np.ndarray, b: np.ndarray, exclude: tuple[str, ...]) -> float:
        """Highest object top within 0.25 m of the horizontal segment a-b (objects not excluded)."""
        w = self.world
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

    # ------------------------------------------------------------------ arm control
    def _arm_step(self, goal: np.ndarray, axes: str, point_offset: np.ndarray | None = None) -> int | None:
        """The arm action that best moves the controlled point towards `goal`, along `axes`
        ("z": height only, "xy": horizontal only, "xyz"); None when no action improves it.
        The controlled point is the hand, or the hand + point_offset (the held object)."""
        w = self.world
        st = w.state
        off = np.zeros(3) if point_offset is None else point_offset
        sel = {"z": [2], "xy": [0, 1], "xyz": [0, 1, 2]}[axes]
        hand_world = self.planner.hand_world

        def cost(s):
            return float(np.linalg.norm((hand_world(s) + off - goal)[sel]))

        cur = cost(st)
        allowed = {self.task.source, self.task.destination}
        options = []
        for a in ARM_ACTIONS:
            nxt = rb.apply_action(st, a)
            if nxt is None:
                continue
            if axes == "xy" and abs(hand_world(nxt)[2] - hand_world(st)[2]) > 1e-6:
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

    def _arm_toward_hand(self, hand_target: tuple[float, float, float], keep_height: bool = False) -> int | None:
        """Wrist actions moving the hand offset (arm-root frame) towards hand_target (x and z only
        when keep_height), checked against the simulator."""
        w = self.world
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

    def _retreat(self) -> None:
        """After a failure at a goal pose: never plan to this pose again (this episode), drive elsewhere."""
        self.bad_goals.add(self.planner.key(self.world.state))
        self.plan = []

    # ------------------------------------------------------------------ phases (action, or None to hand over)
    def _tuck(self) -> int | None:
        a = self._arm_toward_hand(self.cfg.tuck_hand)
        if a is not None:
            return a
        # the wrist is stuck under something (a counter's edge, a sink's rim): lift it clear, then tuck
        st = self.world.state
        if (self.lifts < self.cfg.max_tuck_lifts
                and float(np.abs(np.subtract(st.hand, self.cfg.tuck_hand)).max()) > 1e-3):
            nxt = rb.apply_action(st, A["MoveArmHeightP"])
            if nxt is not None and not self.world.check_state(nxt)[0]:
                self.lifts += 1
                return A["MoveArmHeightP"]
        self.lifts = 0
        self.phase = "drive"
        return None

    def _free_base_action(self) -> int | None:
        """A base action the world accepts from here (turning first), or None if every one is refused."""
        st = self.world.state
        for a in (A["RotateLeft"], A["RotateRight"], A["MoveAhead"]):
            if not self.world.check_state(rb.apply_action(st, a))[0]:
                return a
        return None

    def _stuck(self) -> int | None:
        """No plan, or the plan's move was refused: turn or move if anything is free, else fold the arm."""
        a = self._free_base_action()
        if a is not None:
            return a
        self.phase = "tuck"
        self.lifts = 0
        return None

    def _drive(self) -> int | None:
        c, w, st = self.cfg, self.world, self.world.state
        held = self._held()
        src, dst, _ = self._positions()
        target_name = self.task.destination if held else self.task.source
        target = dst if held else src
        # a pose where a reach or place already failed is not "in reach": drive elsewhere (no livelock)
        if self.planner.in_reach(st, target) and self.planner.key(st) not in self.bad_goals:
            self.phase = "place_up" if held else "reach_up"
            self.plan = []
            return None
        if not self.plan or self.plan_target != target_name:
            if self.wait > 0:  # the last search failed: turn a little before searching again
                self.wait -= 1
                return self._stuck()
            plan = self.planner.plan(st, target, self.blocked, self.bad_goals)
            if plan is None and self.blocked:  # refused moves first: they may have been transient
                self.blocked.clear()
                plan = self.planner.plan(st, target, self.blocked, self.bad_goals)
            if plan is None and self.bad_goals:  # no other pose: try the failed ones again
                self.bad_goals.clear()
                plan = self.planner.plan(st, target, self.blocked, self.bad_goals)
            if not plan:
                self.wait = c.replan_wait
                return self._stuck()
            self.plan, self.plan_target = plan, target_name
        a = self.plan.pop(0)
        if w.check_state(rb.apply_action(st, a))[0]:  # refused (e.g. the arm would sweep a counter)
            self.blocked.add((self.planner.key(st), a))
            self.plan = []
            return None
        return a

    def _reach_up(self) -> int | None:
        c, task = self.cfg, self.task
        src, _, hand = self._positions()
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

    def _reach_over(self) -> int | None:
        src, _, _ = self._positions()
        a = self._arm_step(src, "xy")
        if a is not None:
            return a
        self.phase = "reach_down"
        return None

    def _reach_down(self) -> int | None:
        if self._held():
            self.phase = "carry_up"
            return None
        src, _, _ = self._positions()
        goal = src.copy()
        goal[2] += self.half_h[self.task.source] + 0.02
        a = self._arm_step(goal, "xyz")
        if a is not None:
            return a
        self.phase = "tuck_then_drive"  # cannot get closer: try from another base pose
        return self._retreat()

    def _tuck_then_drive(self) -> int | None:
        self.phase = "tuck"
        return None

    def _carry_up(self) -> int | None:
        c, st, task = self.cfg, self.world.state, self.task
        src, _, hand = self._positions()
        off = src - hand
        bottom = src[2] - self.half_h[task.source]
        # clear the counters, and anything standing near what the tucking arm sweeps over
        tucked_state = replace(st, hand=c.tuck_hand)
        tucked = rb.agent_to_world(tucked_state, rb.hand_in_agent(tucked_state))
        carry = max(c.carry_bottom, self._neighbour_top(src, tucked, (task.source,)) + 0.04)
        if bottom < carry:
            a = self._arm_step(np.array([0, 0, carry + self.half_h[task.source] + 0.01]), "z", off)
            if a is not None:
                return a
        self.phase = "carry_tuck"
        return None

    def _carry_tuck(self) -> int | None:
        a = self._arm_toward_hand(self.cfg.tuck_hand, keep_height=True)
        if a is not None:
            return a
        self.phase = "drive"
        return None

    def _place_up(self) -> int | None:
        c, task = self.cfg, self.task
        src, dst, hand = self._positions()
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

    def _place_over(self) -> int | None:
        src, dst, hand = self._positions()
        a = self._arm_step(dst, "xy", src - hand)
        if a is not None:
            return a
        self.phase = "place_down"
        return None

    def _place_down(self) -> int | None:
        c, task = self.cfg, self.task
        src, dst, hand = self._positions()
        hs, hd = self.half_h[task.source], self.half_h[task.destination]
        goal = dst.copy()  # only as low as the 0.20 m success box needs: less to brush against
        goal[2] += min(max(hd + c.place_gap + hs, 0.12), 0.18)
        a = self._arm_step(goal, "xyz", src - hand)
        if a is not None:
            return a
        self.phase = "carry_up"
        return self._retreat()
