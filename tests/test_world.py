"""Layer 2-3: actions carried out in a room of known geometry (moves, collisions, pickup, pushes, depth)."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest
from tests.conftest import TEST_OBJECTS

from objdis.sim import robot as rb
from objdis.sim.renderer import ROBOT_SEG_ID, Renderer
from objdis.sim.segmentation import segmentation_ids
from objdis.sim.world import MotionConfig, World, mujoco_warnings

A = rb.ACTION_INDEX


def pose(w: World):
    s = w.state
    return (s.x, s.y, s.yaw, s.height, s.hand)


def test_move_ahead_and_rotate(room_world):
    w = room_world
    w.set_robot(rb.RobotState(0.0, 0.0, math.radians(90), rb.ARM_START_HEIGHT, rb.ARM_START_HAND))
    base = w.data.xpos[w.robot_root].copy()
    assert w.step_action(A["MoveAhead"]).success
    np.testing.assert_allclose(w.data.xpos[w.robot_root] - base, [0, 0.20, 0], atol=1e-9)
    assert w.step_action(A["RotateRight"]).success
    assert math.degrees(w.state.yaw) == pytest.approx(45.0)
    hand0 = w.hand_position()
    assert w.step_action(A["MoveArmZP"]).success  # 5 cm forward, along the heading
    along = np.array([math.cos(math.pi / 4), math.sin(math.pi / 4), 0])
    np.testing.assert_allclose(w.hand_position() - hand0, 0.05 * along, atol=1e-9)


def test_move_into_structure_fails_and_leaves_pose(room_world):
    w = room_world
    # base front at 0.62, counter at 0.7
    w.set_robot(rb.RobotState(0.4, 0.0, 0.0, rb.ARM_START_HEIGHT, rb.ARM_START_HAND))
    before, qpos = pose(w), w.data.qpos.copy()
    r = w.step_action(A["MoveAhead"])
    assert not r.success and r.reason == "collision" and "counter" in r.collided_with
    assert pose(w) == before
    np.testing.assert_allclose(w.data.qpos, qpos)
    # the hand lowered onto the counter top is refused as well, and stays above the top
    w.set_robot(rb.RobotState(0.4, 0.0, 0.0, 0.5, (0.0, 0.0, 0.45)))  # hand (0.97, 0, 1.13): over the counter
    results = [w.step_action(A["MoveArmHeightM"]) for _ in range(4)]
    assert [r.success for r in results] == [True, True, False, False]
    assert results[2].reason == "collision" and "counter" in results[2].collided_with
    assert w.state.height == pytest.approx(0.4) and 0.9 < w.hand_position()[2] < 1.0


def test_wall_collision_far_side(room_world):
    w = room_world
    w.set_robot(rb.RobotState(2.1, 1.5, 0.0, rb.ARM_START_HEIGHT, rb.ARM_START_HAND))
    results = [w.step_action(A["MoveAhead"]).success for _ in range(4)]
    assert results == [True, True, False, False]  # the gripper (0.37 m ahead) would enter the wall at x = 2.7
    assert w.state.x == pytest.approx(2.5)


def test_out_of_reach_fails(room_world):
    w = room_world
    before = pose(w)
    results = [w.step_action(A["MoveArmZP"]) for _ in range(10)]
    assert any(not r.success and r.reason == "out_of_reach" for r in results)
    assert w.state.hand[2] <= rb.REACH_MAX_M
    w.set_robot(rb.RobotState(*before[:4], before[4]))


def test_pickup_attaches_and_object_follows(room_world):
    w = room_world
    w.set_robot(rb.RobotState(0.4, 0.0, 0.0, 0.05, (0.0, 0.45, 0.26)))  # hand at (0.78, 0, 0.969): the apple
    assert not w.try_pickup("Mug")
    assert w.try_pickup("Apple") and w.held_name == "Apple"

    def in_hand_frame():
        R = w.data.xmat[w.hand_body].reshape(3, 3)
        return R.T @ (w.object_position("Apple") - w.data.xpos[w.hand_body])

    offset = in_hand_frame()
    moves = ["MoveArmHeightP", "MoveArmHeightP", "MoveArmZM", "RotateLeft", "MoveArmZM", "RotateLeft",
             "MoveAhead"]
    for name in moves:
        r = w.step_action(A[name])
        assert r.success, name
        np.testing.assert_allclose(in_hand_frame(), offset, atol=1e-6)
    assert w.object_position("Apple")[2] > 0.97
    assert r.success


def test_magnet_touches_in_a_state_leaves_the_robot_where_it_is(room_world):
    w = room_world
    over_apple = rb.RobotState(0.4, 0.0, 0.0, 0.05, (0.0, 0.45, 0.26))  # hand at (0.78, 0, 0.969)
    qpos, hand = w.data.qpos.copy(), w.hand_position()
    apple, mug = TEST_OBJECTS.index("Apple"), TEST_OBJECTS.index("Mug")
    assert w.magnet_touches(apple, over_apple) and not w.magnet_touches(mug, over_apple)
    assert not w.magnet_touches(apple)  # the current (start) configuration is far from it
    np.testing.assert_array_equal(w.data.qpos, qpos)
    np.testing.assert_array_equal(w.hand_position(), hand)
    w.set_robot(over_apple)
    assert w.magnet_touches(apple) and w.try_pickup("Apple") and w.held_name == "Apple"


def test_object_qpos_indices_address_each_free_joint(room_world):
    w = room_world
    q = w.object_qpos_indices()
    assert q.shape == (len(TEST_OBJECTS), 7) and len(set(q.ravel())) == q.size
    np.testing.assert_allclose(w.data.qpos[q[:, :3]], w.object_positions(), atol=1e-9)
    np.testing.assert_allclose(np.linalg.norm(w.data.qpos[q[:, 3:]], axis=1), 1.0, atol=1e-9)


def test_mujoco_warnings_names_what_fired(room_world):
    assert mujoco_warnings(room_world.data) == []
    room_world.data.warning[int(mujoco.mjtWarning.mjWARN_BADQACC)].number = 1
    assert mujoco_warnings(room_world.data) == ["mjWARN_BADQACC"]


def test_segmentation_ids_table(room_model):
    table = segmentation_ids(room_model, TEST_OBJECTS)
    assert table.shape == (room_model.ngeom,) and table.dtype == np.int32
    for i, name in enumerate(TEST_OBJECTS):
        assert (table[room_model.geom_bodyid == room_model.body(name).id] == i + 1).all()
    robot = room_model.body_rootid[room_model.geom_bodyid] == room_model.body("robot_base").id
    assert robot.any() and (table[robot] == ROBOT_SEG_ID).all()
    assert table[room_model.geom("counter").id] == 0 and table[room_model.geom("floor").id] == 0


def test_pushing_an_object_is_a_disturbance(room_world):
    w = room_world
    # the box stands on the floor at (0.6, -1.2); drive into it from the west with the arm low
    w.set_robot(rb.RobotState(0.0, -1.2, 0.0, 0.0, (0.0, -0.2, 0.35)))
    w.settle(0.3)
    w.take_snapshot()
    results = [w.step_action(A["MoveAhead"]) for _ in range(2)]
    assert any(r.simulated for r in results)
    assert "Box" in w.moved_objects()
    assert w.displacements()[TEST_OBJECTS.index("Box")] > 0.02
    assert w.moved_objects() == ["Box"]


def test_shortcut_matches_full_physics_when_nothing_is_near(room_model):
    outs = []
    for always in (False, True):
        w = World(room_model, TEST_OBJECTS, MotionConfig(always_simulate=always))
        w.reset()
        w.set_robot(rb.RobotState(-1.0, 1.0, 0.0, rb.ARM_START_HEIGHT, rb.ARM_START_HAND))
        w.settle(1.0)
        for name in ["MoveAhead", "RotateLeft", "MoveArmYP", "MoveAhead"]:
            w.step_action(A[name])
        outs.append((w.hand_position(), w.object_positions()))
    np.testing.assert_allclose(outs[0][0], outs[1][0], atol=1e-9)
    np.testing.assert_allclose(outs[0][1], outs[1][1], atol=2e-3)


def test_depth_is_the_distance_to_a_wall(room_model):
    w = World(room_model, TEST_OBJECTS)
    w.reset()
    # camera level (horizon 0), facing the east wall (inner face at x = 2.95), nothing in between at 1.5 m
    w.set_robot(rb.RobotState(1.8, 1.5, 0.0, 0.0, (0.0, -0.3, 0.1), horizon=0.0))
    r = Renderer(room_model, 64, 64, segmentation_ids(room_model, TEST_OBJECTS))
    try:
        d = r.render_ego(w.data, w.camera_id, rgb=False, segmentation=False)["depth"]
    finally:
        r.close()
    cam_x = w.data.cam_xpos[w.camera_id][0]
    np.testing.assert_allclose(d[16:48, 16:48], 2.95 - cam_x, rtol=2e-3)


def test_segmentation_ids_name_the_right_objects(room_model):
    w = World(room_model, TEST_OBJECTS)
    w.reset()
    w.set_robot(rb.RobotState(0.2, 0.0, 0.0, 0.0, (0.0, -0.3, 0.1), horizon=35.0))
    r = Renderer(room_model, 96, 96, segmentation_ids(room_model, TEST_OBJECTS))
    try:
        seg = r.render_ego(w.data, w.camera_id, rgb=False, depth=False)["segmentation"]
        rgb = r.render_ego(w.data, w.camera_id, depth=False, segmentation=False)["rgb"]
        seg_free = r.render_segmentation(w.data, w.camera_id)
        # a free camera looking down at the apple from 0.6 m sees it in the middle of the image
        cam = mujoco.MjvCamera()
        cam.type = mujoco.mjtCamera.mjCAMERA_FREE
        cam.lookat[:] = w.object_position("Apple")
        cam.distance, cam.azimuth, cam.elevation = 0.6, 180.0, -60.0
        above = r.render_segmentation(w.data, cam)
    finally:
        r.close()
    np.testing.assert_array_equal(seg, seg_free)
    apple = seg == TEST_OBJECTS.index("Apple") + 1
    mug = seg == TEST_OBJECTS.index("Mug") + 1
    assert apple.sum() > 5 and mug.sum() > 5
    # the apple is red and the mug blue in the RGB image where the segmentation says so
    assert rgb[apple][:, 0].mean() > 2 * rgb[apple][:, 2].mean()
    assert rgb[mug][:, 2].mean() > 2 * rgb[mug][:, 0].mean()
    apple_id = TEST_OBJECTS.index("Apple") + 1
    assert above[48, 48] == apple_id and (above == apple_id).sum() > 50
