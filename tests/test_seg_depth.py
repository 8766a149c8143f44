"""Layer 3: the segmenter's depth input (beyond the paper; train_seg.depth_input): the seg frames with their
depth, the gripper-free depth on the robot, a trunk that starts as its RGB self, training, files and the
predicted-mask stage reading it."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch

from objdis.cli.gen_dataset import run_gen_dataset
from objdis.errors import DataError, UserError
from objdis.perception import seg_model
from objdis.perception.scene_input import DEPTH_STEP_M, rgbd, scene_tensor
from objdis.perception.seg_data import load_split
from objdis.perception.seg_model import Segmenter
from objdis.perception.segmenter import ConditionalSegmenter
from objdis.task.env import EnvConfig, ObjDisEnv
from objdis.train.seg_trainer import SegTrainSettings, train_segmenter

torch.set_num_threads(1)


@pytest.fixture(scope="module")
def frames(tmp_path_factory):
    """(the tiny seg frames with depth, the same without)."""
    root = tmp_path_factory.mktemp("segdepth")
    with_depth, plain = root / "depth", root / "plain"
    run_gen_dataset(["dataset=seg", "profile=tiny", f"dataset.out={with_depth}", "dataset.depth=true"], progress=False)
    run_gen_dataset(["dataset=seg", "profile=tiny", f"dataset.out={plain}"], progress=False)
    return with_depth, plain


def settings(data, queries, out, **kw) -> SegTrainSettings:
    base = dict(out=str(out), data_dir=str(data), queries_dir=str(queries), epochs=1, batch_size=4, crop=64,
                query_size=64, query_fusion="global", val_frames=2, threads=1)
    return SegTrainSettings(**{**base, **kw})


def test_the_frames_with_depth_are_the_plain_frames_and_their_depth(frames):
    with_depth, plain = frames
    assert json.loads((with_depth / "manifest.json").read_text())["settings"]["depth"] is True
    assert "depth" not in json.loads((plain / "manifest.json").read_text())["settings"]  # older shards stay current
    rgbd_split, rgb_split = load_split(with_depth, "train", depth=True), load_split(plain, "train")
    assert rgbd_split.rgb.shape == (12, 224, 224, 4) and rgb_split.rgb.shape == (12, 224, 224, 3)
    np.testing.assert_array_equal(rgbd_split.rgb[..., :3], rgb_split.rgb)  # rendering depth draws nothing random
    np.testing.assert_array_equal(load_split(with_depth, "train").rgb, rgb_split.rgb)  # RGB only unless asked
    d = rgbd_split.rgb[..., 3].astype(float) * DEPTH_STEP_M
    objects = rgbd_split.labels > 0
    assert 0.3 < np.median(d[objects]) < 4.0  # the objects in view lie a kitchen's distances away
    assert np.median(d[objects]) < np.median(d[~objects])  # and nearer than what lies around them
    with pytest.raises(DataError, match="dataset.depth=true"):
        load_split(plain, "train", depth=True)


def test_the_gripper_free_depth_is_the_depth_with_the_arm_hidden():
    env = ObjDisEnv(EnvConfig(kitchen_size="tiny", width=96, height=96,
                              sensors=("depth", "depth_gripper_free", "segmentation")))
    try:
        arm_seen = False
        for seed in range(6):
            obs, _ = env.reset(seed=seed)
            arm = obs["segmentation"] == -1
            depth, free = obs["depth"][..., 0], obs["depth_gripper_free"][..., 0]
            np.testing.assert_allclose(free[~arm], depth[~arm], atol=1e-4)
            assert (free[arm] >= depth[arm] - 1e-4).all()  # behind the arm: what it hid, farther away
            arm_seen |= bool(arm.any()) and bool((free[arm] > depth[arm] + 0.01).any())
    finally:
        env.close()
    assert arm_seen  # the comparison saw the arm in front of something


@pytest.mark.parametrize("backbone", ["resnet18", "lite0"])
def test_a_depth_input_starts_as_the_rgb_segmenter_and_then_reads_depth(backbone):
    torch.manual_seed(0)
    with_depth = ConditionalSegmenter(query_fusion="global", backbone=backbone, depth_input=True).eval()
    rgb_only = ConditionalSegmenter(query_fusion="global", backbone=backbone).eval()
    rgb_only.load_state_dict({k: v for k, v in with_depth.state_dict().items() if not k.startswith("depth.")})
    rng = np.random.default_rng(0)
    frames = rng.integers(0, 256, (2, 64, 64, 3), dtype=np.uint8)
    near, far = rgbd(frames, np.full((2, 64, 64), 0.8)), rgbd(frames, rng.uniform(0.5, 4.0, (2, 64, 64)))
    query = scene_tensor(torch.from_numpy(rng.integers(0, 256, (2, 64, 64, 3), dtype=np.uint8)))
    with torch.no_grad():
        plain = rgb_only(scene_tensor(torch.from_numpy(frames)), query)
        torch.testing.assert_close(with_depth(scene_tensor(torch.from_numpy(near)), query), plain)
        with pytest.raises(ValueError, match="4-channel scenes"):
            with_depth(scene_tensor(torch.from_numpy(frames)), query)
    opt = torch.optim.SGD([p for n, p in with_depth.named_parameters() if n.startswith("depth.")], lr=1.0)
    with_depth(scene_tensor(torch.from_numpy(far)), query)[:, 1].mean().backward()
    opt.step()  # one step on the depth convolution alone: the depth now moves the logits
    with torch.no_grad():
        a = with_depth(scene_tensor(torch.from_numpy(near)), query)
        b = with_depth(scene_tensor(torch.from_numpy(far)), query)
    assert not torch.allclose(a, b)


def test_a_depth_segmenter_trains_from_an_rgb_one_and_predicts_from_the_robots_depth(frames, stand_in_queries,
                                                                                     tmp_path):
    with_depth, plain = frames
    rgb_run, depth_run = tmp_path / "rgb", tmp_path / "depth"
    train_segmenter(settings(plain, stand_in_queries, rgb_run), progress=False)
    with pytest.raises(DataError, match="dataset.depth=true"):
        train_segmenter(settings(plain, stand_in_queries, tmp_path / "nodepth", depth_input=True), progress=False)
    train_segmenter(settings(with_depth, stand_in_queries, depth_run, depth_input=True,
                             init_from=str(rgb_run / seg_model.MODEL_FILE)), progress=False)
    model, header = seg_model.load(depth_run / seg_model.MODEL_FILE)
    assert header["depth_input"] is True and model.depth_input
    with pytest.raises(UserError, match="depth_input=true"):  # a depth file cannot start an RGB run
        train_segmenter(settings(with_depth, stand_in_queries, tmp_path / "back",
                                 init_from=str(depth_run / seg_model.MODEL_FILE)), progress=False)

    seg = Segmenter(depth_run / seg_model.MODEL_FILE)
    split = load_split(with_depth, "test", depth=True)
    qmap = seg.query_map(split.rgb[:2, :64, :64, :3])
    depth_m = split.rgb[:2, ..., 3].astype(np.float32) * DEPTH_STEP_M
    with pytest.raises(ValueError, match="depth_gripper_free"):
        seg.predict(split.rgb[:2, ..., :3], qmap)
    np.testing.assert_array_equal(seg.predict(split.rgb[:2, ..., :3], qmap, depth=depth_m),
                                  seg.predict(split.rgb[:2], qmap))  # RGB + depth, or RGB-D frames


def test_the_predicted_mask_stage_reads_the_gripper_free_depth(tiny_tasks, stand_in_queries, tmp_path):
    from objdis.perception.settings import PerceptionSettings
    from objdis.train.env_stack import EnvStack, SegmenterRef

    torch.manual_seed(0)
    path = tmp_path / "segmenter.pt"
    seg_model.save(path, ConditionalSegmenter(query_fusion="global", depth_input=True), query_size=64, trained={})
    stack = EnvStack(EnvConfig(kitchen_size="tiny", width=64, height=64, dataset_dir=str(tiny_tasks), query_size=64),
                     str(stand_in_queries), PerceptionSettings(masks="predicted"), image_size=64,
                     segmenter=SegmenterRef(str(path)))
    env = stack.build(0)
    try:
        assert "depth_gripper_free" in env.unwrapped.cfg.sensors  # added for the segmenter that reads it
        obs, info = env.reset(seed=1)
        for _ in range(3):
            obs, _, _, _, info = env.step(info["expert_action"])
        assert obs["mask"].shape == (1, 64, 64)
    finally:
        env.close()


def test_the_depth_convolution_may_learn_at_its_own_rate_through_the_schedule(tmp_path):
    from objdis.errors import FieldError
    from objdis.train.seg_trainer import param_groups, set_epoch_lr

    base = dict(out=str(tmp_path), data_dir=".", queries_dir=".", backbone="lite0", lr=1e-3, trunk_lr_scale=0.1,
                depth_input=True)
    model = ConditionalSegmenter(backbone="lite0", depth_input=True)
    s = SegTrainSettings(**base, depth_lr_scale=10.0, lr_drop_epoch=3)
    groups = param_groups(model, None, s)
    assert [g["lr"] for g in groups] == pytest.approx([1e-3, 1e-4, 1e-2])
    depth = {id(p) for p in model.depth.parameters()}
    assert {id(p) for p in groups[2]["params"]} == depth and depth.isdisjoint(id(p) for p in groups[0]["params"])
    assert sum(len(g["params"]) for g in groups) == sum(p.requires_grad for p in model.parameters())
    opt = torch.optim.Adam(groups, lr=s.lr)
    set_epoch_lr(opt, s, 3)
    assert [g["lr"] for g in opt.param_groups] == pytest.approx([1e-4, 1e-5, 1e-3])
    plain = param_groups(model, None, SegTrainSettings(**base))  # at 1: in the rest's group, as before
    assert len(plain) == 2 and depth <= {id(p) for p in plain[0]["params"]}
    assert "depth_lr_scale" in SegTrainSettings(**base, depth_lr_scale=10.0).model_keys()
    assert "depth_lr_scale" not in SegTrainSettings(**base).model_keys()  # earlier runs resume
    with pytest.raises(FieldError, match="depth_lr_scale"):
        SegTrainSettings(**{**base, "depth_input": False}, depth_lr_scale=10.0)
