"""Layer 1: segmentation metrics against hand-computed values."""

from __future__ import annotations

import math

import numpy as np

from objdis.perception.seg_metrics import pair_counts, pair_rows, size_bin, summarise


def test_counts_and_rates_of_known_masks():
    true = np.zeros((4, 10, 10), bool)
    pred = np.zeros((4, 10, 10), bool)
    true[0, :2, :5] = True  # 10 px
    pred[0, 1:3, :5] = True  # 10 px, 5 on the object
    true[1, :4, :4] = True  # 16 px, no prediction: a miss
    pred[2, :3, :3] = True  # absent object, 9 px predicted: a false alarm
    true[3, 5:, 5:] = True  # 25 px, prediction elsewhere: missed_object but not missed
    pred[3, :2, :2] = True
    df = pair_rows(*pair_counts(pred, true))
    assert df["inter"].tolist() == [5, 0, 0, 0]
    assert math.isclose(df["iou"][0], 5 / 15) and math.isclose(df["precision"][0], 0.5)
    assert math.isclose(df["recall"][0], 0.5)
    assert df["missed"][1] == 1 and math.isnan(df["precision"][1]) and df["iou"][1] == 0
    assert math.isnan(df["iou"][2]) and df["false_alarm"][2] == 1
    assert df["missed"][3] == 0 and df["missed_object"][3] == 1 and df["precision"][3] == 0
    s = summarise(df).iloc[0]
    assert s["pairs"] == 3 and s["absent_pairs"] == 1
    assert math.isclose(s["miss_rate_pct"], 100 / 3) and math.isclose(s["miss_object_pct"], 200 / 3)
    assert math.isclose(s["mean_iou"], (5 / 15) / 3) and s["false_alarm_pct"] == 100


def test_summaries_by_group_end_with_all():
    df = pair_rows([1, 0], [1, 0], [1, 4])
    df["category"] = ["Apple", "Mug"]
    s = summarise(df, "category")
    assert s["category"].tolist() == ["Apple", "Mug", "all"]
    assert s["miss_rate_pct"].tolist() == [0, 100, 50]


def test_size_bins():
    assert size_bin([1, 19, 20, 99, 100, 1599, 1600, 50000]).tolist() == [
        "<20 px", "<20 px", "20-100 px", "20-100 px", "100-400 px", "400-1600 px", ">=1600 px", ">=1600 px"]
