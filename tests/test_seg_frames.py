"""Layer 3: the segmentation frames (gen-dataset dataset=seg, tiny profile) and their reader."""

from __future__ import annotations

import json

import numpy as np
import pytest

from objdis.cli.gen_dataset import run_gen_dataset
from objdis.data.seg_frames import SegSettings
from objdis.errors import DataError, FieldError
from objdis.perception.seg_data import PairSampling, SegSplit, draw_pair, load_split
from objdis.sim import objects as ob
from objdis.sim import scenes


@pytest.fixture(scope="module")
def seg_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("seg") / "seg"
    run_gen_dataset(["dataset=seg", "profile=tiny", f"dataset.out={out}"], progress=False)
    return out


def test_frames_come_from_segmentation_kitchens_with_a_mask_per_category_in_view(seg_dir):
    m = json.loads((seg_dir / "manifest.json").read_text())
    assert m["format"] == "objdis-seg" and m["version"] == 1
    assert m["splits"] == {"train": [1001], "val": [1081], "test": [1101]}
    assert [m["counts"][s]["frames"] for s in scenes.SPLITS] == [12, 4, 4]
    train = load_split(seg_dir, "train")
    assert train.rgb.shape == (12, 224, 224, 3) and train.labels.shape == (12, 224, 224)
    assert train.rgb.dtype == np.uint8 and train.labels.dtype == np.uint8
    assert int(train.labels.max()) <= len(ob.CATEGORIES)
    for f in range(len(train)):  # the index's pixel counts are the labels' counts
        counts = np.bincount(train.labels[f].ravel(), minlength=len(ob.CATEGORIES) + 1)[1:]
        assert np.array_equal(counts, train.pixels[f])
    assert (train.pixels > 0).sum() >= 12  # several objects in view over the frames
    assert len({train.rgb[f].tobytes() for f in range(len(train))}) == 12  # no two frames alike


def test_looks_change_from_frame_to_frame(seg_dir):
    train = load_split(seg_dir, "train")
    means = train.rgb.reshape(len(train), -1).mean(1)
    assert means.std() > 3.0  # the lighting is randomised per frame


def test_rerun_keeps_current_shards_and_a_changed_shard_is_refused(seg_dir):
    report = run_gen_dataset(["dataset=seg", "profile=tiny", f"dataset.out={seg_dir}"], progress=False)
    assert report.generated == [] and len(report.skipped) == 3
    shard = seg_dir / "shards" / "1081.npz"
    raw = bytearray(shard.read_bytes())
    raw[-10] ^= 0xFF
    shard.write_bytes(bytes(raw))
    with pytest.raises(DataError, match="does not match"):
        load_split(seg_dir, "val")
    report = run_gen_dataset(["dataset=seg", "profile=tiny", f"dataset.out={seg_dir}"], progress=False)
    assert report.generated == [1081]  # the broken shard is remade, the others kept
    assert len(load_split(seg_dir, "val")) == 4


def test_missing_frames_say_how_to_make_them(tmp_path):
    with pytest.raises(DataError, match="gen-dataset dataset=seg"):
        load_split(tmp_path, "train")


class _Bank:
    def sample(self, category, rng):
        return np.full((224, 224, 3), ob.CATEGORIES.index(category), np.uint8)


def _split() -> SegSplit:
    labels = np.zeros((1, 224, 224), np.uint8)
    labels[0, 100:110, 150:170] = 1 + ob.CATEGORIES.index("Mug")  # 200 px
    labels[0, 10:11, 10:12] = 1 + ob.CATEGORIES.index("Egg")  # 2 px: neither positive nor negative
    rgb = np.zeros((1, 224, 224, 3), np.uint8)
    rgb[0, ..., 0] = np.arange(224)[None, :]  # the column index, so flips and crops are visible
    pixels = np.bincount(labels[0].ravel(), minlength=13)[1:][None]
    return SegSplit("train", rgb, labels, np.array([1001]), pixels)


def test_a_pair_is_the_target_mask_cropped_and_flipped_with_its_frame():
    split = _split()
    s = PairSampling(crop=64, target_crop_share=1.0, negative_share=0.0, query_size=96)
    for k in range(30):
        scene, query, target, c = draw_pair(split, 0, _Bank(), s, np.random.default_rng(k))
        assert ob.CATEGORIES[c] == "Mug" and scene.shape == (64, 64, 3) and target.shape == (64, 64)
        assert query.shape == (96, 96, 3) and int(query[0, 0, 0]) == ob.CATEGORIES.index("Mug")
        assert target.sum() > 0  # the crop holds the target
        cols = scene[0, :, 0].astype(int)  # columns run one way or the other: a crop, maybe flipped
        assert abs(cols[-1] - cols[0]) == 63
        flipped = cols[0] > cols[-1]
        x0 = min(cols[0], cols[-1])
        true_cols = np.arange(150, 170)
        on = np.flatnonzero(target.any(0))
        got = (x0 + (63 - on) if flipped else x0 + on)
        assert set(got) <= set(true_cols)


def test_negative_pairs_have_empty_targets_and_skip_tiny_objects():
    split = _split()
    s = PairSampling(crop=None, negative_share=1.0)
    cats = set()
    for k in range(60):
        _, _, target, c = draw_pair(split, 0, _Bank(), s, np.random.default_rng(k))
        assert target.sum() == 0
        cats.add(ob.CATEGORIES[c])
    assert "Mug" not in cats and "Egg" not in cats and len(cats) >= 8


@pytest.mark.parametrize("field,value", [("move_share", -0.1), ("aimed_share", 1.5)])
def test_shares_outside_zero_to_one_name_the_field(field, value):
    with pytest.raises(FieldError, match=f"{field}: must be 0..1, got {value}"):
        SegSettings(**{field: value})


def test_a_frame_with_k_queries_takes_its_positives_then_absent_categories_under_one_crop():
    from objdis.perception.seg_data import draw_pairs

    split = _split()
    s = PairSampling(crop=64, target_crop_share=1.0, negative_share=0.0, query_size=96)
    mug = ob.CATEGORIES.index("Mug")
    for k in range(30):
        scene, queries, targets, cats = draw_pairs(split, 0, _Bank(), s, np.random.default_rng(k), 4)
        assert scene.shape == (64, 64, 3) and queries.shape == (4, 96, 96, 3) and targets.shape == (4, 64, 64)
        assert cats[0] == mug and targets[0].sum() > 0  # the one positive first, the crop placed on it
        assert len(set(cats.tolist())) == 4 and ob.CATEGORIES.index("Egg") not in cats  # 1 px band: neither
        assert all(int(q[0, 0, 0]) == c for q, c in zip(queries, cats, strict=True))  # each its own query
        assert targets[1:].sum() == 0  # absent categories: empty targets
        # the target is the crop (and flip) of the scene it came with: the Mug's columns in the scene's pixels
        cols = scene[0, :, 0].astype(int)
        assert set(cols[np.flatnonzero(targets[0].any(0))]) <= set(range(150, 170))
    s = PairSampling(crop=None, negative_share=1.0)
    _, _, targets, cats = draw_pairs(split, 0, _Bank(), s, np.random.default_rng(0), 12)
    assert mug not in cats[:10].tolist() and targets[:10].sum() == 0  # the 10 absent ones first at share 1
    assert cats[10] == mug and cats[11] in cats[:11]  # then the positive, then a repeat: nothing else is left
