"""A compiled kitchen with the robot in it: carrying out actions with physics, pickup, disturbance.

The robot is kinematic: every action is first *checked* (the target configuration and points along
the way must not put the base, arm or held object into fixed structure) and, when it passes, carried
out over physics substeps so loose objects in the way are pushed, tip over or fall. A refused action
leaves the robot exactly where it started. When nothing loose is near the motion and every object is
at rest, the substeps would change nothing but time, so the motion is applied in one go.
"""

from __future__ import annotations

import math
from collections.abc import Collection
from dataclasses import replace

import mujoco
import numpy as np

from objdis.sim import robot as rb
from objdis.sim.mjcf_common import OBJECT_BIT, STRUCTURE_BIT
from objdis.sim.motion import ActionResult, MotionConfig, motion_duration

HELD_CONTYPE = 8  # a held object stops colliding with the robot, keeps colliding with the rest
PENETRATION_TOL_M = 2e-3  # contacts deeper than this count as a collision
AWAKE_LIN_SPEED = 0.01  # m/s: an object moving faster is not at rest
AWAKE_ANG_SPEED = 0.1  # rad/s
DISTURBANCE_M = 0.02  # the original's 2 cm (SRwD)
OUT_OF_REACH = "out_of_reach"  # check_state's refusal of a configuration the arm cannot reach
SELF_COLLISION = "self_collision"  # ... and of one with the arm in the robot's own body or head


def mujoco_warnings(data: mujoco.MjData) -> list[str]:
    """The MuJoCo warnings raised so far in ``data``: the names of the warning kinds that fired."""
    return [mujoco.mjtWarning(i).name for i in range(len(data.warning)) if data.warning[i].number > 0]


class World:
    """MuJoCo model + data of one kitchen, the robot's state and what it holds."""

    def __init__(self, model: mujoco.MjModel, object_names: list[str], motion: MotionConfig | None = None):
        self.model = model
        self.data = mujoco.MjData(model)
        self.motion = motion or MotionConfig()
        m = model
        if self.motion.sleep:
            m.opt.enableflags |= int(mujoco.mjtEnableBit.mjENBL_SLEEP)
        else:
            m.opt.enableflags &= ~int(mujoco.mjtEnableBit.mjENBL_SLEEP)
        self._jq = {j: int(m.jnt_qposadr[m.joint(j).id]) for j in rb.ROBOT_JOINTS}
        self._jd = {j: int(m.jnt_dofadr[m.joint(j).id]) for j in rb.ROBOT_JOINTS}
        self._robot_qadr = np.array([self._jq[j] for j in rb.ROBOT_JOINTS])
        self._robot_dadr = np.array([self._jd[j] for j in rb.ROBOT_JOINTS])
        self.robot_root = m.body("robot_base").id
        self.hand_body = m.body("hand").id
        self.hand_site = m.site("hand_site").id
        self.magnet_geom = m.geom("magnet").id
        self.camera_id = m.camera("head_camera").id

        self.object_names = list(object_names)
        self.object_body = np.array([m.body(n).id for n in self.object_names], dtype=int)
        jadr = [m.body_jntadr[b] for b in self.object_body]
        self._obj_qadr = np.array([m.jnt_qposadr[j] for j in jadr], dtype=int)
        self._obj_dadr = np.array([m.jnt_dofadr[j] for j in jadr], dtype=int)
        self.object_index = {n: i for i, n in enumerate(self.object_names)}

        # Role of every geom: -1 structure, -2 robot, -3 other (visual-only / untracked), i >= 0 object i.
        body_obj = np.full(m.nbody, -3, dtype=int)
        body_obj[0] = -1
        body_obj[self.object_body] = np.arange(len(self.object_names))
        body_obj[m.body_rootid == self.robot_root] = -2
        self.geom_role = body_obj[m.geom_bodyid]
        self.geom_role[(m.geom_contype == 0) & (m.geom_conaffinity == 0)] = -3
        self._obj_geoms = [np.flatnonzero(self.geom_role == i) for i in range(len(self.object_names))]
        self._geom_roles = self.geom_role.tolist()  # _probe reads a few contacts' roles: a list is cheaper there
        self._obj_tree = np.array([m.body_treeid[b] for b in self.object_body], dtype=int)
        self._default_sleep_policy = m.tree_sleep_policy.copy()
        self._default_contype = m.geom_contype.copy()
        self._default_conaffinity = m.geom_conaffinity.copy()

        self.state: rb.RobotState | None = None
        self.magnet_object: str | None = None  # the one object the magnet picks up (the task's source)
        self.held: int | None = None  # index of the held object
        self._held_rel: tuple[np.ndarray, np.ndarray] | None = None  # (pos, quat) in the hand frame
        self.snapshot: np.ndarray | None = None
        self.exempt: frozenset[str] = frozenset()  # objects whose displacement is no disturbance

    # ------------------------------------------------------------------ state
    def reset(self) -> None:
        """Back to the compiled model's initial state (objects at their default placements)."""
        mujoco.mj_resetData(self.model, self.data)
        self.model.geom_contype[:] = self._default_contype
        self.model.geom_conaffinity[:] = self._default_conaffinity
        self.model.tree_sleep_policy[:] = self._default_sleep_policy
        self.held, self._held_rel, self.state, self.snapshot = None, None, None, None
        self.exempt = frozenset()
        self.magnet_object = None

    def place_object(self, name: str, pos, quat=(1.0, 0.0, 0.0, 0.0)) -> None:
        i = self.object_index[name]
        a = self._obj_qadr[i]
        self.data.qpos[a : a + 3] = pos
        self.data.qpos[a + 3 : a + 7] = quat
        self.data.qvel[self._obj_dadr[i] : self._obj_dadr[i] + 6] = 0.0

    def object_positions(self) -> np.ndarray:
        """(K, 3) world positions of every tracked object's body origin."""
        return self.data.xpos[self.object_body].copy()

    def object_position(self, name: str) -> np.ndarray:
        return self.data.xpos[self.object_body[self.object_index[name]]].copy()

    def hand_position(self) -> np.ndarray:
        return self.data.site_xpos[self.hand_site].copy()

    def object_qpos_indices(self) -> np.ndarray:
        """(K, 7) indices into ``data.qpos`` of each object's free joint: position (3), then quaternion (4)."""
        return self._obj_qadr[:, None] + np.arange(7)

    def take_snapshot(self, exempt: Collection[str] = ()) -> None:
        """Object positions that later displacements are measured from (SRwD). The `exempt` objects (a
        task's source and destination) are moved on purpose: they never count as a disturbance."""
        self.snapshot = self.object_positions()
        self.exempt = frozenset(exempt)

    def displacements(self) -> np.ndarray:
        """(K,) max per-axis displacement of each object since the snapshot."""
        return np.abs(self.object_positions() - self.snapshot).max(axis=1)

    def _counted(self) -> np.ndarray:
        """(K,) bool: the objects whose displacement counts (not exempt, not held: it moves with the hand)."""
        return np.array([n not in self.exempt and i != self.held for i, n in enumerate(self.object_names)], bool)

    def disturbance_report(self) -> tuple[list[str], float]:
        """(moved, largest): the objects that count displaced more than DISTURBANCE_M on any axis since the
        snapshot (SRwD), and the largest displacement (m) of an object that counts (0.0 when none counts).
        One pass over the objects for both (the env reports them every step)."""
        counted, disp = self._counted(), self.displacements()
        moved = [self.object_names[i] for i in np.flatnonzero(counted & (disp > DISTURBANCE_M))]
        return moved, float(disp[counted].max()) if counted.any() else 0.0

    def moved_objects(self) -> list[str]:
        """The objects that count, displaced more than DISTURBANCE_M on any axis since the snapshot (SRwD)."""
        return self.disturbance_report()[0]

    def disturbance(self) -> float:
        """The largest displacement (m) of an object that counts; 0.0 when none counts."""
        return self.disturbance_report()[1]

    # ------------------------------------------------------------------ robot configuration
    def _robot_q(self, state: rb.RobotState) -> np.ndarray | None:
        """Joint values of a configuration, None when the arm cannot reach its hand target."""
        jp = rb.joint_values(state)
        return None if jp is None else np.array([jp[j] for j in rb.ROBOT_JOINTS])

    def _write_robot(self, q: np.ndarray, qvel: np.ndarray | None = None) -> None:
        d = self.data
        d.qpos[self._robot_qadr] = q
        d.qvel[self._robot_dadr] = 0.0 if qvel is None else qvel
        if self.held is not None:
            mujoco.mj_kinematics(self.model, d)
            self._write_held()

    def _write_held(self) -> None:
        d, i = self.data, self.held
        rel_pos, rel_quat = self._held_rel
        hpos, hquat = d.xpos[self.hand_body], d.xquat[self.hand_body]
        pos = np.empty(3)
        mujoco.mju_rotVecQuat(pos, rel_pos, hquat)
        quat = np.empty(4)
        mujoco.mju_mulQuat(quat, hquat, rel_quat)
        a = self._obj_qadr[i]
        d.qpos[a : a + 3] = hpos + pos
        d.qpos[a + 3 : a + 7] = quat
        d.qvel[self._obj_dadr[i] : self._obj_dadr[i] + 6] = 0.0

    def set_robot(self, state: rb.RobotState) -> None:
        """Teleport the robot to a configuration (no collision checks) and update kinematics.
        The configuration must be reachable (ValueError otherwise)."""
        q = self._robot_q(state)
        if q is None:
            raise ValueError(f"hand target {state.hand} is out of the arm's reach: cannot set the robot there")
        self.state = state
        self._write_robot(q)
        mujoco.mj_forward(self.model, self.data)

    def _probe(self, q: np.ndarray, allowed_depth: float = 0.0) -> tuple[list[str], set[str], float]:
        """At configuration q: the structure hit by the robot / held object (contacts deeper than
        allowed_depth + tolerance), the loose objects near it (within the robot's 3 cm margin, or
        touching the held object), and the deepest contact with structure."""
        m, d = self.model, self.data
        d.qpos[self._robot_qadr] = q
        mujoco.mj_kinematics(m, d)
        if self.held is not None:
            self._write_held()
            mujoco.mj_kinematics(m, d)
        mujoco.mj_collision(m, d)
        n = d.ncon
        if n == 0:
            return [], set(), 0.0
        # a handful of contacts: a plain loop over them is several times cheaper than numpy's masks here
        contact = d.contact
        role, held = self._geom_roles, (-4 if self.held is None else self.held)
        hit_below = -(allowed_depth + PENETRATION_TOL_M)
        depth, hit, near_idx = 0.0, set(), set()
        for (g1, g2), dist in zip(contact.geom[:n].tolist(), contact.dist[:n].tolist(), strict=True):
            r1, r2 = role[g1], role[g2]
            mover1, mover2 = r1 == -2 or r1 == held, r2 == -2 or r2 == held
            if (mover1 and r2 == -1) or (mover2 and r1 == -1):  # the robot or what it holds against structure
                depth = max(depth, -dist)
                if dist < hit_below:
                    hit.update(gg for gg in (g1, g2) if role[gg] == -1)
            if mover1 and r2 >= 0 and r2 != held:
                near_idx.add(r2)
            if mover2 and r1 >= 0 and r1 != held:
                near_idx.add(r1)
        names = sorted({m.geom(gg).name for gg in hit})
        return names, {self.object_names[i] for i in near_idx}, depth

    def check_state(self, state: rb.RobotState) -> tuple[list[str], set[str]]:
        """(structure hit, loose objects near) for a configuration; the current state is restored.
        A configuration the arm cannot reach is refused like a collision: hits == [OUT_OF_REACH]; one
        with the arm in the robot's own body or head: hits == [SELF_COLLISION]."""
        q = self._robot_q(state)
        if q is None:
            return [OUT_OF_REACH], set()
        if rb.self_collision(state):
            return [SELF_COLLISION], set()
        current = self.data.qpos[self._robot_qadr].copy()
        hits, near, _ = self._probe(q)
        self._write_robot(current)
        mujoco.mj_kinematics(self.model, self.data)
        return hits, near

    def camera_pose(self) -> np.ndarray:
        """4x4 camera-to-world transform of the head camera (OpenGL axes: looks along -z, y up)."""
        T = np.eye(4)
        T[:3, :3] = self.data.cam_xmat[self.camera_id].reshape(3, 3)
        T[:3, 3] = self.data.cam_xpos[self.camera_id]
        return T

    def objects_awake(self) -> bool:
        """Is any loose object still moving (faster than the at-rest thresholds)?"""
        v = self.data.qvel[self._obj_dadr[:, None] + np.arange(6)]  # (K, 6): linear then angular
        lin = np.einsum("ij,ij->i", v[:, :3], v[:, :3])
        ang = np.einsum("ij,ij->i", v[:, 3:], v[:, 3:])
        return bool((lin > AWAKE_LIN_SPEED**2).any() or (ang > AWAKE_ANG_SPEED**2).any())

    # ------------------------------------------------------------------ actions
    def step_action(self, action: int) -> ActionResult:
        """Carry out one of the 11 actions; on failure the robot is left where it started."""
        old = self.state
        new, refused = rb.propose(old, action)
        if new is None:
            return ActionResult(False, refused)
        q0, q1 = self._robot_q(old), self._robot_q(new)
        if q0 is None or q1 is None:  # cannot happen: every state the world sets is reachable
            return ActionResult(False, "out_of_reach")
        dq = q1 - q0
        yaw_i = rb.ROBOT_JOINTS.index("base_yaw")
        dq[yaw_i] = math.atan2(math.sin(dq[yaw_i]), math.cos(dq[yaw_i]))
        near_any = False
        # A configuration already in contact (e.g. an object caught by the magnet while pressed on
        # a counter) may move as long as it does not go deeper: the robot can always back out.
        _, _, start_depth = self._probe(q0)
        k = self.motion.check_points
        for s in np.arange(1, k + 1) / k:
            hits, near, _ = self._probe(q0 + s * dq, start_depth)
            near_any = near_any or bool(near)
            if hits:
                self._write_robot(q0)
                mujoco.mj_forward(self.model, self.data)
                return ActionResult(False, "collision", collided_with=hits)
        self.state = new
        simulate = near_any or self.motion.always_simulate or self.objects_awake()
        picked = False
        if simulate:
            frac = self._simulate_motion(q0, dq, motion_duration(self.motion, old, new))
            picked = frac is not None
            if picked and frac < 1.0:
                self.state = self._state_from_q(old, q0 + frac * dq)
                self._write_robot(self._robot_q(self.state))  # joints exactly at the (rounded) state
                mujoco.mj_forward(self.model, self.data)
        else:
            self._write_robot(q0 + dq)
            mujoco.mj_forward(self.model, self.data)
        if self.magnet_object is not None and self.held is None:
            picked = self.try_pickup(self.magnet_object)
        return ActionResult(True, simulated=simulate, picked_up=picked)

    def _simulate_motion(self, q0: np.ndarray, dq: np.ndarray, duration: float) -> float | None:
        """Physics substeps along the motion. The magnet catches its object the moment it touches
        (before the gripper can push it) and the motion stops there, as a hand stops when it grabs.
        Returns the fraction of the motion done when the magnet caught, None if it did not."""
        m, d = self.model, self.data
        n = max(1, int(math.ceil(duration / m.opt.timestep)))
        qvel = dq / (n * m.opt.timestep)
        caught = None
        for i in range(1, n + 1):
            self._write_robot(q0 + dq * (i / n), qvel)
            mujoco.mj_step(m, d)
            if self.magnet_object is not None and self.held is None:
                mujoco.mj_kinematics(m, d)
                if self.try_pickup(self.magnet_object):
                    caught = i / n
                    break
        self._write_robot(q0 + dq * (1.0 if caught is None else caught))
        self.settle(self.motion.settle_max_s, until_rest=True)
        return caught

    def _state_from_q(self, old: rb.RobotState, q: np.ndarray) -> rb.RobotState:
        """The RobotState of a configuration reached part-way through a motion (the magnet caught).

        Read back from forward kinematics, so a hand that stayed at the reach limit comes back as
        0.65 + 2e-16 m: the hand and height are rounded to the lattice's precision, which arm_ik's
        tolerance accepts. The state is reachable, so every later action and probe can use it."""
        j = dict(zip(rb.ROBOT_JOINTS, q, strict=True))
        height = round(float(j["lift"] - rb.LIFT_MIN_M) / (rb.LIFT_MAX_M - rb.LIFT_MIN_M), rb.LATTICE_DECIMALS)
        st = replace(old, x=float(j["base_x"]), y=float(j["base_y"]), yaw=rb.wrap_yaw(float(j["base_yaw"])),
                     height=min(1.0, max(0.0, height)))
        hand = rb.snap_hand(rb.world_to_agent(st.x, st.y, st.yaw, self.data.site_xpos[self.hand_site])
                            - rb.arm_root_in_agent(st))
        for cand in (replace(st, hand=hand), replace(st, hand=old.hand)):  # the first is reachable in
            if rb.reachable(cand):  # practice; the second and `old` keep the guarantee
                return cand
        return old

    def settle(self, seconds: float, until_rest: bool = False) -> None:
        """Run physics with the robot held still (for `seconds`, or until objects rest)."""
        m, d = self.model, self.data
        q = d.qpos[self._robot_qadr].copy()
        for i in range(int(round(seconds / m.opt.timestep))):
            if until_rest and i % 10 == 0 and i > 0 and not self.objects_awake():
                break
            self._write_robot(q)
            mujoco.mj_step(m, d)
        self._write_robot(q)
        mujoco.mj_forward(m, d)

    # ------------------------------------------------------------------ pickup
    def magnet_touches(self, i: int, state: rb.RobotState | None = None) -> bool:
        """Does one of object i's geoms touch the magnet sphere: at the current configuration, or with
        the robot in ``state`` (kinematics only; the current configuration is restored)?"""
        m, d = self.model, self.data
        saved = None
        if state is not None:
            saved = d.qpos[self._robot_qadr].copy()
            d.qpos[self._robot_qadr] = self._robot_q(state)
            mujoco.mj_kinematics(m, d)
        touch = any(mujoco.mj_geomDistance(m, d, self.magnet_geom, int(g), 0.05, None) <= 0.0
                    for g in self._obj_geoms[i])
        if saved is not None:
            d.qpos[self._robot_qadr] = saved
            mujoco.mj_kinematics(m, d)
        return touch

    def try_pickup(self, name: str) -> bool:
        """Magnetic pickup: attach `name` if one of its geoms touches the magnet sphere."""
        if self.held is not None:
            return False
        i = self.object_index[name]
        if self.magnet_touches(i):
            self._attach(i)
            return True
        return False

    def _attach(self, i: int) -> None:
        d = self.data
        b = self.object_body[i]
        hquat_inv = np.empty(4)
        mujoco.mju_negQuat(hquat_inv, d.xquat[self.hand_body])
        rel_pos = np.empty(3)
        mujoco.mju_rotVecQuat(rel_pos, d.xpos[b] - d.xpos[self.hand_body], hquat_inv)
        rel_quat = np.empty(4)
        mujoco.mju_mulQuat(rel_quat, hquat_inv, d.xquat[b])
        self.held, self._held_rel = i, (rel_pos, rel_quat)
        # A sleeping tree's kinematics are not recomputed: the held object must stay awake.
        self.model.tree_sleep_policy[self._obj_tree[i]] = mujoco.mjtSleepPolicy.mjSLEEP_NEVER
        for g in self._obj_geoms[i]:
            self.model.geom_contype[g] = HELD_CONTYPE
            self.model.geom_conaffinity[g] = STRUCTURE_BIT | OBJECT_BIT
        self._write_robot(self.data.qpos[self._robot_qadr].copy())
        mujoco.mj_forward(self.model, d)

    @property
    def held_name(self) -> str | None:
        return None if self.held is None else self.object_names[self.held]
