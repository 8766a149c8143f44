"""Layer 2: the object location estimator against analytic references (synthetic depth and masks)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from objdis.perception.gate import MaskGate
from objdis.perception.geometry import agent_to_start, backproject
from objdis.perception.locator import UNSEEN, LocatorConfig, ObjectLocator
from objdis.sim.robot import camera_intrinsics, world_to_agent
from objdis.task.odometry import start_to_agent


def look_at(eye, target) -> np.ndarray:
    """Camera-to-world (OpenGL: looks along -z, y up) at `eye` looking at `target`, world z up."""
    eye, target = np.asarray(eye, float), np.asarray(target, float)
    back = eye - target
    back /= np.linalg.norm(back)
    right = np.cross([0.0, 0.0, 1.0], back)
    right /= np.linalg.norm(right)
    up = np.cross(back, right)
    T = np.eye(4)
    T[:3, :3] = np.stack([right, up, back], axis=1)
    T[:3, 3] = eye
    return T


def render_plane_patch(T, K, size, point, half=0.05):
    """Depth of a fronto-parallel square patch centred on `point` (planar depth), and its mask."""
    pc = np.linalg.inv(T) @ np.append(point, 1.0)
    z = -pc[2]
    u = K[0, 0] * pc[0] / z + K[0, 2]
    v = -K[1, 1] * pc[1] / z + K[1, 2]
    r = K[0, 0] * half / z
    vv, uu = np.mgrid[0:size, 0:size] + 0.5
    mask = (np.abs(uu - u) <= r) & (np.abs(vv - v) <= r)
    depth = np.full((size, size), 20.0)
    depth[mask] = z
    return depth, mask


@pytest.mark.parametrize("size", [64, 224])
def test_backprojection_at_pixel_centres_recovers_the_surface(size):
    K = camera_intrinsics(size, size)
    T = look_at((0.3, -0.2, 1.5), (1.5, 0.4, 0.9))
    point = np.array([1.5, 0.4, 0.9])
    depth, mask = render_plane_patch(T, K, size, point)
    pts = backproject(depth, mask, K, T)
    # every point lies on the patch plane (through `point`, facing the camera) ...
    normal = T[:3, 2]
    assert np.abs((pts - point) @ normal).max() < 1e-9
    # ... and the patch's pixels average to its centre, within one pixel's footprint at that depth
    footprint = np.linalg.norm(point - T[:3, 3]) / K[0, 0]
    assert np.linalg.norm(pts.mean(axis=0) - point) < footprint

    # an empty mask: no points, the shape the scan would give (the estimator adds nothing)
    empty = backproject(depth, np.zeros_like(mask), K, T)
    assert empty.shape == (0, 3) and empty.dtype == pts.dtype

def test_frames_round_trip_and_follow_the_agent():
    rng = np.random.default_rng(0)
    pts = rng.normal(size=(5, 3))
    belief = (0.4, -1.2, math.radians(135.0))
    back = np.stack([start_to_agent(belief, p) for p in agent_to_start(belief, pts)])
    assert np.allclose(back, pts)
    # a world point seen from two poses: the agent-frame coordinates differ, the start-frame ones agree
    world = np.array([[2.0, 1.0, 0.8]])
    start = (0.0, 0.0, 0.0)
    moved = (0.5, 0.3, math.radians(45.0))
    a0 = world_to_agent(*start, world)
    a1 = world_to_agent(*moved, world)
    # the belief of the moved pose in the start frame (start faces +x: right = -y, forward = +x)
    b1 = (-(moved[1] - start[1]), moved[0] - start[0], moved[2] - start[2])
    assert np.allclose(agent_to_start((0.0, 0.0, 0.0), a0), agent_to_start(b1, a1))


def test_a_known_point_is_recovered_and_followed_through_motion():
    loc = ObjectLocator()
    obj_agent = np.array([[0.3, 0.9, 1.2]])  # right, up, forward of the start pose
    belief0 = (0.0, 0.0, 0.0)
    assert np.allclose(loc.output(np.zeros(3), belief0), [UNSEEN] * 3)  # before first seen
    loc.observe(obj_agent, belief0)
    hand = np.array([0.0, 1.0, 0.3])
    assert np.allclose(loc.output(hand, belief0), np.abs(obj_agent[0] - hand))
    # turn left 90 deg and move 0.5 m: the object is now to the right and behind
    belief1 = (-0.5, 0.0, math.radians(90.0))
    # by hand: the agent stands at start-frame (x, z) = (-0.5, 0) facing -x, so its right is +z and
    # the object at (0.3, 1.2) is 1.2 m to its right and 0.8 m behind
    expected = np.array([1.2, 0.9, -0.8])
    assert np.allclose(loc.estimate_agent(belief1), expected)
    # out of view (occluded): the estimate stays
    loc.observe(np.zeros((0, 3)), belief1)
    assert np.allclose(loc.estimate_agent(belief1), expected)


def test_aggregation_weights_points_and_recency():
    belief = (0.0, 0.0, 0.0)
    a, b = np.zeros((1, 3)), np.ones((3, 3))
    count = ObjectLocator(LocatorConfig(weighting="count"))
    count.observe(a, belief)
    count.observe(b, belief)
    assert np.allclose(count.estimate_agent(belief), 0.75)  # 3 of 4 points at 1
    recency = ObjectLocator(LocatorConfig(weighting="recency"))
    recency.observe(a, belief)  # weight 1 * 1
    recency.observe(b, belief)  # weight 2 * 3
    assert np.allclose(recency.estimate_agent(belief), 6.0 / 7.0)


def test_reobservation_corrects_a_wrong_estimate():
    loc = ObjectLocator()
    belief = (0.0, 0.0, 0.0)
    loc.observe(np.array([[1.0, 1.0, 1.0]]), belief)
    loc.observe(np.full((99, 3), 2.0), belief)
    assert np.allclose(loc.estimate_agent(belief), 1.99)


def test_signed_output_has_a_validity_flag():
    loc = ObjectLocator(LocatorConfig(signed=True))
    belief = (0.0, 0.0, 0.0)
    assert np.array_equal(loc.output(np.zeros(3), belief), np.zeros(4))
    loc.observe(np.array([[-0.2, 0.5, 1.0]]), belief)
    assert np.allclose(loc.output(np.zeros(3), belief), [-0.2, 0.5, 1.0, 1.0])


def test_the_gt_mask_gate():
    gate = MaskGate()
    mask = np.zeros((224, 224), bool)
    mask[:5, :4] = True  # 20 px
    assert gate.keep(mask, (0, 0), (1.0, 1.0))
    assert not gate.keep(mask, (0, 0), (1.2, 1.2))  # 1.7 m away
    small = np.zeros((224, 224), bool)
    small[:19, :1] = True
    assert not gate.keep(small, (0, 0), (0.5, 0.0))
    assert not gate.apply(small, (0, 0), (0.5, 0.0)).any()
    low = np.zeros((64, 64), bool)
    low[:2, :1] = True  # 2 px at 64 = ~24 px at 224
    assert gate.keep(low, (0, 0), (0.5, 0.0))
    assert MaskGate(enabled=False).keep(small, (0, 0), (9.0, 0.0))


def test_in_the_env_the_estimate_matches_the_ground_truth_vector_and_survives_turning_away():
    """No noise, GT masks: the estimator's output tracks the privileged ArmPointNav vector (surface
    points sit a few cm in front of the object's centre), and keeps doing so once the source is out of view."""
    from objdis.perception.gate import MaskGate
    from objdis.perception.stage import LocationEstimates
    from objdis.sim import robot as rb
    from objdis.task.env import EnvConfig, ObjDisEnv

    env = LocationEstimates(ObjDisEnv(EnvConfig(kitchen_size="tiny", width=96, height=96)),
                            gate=MaskGate(enabled=False))
    try:
        for seed in range(40):
            obs, info = env.reset(seed=seed)
            if info["source_pixels"] >= 30:
                break
        else:
            pytest.fail("no tiny task with the source in view at the start")
        assert np.abs(obs["source_location"] - obs["arm_pointnav"]).max() < 0.08
        assert np.array_equal(obs["object_location"], obs["source_location"])
        for _ in range(4):  # turn away: 180 deg
            obs, *_ , info = env.step(rb.ACTION_INDEX["RotateLeft"])
        assert info["source_pixels"] == 0
        assert np.abs(obs["source_location"] - obs["arm_pointnav"]).max() < 0.08
        # the info's error (the episode's estimate_error_* metrics): a few cm, the surface to the centre
        assert 0.0 <= info["source_estimate_error"] < 0.12
        assert math.isnan(info["destination_estimate_error"]) or info["destination_estimate_error"] >= 0.0
        gap = np.linalg.norm(np.asarray(info["source_position"]) - np.asarray(info["destination_position"]))
        # the source estimate from the destination: the objects' distance, give or take the estimate's error
        assert abs(info["source_estimate_to_destination"] - gap) <= info["source_estimate_error"] + 1e-6
    finally:
        env.close()


def test_corrupted_masks_reach_the_policy_and_the_estimator_alike():
    from objdis.perception.corruption import MaskCorruption
    from objdis.perception.gate import MaskGate
    from objdis.perception.locator import UNSEEN
    from objdis.perception.stage import LocationEstimates
    from objdis.task.env import EnvConfig, ObjDisEnv

    env = LocationEstimates(ObjDisEnv(EnvConfig(kitchen_size="tiny", width=64, height=64)),
                            gate=MaskGate(enabled=False), corruption=MaskCorruption("missing", 0.0), write_masks=True)
    try:
        for seed in range(40):
            obs, info = env.reset(seed=seed)
            if info["source_pixels"] > 0:
                break
        assert info["source_pixels"] > 0
        assert not obs["source_mask"].any()  # recall 0: the policy sees no mask ...
        assert np.allclose(obs["source_location"], UNSEEN)  # ... and the estimator saw nothing
    finally:
        env.close()


def test_bench_perception_times_the_estimator_beside_the_env_step():
    from objdis.perception.bench import measure_estimator
    from objdis.task.env import EnvConfig

    row = measure_estimator(EnvConfig(kitchen_size="tiny", width=32, height=32), steps=10)
    assert row["steps"] == 10 and row["env_step_ms"] > 0 and row["estimator_ms"] > 0
    assert row["estimator_share_of_env_step"] == row["estimator_ms"] / row["env_step_ms"]


def test_mode_keeps_the_place_seen_most_and_ignores_scattered_false_alarms():
    """A source seen 10 frames of 5 points at A, with false alarms of 8 points in 4 frames at 4 other places
    (a predicted mask marking other things): the count-weighted mean is dragged ~1 m off, "mode" keeps A."""
    belief = (0.0, 0.0, 0.0)
    a = np.array([1.0, 0.0, 2.0])
    count, mode = ObjectLocator(), ObjectLocator(LocatorConfig(weighting="mode"))
    alarms = [np.array(p, dtype=float) for p in ([4.0, 0.0, 0.0], [4.0, 0.5, 4.0], [5.0, 0.0, 2.0], [3.0, 0.0, -1.0])]
    for i in range(14):
        pts = np.tile(a + 0.01 * (i % 3), (5, 1)) if i < 10 else np.tile(alarms[i - 10], (8, 1))
        for loc in (count, mode):
            loc.observe(pts, belief)
    assert np.linalg.norm(count.estimate_start() - a) > 0.5
    assert np.linalg.norm(mode.estimate_start() - a) < 0.02
    # a single frame: its own mean; two places of equal support: the earlier
    one = ObjectLocator(LocatorConfig(weighting="mode"))
    one.observe(np.tile(a, (3, 1)), belief)
    assert np.allclose(one.estimate_start(), a)
    one.observe(np.tile(a + [1.0, 0.0, 0.0], (3, 1)), belief)
    assert np.allclose(one.estimate_start(), a)
    with pytest.raises(ValueError, match="mode_radius_m"):
        LocatorConfig(weighting="mode", mode_radius_m=0.0)


def test_the_frame_median_stays_on_the_object_when_the_mask_spills_behind_it():
    """A frame of 60 points on an object 1.5 m ahead and 40 on the wall 1 m behind it (a predicted mask past its
    outline): the mean lands 40 cm back, the per-axis median on the object; with no spill both are the same."""
    belief = (0.0, 0.0, 0.0)
    rng = np.random.default_rng(0)
    obj = np.array([0.1, 0.9, 1.5]) + rng.uniform(-0.03, 0.03, (60, 3))
    wall = np.array([0.1, 0.9, 2.5]) + rng.uniform(-0.05, 0.05, (40, 3))
    mean, median = ObjectLocator(), ObjectLocator(LocatorConfig(frame_point="median"))
    for loc in (mean, median):
        loc.observe(np.concatenate([obj, wall]), belief)
    truth = agent_to_start(belief, obj).mean(axis=0)
    assert np.linalg.norm(mean.estimate_start() - truth) > 0.35
    assert np.linalg.norm(median.estimate_start() - truth) < 0.05
    clean_mean, clean_median = ObjectLocator(), ObjectLocator(LocatorConfig(frame_point="median"))
    for loc in (clean_mean, clean_median):
        loc.observe(obj, belief)
    assert np.linalg.norm(clean_mean.estimate_start() - clean_median.estimate_start()) < 0.02
    with pytest.raises(ValueError, match="frame_point"):
        LocatorConfig(frame_point="trimmed")


def test_restart_forgets_a_place_the_object_left():
    """An object seen 30 frames at A, then pushed 0.3 m to B: averaged in (the original) the estimate
    stays near A; with restart_m the first frame at B restarts it there."""
    a, b = np.array([[0.0, 0.0, 1.0]]), np.array([[0.3, 0.0, 1.0]])
    plain, restart = ObjectLocator(), ObjectLocator(LocatorConfig(restart_m=0.1))
    for loc in (plain, restart):
        for _ in range(30):
            loc.observe(a, (0.0, 0.0, 0.0))
        loc.observe(b, (0.0, 0.0, 0.0))
    assert np.linalg.norm(plain.estimate_start() - np.array([0.0, 0.0, 1.0])) < 0.02
    assert np.allclose(restart.estimate_start(), [0.3, 0.0, 1.0])
    near = ObjectLocator(LocatorConfig(restart_m=0.1))  # a frame within restart_m is averaged in as usual
    near.observe(a, (0.0, 0.0, 0.0))
    near.observe(a + [0.05, 0.0, 0.0], (0.0, 0.0, 0.0))
    assert np.allclose(near.estimate_start(), [0.025, 0.0, 1.0])
    with pytest.raises(ValueError, match="restart_m"):
        LocatorConfig(restart_m=0.0)


@pytest.mark.parametrize("roles,dest", [("source", None), ("both", 0.1)])
def test_restart_reaches_the_roles_it_names(roles, dest):
    from objdis.perception.stage import LocationEstimates
    from objdis.task.env import EnvConfig, ObjDisEnv

    env = LocationEstimates(ObjDisEnv(EnvConfig(kitchen_size="tiny", width=32, height=32)),
                            LocatorConfig(restart_m=0.1, restart_roles=roles))
    try:
        assert env.locators[0].cfg.restart_m == 0.1 and env.locators[1].cfg.restart_m == dest
    finally:
        env.close()
    with pytest.raises(ValueError, match="restart_roles"):
        LocatorConfig(restart_roles="destination")


def test_the_seen_gate_judges_a_mask_by_its_own_pixels_and_depth():
    """gate.predicted (beyond the paper): the GT gate's thresholds on a predicted mask, from its points."""
    gate = MaskGate(predicted=True)
    mask = np.zeros((224, 224), bool)
    mask[:5, :4] = True  # 20 px
    assert gate.keep_seen(mask, np.full(20, 1.4))
    assert not gate.keep_seen(mask, np.r_[np.full(11, 1.6), np.full(9, 0.5)])  # median 1.6 m
    assert gate.keep_seen(mask, np.r_[np.full(9, 3.0), np.full(11, 0.5)])  # far false alarms in the minority
    small = np.zeros((224, 224), bool)
    small[:19, :1] = True
    assert not gate.keep_seen(small, np.full(19, 0.5))
    assert not gate.keep_seen(np.zeros((224, 224), bool), np.zeros(0))
    assert MaskGate(enabled=False, predicted=True).keep_seen(small, np.full(19, 9.0))


def test_in_the_env_the_seen_gate_agrees_with_the_gt_gate_on_gt_masks():
    """The raw instance masks through the seen gate (their own depth) and through the original's gate (the
    object's true distance): the same decision except near the 1.5 m border (surface points lie in front of
    the centre); a mask far beyond it is always zeroed, a big near one always kept."""
    from objdis.perception.stage import LocationEstimates
    from objdis.task.env import EnvConfig, ObjDisEnv

    def raw(obs, info):
        return obs["source_mask"].astype(bool), obs["destination_mask"].astype(bool)

    env = LocationEstimates(ObjDisEnv(EnvConfig(kitchen_size="tiny", width=96, height=96)), mask_source=raw,
                            seen_gate=MaskGate(predicted=True))
    gate, rng, decisions = MaskGate(), np.random.default_rng(0), []
    try:
        for seed in range(6):
            obs, info = env.reset(seed=seed)
            for _ in range(40):
                obs, *_, info = env.step(int(rng.integers(0, 3)) + 8)  # MoveAhead / RotateRight / RotateLeft
                mask = obs["source_mask"].astype(bool)
                if mask.any():
                    d = math.dist(info["agent_pose"][:2], info["source_position"][:2])
                    decisions.append((d, int(mask.sum()), gate.keep(mask, info["agent_pose"][:2],
                                      info["source_position"][:2]), bool(env.last_masks[0].any())))
    finally:
        env.close()
    assert len(decisions) >= 30
    d, px, gt, seen = (np.array(c) for c in zip(*decisions, strict=True))
    assert (gt == seen).mean() >= 0.9
    assert not seen[d > 1.8].any() and seen[(d < 1.2) & (px >= 2 * gate.min_pixels_at(96, 96))].all()
    assert (d > 1.8).any() and ((d < 1.2) & (px >= 2 * gate.min_pixels_at(96, 96))).any()


def test_forget_drops_a_place_looked_at_and_found_unmarked():
    """Negative evidence (forget_after, beyond the paper): a false alarm at A kept by the count-weighted mean is
    forgotten after forget_after steps in a row with A in clear view and no masked point near it; a step with A
    out of view or marked again keeps it; the next marked frame starts the estimate anew."""
    pose, a, b = (0.0, 0.0, 0.0), np.array([[0.0, 0.0, 1.0]]), np.array([[0.5, 0.0, 1.0]])
    none = np.zeros((0, 3))
    loc = ObjectLocator(LocatorConfig(forget_after=2, signed=True))
    for _ in range(5):
        loc.observe(a, pose)
    loc.observe(none, pose, in_view=True)
    loc.observe(none, pose, in_view=False)  # looked away: the run of misses starts again
    loc.observe(none, pose, in_view=True)
    loc.observe(a + [0.1, 0.0, 0.0], pose, in_view=True)  # marked near the estimate: not a miss
    loc.observe(none, pose, in_view=True)
    assert loc.seen and loc.forgotten == 0
    loc.observe(b, pose, in_view=True)  # marked, but 0.5 m away: the second miss at A; B starts it anew
    assert loc.forgotten == 1 and np.allclose(loc.estimate_start(), [0.5, 0.0, 1.0])
    loc.observe(none, pose, in_view=True)
    loc.observe(none, pose, in_view=True)
    assert not loc.seen and loc.forgotten == 2
    assert loc.output(np.zeros(3), pose)[3] == 0.0  # the policy's input as before a first sighting
    never = ObjectLocator(LocatorConfig())  # 0, the original: the estimate stays whatever is seen
    never.observe(a, pose)
    for _ in range(10):
        never.observe(none, pose, in_view=True)
    assert never.seen
    with pytest.raises(ValueError, match="forget_after"):
        LocatorConfig(forget_after=-1)


def test_confirm_waits_for_agreeing_observations_before_an_estimate_is_born():
    """confirm_frames (beyond the paper): a false alarm marked once at B does not start an estimate; two frames
    marking A (within confirm_radius_m, steps apart) do, from those two only; after a forgetting the next one
    needs confirming again. 1 (the default, the original): born on the first frame."""
    pose, a, b = (0.0, 0.0, 0.0), np.array([[0.0, 0.0, 1.0], [0.1, 0.0, 1.0]]), np.array([[2.0, 0.0, 1.0]])
    none = np.zeros((0, 3))
    loc = ObjectLocator(LocatorConfig(confirm_frames=2, signed=True, forget_after=1))
    loc.observe(b, pose)
    assert not loc.seen and loc.output(np.zeros(3), pose)[3] == 0.0
    loc.observe(a, pose)  # A once: B and A disagree
    assert not loc.seen
    loc.observe(none, pose)
    loc.observe(a + [0.2, 0.0, 0.0], pose)  # A again, two steps later, 0.2 m off: confirmed
    assert loc.seen and np.allclose(loc.estimate_start(), [0.15, 0.0, 1.0])  # B's point left out
    loc.observe(none, pose, in_view=True)  # looked at, unmarked: forgotten
    assert not loc.seen
    loc.observe(b, pose)
    assert not loc.seen  # confirming again, from nothing
    first = ObjectLocator(LocatorConfig(signed=True))
    first.observe(b, pose)
    assert first.seen and np.allclose(first.estimate_start(), [2.0, 0.0, 1.0])
    with pytest.raises(ValueError, match="confirm_frames"):
        LocatorConfig(confirm_frames=0)


def test_clear_view_is_in_the_frame_in_range_and_not_hidden():
    from objdis.perception.geometry import in_clear_view

    K = camera_intrinsics(64, 64)
    T = look_at([0.0, 0.0, 1.0], [2.0, 0.0, 1.0])  # the base at the origin facing world +x, the camera 1 m up
    far, near = np.full((64, 64), 20.0), np.full((64, 64), 0.3)
    pose = (0.0, 0.0, 0.0)
    ahead = np.array([0.0, 1.0, 0.8])  # agent frame: right, up, forward
    assert in_clear_view(ahead, pose, far, K, T, max_range_m=1.0)
    assert not in_clear_view(ahead, pose, near, K, T, max_range_m=1.0)  # something nearer hides it
    assert not in_clear_view(np.array([0.0, 1.0, 1.5]), pose, far, K, T, max_range_m=1.0)  # beyond the range
    assert not in_clear_view(np.array([0.9, 1.0, 0.3]), pose, far, K, T, max_range_m=1.0)  # outside the frame
    assert not in_clear_view(np.array([0.0, 1.0, -0.5]), pose, far, K, T, max_range_m=1.0)  # behind the camera
    turned = (0.0, 0.0, math.pi / 2)  # the base turned left: the same agent-frame point is still ahead of it
    assert in_clear_view(ahead, turned, far, K, look_at([0.0, 0.0, 1.0], [0.0, 2.0, 1.0]), max_range_m=1.0)


def test_in_the_env_a_source_in_view_is_never_forgotten_and_a_vanished_mark_is():
    """GT masks with forget_after=1: the source in view keeps being marked where the estimate is, so the clear view
    (judged from the env's camera) never forgets it; a stand-in mask source that marks the source only at the
    first step leaves its place in clear view unmarked, and the estimate is forgotten."""
    from objdis.perception.stage import LocationEstimates
    from objdis.task.env import EnvConfig, ObjDisEnv

    cfg = LocatorConfig(forget_after=1, signed=True, forget_range_m=3.0)

    def first_only(obs, info):
        m = obs["source_mask"].astype(bool) if info["step"] == 0 else np.zeros(obs["source_mask"].shape, bool)
        return m, np.zeros_like(m)

    kept = LocationEstimates(ObjDisEnv(EnvConfig(kitchen_size="tiny", width=96, height=96)), cfg,
                             gate=MaskGate(enabled=False))
    gone = LocationEstimates(ObjDisEnv(EnvConfig(kitchen_size="tiny", width=96, height=96)), cfg,
                             gate=MaskGate(enabled=False), mask_source=first_only)
    try:
        for seed in range(40):
            _, info = kept.reset(seed=seed)
            if info["source_pixels"] >= 60:
                break
        else:
            pytest.fail("no tiny task with the source well in view at the start")
        gone.reset(seed=seed)
        for _ in range(3):  # the arm raised: the view stays
            kept.step(0)
            obs, *_ = gone.step(0)
        assert kept.locators[0].seen and kept.locators[0].forgotten == 0
        assert gone.locators[0].forgotten == 1 and obs["source_location"][3] == 0.0
    finally:
        kept.close()
        gone.close()
