"""Per-episode ObjDis metrics and their aggregation, on hand-built info sequences (no simulator)."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from objdis.sim.robot import ACTIONS
from objdis.task.metrics import CONTINUOUS_METRICS, RATE_METRICS, EpisodeRecorder, summarize

TERMS = ("step", "failed_action", "pickup", "success")


def reset_info(task_id="t0", scene="kitchen_0", source="Apple", destination="Pot"):
    return {
        "task_id": task_id,
        "scene": scene,
        "source": source,
        "destination": destination,
        "step": 0,
        "agent_pose": np.zeros(4),
        "held": False,
        "picked_up": False,
        "success": False,
        "source_visible": False,
        "destination_visible": False,
        "action": "",
        "action_success": True,
        "failure_reason": "",
        "moved_objects": (),
        "disturbance": 0.0,
        "visited_cells": 1,
    }


def step_info(
    prev,
    action="MoveAhead",
    ok=True,
    picked=None,
    success=False,
    src_vis=False,
    dst_vis=False,
    moved=None,
    cells=None,
    terms=None,
):
    info = dict(prev)
    info.update(
        step=prev["step"] + 1,
        action=action,
        action_success=ok,
        failure_reason="" if ok else "blocked",
        source_visible=src_vis,
        destination_visible=dst_vis,
        success=success,
    )
    if picked is not None:
        info["picked_up"] = info["held"] = picked
    if moved is not None:
        info["moved_objects"] = tuple(moved)
    if cells is not None:
        info["visited_cells"] = cells
    t = {f"reward_{k}": 0.0 for k in TERMS}
    t["reward_step"] = -0.01
    if not ok:
        t["reward_failed_action"] = -0.03
    t.update({f"reward_{k}": v for k, v in (terms or {}).items()})
    info.update(t)
    return info


def run(steps, free_cells=None, **reset_kw):
    """steps: list of step_info kwargs; the reward is the sum of the terms."""
    info = reset_info(**reset_kw)
    rec = EpisodeRecorder(info, free_cells=free_cells)
    for kw in steps:
        info = step_info(info, **kw)
        rec.add(sum(v for k, v in info.items() if k.startswith("reward_")), info)
    return rec.result()


def test_success_without_disturbance_is_srwd():
    r = run(
        [
            {"action": "MoveAhead"},
            {"action": "MoveArmZP", "picked": True, "terms": {"pickup": 5.0}},
            {"action": "MoveArmXP", "success": True, "terms": {"success": 10.0}},
        ]
    )
    assert (r["PU"], r["SR"], r["SRwD"]) == (1.0, 1.0, 1.0)
    assert r["ep_length"] == 3 and r["eplen_pickup"] == 2 and r["eplen_success"] == 3
    assert r["unwanted_moved"] == 0 and r["pair"] == "Apple->Pot"
    assert (r["task_id"], r["scene"], r["source"], r["destination"]) == ("t0", "kitchen_0", "Apple", "Pot")


def test_success_with_moved_object_is_not_srwd():
    r = run(
        [
            {"action": "MoveArmZP", "picked": True, "moved": ["Mug"]},
            {"action": "MoveArmXP", "success": True, "moved": ["Mug", "Bread"]},
        ]
    )
    assert (r["PU"], r["SR"], r["SRwD"]) == (1.0, 1.0, 0.0)
    assert r["unwanted_moved"] == 2


def test_moved_object_that_settles_back_counts_at_the_end_only():
    r = run(
        [
            {"action": "MoveArmZP", "picked": True, "moved": ["Mug"]},
            {"action": "MoveArmXP", "success": True, "moved": []},
        ]
    )
    assert r["SRwD"] == 1.0 and r["unwanted_moved"] == 0


def test_pickup_without_success():
    r = run(
        [{"action": "MoveAhead"}] * 4
        + [{"action": "MoveArmYM", "picked": True}]
        + [{"action": "RotateLeft"}] * 2
    )
    assert (r["PU"], r["SR"], r["SRwD"]) == (1.0, 0.0, 0.0)
    assert r["eplen_pickup"] == 5 and math.isnan(r["eplen_success"]) and r["ep_length"] == 7


def test_delivery_gap_tracks_the_closest_step_after_the_pickup():
    info = reset_info()
    rec = EpisodeRecorder(info)
    dst = np.array([1.0, 1.0, 0.9])
    for src, picked, held in (([0.0, 0.0, 0.9], False, False),  # before the pickup: not counted
                              ([0.5, 1.0, 1.2], True, True),     # gap 0.5 (x)
                              ([1.1, 1.05, 1.3], True, True),    # gap 0.4 (z): the closest, 0.4 m above it
                              ([1.0, 2.0, 0.9], True, False)):   # dropped far away: gap 1.0
        info = step_info(info, picked=picked, dst_vis=True)
        info.update(held=held, source_position=np.array(src), destination_position=dst)
        rec.add(0.0, info)
    r = rec.result()
    assert r["delivery_gap_min"] == pytest.approx(0.4) and r["delivery_dz_at_min"] == pytest.approx(0.4)
    assert r["delivery_xy_at_min"] == pytest.approx(math.hypot(0.1, 0.05))
    assert r["delivery_gap_final"] == pytest.approx(1.0) and r["held_at_end"] == 0.0
    assert r["frames_destination_visible_after_pickup"] == 3 and r["frames_destination_visible"] == 4


def test_delivery_columns_are_nan_without_a_pickup_or_positions():
    for r in (run([{"action": "MoveAhead"}]), run([{"action": "MoveArmZP", "picked": True}])):
        assert all(math.isnan(r[c]) for c in ("delivery_gap_min", "delivery_xy_at_min", "delivery_dz_at_min",
                                              "delivery_gap_final"))
    assert math.isnan(run([{"action": "MoveAhead"}])["held_at_end"])
    assert math.isnan(run([{"action": "MoveAhead"}])["frames_destination_visible_after_pickup"])
    assert run([{"action": "MoveArmZP", "picked": True}])["held_at_end"] == 1.0


def test_estimate_errors_split_at_the_pickup():
    info = reset_info()
    rec = EpisodeRecorder(info)
    nan = math.nan
    # (source error, destination error, picked): before the pickup the source's, from it on the destination's
    for src, dst, picked in ((nan, nan, False), (2.0, nan, False), (0.1, nan, False), (0.04, 3.0, False),
                             (0.3, 1.0, True), (0.3, 0.2, True)):
        info = step_info(info, picked=picked)
        info.update(source_estimate_error=src, destination_estimate_error=dst, source_estimate_to_destination=src + 1)
        rec.add(0.0, info)
    r = rec.result()
    assert r["source_estimate_to_destination_last"] == pytest.approx(1.04)  # the step before the pickup's
    assert r["source_estimate_error_median"] == pytest.approx(0.1)  # of 2.0, 0.1, 0.04 (the first step: none yet)
    assert r["source_estimate_error_last"] == pytest.approx(0.04)  # the step before the pickup
    assert r["source_false_lead_frac"] == pytest.approx(1 / 3)  # 2.0 of the three over 0.5 m
    assert r["destination_estimate_error_median"] == pytest.approx(0.6)  # 1.0 and 0.2: not the 3.0 before
    assert r["source_estimate_first_step"] == 2.0  # the first step is 1 and had none
    assert r["source_estimate_right_step"] == 3.0  # 0.1 m: within RIGHT_M; the 0.3 m after the pickup do not count


def test_estimate_right_step_is_nan_when_it_never_came_right():
    info = reset_info()
    rec = EpisodeRecorder(info)
    for src in (0.9, 0.25, 0.6):
        info = step_info(info)
        info.update(source_estimate_error=src)
        rec.add(0.0, info)
    r = rec.result()
    assert r["source_estimate_first_step"] == 1.0 and math.isnan(r["source_estimate_right_step"])


def test_estimate_error_columns_are_nan_without_a_perception_stage():
    r = run([{"action": "MoveAhead"}, {"action": "MoveArmZP", "picked": True}])
    assert all(math.isnan(r[c]) for c in ("source_estimate_error_median", "source_estimate_error_last",
                                          "source_false_lead_frac", "destination_estimate_error_median",
                                          "source_estimate_first_step", "source_estimate_right_step",
                                          "source_estimate_to_destination_last"))


def test_never_picked_up():
    r = run([{"action": "RotateRight"}] * 3)
    assert (r["PU"], r["SR"], r["SRwD"]) == (0.0, 0.0, 0.0)
    assert math.isnan(r["eplen_pickup"]) and math.isnan(r["eplen_success"])


def test_empty_episode():
    r = EpisodeRecorder(reset_info()).result()
    assert r["ep_length"] == 0 and r["PU"] == 0.0 and r["return"] == 0.0
    assert math.isnan(r["frac_source_visible"]) and math.isnan(r["percent_room_visited"])


def test_counts_visibility_and_room():
    r = run(
        [
            {"action": "MoveAhead", "src_vis": True, "cells": 2},
            {"action": "MoveAhead", "ok": False, "src_vis": True},
            {"action": "MoveAhead", "ok": False, "src_vis": True, "dst_vis": True},
            {"action": "RotateLeft", "dst_vis": False, "cells": 3},
            {"action": "MoveArmZP", "ok": False, "cells": 5},
        ],
        free_cells=20,
    )
    assert r["failed_actions"] == 3
    assert r["count_MoveAhead"] == 3 and r["success_rate_MoveAhead"] == pytest.approx(1 / 3)
    assert r["count_RotateLeft"] == 1 and r["success_rate_RotateLeft"] == 1.0
    assert r["count_MoveArmZP"] == 1 and r["success_rate_MoveArmZP"] == 0.0
    assert r["count_RotateRight"] == 0 and math.isnan(r["success_rate_RotateRight"])
    assert all(f"count_{a}" in r and f"success_rate_{a}" in r for a in ACTIONS)
    assert sum(r[f"count_{a}"] for a in ACTIONS) == r["ep_length"] == 5
    assert r["frames_source_visible"] == 3 and r["frames_destination_visible"] == 1
    assert r["frac_source_visible"] == pytest.approx(0.6) and r["frac_destination_visible"] == pytest.approx(
        0.2
    )
    assert r["percent_room_visited"] == pytest.approx(25.0)


def test_reset_frame_visibility_not_counted():
    info = reset_info()
    info["source_visible"] = True
    rec = EpisodeRecorder(info)
    rec.add(-0.01, step_info(info, src_vis=False))
    assert rec.result()["frames_source_visible"] == 0


def test_returns():
    r = run(
        [
            {"action": "MoveAhead"},
            {"action": "MoveAhead", "ok": False},
            {"action": "MoveArmZP", "picked": True, "terms": {"pickup": 5.0}},
            {"action": "MoveArmXP", "success": True, "terms": {"success": 10.0}},
        ]
    )
    expected = 4 * -0.01 - 0.03 + 5.0 + 10.0
    assert r["return"] == pytest.approx(expected)
    terms = {k: v for k, v in r.items() if k.startswith("return_")}
    assert set(terms) == {f"return_{t}" for t in TERMS}
    assert sum(terms.values()) == pytest.approx(r["return"])
    assert terms["return_step"] == pytest.approx(-0.04) and terms["return_failed_action"] == pytest.approx(
        -0.03
    )
    assert terms["return_pickup"] == 5.0 and terms["return_success"] == 10.0


def test_return_uses_given_rewards():
    info = reset_info()
    rec = EpisodeRecorder(info)
    rec.add(1.5, step_info(info))
    assert rec.result()["return"] == 1.5 and rec.result()["return_step"] == pytest.approx(-0.01)


def test_mismatched_task_rejected():
    rec = EpisodeRecorder(reset_info())
    with pytest.raises(ValueError):
        rec.add(0.0, step_info(reset_info(task_id="other")))
    with pytest.raises(ValueError):
        EpisodeRecorder(reset_info(), free_cells=0)


# ---------------------------------------------------------------------------------------- aggregation
def wilson(k, n, z=1.96):
    p = k / n
    c = (p + z * z / (2 * n)) / (1 + z * z / n)
    h = z / (1 + z * z / n) * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    return 100 * (c - h), 100 * (c + h)


def episodes():
    return pd.DataFrame(
        [
            {
                "scene": "k0",
                "pair": "Apple->Pot",
                "PU": 1.0,
                "SR": 1.0,
                "SRwD": 1.0,
                "ep_length": 10,
                "eplen_pickup": 4.0,
                "eplen_success": 10.0,
                "return": 14.0,
            },
            {
                "scene": "k0",
                "pair": "Mug->Pan",
                "PU": 1.0,
                "SR": 0.0,
                "SRwD": 0.0,
                "ep_length": 200,
                "eplen_pickup": 50.0,
                "eplen_success": np.nan,
                "return": 3.0,
            },
            {
                "scene": "k1",
                "pair": "Apple->Pot",
                "PU": 1.0,
                "SR": 1.0,
                "SRwD": 0.0,
                "ep_length": 30,
                "eplen_pickup": 12.0,
                "eplen_success": 30.0,
                "return": 12.0,
            },
            {
                "scene": "k1",
                "pair": "Apple->Pot",
                "PU": 0.0,
                "SR": 1.0,
                "SRwD": 1.0,
                "ep_length": 20,
                "eplen_pickup": np.nan,
                "eplen_success": 20.0,
                "return": 13.0,
            },
        ]
    )


def test_summarize_overall():
    s = summarize(episodes())
    assert len(s) == 1
    row = s.iloc[0]
    assert row["n"] == 4
    assert row["SR_mean"] == pytest.approx(75.0)
    lo, hi = wilson(3, 4)
    assert row["SR_ci95_low"] == pytest.approx(lo, rel=1e-9) and row["SR_ci95_high"] == pytest.approx(
        hi, rel=1e-9
    )
    assert row["SRwD_mean"] == pytest.approx(50.0)
    lo, hi = wilson(2, 4)
    assert row["SRwD_ci95_low"] == pytest.approx(lo, rel=1e-9) and row["SRwD_ci95_high"] == pytest.approx(
        hi, rel=1e-9
    )
    # ep_length 10, 200, 30, 20: mean 65, sample std computed by hand
    lengths = [10, 200, 30, 20]
    sd = math.sqrt(sum((x - 65) ** 2 for x in lengths) / 3)
    assert row["ep_length_mean"] == pytest.approx(65.0)
    assert row["ep_length_ci95"] == pytest.approx(1.96 * sd / 2, rel=1e-9)
    # NaNs ignored: eplen_success over 10, 30, 20 (k = 3); eplen_pickup over 4, 50, 12
    sd3 = math.sqrt(((10 - 20) ** 2 + (30 - 20) ** 2 + 0) / 2)
    assert row["eplen_success_mean"] == pytest.approx(20.0)
    assert row["eplen_success_ci95"] == pytest.approx(1.96 * sd3 / math.sqrt(3), rel=1e-9)
    assert row["eplen_pickup_mean"] == pytest.approx(22.0)
    # metrics absent from the table give NaN columns; every documented column is present
    assert math.isnan(row["percent_room_visited_mean"]) and math.isnan(row["failed_actions_ci95"])
    for m in RATE_METRICS:
        assert {f"{m}_mean", f"{m}_ci95_low", f"{m}_ci95_high"} <= set(s.columns)
    for m in CONTINUOUS_METRICS:
        assert {f"{m}_mean", f"{m}_ci95"} <= set(s.columns)


def test_summarize_by_pair():
    s = summarize(episodes(), by="pair").set_index("pair")
    assert list(s.index) == ["Apple->Pot", "Mug->Pan"]
    a, m = s.loc["Apple->Pot"], s.loc["Mug->Pan"]
    assert a["n"] == 3 and m["n"] == 1
    assert a["SR_mean"] == pytest.approx(100.0) and m["SR_mean"] == 0.0
    lo, hi = wilson(3, 3)
    assert a["SR_ci95_low"] == pytest.approx(lo, rel=1e-9) and a["SR_ci95_high"] == pytest.approx(100.0)
    lo, hi = wilson(0, 1)
    assert m["SR_ci95_low"] == pytest.approx(0.0) and m["SR_ci95_high"] == pytest.approx(hi, rel=1e-9)
    assert a["PU_mean"] == pytest.approx(200 / 3)
    assert a["return_mean"] == pytest.approx(13.0) and a["return_ci95"] == pytest.approx(
        1.96 * 1.0 / math.sqrt(3), rel=1e-9
    )
    # a single value: mean defined, ci NaN; all-NaN: both NaN
    assert m["ep_length_mean"] == 200 and math.isnan(m["ep_length_ci95"])
    assert math.isnan(m["eplen_success_mean"]) and math.isnan(m["eplen_success_ci95"])


def test_summarize_by_scene_and_list():
    s = summarize(episodes(), by="scene").set_index("scene")
    assert s.loc["k0", "n"] == 2 and s.loc["k1", "n"] == 2
    assert s.loc["k0", "SR_mean"] == pytest.approx(50.0) and s.loc["k1", "SRwD_mean"] == pytest.approx(50.0)
    lo, hi = wilson(1, 2)
    assert s.loc["k0", "SR_ci95_low"] == pytest.approx(lo, rel=1e-9)
    assert s.loc["k0", "SR_ci95_high"] == pytest.approx(hi, rel=1e-9)
    two = summarize(episodes(), by=["scene", "pair"])
    assert list(two.columns[:3]) == ["scene", "pair", "n"] and len(two) == 3
    assert two["n"].sum() == 4


def test_summarize_recorder_rows():
    rows = [
        run(
            [{"action": "MoveArmZP", "picked": True}, {"action": "MoveAhead", "success": True}], free_cells=10
        ),
        run([{"action": "MoveAhead"}], free_cells=10, task_id="t1"),
    ]
    s = summarize(pd.DataFrame(rows)).iloc[0]
    assert s["n"] == 2 and s["SR_mean"] == 50.0 and s["PU_mean"] == 50.0
    assert s["percent_room_visited_mean"] == pytest.approx(10.0)


def test_summarize_unknown_group_column():
    with pytest.raises(KeyError):
        summarize(episodes(), by="room")


def test_source_initially_visible_comes_from_the_reset_frame():
    unsaid = {k: v for k, v in reset_info().items() if k != "source_visible"}
    assert math.isnan(EpisodeRecorder(unsaid).result()["source_initially_visible"])  # not said: NaN
    seen = EpisodeRecorder({**reset_info(), "source_visible": True})
    seen.add(0.0, {"step": 1, "source_visible": False, "action": "RotateLeft"})
    assert seen.result()["source_initially_visible"] == 1.0 and seen.result()["frames_source_visible"] == 0
    assert EpisodeRecorder({**reset_info(), "source_visible": False}).result()["source_initially_visible"] == 0.0
