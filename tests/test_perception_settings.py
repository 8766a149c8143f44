"""Layer 3: the perception node and its presets (composed from the config), and what each part reaches:
depth noise the policy's depth only, corruption the policy's masks and the estimator alike, predicted
masks from a segmenter."""

from __future__ import annotations

import numpy as np
import pytest

from objdis.cli.settings import perception_settings
from objdis.config import load_config
from objdis.perception.settings import PerceptionSettings, wrap
from objdis.perception.stage import behind_arm
from objdis.task.env import EnvConfig, ObjDisEnv


def test_presets_compose_with_each_other_and_with_key_overrides():
    cfg = load_config(["depth_noise=redwood", "mask_corruption=partial", "perception.corruption.p=0.3",
                       "motion_noise=locobot", "perception.locator.weighting=recency"])
    s = perception_settings(cfg)
    assert s.depth_noise.enabled and s.corruption.kind == "partial" and s.corruption.p == 0.3
    assert s.locator.weighting == "recency" and float(cfg.env.motion_noise) == 1.0
    plain = perception_settings(load_config([]))
    assert plain == PerceptionSettings()  # the defaults are the original's: GT masks, gate on, no noise
    assert plain.gate.enabled and plain.corruption.kind == "none" and not plain.depth_noise.enabled


def test_per_role_thresholds_are_read_checked_and_reach_the_segmenter_ref():
    from objdis.cli.settings import env_stack
    from objdis.errors import UserError

    base = ["mask=pred", "segmenter.checkpoint=docs/results/cpu/segmenter-lite0.pt"]
    ref = env_stack(load_config([*base, "segmenter.source_thresholds=[0.7,0.98]"]), 64, False).segmenter
    assert ref.role_thresholds == (("source", 0.7, 0.98),)  # the destination's: the file's
    ref = env_stack(load_config([*base, "segmenter.destination_thresholds=[null,0.95]"]), 64, False).segmenter
    assert ref.role_thresholds == (("destination", None, 0.95),)
    assert env_stack(load_config(base), 64, False).segmenter.role_thresholds == ()
    for bad in ("[1.5,0.9]", "[0.5]", "[0.5,null]"):
        with pytest.raises(UserError, match="segmenter.source_thresholds"):
            env_stack(load_config([*base, f"segmenter.source_thresholds={bad}"]), 64, False)


def _env(**kw):
    return ObjDisEnv(EnvConfig(kitchen_size="tiny", width=64, height=64, **kw))


def _first_with_source(env):
    for seed in range(40):
        obs, info = env.reset(seed=seed)
        if info["source_pixels"] >= 10:
            return obs, info
    pytest.fail("no tiny task with the source in view at the start")


def test_depth_noise_reaches_the_policy_depth_but_not_the_estimator():
    clean, noisy = (wrap(_env(), PerceptionSettings(gate=g, depth_noise=d)) for g, d in
                    ((_no_gate(), _depth(False)), (_no_gate(), _depth(True))))
    try:
        a, _ = _first_with_source(clean)
        b, _ = _first_with_source(noisy)
        assert np.array_equal(a["rgb"], b["rgb"])  # the same state
        assert not np.array_equal(a["depth"], b["depth"])  # the policy's depth is noisy ...
        assert np.abs(a["depth"] - b["depth"]).mean() < 0.5
        assert np.array_equal(a["source_location"], b["source_location"])  # ... the estimator's is not
    finally:
        clean.close()
        noisy.close()


def _no_gate():
    from objdis.perception.gate import MaskGate

    return MaskGate(enabled=False)


def _depth(on: bool):
    from objdis.perception.settings import DepthNoiseSettings

    return DepthNoiseSettings(enabled=on)


class _EverywhereSegmenter:
    """A stand-in segmenter that marks the whole frame and counts its query-trunk calls."""

    def __init__(self):
        self.query_calls = 0

    def query_map(self, queries):
        self.query_calls += 1
        return np.zeros((len(queries), 1))

    def predict(self, frames, *maps, roles=None):
        return np.ones((len(frames), len(maps), *frames.shape[1:3]), bool)


def test_predicted_masks_replace_the_gt_masks_and_corruption_applies_to_them(stand_in_queries):
    from objdis.perception.corruption import MaskCorruption

    seg = _EverywhereSegmenter()
    s = PerceptionSettings(masks="predicted")
    env = wrap(_env(sensors=(*EnvConfig().sensors, *s.sensors()), queries_dir=str(stand_in_queries)), s, seg)
    gone = wrap(_env(sensors=(*EnvConfig().sensors, *s.sensors()), queries_dir=str(stand_in_queries)),
                PerceptionSettings(masks="predicted", corruption=MaskCorruption("missing", 0.0)),
                _EverywhereSegmenter())
    try:
        obs, info = env.reset(seed=0)
        seen = ~behind_arm(obs)  # the segmenter's whole frame, less where the arm is in front (not the GT's)
        assert np.array_equal(obs["source_mask"].astype(bool), seen) and seen.mean() > 0.9
        assert np.array_equal(obs["destination_mask"].astype(bool), seen)
        for _ in range(3):
            obs, *_ = env.step(0)
        assert seg.query_calls == 2  # once per role, at the episode's start
        obs, _ = gone.reset(seed=0)
        assert not obs["source_mask"].any()
    finally:
        env.close()
        gone.close()
    with pytest.raises(ValueError, match="segmenter"):
        wrap(_env(), PerceptionSettings(masks="predicted"))


def test_predicted_masks_lose_what_the_arm_hides_as_the_camera_sees_it(stand_in_queries):
    """The segmenter reads the frame without the arm, so its mask covers an object behind the arm; the camera's
    depth there is the arm's. perception.arm_occlusion (the default) cuts those pixels, which are exactly where
    the arm is drawn, so the estimator never back-projects the arm; false keeps the masks whole (the old rows)."""
    from objdis.sim.robot import ACTIONS

    cut = PerceptionSettings(masks="predicted")
    whole = perception_settings(load_config(["perception.masks=predicted", "perception.arm_occlusion=false"]))
    assert cut.arm_occlusion and not whole.arm_occlusion and whole == PerceptionSettings(masks="predicted",
                                                                                       arm_occlusion=False)
    assert "depth_gripper_free" in cut.sensors() and "depth_gripper_free" not in whole.sensors()
    assert "depth_gripper_free" not in PerceptionSettings().sensors()  # GT masks come from the camera's view
    envs = [wrap(_env(sensors=(*EnvConfig().sensors, *s.sensors()), queries_dir=str(stand_in_queries)), s,
                 _EverywhereSegmenter()) for s in (cut, whole)]
    try:
        for env in envs:
            env.reset(seed=0)
        for action in ("MoveArmHeightM", "MoveArmZP", "MoveArmYM"):  # the arm lowered and out, in view
            a, b = (env.step(ACTIONS.index(action))[0] for env in envs)
            arm = (a["rgb"] != a["rgb_gripper_free"]).any(-1)  # where the arm is drawn
            assert arm.sum() > 20
            assert np.array_equal(a["source_mask"].astype(bool), ~arm)
            assert b["source_mask"].all()  # the whole frame, the arm's pixels too
            # the estimate: whole, it takes in the arm's points, nearer than the scene behind it
            assert not np.array_equal(a["source_location"], b["source_location"])
    finally:
        for env in envs:
            env.close()
    with pytest.raises(ValueError, match="depth_gripper_free"):
        behind_arm({"depth": np.zeros((4, 4, 1), np.float32)})


def test_gate_predicted_gates_predicted_masks_by_their_own_depth(stand_in_queries):
    """perception.gate.predicted=true (beyond the paper): the predicted masks go through the seen gate; GT masks
    keep the original's gate alone. A whole-frame mask of a tiny kitchen is mostly farther than 1.5 m."""
    from dataclasses import asdict

    from objdis.perception.gate import MaskGate
    from objdis.train.run_header import with_defaults

    s = PerceptionSettings(masks="predicted", gate=MaskGate(predicted=True))
    assert perception_settings(load_config(["perception.masks=predicted", "perception.gate.predicted=true"])) == s
    sensors = (*EnvConfig().sensors, *s.sensors())
    plain = wrap(_env(sensors=sensors, queries_dir=str(stand_in_queries)), PerceptionSettings(masks="predicted"),
                 _EverywhereSegmenter())
    gated = wrap(_env(sensors=sensors, queries_dir=str(stand_in_queries)), s, _EverywhereSegmenter())
    try:
        assert plain.seen_gate is None and gated.seen_gate == s.gate
        assert wrap(_env(), PerceptionSettings(gate=MaskGate(predicted=True))).seen_gate is None
        kept = {"plain": 0, "gated": 0}
        for seed in range(5):
            for name, env in (("plain", plain), ("gated", gated)):
                obs, _ = env.reset(seed=seed)
                kept[name] += bool(obs["source_mask"].any())
        assert kept["plain"] == 5 and kept["gated"] < 5
    finally:
        plain.close()
        gated.close()
    # a run saved without an option resumes: its perception settings read with that key's default
    old = asdict(PerceptionSettings())
    del old["gate"]["predicted"]
    assert with_defaults(old, asdict(PerceptionSettings())) == asdict(PerceptionSettings())


def test_gate_corrupted_gates_the_confused_masks_by_their_own_depth():
    """perception.gate.corrupted=true (beyond the paper): after category confusion, a replacement mask counts only
    when it is itself near and big (the seen gate); off, and without a corruption, no such gate. Every frame
    confused (p = 1) on 6 tiny-kitchen episodes of random moves: the gated stage keeps fewer masks, and each one it
    keeps lies within 1.5 m by its median point."""
    import math

    import numpy as np

    from objdis.perception.corruption import MaskCorruption
    from objdis.perception.gate import MaskGate
    from objdis.perception.geometry import backproject
    from objdis.sim.robot import world_to_agent

    confusion = MaskCorruption("confusion", 1.0)
    s = PerceptionSettings(gate=MaskGate(corrupted=True), corruption=confusion)
    assert perception_settings(load_config(["mask_corruption=confusion", "perception.corruption.p=1.0",
                                            "perception.gate.corrupted=true"])) == s
    sensors = tuple(dict.fromkeys((*EnvConfig().sensors, *s.sensors())))
    assert wrap(_env(), PerceptionSettings(gate=MaskGate(corrupted=True))).corrupted_gate is None  # no corruption
    plain = wrap(_env(sensors=sensors), PerceptionSettings(corruption=confusion))
    gated = wrap(_env(sensors=sensors), s)
    assert plain.corrupted_gate is None and gated.corrupted_gate == s.gate
    kept = {"plain": 0, "gated": 0}
    try:
        for name, env in (("plain", plain), ("gated", gated)):
            rng = np.random.default_rng(0)
            for seed in range(6):
                env.reset(seed=seed)
                for _ in range(30):
                    obs, _, _, _, info = env.step(int(rng.integers(0, 3)) + 8)  # MoveAhead / RotateRight / RotateLeft
                    for m in env.last_masks:
                        if not m.any():
                            continue
                        kept[name] += 1
                        if name == "gated":
                            x, y, yaw = (float(v) for v in info["agent_pose"][:3])
                            pts = world_to_agent(x, y, math.radians(yaw), backproject(
                                obs["depth"][..., 0], m, env.unwrapped.intrinsics, info["camera_pose"]))
                            assert np.median(np.hypot(pts[:, 0], pts[:, 2])) <= 1.5
    finally:
        plain.close()
        gated.close()
    assert 0 < kept["gated"] < kept["plain"]


class _FrameSegmenter:
    """A stand-in whose mask depends on the frame alone (red above its mean, per role a different cut), and
    that records the batch size of every call."""

    def __init__(self):
        self.batches = []

    def query_map(self, queries):
        return np.zeros((len(queries), 1))

    def predict(self, frames, *maps, roles=None):
        self.batches.append(len(frames))
        red = frames[..., 0].astype(float)
        cut = red.mean(axis=(1, 2), keepdims=True)
        return np.stack([red > cut + k for k in range(len(maps))], 1)


def test_step_together_answers_every_envs_frame_in_one_pass_and_changes_nothing(stand_in_queries):
    """Three predicted-mask envs stepped together give what each gives stepped alone (same masks, estimates
    and rewards), with one segmenter call a step for the three frames instead of three."""
    from objdis.perception.stage import step_together

    s = PerceptionSettings(masks="predicted", gate=_no_gate())

    def envs(seg):
        return [wrap(_env(sensors=(*EnvConfig().sensors, *s.sensors()), queries_dir=str(stand_in_queries)), s, seg)
                for _ in range(3)]

    alone_seg, together_seg = _FrameSegmenter(), _FrameSegmenter()
    alone, together = envs(alone_seg), envs(together_seg)
    try:
        for j in range(3):
            alone[j].reset(seed=j)
            together[j].reset(seed=j)
        together_seg.batches.clear()
        actions = [[0, 2, 1], [3, 0, 0], [1, 1, 2]]
        for step in actions:
            a = [env.step(act) for env, act in zip(alone, step, strict=True)]
            b = step_together(together, step)
            for (oa, ra, *_), (ob, rb, *_) in zip(a, b, strict=True):
                assert ra == rb
                for key in ("source_mask", "destination_mask", "source_location", "object_location"):
                    assert np.array_equal(oa[key], ob[key]), key
        assert together_seg.batches == [3, 3, 3]
        assert ob["source_mask"].any()  # (the stand-in marks something: the comparison is not of empties)
    finally:
        for env in alone + together:
            env.close()


class _AskedSegmenter(_EverywhereSegmenter):
    """The whole frame for both roles, recording whether each call asked for exclusive masks."""

    def __init__(self):
        super().__init__()
        self.exclusive = []

    def predict(self, frames, *maps, roles=None, exclusive=False):
        self.exclusive.append(exclusive)
        return super().predict(frames, *maps, roles=roles)


def test_exclusive_masks_reach_the_segmenter_only_when_asked(stand_in_queries):
    """perception.exclusive_masks=true (beyond the paper) asks the segmenter for masks whose queries compete for
    the pixels (Segmenter.predict's exclusive, tested in test_seg_metrics); the default asks as before."""
    on = perception_settings(load_config(["perception.masks=predicted", "perception.exclusive_masks=true"]))
    assert on.exclusive_masks and not PerceptionSettings(masks="predicted").exclusive_masks
    for s, asked in ((on, [True, True]), (PerceptionSettings(masks="predicted"), [False, False])):
        seg = _AskedSegmenter()
        env = wrap(_env(sensors=(*EnvConfig().sensors, *s.sensors()), queries_dir=str(stand_in_queries)), s, seg)
        try:
            env.reset(seed=0)
            env.step(0)
        finally:
            env.close()
        assert seg.exclusive == asked
