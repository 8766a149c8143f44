"""The arm never passes through the robot's own head camera (a self-collision is refused)."""

from __future__ import annotations

import mujoco
import numpy as np

from objdis.sim import robot as rb

ARM_GEOMS = ("shoulder_visual", "upper_arm_visual", "upper_arm_collision", "elbow_visual", "forearm_visual",
             "forearm_collision", "gripper_visual", "carriage_visual")


def camera_inside_arm(world) -> list[str]:
    """Arm geoms (from the MJCF, independent of robot.py's model) whose surface contains the camera
    or comes within 1 cm of it."""
    m, d = world.model, world.data
    cam = d.cam_xpos[world.camera_id]
    inside = []
    for name in ARM_GEOMS:
        g = m.geom(name).id
        pos, mat, size = d.geom_xpos[g], d.geom_xmat[g].reshape(3, 3), m.geom_size[g]
        local = mat.T @ (cam - pos)
        t = m.geom_type[g]
        if t == mujoco.mjtGeom.mjGEOM_SPHERE:
            dist = np.linalg.norm(local) - size[0]
        elif t == mujoco.mjtGeom.mjGEOM_CAPSULE:
            z = np.clip(local[2], -size[1], size[1])
            dist = np.linalg.norm(local - np.array([0, 0, z])) - size[0]
        elif t == mujoco.mjtGeom.mjGEOM_BOX:
            dist = np.linalg.norm(np.maximum(np.abs(local) - size, 0.0))
        elif t == mujoco.mjtGeom.mjGEOM_CYLINDER:
            radial = max(np.hypot(local[0], local[1]) - size[0], 0.0)
            dist = np.hypot(radial, max(abs(local[2]) - size[1], 0.0))
        else:
            continue
        if dist < 0.01:
            inside.append(name)
    return inside


def test_raising_the_arm_from_the_start_pose_stops_before_the_camera(room_world):
    w = room_world
    results = [w.step_action(rb.ACTION_INDEX["MoveArmHeightP"]) for _ in range(12)]
    assert any(r.reason == "self_collision" for r in results)  # else the arm would reach the camera
    assert not camera_inside_arm(w)


def test_random_arm_motions_never_put_the_camera_inside_the_arm(room_world):
    w = room_world
    rng = np.random.default_rng(0)
    refused = 0
    for _ in range(400):
        r = w.step_action(int(rng.integers(8)))  # the 8 arm actions
        refused += r.reason == "self_collision"
        assert not camera_inside_arm(w), w.state
        assert not rb.self_collision(w.state)
    assert refused > 0


def test_check_state_refuses_a_self_collision(room_world):
    w = room_world
    st = rb.RobotState(w.state.x, w.state.y, w.state.yaw, 0.7, (0.0, 0.0, 0.25))
    assert rb.arm_hits_head(st)
    assert w.check_state(st)[0] == ["self_collision"]


def test_the_cached_answer_is_the_worked_out_one_wherever_the_base_stands():
    """self_collision keeps one answer per (height, hand): the same as working it out, for any base pose."""
    rng = np.random.default_rng(0)
    answers = set()
    for _ in range(300):
        hand = tuple(float(v) for v in np.round(rng.uniform([-0.4, -0.5, -0.1], [0.4, 0.4, 0.6]), 2))
        st = rb.RobotState(*rng.uniform(-3, 3, 2), float(rng.uniform(-3, 3)), float(rng.integers(11)) / 10, hand)
        assert rb.self_collision(st) == (rb.hand_hits_own_body(st) or rb.arm_hits_head(st))
        answers.add(rb.self_collision(st))
    assert answers == {True, False}


def reference_arm_hits_head(st: rb.RobotState) -> bool:
    """arm_hits_head written plainly: 25 points on each link, every point's distance to the head box and to the
    camera, no early exit (what the fast test, with its bounding sphere, must answer pose for pose)."""
    pts = rb.arm_points(st)
    if pts is None:
        return False
    shoulder, elbow, hand = pts
    carriage = np.array([0.0, st.lift_m, rb.CARRIAGE_FORWARD_M])
    head_c, head_h = np.array(rb.HEAD_CENTER_AGENT), np.array(rb.HEAD_HALF_SIZE)
    if (np.abs(carriage - head_c) < np.array(rb.CARRIAGE_HALF) + head_h + rb.SELF_MARGIN_M).all():
        return True
    t = np.linspace(0.0, 1.0, 25)[:, None]
    points = np.concatenate([shoulder[None], shoulder + t * (elbow - shoulder), elbow[None],
                             elbow + t * (hand - elbow), hand[None]])
    radii = np.array([rb.SHOULDER_RADIUS_M] + [rb.UPPER_ARM_RADIUS_M] * 25 + [rb.ELBOW_RADIUS_M]
                     + [rb.FOREARM_RADIUS_M] * 25 + [rb.GRIPPER_RADIUS_M])
    to_box = np.linalg.norm(np.maximum(np.abs(points - head_c) - head_h, 0.0), axis=1)
    camera = np.array([0.0, rb.CAMERA_HEIGHT_M, rb.CAMERA_FORWARD_M])
    return bool((to_box < radii + rb.SELF_MARGIN_M).any()
                or (np.linalg.norm(points - camera, axis=1) < radii + rb.CAMERA_CLEARANCE_M).any())


def test_the_head_test_gives_the_plain_answer_on_the_lattice():
    """Hand targets on the wrist's 5 cm lattice at every arm height (all 109,473 reachable ones gave the same answer
    when the fast test was written; a sample here), hits and misses both present, many near the head."""
    rng = np.random.default_rng(1)
    answers = []
    for _ in range(4000):
        hand = tuple(round(0.05 * int(v), 6) for v in rng.integers(-14, 15, 3))
        if rb.arm_ik(hand) is None:
            continue
        st = rb.RobotState(0.0, 0.0, 0.0, round(0.05 * int(rng.integers(21)), 6), hand)
        assert rb.arm_hits_head(st) == reference_arm_hits_head(st), st
        answers.append(rb.arm_hits_head(st))
    assert len(answers) > 500 and 0.05 < np.mean(answers) < 0.95
