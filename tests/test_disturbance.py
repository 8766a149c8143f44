"""Layer 2: one disturbance rule (SRwD): objects other than the exempt source / destination moved > 2 cm."""

from __future__ import annotations

from objdis.sim import robot as rb
from objdis.sim.world import DISTURBANCE_M

A = rb.ACTION_INDEX


def push_the_box(w, exempt=()):
    # the box stands on the floor at (0.6, -1.2); drive into it from the west with the arm low
    w.set_robot(rb.RobotState(0.0, -1.2, 0.0, 0.0, (0.0, -0.2, 0.35)))
    w.settle(0.3)
    w.take_snapshot(exempt=exempt)
    for _ in range(2):
        w.step_action(A["MoveAhead"])
    assert w.displacements()[w.object_index["Box"]] > DISTURBANCE_M


def test_a_pushed_object_is_moved_and_sets_the_disturbance(room_world):
    push_the_box(room_world)
    assert room_world.moved_objects() == ["Box"]
    assert room_world.disturbance() == room_world.displacements()[room_world.object_index["Box"]]


def test_exempt_objects_never_count(room_world):
    push_the_box(room_world, exempt=("Box", "Mug"))
    assert room_world.moved_objects() == []
    assert room_world.disturbance() < DISTURBANCE_M  # only the Apple counts, and it stayed


def test_a_reset_forgets_the_exempt_objects(room_world):
    room_world.take_snapshot(exempt=("Box",))
    room_world.reset()
    assert room_world.exempt == frozenset()
