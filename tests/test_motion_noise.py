"""Layer 1-3: LoCoBot motion noise on the odometry (objdis.task.motion_noise): its statistics, its
scaling, and the env's belief drifting while the robot's true pose stays exact."""

from __future__ import annotations

import math

import numpy as np
import pytest

from objdis.config import load_config
from objdis.errors import UserError
from objdis.sim import robot as rb
from objdis.sim.robot import world_to_agent
from objdis.task.env import EnvConfig, ObjDisEnv
from objdis.task.factory import create_env
from objdis.task.make import env_config
from objdis.task.motion_noise import (
    LOCOBOT_MOVEBASE_LINEAR,
    LOCOBOT_MOVEBASE_ROTATIONAL,
    LoCoBotOdometry,
    TruncatedGaussian,
)
from objdis.task.odometry import ExactOdometry

N = 20_000
STEP_M, TURN_RAD = rb.MOVE_AHEAD_M, math.radians(rb.ROTATE_DEG)


def truncnorm_moments(mean: float, std: float, lo: float, hi: float) -> tuple[float, float]:
    """Mean and std of N(mean, std^2) truncated to [lo, hi] (the textbook formulas)."""
    a, b = (lo - mean) / std, (hi - mean) / std
    pdf = lambda t: math.exp(-t * t / 2) / math.sqrt(2 * math.pi)  # noqa: E731
    cdf = lambda t: 0.5 * (1 + math.erf(t / math.sqrt(2)))  # noqa: E731
    z = cdf(b) - cdf(a)
    m = (pdf(a) - pdf(b)) / z
    var = 1 + (a * pdf(a) - b * pdf(b)) / z - m * m
    return mean + std * m, std * math.sqrt(var)


def draws(odo, forward, yaw, seed=0, n=N) -> np.ndarray:
    """(n, 3): the noise (believed - true) in forward m, right m, yaw rad of n calls."""
    rng = np.random.default_rng(seed)
    out = np.array([odo(forward, yaw, rng) for _ in range(n)])
    return np.stack([out[:, 0] - forward, -out[:, 1], out[:, 2] - yaw], axis=1)


def assert_matches(samples: np.ndarray, gauss: TruncatedGaussian, i: int, lower: float | None = None, scale=1.0):
    lo, hi = gauss.bounds(None if lower is None else (lower,) + (None,) * (len(gauss.mean) - 1))
    mean, std = truncnorm_moments(gauss.mean[i], float(gauss.std[i]), lo[i], hi[i])
    x = samples / scale
    assert x.min() >= lo[i] - 1e-12 and x.max() <= hi[i] + 1e-12  # the +-3 std (and no-reverse) truncation
    assert abs(x.mean() - mean) < 4 * std / math.sqrt(len(x))
    assert abs(x.std() - std) < 0.03 * std


def test_a_move_draws_movebase_linear_noise_in_metres_and_radians():
    noise = draws(LoCoBotOdometry(1.0), STEP_M, 0.0)
    lin, rot = LOCOBOT_MOVEBASE_LINEAR.linear, LOCOBOT_MOVEBASE_LINEAR.rotation
    # forward: also cut at -0.95 * 0.2 m, so the believed move never reverses
    assert_matches(noise[:, 0], lin, 0, lower=-0.95 * STEP_M)
    assert noise[:, 0].min() > -0.95 * STEP_M and noise[:, 0].mean() > 0.074  # biased: the mean is in
    assert_matches(noise[:, 1], lin, 1)  # lateral (right), +-3 std
    assert_matches(noise[:, 2], rot, 0)  # yaw, radians, + = left
    # the paper's "x=1 ~ noise as large as the 20 cm step"
    assert 0.15 < np.sqrt((noise[:, :2] ** 2).sum(1).mean()) < 0.30


def test_a_turn_draws_movebase_rotational_noise_signed_like_the_turn():
    rot = LOCOBOT_MOVEBASE_ROTATIONAL
    left, right = draws(LoCoBotOdometry(1.0), 0.0, TURN_RAD), draws(LoCoBotOdometry(1.0), 0.0, -TURN_RAD)
    assert_matches(left[:, 2], rot.rotation, 0)
    np.testing.assert_array_equal(right[:, 2], -left[:, 2])  # a right turn overshoots to the right
    np.testing.assert_array_equal(right[:, :2], left[:, :2])
    assert np.all(left[:, 0] == 0.002)  # cov 0: the forward part is its mean
    assert_matches(left[:, 1], rot.linear, 1)


def test_multiplier_scales_the_noise_linearly_and_zero_is_exact():
    one, two, half = (draws(LoCoBotOdometry(m), STEP_M, 0.0, seed=3, n=500) for m in (1.0, 2.0, 0.5))
    np.testing.assert_allclose(two, 2 * one, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(half, 0.5 * one, rtol=1e-12, atol=1e-15)
    rng = np.random.default_rng(0)
    before = rng.bit_generator.state
    assert LoCoBotOdometry(0.0)(STEP_M, 0.0, rng) == ExactOdometry()(STEP_M, 0.0, rng) == (STEP_M, 0.0, 0.0)
    assert rng.bit_generator.state == before  # draws nothing


def test_mvole_code_units_are_cm_and_degrees_without_cross_terms():
    move = draws(LoCoBotOdometry(1.0, "mvole_code"), STEP_M, 0.0, n=4000)
    turn = draws(LoCoBotOdometry(1.0, "mvole_code"), 0.0, TURN_RAD, n=4000)
    assert_matches(move[:, 0], LOCOBOT_MOVEBASE_LINEAR.linear, 0, scale=0.01)
    assert np.all(move[:, 2] == 0) and np.all(turn[:, :2] == 0)
    assert_matches(turn[:, 2], LOCOBOT_MOVEBASE_ROTATIONAL.rotation, 0, scale=math.pi / 180)


@pytest.mark.parametrize("bad", [-0.1, math.nan, math.inf])
def test_a_bad_multiplier_is_refused(bad):
    with pytest.raises(ValueError, match="multiplier"):
        LoCoBotOdometry(bad)
    with pytest.raises(ValueError, match="units"):
        LoCoBotOdometry(1.0, "inches")


# ---------------------------------------------------------------------------------------------- the env
ACTS = [rb.ACTION_INDEX[a] for a in ("MoveAhead", "RotateLeft", "MoveAhead", "RotateRight", "RotateRight",
                                     "MoveAhead", "RotateLeft", "MoveAhead", "RotateLeft", "MoveAhead")]


ERRORS: dict = {}  # (noise, seed) -> the infos' belief_error of each step
BELIEVED: dict = {}  # (noise, seed) -> each step's (true x, y, believed x, y) in the world


def run(noise: float, seed: int = 7) -> tuple[list, list, list]:
    env = ObjDisEnv(EnvConfig(kitchen_size="tiny", width=32, height=32, sensors=("relative_agent_pose",),
                              motion_noise=noise))
    try:
        obs, info = env.reset(seed=seed)
        poses, beliefs, ok = [info["agent_pose"].copy()], [obs["relative_agent_pose"].copy()], []
        errors = [info["belief_error"]]
        world = [[*info["agent_pose"][:2], *info["belief_position"]]]
        for a in ACTS:
            obs, *_, info = env.step(a)
            poses.append(info["agent_pose"].copy())
            beliefs.append(obs["relative_agent_pose"].copy())
            ok.append(info["action_success"])
            errors.append(info["belief_error"])
            world.append([*info["agent_pose"][:2], *info["belief_position"]])
        ERRORS[(noise, seed)] = errors
        BELIEVED[(noise, seed)] = np.array(world)
    finally:
        env.close()
    return poses, beliefs, ok


def true_relative(poses) -> np.ndarray:
    """(x right, z forward, yaw deg + = left) of each true pose in the episode's start frame."""
    x0, y0, yaw0 = poses[0][0], poses[0][1], math.radians(poses[0][2])
    rel = [world_to_agent(x0, y0, yaw0, np.array([p[0], p[1], 0.0])) for p in poses]
    return np.array([[r[0], r[2], (p[2] - poses[0][2] + 180) % 360 - 180] for r, p in zip(rel, poses, strict=True)])


def test_noisy_odometry_drifts_the_belief_but_not_the_robot_reproducibly():
    exact_poses, exact_beliefs, ok = run(0.0)
    assert sum(ok[i] for i, a in enumerate(ACTS) if a == rb.ACTION_INDEX["MoveAhead"]) >= 2
    noisy_poses, noisy_beliefs, _ = run(1.0)
    again_poses, again_beliefs, _ = run(1.0)
    other_beliefs = run(1.0, seed=8)[1]
    # the robot moves exactly: the same true poses with and without noise
    np.testing.assert_allclose(np.array(noisy_poses), np.array(exact_poses), atol=1e-9)
    truth = true_relative(exact_poses)
    exact = np.array(exact_beliefs)
    np.testing.assert_allclose(exact[:, [0, 2]], truth[:, :2], atol=1e-5)
    np.testing.assert_allclose(-exact[:, 4], truth[:, 2], atol=1e-3)  # the sensor's yaw: + = turned right
    noisy = np.array(noisy_beliefs)
    drift = np.linalg.norm(noisy[:, [0, 2]] - truth[:, :2], axis=1)
    assert drift[0] == 0 and drift[-1] > 0.05  # the belief walks away from the truth
    np.testing.assert_allclose(ERRORS[(1.0, 7)], drift, atol=1e-5)  # info["belief_error"] is that distance
    assert max(ERRORS[(0.0, 7)]) < 1e-5
    # info["belief_position"]: the belief in world coordinates (the true position without noise)
    exact_world, noisy_world = BELIEVED[(0.0, 7)], BELIEVED[(1.0, 7)]
    np.testing.assert_allclose(exact_world[:, 2:], exact_world[:, :2], atol=1e-5)
    np.testing.assert_allclose(np.linalg.norm(noisy_world[:, 2:] - noisy_world[:, :2], axis=1), drift, atol=1e-5)
    np.testing.assert_array_equal(noisy, np.array(again_beliefs))  # same seed, same noise
    assert not np.allclose(noisy, np.array(other_beliefs))


def test_the_config_key_gives_the_env_locobot_odometry():
    env = create_env(env_config(load_config(["profile=tiny", "env.motion_noise=0.5"])))
    try:
        odo = env.unwrapped.odometry
        assert isinstance(odo, LoCoBotOdometry) and odo.multiplier == 0.5
    finally:
        env.close()
    assert isinstance(ObjDisEnv(EnvConfig(kitchen_size="tiny")).odometry, ExactOdometry)


@pytest.mark.parametrize("override, needle", [("env.motion_noise=-1", "env.motion_noise: must be a multiplier"),
                                              ("env.motion_noise=abc", "env.motion_noise: expected a number"),
                                              ("env.motion_noise_units=cm", "env.motion_noise_units: unknown units")])
def test_bad_motion_noise_keys_are_one_user_error(override, needle):
    with pytest.raises(UserError, match=needle):
        env_config(load_config(["profile=tiny", override]))


@pytest.mark.parametrize("noise", [0.0, 1.0])
def test_armpointnav_sees_its_target_from_the_believed_pose(noise):
    """ArmPointNav's GT vector goes through the odometry (the paper's ArmPointNav 'with the same noise model'):
    target - hand with the target placed from the believed base pose (world position info["belief_position"],
    heading start + believed turn), the hand exact; without noise it is the true vector."""
    env = ObjDisEnv(EnvConfig(kitchen_size="tiny", width=32, height=32, motion_noise=noise,
                              sensors=("relative_agent_pose", "arm_pointnav", "arm_pointnav_signed")))
    try:
        obs, info = env.reset(seed=7)
        start_yaw = math.radians(info["agent_pose"][2])
        gaps = []
        for a in ACTS:
            obs, *_, info = env.step(a)
            st = env.world.state
            hand = world_to_agent(st.x, st.y, st.yaw, info["hand_position"])
            target = info["destination_position"] if info["picked_up"] else info["source_position"]
            believed_yaw = start_yaw - math.radians(obs["relative_agent_pose"][4])  # the sensor's yaw: + = right
            seen = world_to_agent(*info["belief_position"], believed_yaw, target) - hand
            np.testing.assert_allclose(obs["arm_pointnav_signed"], seen, atol=1e-4)
            np.testing.assert_allclose(obs["arm_pointnav"], np.abs(seen), atol=1e-4)
            gaps.append(np.linalg.norm(seen - (world_to_agent(st.x, st.y, st.yaw, target) - hand)))
        assert (max(gaps) < 1e-5) if noise == 0 else (gaps[-1] > 0.05)
    finally:
        env.close()
