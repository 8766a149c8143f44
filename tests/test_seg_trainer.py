"""Layer 3: train-seg on the tiny frames: files, resume (after an epoch and part-way through one) gives the
weights of an uninterrupted run, the model file's checks, and the predicted-mask input."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pandas as pd
import pytest
import torch

from objdis.cli.gen_dataset import run_gen_dataset
from objdis.errors import FieldError, UserError
from objdis.perception import seg_model
from objdis.perception.seg_model import Segmenter
from objdis.perception.stage import predicted_masks
from objdis.train import seg_trainer
from objdis.train.seg_trainer import SegTrainSettings, train_segmenter


@pytest.fixture(scope="module")
def data(tmp_path_factory, stand_in_queries):
    seg = tmp_path_factory.mktemp("segtrain") / "seg"
    run_gen_dataset(["dataset=seg", "profile=tiny", f"dataset.out={seg}"], progress=False)
    return seg, stand_in_queries


def settings(data, out, **kw) -> SegTrainSettings:
    seg, queries = data
    base = dict(out=str(out), data_dir=str(seg), queries_dir=str(queries), epochs=2, batch_size=4, crop=64,
                query_size=64, query_fusion="global", val_frames=2, threads=1)  # a checkpoint after each epoch
    return SegTrainSettings(**{**base, **kw})


def weights(out) -> dict:
    model, _ = seg_model.load(out / seg_model.MODEL_FILE)
    return model.state_dict()


def same(a: dict, b: dict) -> bool:
    return a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)


@pytest.fixture(scope="module")
def straight(data, tmp_path_factory):
    out = tmp_path_factory.mktemp("straight") / "run"
    result = train_segmenter(settings(data, out), progress=False)
    return out, result


def test_training_writes_the_model_metrics_and_checkpoint(straight, data):
    out, result = straight
    assert result["epochs"] == 2
    assert {"checkpoint.pt", "model.pt", "metrics.csv"} <= {p.name for p in out.iterdir()}
    lines = (out / "metrics.csv").read_text().splitlines()
    assert lines[0].startswith("epoch,frames,train_loss") and len(lines) == 3
    model, header = seg_model.load(out / "model.pt")
    assert header["query_size"] == 64 and header["query_fusion"] == "global" and header["trained"]["epochs"] == 2
    ious = [float(line.split(",")[4]) for line in lines[1:]]  # best.pt: the epoch of the best val mean IoU
    _, best = seg_model.load(out / "best.pt")
    assert best["trained"]["epochs"] == 1 + max(range(len(ious)), key=lambda k: (ious[k], k))
    with pytest.raises(UserError, match="resume=true"):
        train_segmenter(settings(data, out), progress=False)


def test_resume_after_an_epoch_gives_the_uninterrupted_weights(straight, data, tmp_path):
    out = tmp_path / "run"
    train_segmenter(settings(data, out, epochs=1), progress=False)
    train_segmenter(settings(data, out, resume=True), progress=False)
    assert same(weights(out), weights(straight[0]))


@pytest.mark.slow  # (27 s) the fast layer: test_segmenter's gated fusion learns the two-squares task
def test_gated_fusion_with_the_query_class_loss_trains_and_resumes(data, tmp_path):
    kw = dict(query_fusion="gated", query_class_weight=1.0)
    straight_out, out = tmp_path / "straight", tmp_path / "run"
    train_segmenter(settings(data, straight_out, **kw), progress=False)
    train_segmenter(settings(data, out, epochs=1, **kw), progress=False)
    ck = torch.load(out / "checkpoint.pt", map_location="cpu", weights_only=False)
    assert ck["query_head"]["weight"].shape == (12, 512)  # the training-only head is kept for resume
    train_segmenter(settings(data, out, resume=True, **kw), progress=False)
    assert same(weights(out), weights(straight_out))
    model, header = seg_model.load(out / "model.pt")
    assert header["query_fusion"] == "gated" and "query_head" not in str(list(model.state_dict()))
    with pytest.raises(UserError, match="other settings"):  # the loss weight is part of the run
        train_segmenter(settings(data, out, resume=True, epochs=3, query_fusion="gated"), progress=False)


def test_resume_part_way_through_an_epoch_loses_nothing(straight, data, tmp_path, monkeypatch):
    out = tmp_path / "run"
    real, calls = seg_trainer._batch, []

    def killed_after_four(*args, **kw):
        calls.append(1)
        if len(calls) > 4:  # epoch 2's second batch: a checkpoint was taken after every step before it
            raise KeyboardInterrupt
        return real(*args, **kw)

    monkeypatch.setattr(seg_trainer, "_batch", killed_after_four)
    with pytest.raises(KeyboardInterrupt):  # a checkpoint after every step (a 300 MB write: the other tests
        train_segmenter(settings(data, out, checkpoint_minutes=1e-9), progress=False)  # take one an epoch)
    ck = torch.load(out / "checkpoint.pt", weights_only=False)
    assert (ck["epoch"], ck["step"]) == (1, 1)
    monkeypatch.setattr(seg_trainer, "_batch", real)
    train_segmenter(settings(data, out, resume=True, checkpoint_minutes=1e-9), progress=False)
    assert same(weights(out), weights(straight[0]))


def test_k_queries_per_scene_decode_each_pair_as_its_own_forward_pass_would(data, tmp_path):
    s = settings(data, tmp_path / "run", queries_per_scene=3)
    train = seg_trainer.load_split(s.data_dir, "train")
    queries = seg_trainer.QueryBank(s.queries_dir)
    x, q, y, c = seg_trainer._batch(train, queries, np.arange(2), s, 0, torch.device("cpu"))
    assert x.shape[0] == 2 and q.shape[0] == y.shape[0] == c.shape[0] == 6
    model = seg_trainer.ConditionalSegmenter(query_fusion="global").eval()
    features = {k: v.repeat_interleave(3, dim=0) for k, v in model.scene.features(x).items()}
    with torch.no_grad():
        batched = model.decode(features, model.query_map(q))
        for i in range(6):  # pair i is scene i // 3 with its own query: the scene-major order the targets have
            assert torch.allclose(batched[i:i + 1], model(x[i // 3:i // 3 + 1], q[i:i + 1]), atol=1e-5)
    for i in range(2):  # the targets are of the pairs' own categories, in the scene's own crop
        again = seg_trainer.draw_pairs(train, i, queries, s.sampling(), np.random.default_rng([s.seed, 0, i]), 3)
        assert torch.equal(y[3 * i:3 * i + 3], torch.from_numpy(again[2]).long())
        assert c[3 * i:3 * i + 3].tolist() == again[3].tolist()


@pytest.mark.slow  # (~20 s) K queries a scene: trains, resumes part-way to the same weights, K is part of the run
def test_k_queries_per_scene_train_and_resume(data, tmp_path):
    straight_out, out = tmp_path / "straight", tmp_path / "run"
    train_segmenter(settings(data, straight_out, queries_per_scene=3), progress=False)
    train_segmenter(settings(data, out, epochs=1, queries_per_scene=3), progress=False)
    train_segmenter(settings(data, out, resume=True, queries_per_scene=3), progress=False)
    assert same(weights(out), weights(straight_out))
    with pytest.raises(UserError, match="other settings"):
        train_segmenter(settings(data, out, resume=True, epochs=3), progress=False)
    with pytest.raises(FieldError, match="queries_per_scene: must be at most 12"):
        settings(data, out, queries_per_scene=13)


def test_resume_with_other_settings_or_a_broken_checkpoint_is_refused(straight, data, tmp_path):
    out = tmp_path / "run"
    train_segmenter(settings(data, out, epochs=1), progress=False)
    with pytest.raises(UserError, match="other settings"):
        train_segmenter(settings(data, out, resume=True, crop=96), progress=False)
    (out / "checkpoint.pt").write_bytes(b"not a checkpoint")
    with pytest.raises(UserError, match="not a readable checkpoint"):
        train_segmenter(settings(data, out, resume=True), progress=False)


def test_model_file_errors_say_what_to_do(tmp_path):
    with pytest.raises(ValueError, match="train-seg"):
        seg_model.load(tmp_path / "none.pt")
    torch.save({"format": "something-else"}, tmp_path / "foreign.pt")
    with pytest.raises(ValueError, match="not an objdis segmentation model"):
        seg_model.load(tmp_path / "foreign.pt")
    (tmp_path / "junk.pt").write_bytes(b"junk")
    with pytest.raises(ValueError, match="not a readable model file"):
        seg_model.load(tmp_path / "junk.pt")


def test_half_precision_files_load_to_the_same_masks(straight, tmp_path):
    model, header = seg_model.load(straight[0] / "model.pt")
    seg_model.save(tmp_path / "half.pt", model, header["query_size"], header["trained"], half=True)
    assert (tmp_path / "half.pt").stat().st_size < 0.6 * (straight[0] / "model.pt").stat().st_size
    full, half = Segmenter(straight[0] / "model.pt"), Segmenter(tmp_path / "half.pt")
    rng = np.random.default_rng(0)
    frames = rng.integers(0, 255, (2, 64, 64, 3), dtype=np.uint8)
    q = rng.integers(0, 255, (2, 64, 64, 3), dtype=np.uint8)
    a, b = full.predict(frames, full.query_map(q)), half.predict(frames, half.query_map(q))
    assert (a == b).mean() > 0.99


def test_predicting_two_roles_matches_two_forward_passes(straight):
    seg = Segmenter(straight[0] / "model.pt")
    rng = np.random.default_rng(1)
    frames = rng.integers(0, 255, (3, 96, 96, 3), dtype=np.uint8)
    qa, qb = (rng.integers(0, 255, (3, 80, 80, 3), dtype=np.uint8) for _ in range(2))
    ma, mb = seg.query_map(qa), seg.query_map(qb)
    both = seg.predict(frames, ma, mb)
    assert both.shape == (3, 2, 96, 96)
    assert np.array_equal(both[:, 0], seg.predict(frames, ma)[:, 0])
    assert np.array_equal(both[:, 1], seg.predict(frames, mb)[:, 0])


def test_the_predicted_mask_input_runs_the_query_trunk_once_per_episode(straight, monkeypatch):
    seg = Segmenter(straight[0] / "model.pt")
    calls = []
    real = seg.query_map
    monkeypatch.setattr(seg, "query_map", lambda q: calls.append(1) or real(q))
    masks = predicted_masks(seg, arm_occlusion=False)  # (no depth in these hand-made observations to cut by)
    rng = np.random.default_rng(2)
    obs = {"rgb_gripper_free": rng.integers(0, 255, (64, 64, 3), dtype=np.uint8),
           "query_source": rng.integers(0, 255, (64, 64, 3), dtype=np.uint8),
           "query_destination": rng.integers(0, 255, (64, 64, 3), dtype=np.uint8)}
    for step in range(5):
        src, dst = masks(obs, {"step": step})
        assert src.shape == dst.shape == (64, 64) and src.dtype == bool
    assert len(calls) == 2  # source and destination, at step 0 only
    masks(obs, {"step": 0})  # the next episode
    assert len(calls) == 4


def test_settings_ranges():
    with pytest.raises(ValueError, match="crop"):
        SegTrainSettings(out="o", data_dir="d", queries_dir="q", crop=100)
    with pytest.raises(ValueError, match="query_fusion"):
        SegTrainSettings(out="o", data_dir="d", queries_dir="q", query_fusion="nope")
    s = SegTrainSettings(out="o", data_dir="d", queries_dir="q")
    assert replace(s, crop=None).sampling().crop is None


def test_bench_perception_times_the_segmenter_beside_the_env_step():
    from objdis.perception.bench import measure_estimator
    from objdis.task.env import EnvConfig

    seg = Segmenter(None, query_size=32, query_fusion="global")  # untrained: the same speed
    row = measure_estimator(EnvConfig(kitchen_size="tiny", width=64, height=64), steps=9, segmenter=seg)
    for key in ("segmenter_query_ms", "segmenter_b1_ms", "segmenter_b1_two_roles_ms", "segmenter_b8_ms_per_frame"):
        assert row[key] > 0
    assert row["segmenter_b1_over_env_step"] == row["segmenter_b1_ms"] / row["env_step_ms"]


def test_a_recorded_threshold_is_applied_and_only_shrinks_masks(straight, tmp_path):
    import shutil

    path = tmp_path / "model.pt"
    shutil.copy(straight[0] / "model.pt", path)
    base = Segmenter(path)
    assert base.threshold == 0.5
    seg_model.set_threshold(path, 0.9)
    high = Segmenter(path)
    assert high.threshold == 0.9 and Segmenter(path, threshold=0.6).threshold == 0.6
    rng = np.random.default_rng(3)
    frames = rng.integers(0, 255, (2, 64, 64, 3), dtype=np.uint8)
    q = rng.integers(0, 255, (2, 64, 64, 3), dtype=np.uint8)
    lo, hi = base.predict(frames, base.query_map(q)), high.predict(frames, high.query_map(q))
    assert not (hi & ~lo).any()  # a higher threshold never adds a pixel
    prob = base.probabilities(frames, base.query_map(q))
    assert np.array_equal(hi[:, 0], prob > 0.9)


def test_the_category_model_trains_loads_and_predicts_from_category_names(data, tmp_path):
    """condition=category (the detector stand-in): no query trunk, the category's index conditions it."""
    out = tmp_path / "category"
    train_segmenter(settings(data, out, epochs=1, condition="category"), progress=False)
    seg = Segmenter(out / "model.pt")
    assert seg.condition == "category" and not hasattr(seg.model.query, "layer4")
    frames = np.zeros((2, 64, 64, 3), np.uint8)
    maps = seg.target_map(np.zeros((1, 64, 64, 3), np.uint8), ["Apple"])
    assert maps.shape == (1, 512, 1, 1)
    assert seg.predict(frames[:1], maps).shape == (1, 1, 64, 64)
    other = seg.target_map(None, ["Pot"])
    assert not torch.equal(maps, other)  # one learnt vector per category
    with pytest.raises(ValueError, match="category model"):
        from objdis.policy.query_features import _trunk

        _trunk("segmenter", str(out / "model.pt"))
    with pytest.raises(ValueError, match="query trunk"):
        settings(data, out, condition="category", query_class_weight=1.0)


def test_a_shipped_file_leaves_out_the_unused_fc_layers_and_gives_the_same_masks(straight, tmp_path):
    src = tmp_path / "model.pt"
    src.write_bytes((straight[0] / "model.pt").read_bytes())
    seg_model.set_threshold(src, 0.7)
    header = seg_model.ship(src, tmp_path / "shipped.pt")
    d = torch.load(tmp_path / "shipped.pt", weights_only=False)
    assert d["dropped"] == ["scene.fc.", "query.fc."] and d["threshold"] == header["threshold"] == 0.7
    assert not [k for k in d["state_dict"] if ".fc." in k]
    assert all(v.dtype == torch.float16 for v in d["state_dict"].values() if v.is_floating_point())
    full, shipped = Segmenter(src), Segmenter(tmp_path / "shipped.pt")
    assert shipped.threshold == 0.7
    rng = np.random.default_rng(1)
    frames = rng.integers(0, 255, (2, 64, 64, 3), dtype=np.uint8)
    q = rng.integers(0, 255, (2, 64, 64, 3), dtype=np.uint8)
    a, b = full.predict(frames, full.query_map(q)), shipped.predict(frames, shipped.query_map(q))
    assert (a == b).mean() > 0.99
    # only the listed layers may be absent: a file missing another one is refused
    del d["state_dict"]["fuse.0.weight"]
    torch.save(d, tmp_path / "broken.pt")
    with pytest.raises(ValueError, match="missing \\['fuse.0.weight'\\]"):
        seg_model.load(tmp_path / "broken.pt")


def test_eval_seg_on_a_shipped_file_keeps_its_threshold_and_bytes(straight, data, tmp_path, capsys):
    from objdis.cli.main import main

    src = tmp_path / "model.pt"
    src.write_bytes((straight[0] / "model.pt").read_bytes())
    seg_model.set_threshold(src, 0.7)
    seg_model.ship(src, tmp_path / "shipped.pt")
    before = (tmp_path / "shipped.pt").read_bytes()
    seg, queries = data
    assert main(["eval-seg", "profile=tiny", f"segmenter.checkpoint={tmp_path / 'shipped.pt'}", "eval_seg.episodes=0",
                 f"paths.seg={seg}", f"paths.queries={queries}", f"out_dir={tmp_path}"]) == 0
    said = capsys.readouterr().out
    assert "shipped segmenter: its mask threshold 0.7 is used" in said and "recorded in" not in said
    assert (tmp_path / "shipped.pt").read_bytes() == before
    assert not list(tmp_path.glob("eval-seg/latest/thresholds.csv"))
    run = tmp_path / "eval-seg" / "latest"
    assert "in_view" in pd.read_csv(run / "pairs_seg.csv").columns
    assert set(pd.read_csv(run / "false_alarms.csv").columns) == {"query", "in_view", "pairs", "false_alarm_pct"}


@pytest.mark.parametrize("field,value", [("target_crop_share", 1.1), ("negative_share", -0.5), ("dropout", 2.0)])
def test_shares_outside_zero_to_one_name_the_field(field, value):
    with pytest.raises(FieldError, match=f"{field}: must be 0..1, got {value}"):
        SegTrainSettings(out="o", data_dir="d", queries_dir="q", **{field: value})


def test_the_dice_loss_against_its_analytic_values():
    big = 30.0  # logits this far apart: softmax probabilities 1 and 0 to float precision

    def logits(obj):  # (N, H, W) bool -> (N, 2, H, W): the object class where obj
        o = torch.as_tensor(obj, dtype=torch.float32)
        return torch.stack([(1 - o) * big, o * big], dim=1)

    y = torch.zeros(1, 4, 4, dtype=torch.long)
    y[0, :2, :2] = 1  # 4 object pixels
    assert seg_trainer.dice_loss(logits(y.bool()), y) == pytest.approx(0.0, abs=1e-6)
    none = torch.zeros(1, 4, 4, dtype=torch.long)
    assert seg_trainer.dice_loss(logits(none.bool()), none) == pytest.approx(0.0, abs=1e-6)  # absent, none marked
    everything = torch.ones(1, 4, 4, dtype=torch.bool)
    assert seg_trainer.dice_loss(logits(everything), none) == pytest.approx(1 - 1 / 17)  # absent, all 16 marked
    half = torch.zeros(1, 4, 4, dtype=torch.bool)
    half[0, :2, :] = True  # 8 marked, 4 of them on the object: 1 - (2*4 + 1) / (8 + 4 + 1)
    assert seg_trainer.dice_loss(logits(half), y) == pytest.approx(1 - 9 / 13)
    both = seg_trainer.dice_loss(logits(torch.cat([half, everything])), torch.cat([y, none]))
    assert both == pytest.approx(((1 - 9 / 13) + (1 - 1 / 17)) / 2)  # the mean over pairs
    uniform = torch.zeros(1, 2, 4, 4, requires_grad=True)  # p = 0.5 everywhere: the gradient lowers the
    seg_trainer.dice_loss(uniform, y).backward()  # object logit off the object and raises it on it
    g = uniform.grad[0, 1]
    assert (g[:2, :2] < 0).all() and (g[2:, :] > 0).all()


def test_the_dice_weight_is_checked_and_part_of_a_run(data, tmp_path):
    with pytest.raises(FieldError, match="dice_weight"):
        settings(data, tmp_path, dice_weight=-1.0)
    assert "dice_weight" not in settings(data, tmp_path).model_keys()  # (runs saved without the option resume)
    assert settings(data, tmp_path, dice_weight=1.0).model_keys()["dice_weight"] == 1.0
    out = tmp_path / "dice"
    train_segmenter(settings(data, out, epochs=1, dice_weight=1.0), progress=False)
    _, header = seg_model.load(out / "model.pt")
    assert header["trained"]["settings"]["dice_weight"] == 1.0
    with pytest.raises(UserError, match="other settings"):  # the loss weight is part of the run
        train_segmenter(settings(data, out, epochs=2, resume=True), progress=False)


def test_init_from_starts_a_new_run_from_a_trained_file_and_is_part_of_the_run(straight, data, tmp_path):
    trained, _ = straight
    source = weights(trained)
    out = tmp_path / "finetune"
    kw = dict(init_from=str(trained / seg_model.MODEL_FILE), epochs=1, lr=1e-12, negative_share=0.5)
    train_segmenter(settings(data, out, **kw), progress=False)
    tuned = weights(out)
    # a step of 1e-12 leaves the parameters the file's (Adam moves each by ~lr a step; the batch-norm statistics
    # move with the batches); a fresh start is far from them
    params = [k for k, _ in seg_model.load(trained / seg_model.MODEL_FILE)[0].named_parameters()]
    assert all(torch.allclose(tuned[k], source[k], atol=1e-6) for k in params)
    fresh = tmp_path / "fresh"
    train_segmenter(settings(data, fresh, epochs=1, lr=1e-12, negative_share=0.5), progress=False)
    assert not same(weights(fresh), source)
    with pytest.raises(UserError, match="other settings"):  # resuming without it is another run
        train_segmenter(settings(data, out, epochs=2, lr=1e-12, negative_share=0.5, resume=True), progress=False)
    train_segmenter(settings(data, out, **{**kw, "epochs": 2}, resume=True), progress=False)  # with it: resumes


def test_init_from_a_missing_file_or_another_architecture_says_what_to_do(straight, data, tmp_path):
    trained, _ = straight
    with pytest.raises(UserError, match="train_seg.init_from: no segmentation model"):
        train_segmenter(settings(data, tmp_path / "a", init_from=str(tmp_path / "none.pt")), progress=False)
    with pytest.raises(UserError, match="query_fusion"):
        train_segmenter(settings(data, tmp_path / "b", init_from=str(trained / seg_model.MODEL_FILE),
                                 query_fusion="gated"), progress=False)


def test_a_presence_segmenter_gets_both_thresholds_chosen_on_val_and_recorded(data, tmp_path):
    from objdis.experiments.seg_eval import MAX_FALSE_ALARM_PCT, PRESENCE_THRESHOLDS, THRESHOLDS, choose_threshold
    from objdis.perception.segmenter import ConditionalSegmenter

    seg_root, queries = data
    torch.manual_seed(0)
    path = tmp_path / "model.pt"
    seg_model.save(path, ConditionalSegmenter(query_fusion="gated", presence=True), 64, {})
    segmenter = Segmenter(path)
    threshold, table = choose_threshold(segmenter, str(seg_root), str(queries), 4, 0, progress=False)
    assert len(table) == len(PRESENCE_THRESHOLDS) * len(THRESHOLDS) and threshold in THRESHOLDS
    chosen = segmenter.model.presence_threshold
    row = table[(table["presence_threshold"] == chosen) & (table["threshold"] == threshold)].iloc[0]
    best = table.loc[table.groupby("presence_threshold")["mean_iou"].idxmax()]  # each presence threshold's best
    assert row["mean_iou"] == best[best["presence_threshold"] == chosen]["mean_iou"].iloc[0]
    ok = best[best["false_alarm_pct"] <= MAX_FALSE_ALARM_PCT]
    assert chosen == (ok.iloc[0] if len(ok) else best.loc[best["false_alarm_pct"].idxmin()])["presence_threshold"]
    seg_model.set_threshold(path, threshold, chosen)
    again = Segmenter(path)
    assert again.threshold == threshold and again.model.presence_threshold == chosen
