"""Layer 2: mask corruption matches its parameters (sample rates over many frames)."""

from __future__ import annotations

import numpy as np
import pytest

from objdis.perception.corruption import MaskCorruption


def scene():
    seg = np.zeros((40, 40), np.int32)
    seg[5:15, 5:15] = 3  # the target
    seg[20:30, 20:25] = 7
    seg[30:35, 0:10] = 9
    return seg, seg == 3


@pytest.mark.parametrize("p", [0.0, 0.3, 0.9, 1.0])
def test_missing_masks_keep_the_whole_mask_with_probability_p(p):
    seg, mask = scene()
    rng = np.random.default_rng(0)
    kept = [MaskCorruption("missing", p).apply(mask, seg, 3, rng) for _ in range(4000)]
    whole = np.mean([np.array_equal(k, mask) for k in kept])
    empty = np.mean([not k.any() for k in kept])
    assert whole + empty == pytest.approx(1.0)
    assert whole == pytest.approx(p, abs=3 * np.sqrt(p * (1 - p) / 4000) + 1e-9)


@pytest.mark.parametrize("p", [0.1, 0.6])
def test_partial_masks_keep_each_pixel_with_probability_p(p):
    seg, mask = scene()
    rng = np.random.default_rng(1)
    out = np.stack([MaskCorruption("partial", p).apply(mask, seg, 3, rng) for _ in range(500)])
    assert not out[:, ~mask].any()  # never a pixel outside the mask
    frac = out[:, mask].mean()
    assert frac == pytest.approx(p, abs=3 * np.sqrt(p * (1 - p) / out[:, mask].size))


def test_category_confusion_swaps_in_another_instance_with_probability_p():
    seg, mask = scene()
    rng = np.random.default_rng(2)
    p = 0.3
    outs = [MaskCorruption("confusion", p).apply(mask, seg, 3, rng) for _ in range(4000)]
    swapped = [o for o in outs if not np.array_equal(o, mask)]
    assert len(swapped) / 4000 == pytest.approx(p, abs=3 * np.sqrt(p * (1 - p) / 4000))
    ids = [int(np.unique(seg[o])[0]) for o in swapped]
    assert set(ids) == {7, 9} and abs(ids.count(7) / len(ids) - 0.5) < 0.06  # uniform over the others


def test_confusion_without_other_instances_gives_no_mask():
    seg, mask = scene()
    seg[seg > 3] = 0
    out = MaskCorruption("confusion", 1.0).apply(mask, seg, 3, np.random.default_rng(0))
    assert not out.any()


def test_bad_parameters_are_refused():
    with pytest.raises(ValueError, match="kind"):
        MaskCorruption("blur", 0.5)
    with pytest.raises(ValueError, match="p must be"):
        MaskCorruption("partial", 1.5)
