"""Layer 1: segmentation metrics against hand-computed values."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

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


def test_mask_operating_point_counts_detections_and_false_alarms():
    """The estimator-facing reading of a threshold: detection frames (target visible, >= 20 px marked with
    IoU > 0.1) against false-alarm frames (target absent, >= 20 px marked)."""
    import numpy as np
    import pandas as pd

    from objdis.experiments.mask_operating_point import frame_rows, operating_points

    gt = np.zeros((10, 10), bool)
    gt[:5, :5] = True  # 25 px
    p = np.zeros((10, 10))
    p[:5, :5] = 0.95  # the object, marked above 0.9 only
    p[5:, 5:] = 0.6  # something else, marked at 0.5
    seen = frame_rows(p, gt, (0.5, 0.9))
    assert seen["gt_px"] == 25 and seen["px@0.5"] == 50 and seen["px@0.9"] == 25
    assert seen["iou@0.9"] == 1.0 and seen["iou@0.5"] == 0.5
    absent = frame_rows(p, np.zeros_like(gt), (0.5, 0.9))
    frames = pd.DataFrame([{"role": "source", **seen}, {"role": "source", **absent}, {"role": "source", **absent}])
    t = operating_points(frames, (0.5, 0.9)).set_index("threshold")
    assert (t["visible"] == 1).all() and (t["absent"] == 2).all()
    assert t.loc[0.5, "detection_rate"] == 1.0 and t.loc[0.5, "false_alarm_rate"] == 1.0
    assert t.loc[0.5, "detections_per_false_alarm"] == 0.5
    assert t.loc[0.9, "false_alarm_rate"] == 1.0 and t.loc[0.9, "detections_per_false_alarm"] == 0.5  # 25 px left
    small = operating_points(frames, (0.9,), min_pixels=30).iloc[0]  # 25 px marked: below min_pixels
    assert small["visible"] == 0 and small["false_alarm_rate"] == 0.0
    assert small["detections_per_false_alarm"] == float("inf")
    # the source once held: its frames do not count (the gripper hides it from the GT mask); the destination's do
    held = pd.DataFrame([{"role": r, "picked_up": up, **absent}
                         for r in ("source", "destination") for up in (False, True)])
    t = operating_points(pd.concat([frames.assign(picked_up=False), held]), (0.5,)).set_index("role")
    assert t.loc["source", "absent"] == 3 and t.loc["destination", "absent"] == 2


def test_best_threshold_pools_both_roles_detections_per_false_alarm():
    """record=true's choice: the pooled ratio, not one role's; a tie keeps the lower threshold."""
    import pandas as pd

    from objdis.experiments.mask_operating_point import best_threshold

    def rows(t, src, dst):  # (detections, false alarms) a role
        return [{"role": "source", "threshold": t, "detections": src[0], "false_alarms": src[1]},
                {"role": "destination", "threshold": t, "detections": dst[0], "false_alarms": dst[1]}]

    # the source alone is best at 0.9 (20/2), the pool at 0.99 (10+18 / 2+4 = 4.7 against 20+10 / 2+10 = 2.5)
    points = pd.DataFrame(rows(0.9, (20, 2), (10, 10)) + rows(0.99, (10, 2), (18, 4)))
    assert best_threshold(points) == 0.99
    tied = pd.DataFrame(rows(0.5, (4, 1), (4, 1)) + rows(0.9, (2, 1), (6, 1)))
    assert best_threshold(tied) == 0.5
    no_alarms = pd.DataFrame(rows(0.5, (4, 1), (4, 1)) + rows(0.9, (3, 0), (3, 0)))
    assert best_threshold(no_alarms) == 0.9  # 6 detections, no false alarm: counted as 6 per 1


def test_false_alarms_by_context_counts_absent_pairs_by_what_is_in_view():
    from objdis.experiments.seg_eval import ANY, NOTHING, false_alarms_by_context

    rows = pd.DataFrame({  # Pan absent: beside a Pot twice (1 marked), beside nothing twice (0 marked); a positive
        "category": ["Pan", "Pan", "Pan", "Pan", "Pot", "Egg"],
        "true": [0, 0, 0, 0, 0, 30],
        "false_alarm": [1.0, 0.0, 0.0, 0.0, 1.0, np.nan],
        "in_view": ["Pot", "Pot|Egg", "", np.nan, "Egg", "Pan"],
    })
    t = false_alarms_by_context(rows).set_index(["query", "in_view"])
    assert t.loc[("Pan", "Pot"), "pairs"] == 2 and t.loc[("Pan", "Pot"), "false_alarm_pct"] == 50.0
    assert t.loc[("Pan", NOTHING), "pairs"] == 2 and t.loc[("Pan", NOTHING), "false_alarm_pct"] == 0.0
    assert t.loc[("Pan", ANY), "pairs"] == 2 and t.loc[("Pan", "Egg"), "false_alarm_pct"] == 0.0
    assert t.loc[("Pot", "Egg"), "false_alarm_pct"] == 100.0 and t.loc[("Pot", NOTHING), "pairs"] == 0
    assert np.isnan(t.loc[("Pot", NOTHING), "false_alarm_pct"])
    # the positive not counted
    assert t.loc[("all", ANY), "pairs"] == 3 and t.loc[("all", "Egg"), "false_alarm_pct"] == 50.0
    assert ("Pan", "Pan") not in t.index


def test_a_presence_output_makes_each_pair_of_thresholds_an_operating_point():
    """mask-operating-point with a presence output: a frame below the presence threshold has no mask; the best
    pair pools both roles (record=true writes both thresholds)."""
    import pandas as pd

    from objdis.experiments.mask_operating_point import best_point, operating_points

    # visible frames (60 GT px, the mask overlapping) and absent ones (0 GT px, a 40 px false mask)
    def frame(role, visible, presence):
        return {"role": role, "gt_px": 60 if visible else 0, "presence": presence, "px@0.5": 40,
                "iou@0.5": 0.5 if visible else 0.0}

    frames = pd.DataFrame([frame("source", True, 0.8), frame("source", True, 0.4), frame("source", False, 0.6),
                           frame("destination", True, 0.9), frame("destination", False, 0.2)])
    t = operating_points(frames, (0.5,), presence_thresholds=(None, 0.5, 0.7)).set_index(["role", "presence_threshold"])
    assert t.loc[("source", 0.5), "detections"] == 1 and t.loc[("source", 0.5), "false_alarms"] == 1
    assert t.loc[("source", 0.7), "false_alarms"] == 0 and t.loc[("destination", 0.5), "false_alarms"] == 0
    ungated = operating_points(frames, (0.5,)).set_index("role")
    assert ungated.loc["source", "detections"] == 2 and ungated.loc["destination", "false_alarms"] == 1
    # pooled: None 3 det / 2 FA, 0.5: 2 / 1, 0.7: 2 / 0 (counted as 2 per 1): a tie of 0.5 and 0.7 keeps 0.5
    assert best_point(operating_points(frames, (0.5,), presence_thresholds=(None, 0.5, 0.7))) == (0.5, 0.5)


def test_each_role_gets_the_pair_with_the_most_detections_above_the_target_ratio(tmp_path):
    """record=true with a presence output: a role's pair is the most detections among those with >= 5 detection
    frames per false-alarm frame (else the best ratio); the Segmenter then masks that role at its pair."""
    import numpy as np
    import pandas as pd
    import torch

    from objdis.experiments.mask_operating_point import best_role_point, record_threshold
    from objdis.perception import seg_model
    from objdis.perception.segmenter import ConditionalSegmenter

    def row(role, pt, det, fa):
        return {"role": role, "presence_threshold": pt, "threshold": 0.5, "detections": det, "false_alarms": fa}

    points = pd.DataFrame([row("source", 0.3, 77, 10), row("source", 0.9, 17, 0), row("source", 0.5, 70, 20),
                           row("destination", 0.7, 62, 20), row("destination", 0.9, 48, 6)])
    assert best_role_point(points, "source") == (0.3, 0.5)  # 7.7 per alarm, the most detections above 5
    assert best_role_point(points, "destination") == (0.9, 0.5)  # 8 per alarm; 0.7's 3.1 is below the bar
    assert best_role_point(points.assign(false_alarms=100), "source") == (0.3, 0.5)  # none above: the best ratio
    torch.manual_seed(0)
    path = tmp_path / "m.pt"
    seg_model.save(path, ConditionalSegmenter(query_fusion="gated", backbone="lite0", presence=True), 64, {})
    pt, t, roles = record_threshold(path, points)
    assert roles == {"source": (0.3, 0.5), "destination": (0.9, 0.5)}
    seg = seg_model.Segmenter(path)
    assert seg.thresholds_of("source") == (0.3, 0.5) and seg.thresholds_of(None) == (None, seg.threshold)
    rng = np.random.default_rng(0)
    q = seg.query_map(rng.integers(0, 255, (1, 64, 64, 3), dtype=np.uint8))
    frame = rng.integers(0, 255, (1, 64, 64, 3), dtype=np.uint8)
    seg.role_thresholds = {"source": [1.0, 0.5], "destination": [0.0, 0.0]}  # nothing passes / everything does
    m = seg.predict(frame, q, q, roles=("source", "destination"))
    assert not m[0, 0].any() and m[0, 1].all()
    assert seg_model.Segmenter(path, threshold=0.6).role_thresholds == {}  # an explicit threshold: for every role
    # segmenter.source_thresholds: one role's pair replaced, the other role's kept from the file
    opened = seg_model.open_segmenter(path, role_thresholds=(("source", 0.7, 0.98),))
    assert opened.thresholds_of("source") == (0.7, 0.98) and opened.thresholds_of("destination") == (0.9, 0.5)


def test_exclusive_masks_give_each_pixel_to_the_query_that_scores_it_higher(tmp_path):
    """perception.exclusive_masks (beyond the paper): with every pixel marked for both queries, the exclusive
    masks split the frame between them by their object probabilities (before presence), with no pixel in both
    and none lost; the same query twice keeps both masks whole (a tie)."""
    import torch

    from objdis.perception import seg_model
    from objdis.perception.segmenter import ConditionalSegmenter, object_probability

    torch.manual_seed(0)
    path = tmp_path / "m.pt"
    seg_model.save(path, ConditionalSegmenter(query_fusion="gated", backbone="lite0", presence=True), 64, {})
    seg = seg_model.Segmenter(path)
    seg.role_thresholds = {"source": [0.0, 0.0], "destination": [0.0, 0.0]}  # everything marked for both
    rng = np.random.default_rng(0)
    q1, q2 = (seg.query_map(rng.integers(0, 255, (1, 64, 64, 3), dtype=np.uint8)) for _ in range(2))
    frame = rng.integers(0, 255, (1, 64, 64, 3), dtype=np.uint8)
    both = seg.predict(frame, q1, q2, roles=("source", "destination"))
    assert both.all()
    m = seg.predict(frame, q1, q2, roles=("source", "destination"), exclusive=True)
    f = seg.model.scene_features(seg.scenes(frame, None))
    p1, p2 = (object_probability(seg.model.decode_parts(f, q)[0])[0].detach().numpy() for q in (q1, q2))
    assert np.array_equal(m[0, 0], p1 >= p2) and np.array_equal(m[0, 1], p2 >= p1)
    assert (m[0, 0] | m[0, 1]).all() and 0 < m[0, 0].mean() < 1
    assert seg.predict(frame, q1, q1, roles=("source", "destination"), exclusive=True).all()
