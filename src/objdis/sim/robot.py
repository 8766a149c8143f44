"""The robot's kinematics and the 11 actions of the original, independent of MuJoCo.

Frames (documented once, used everywhere):

- **world**: MuJoCo's, z up. The base pose is (x, y, yaw); yaw = 0 faces +x.
- **agent frame** (ManipulaTHOR's convention, used by every observation vector): x right, y up,
  z forward, origin on the floor under the base centre.
- **arm-root frame**: the agent frame translated to the arm root (which rides the lift). The wrist
  actions move the hand by 5 cm along its axes; the hand target is solved to joint angles by the
  analytic IK below (shoulder yaw, then a planar 2-link shoulder/elbow solution, wrist kept level).

Action order and step sizes are the original's (see shared/reference/original-implementation.md).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, replace

import numpy as np

ACTIONS: tuple[str, ...] = (
    "MoveArmHeightP",
    "MoveArmHeightM",
    "MoveArmXP",
    "MoveArmXM",
    "MoveArmYP",
    "MoveArmYM",
    "MoveArmZP",
    "MoveArmZM",
    "MoveAhead",
    "RotateRight",
    "RotateLeft",
)
ACTION_INDEX = {name: i for i, name in enumerate(ACTIONS)}

MOVE_AHEAD_M = 0.20  # MoveAhead step (m)
ROTATE_DEG = 45.0  # RotateRight / RotateLeft step (deg)
WRIST_STEP_M = 0.05  # wrist x/y/z step in the arm-root frame (m)
HEIGHT_STEP = 0.05  # step of the normalised arm height h in [0, 1]
LIFT_MIN_M = 0.451  # arm-root height at h = 0 (ManipulaTHOR's range)
LIFT_MAX_M = 1.801  # arm-root height at h = 1

# Geometry, matching assets/robot.xml.
BASE_RADIUS_M = 0.22
ARM_ROOT_FORWARD_M = 0.12  # arm root ahead of the base centre (lift at 0.08, root +0.04)
UPPER_ARM_M = 0.33
FOREARM_M = 0.33
REACH_MIN_M = 0.08
REACH_MAX_M = UPPER_ARM_M + FOREARM_M - 0.01
HAND_MIN_FORWARD_M = -0.05  # the hand may not go behind the arm root (the mast is there)
CAMERA_HEIGHT_M = 1.5
CAMERA_FORWARD_M = 0.16  # head at 0.10, camera 0.06 ahead of it
CAMERA_FOVY_DEG = 100.0
# The head (robot.xml's head box at 0.10 m ahead, 1.5 m up) and the camera ahead of it: no arm link
# may enter this volume (the self-collision Unity refuses; MuJoCo is told not to compute it).
HEAD_CENTER_AGENT = (0.0, CAMERA_HEIGHT_M, 0.10)  # x right, y up, z forward
HEAD_HALF_SIZE = (0.09, 0.04, 0.05)  # half sizes along x right, y up, z forward
CAMERA_CLEARANCE_M = 0.02  # no arm link surface closer than this to the camera's optical centre (the lens)
SELF_MARGIN_M = 0.01
# Arm link radii (robot.xml's collision / visual geoms): carriage box, shoulder, upper arm, elbow, forearm, gripper.
CARRIAGE_FORWARD_M, CARRIAGE_HALF = 0.08, (0.06, 0.04, 0.03)
SHOULDER_RADIUS_M = 0.035
UPPER_ARM_RADIUS_M = 0.025
ELBOW_RADIUS_M = 0.03
FOREARM_RADIUS_M = 0.02
GRIPPER_RADIUS_M = 0.035

# Tolerances of the reach and joint-limit checks: a configuration reached part-way through a motion is
# read back from forward kinematics (float error ~1e-15) and rounded to LATTICE_DECIMALS; it must
# stay valid for arm_ik exactly at the limits (0.65 + 2e-16 m is within reach).
LIMIT_TOL_M = 1e-6
LIMIT_TOL_RAD = 1e-4
LATTICE_DECIMALS = 6

# Joint limits (radians), matching robot.xml.
SHOULDER_YAW_LIMIT = 2.6
SHOULDER_PITCH_RANGE = (-2.2, 1.75)
ELBOW_RANGE = (-0.05, 3.0)

ARM_JOINTS = ("lift", "shoulder_yaw", "shoulder_pitch", "elbow", "wrist_pitch")
BASE_JOINTS = ("base_x", "base_y", "base_yaw")
ROBOT_JOINTS = BASE_JOINTS + ("head_tilt",) + ARM_JOINTS


@dataclass(frozen=True)
class RobotState:
    """Everything that fixes the robot's configuration.

    x, y: base position (m, world); yaw: heading (rad, world, 0 = +x);
    height: normalised arm height h in [0, 1]; hand: hand target in the arm-root frame
    (x right, y up, z forward, m); horizon: camera pitch (deg, + = looking down).
    """

    x: float
    y: float
    yaw: float
    height: float
    hand: tuple[float, float, float]
    horizon: float = 30.0

    @property
    def lift_m(self) -> float:
        return LIFT_MIN_M + self.height * (LIFT_MAX_M - LIFT_MIN_M)


# The arm's start pose: the hand 25 cm in front of the arm root at 1 m, low in the camera's view
# (it occludes what lies behind it, as in ManipulaTHOR), 0.37 m ahead of the base centre.
ARM_START_HEIGHT = 0.4
ARM_START_HAND = (0.0, 0.0, 0.25)


def arm_ik(hand: tuple[float, float, float]) -> tuple[float, float, float, float] | None:
    """Joint angles (shoulder_yaw, shoulder_pitch, elbow, wrist_pitch) putting the hand at `hand`.

    `hand` is in the arm-root frame (x right, y up, z forward). Returns None when the target is out
    of reach or outside the joint limits. Elbow-up solution; the wrist keeps the gripper level.
    """
    hx, hy, hz = (float(v) for v in hand)
    dist = math.sqrt(hx * hx + hy * hy + hz * hz)
    tol, atol = LIMIT_TOL_M, LIMIT_TOL_RAD
    if not (REACH_MIN_M - tol <= dist <= REACH_MAX_M + tol) or hz < HAND_MIN_FORWARD_M - tol:
        return None
    # Robot frame: forward = hz, left = -hx, up = hy.
    fwd, left, up = hz, -hx, hy
    r = math.hypot(fwd, left)
    yaw = math.atan2(left, fwd) if r > 1e-9 else 0.0
    if abs(yaw) > SHOULDER_YAW_LIMIT + atol:
        return None
    l1, l2 = UPPER_ARM_M, FOREARM_M
    cos_inner = (l1 * l1 + dist * dist - l2 * l2) / (2 * l1 * dist)
    inner = math.acos(max(-1.0, min(1.0, cos_inner)))
    elev1 = math.atan2(up, r) + inner  # upper-arm elevation above horizontal (elbow up)
    ex, ez = l1 * math.cos(elev1), l1 * math.sin(elev1)
    elev2 = math.atan2(up - ez, r - ex)  # forearm elevation
    # Pitch joints rotate about +y: positive turns +x downwards, so joint = -elevation.
    shoulder_pitch = -elev1
    elbow = -(elev2 - elev1)
    wrist = -(shoulder_pitch + elbow)
    if not (SHOULDER_PITCH_RANGE[0] - atol <= shoulder_pitch <= SHOULDER_PITCH_RANGE[1] + atol):
        return None
    if not (ELBOW_RANGE[0] - atol <= elbow <= ELBOW_RANGE[1] + atol):
        return None
    return yaw, shoulder_pitch, elbow, wrist


def wrap_yaw(yaw: float) -> float:
    """A heading in (-pi, pi]: one value per direction (atan2 gives -pi or +pi for the same one)."""
    y = math.atan2(math.sin(yaw), math.cos(yaw))
    return math.pi if y <= -math.pi + 1e-12 else y


def reachable(state: RobotState) -> bool:
    """Can the arm's joints put the hand at the state's hand target (reach and joint limits)?"""
    return arm_ik(state.hand) is not None


def snap_hand(hand) -> tuple[float, float, float]:
    """A hand target read back from forward kinematics, rounded to the lattice's precision."""
    return tuple(round(float(v), LATTICE_DECIMALS) for v in hand)


def arm_root_in_agent(state: RobotState) -> np.ndarray:
    """Arm-root position in the agent frame (x right, y up, z forward)."""
    return np.array([0.0, state.lift_m, ARM_ROOT_FORWARD_M])


def hand_in_agent(state: RobotState) -> np.ndarray:
    """Hand (gripper centre) position in the agent frame."""
    return arm_root_in_agent(state) + np.asarray(state.hand, dtype=float)


def agent_to_world(state: RobotState, p_agent: np.ndarray) -> np.ndarray:
    """A point in the agent frame (x right, y up, z forward) to world coordinates."""
    return pose_to_world(state.x, state.y, state.yaw, p_agent)


def pose_to_world(x: float, y: float, yaw: float, p_agent: np.ndarray) -> np.ndarray:
    """A point in the agent frame of a base at (x, y, yaw) to world coordinates (the inverse of world_to_agent)."""
    right, up, fwd = p_agent
    c, s = math.cos(yaw), math.sin(yaw)
    # forward = (c, s), left = (-s, c), right = (s, -c)
    return np.array([x + fwd * c + right * s, y + fwd * s - right * c, up])


def world_to_agent(x: float, y: float, yaw: float, p_world: np.ndarray) -> np.ndarray:
    """World points (3,) or (N, 3) into the agent frame of a base at (x, y, yaw)."""
    p = np.asarray(p_world, dtype=float)
    dx, dy = p[..., 0] - x, p[..., 1] - y
    c, s = math.cos(yaw), math.sin(yaw)
    fwd = dx * c + dy * s
    left = -dx * s + dy * c
    if p.ndim == 1:  # one point (the planners' hot path): a plain array is 3x faster than a stack
        return np.array([-left, p[2], fwd])
    return np.stack([-left, p[..., 2], fwd], axis=-1)


def hand_hits_own_body(state: RobotState) -> bool:
    """The hand inside the base drum (self-collision, which MuJoCo is told not to compute)."""
    p = hand_in_agent(state)
    return p[1] < 0.40 and math.hypot(p[0], p[2]) < BASE_RADIUS_M + 0.05


def arm_points(state: RobotState) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """(shoulder, elbow, hand) centres in the agent frame, None if the hand target is unreachable."""
    ik = arm_ik(state.hand)
    if ik is None:
        return None
    yaw, pitch, _, _ = ik
    elev = -pitch
    root = arm_root_in_agent(state)
    # robot frame forward = z, left = -x, up = y
    d = np.array([-math.cos(elev) * math.sin(yaw), math.sin(elev), math.cos(elev) * math.cos(yaw)])
    return root, root + UPPER_ARM_M * d, root + np.asarray(state.hand, dtype=float)


_LINK_T = np.concatenate([[0.0], np.linspace(0.0, 1.0, 25), [0.0], np.linspace(0.0, 1.0, 25), [0.0]])[:, None]
_LINK_RADII = np.concatenate([[SHOULDER_RADIUS_M], np.full(25, UPPER_ARM_RADIUS_M), [ELBOW_RADIUS_M],
                              np.full(25, FOREARM_RADIUS_M), [GRIPPER_RADIUS_M]])
_LINK_FROM = np.repeat([0, 0, 1, 1, 2], [1, 25, 1, 25, 1])  # each point: its link's start (shoulder, elbow, hand)
_LINK_TO = np.repeat([0, 1, 1, 2, 2], [1, 25, 1, 25, 1])  # and end; a joint's point is its own start
_HEAD_C, _HEAD_H = np.array(HEAD_CENTER_AGENT), np.array(HEAD_HALF_SIZE)
_CAMERA_AGENT = np.array([0.0, CAMERA_HEIGHT_M, CAMERA_FORWARD_M])
# A sphere around the head that holds every point a link point must come within to hit the head or the camera:
# an arm whose two segments stay outside it cannot hit either (the cheap test that settles most poses).
_HEAD_REACH_M = max(math.sqrt(sum(h * h for h in HEAD_HALF_SIZE)) + SELF_MARGIN_M,
                    float(np.linalg.norm(_CAMERA_AGENT - _HEAD_C)) + CAMERA_CLEARANCE_M) + float(_LINK_RADII.max())


def _segment_distance(a: np.ndarray, b: np.ndarray, p: np.ndarray) -> float:
    """Distance from point p to the segment a-b (3-vectors)."""
    ab, ap = b - a, p - a
    t = min(max(float(ab @ ap) / max(float(ab @ ab), 1e-12), 0.0), 1.0)
    return float(np.linalg.norm(ap - t * ab))


def _link_points(shoulder: np.ndarray, elbow: np.ndarray, hand: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(53, 3) points of the arm's links (shoulder, the upper arm's 25, elbow, the forearm's 25, gripper) and
    each point's link radius: start + t * (end - start) for every point in one broadcast."""
    joints = np.stack([shoulder, elbow, hand])
    a = joints[_LINK_FROM]
    return a + _LINK_T * (joints[_LINK_TO] - a), _LINK_RADII


def arm_hits_head(state: RobotState) -> bool:
    """Does any arm link (carriage, shoulder, upper arm, elbow, forearm, gripper) enter the head or
    come within CAMERA_CLEARANCE_M of the camera? Refused like any self-collision."""
    pts = arm_points(state)
    if pts is None:
        return False
    shoulder, elbow, hand = pts
    m = SELF_MARGIN_M
    carriage_c = (0.0, state.lift_m, CARRIAGE_FORWARD_M)
    # the carriage box against the head box: overlap of two axis-aligned boxes
    if all(abs(c1 - c2) < h1 + h2 + m
           for c1, c2, h1, h2 in zip(carriage_c, HEAD_CENTER_AGENT, CARRIAGE_HALF, HEAD_HALF_SIZE, strict=True)):
        return True
    if min(_segment_distance(shoulder, elbow, _HEAD_C), _segment_distance(elbow, hand, _HEAD_C)) > _HEAD_REACH_M + 1e-6:
        return False  # the whole arm is far from the head (most poses): the points' test below would say so too
    pts_, r = _link_points(shoulder, elbow, hand)  # every link's points at once: one test for all of them
    outside = np.maximum(np.abs(pts_ - _HEAD_C) - _HEAD_H, 0.0)  # each point to the head box, per axis
    if (np.einsum("ij,ij->i", outside, outside) < (r + m) ** 2).any():  # squared: the norm test
        return True
    to_camera = pts_ - _CAMERA_AGENT
    return bool((np.einsum("ij,ij->i", to_camera, to_camera) < (r + CAMERA_CLEARANCE_M) ** 2).any())


def self_collision(state: RobotState) -> bool:
    """The arm in the robot's own body: the hand in the base drum, or a link in the head / camera. It depends
    on the arm's height and hand target only, so each pair is worked out once a process (the expert and the
    world ask for the same lattice poses again and again)."""
    return _arm_in_body(float(state.height), tuple(float(v) for v in state.hand))


@functools.lru_cache(maxsize=1 << 16)
def _arm_in_body(height: float, hand: tuple[float, float, float]) -> bool:
    arm = RobotState(0.0, 0.0, 0.0, height, hand)
    return hand_hits_own_body(arm) or arm_hits_head(arm)


def propose(state: RobotState, action: int) -> tuple[RobotState | None, str]:
    """The state an action aims for and "", or None and why it is refused before any collision check:
    "height_limit" (arm height outside [0, 1]), "out_of_reach" (hand out of reach or joint limits),
    "self_collision" (the arm into the robot's own body or head). Base motions are always proposed;
    the world checks them for collisions."""
    name = ACTIONS[action]
    if name == "MoveAhead":
        return replace(
            state,
            x=state.x + MOVE_AHEAD_M * math.cos(state.yaw),
            y=state.y + MOVE_AHEAD_M * math.sin(state.yaw),
        ), ""
    if name in ("RotateRight", "RotateLeft"):
        sign = -1.0 if name == "RotateRight" else 1.0  # right = clockwise seen from above
        return replace(state, yaw=wrap_yaw(state.yaw + sign * math.radians(ROTATE_DEG))), ""
    if name.startswith("MoveArmHeight"):
        h = round(state.height + (HEIGHT_STEP if name.endswith("P") else -HEIGHT_STEP), LATTICE_DECIMALS)
        if not (0.0 <= h <= 1.0):
            return None, "height_limit"
        new = replace(state, height=h)
    else:
        axis = "XYZ".index(name[len("MoveArm")])
        delta = WRIST_STEP_M if name.endswith("P") else -WRIST_STEP_M
        hand = list(state.hand)
        hand[axis] = round(hand[axis] + delta, LATTICE_DECIMALS)
        new = replace(state, hand=(hand[0], hand[1], hand[2]))
        if arm_ik(new.hand) is None:
            return None, "out_of_reach"
    if self_collision(new):
        return None, "self_collision"
    return new, ""


def apply_action(state: RobotState, action: int) -> RobotState | None:
    """The state an action aims for, or None if it is refused before any collision check
    (`propose` says why)."""
    return propose(state, action)[0]


def joint_values(state: RobotState) -> dict[str, float] | None:
    """Joint values (MuJoCo qpos) for a state, None when the hand target is unreachable (one IK)."""
    ik = arm_ik(state.hand)
    if ik is None:
        return None
    yaw_j, pitch, elbow, wrist = ik
    return {
        "base_x": state.x,
        "base_y": state.y,
        "base_yaw": state.yaw,
        "head_tilt": math.radians(state.horizon),
        "lift": state.lift_m,
        "shoulder_yaw": yaw_j,
        "shoulder_pitch": pitch,
        "elbow": elbow,
        "wrist_pitch": wrist,
    }


def joint_positions(state: RobotState) -> dict[str, float]:
    """Joint values (MuJoCo qpos) for a state. The hand target must be reachable (see `reachable`):
    an unreachable one raises ValueError (callers that probe configurations use `joint_values`)."""
    jp = joint_values(state)
    if jp is None:
        raise ValueError(f"hand target {state.hand} is out of reach")
    return jp


def camera_intrinsics(width: int, height: int, fovy_deg: float = CAMERA_FOVY_DEG) -> np.ndarray:
    """Pinhole K (3x3) of the head camera: square pixels, principal point at the image centre."""
    f = 0.5 * height / math.tan(math.radians(fovy_deg) / 2)
    return np.array([[f, 0.0, width / 2.0], [0.0, f, height / 2.0], [0.0, 0.0, 1.0]])
