"""The failure-mode breakdown quoted in the agents' Reading (`objdis diagnose failure-modes`), on a hand-made
episodes table."""

import math

import pandas as pd
import pytest

from objdis.cli.main import main
from objdis.experiments.failure_modes import episodes_path, failure_modes


def table():
    # never seen; seen, not picked; picked, not delivered; delivered (twice)
    return pd.DataFrame({
        "frames_source_visible": [0, 5, 9, 3, 7],
        "PU": [0.0, 0.0, 1.0, 1.0, 1.0],
        "SR": [0.0, 0.0, 0.0, 1.0, 1.0],
        "eplen_pickup": [math.nan, math.nan, 40.0, 20.0, 60.0],
        "source_initially_visible": [0.0, 1.0, 0.0, 1.0, 0.0],
        "count_MoveArmX": [0, 4, 2, 1, 3],
        "count_MoveArmHeightP": [0, 6, 0, 1, 1],
        "count_MoveAhead": [50, 10, 10, 10, 10],
    })


def test_shares_sum_to_100_and_match_the_hand_count():
    f = failure_modes(table())
    assert f["episodes"] == 5
    assert (f["never_seen"], f["seen_not_picked"], f["picked_not_delivered"], f["delivered"]) == \
        (20.0, 20.0, 20.0, 40.0)
    assert f["arm_actions"] == pytest.approx((0 + 10 + 2 + 2 + 4) / 5)
    assert f["median_pickup_step"] == 40.0
    assert f["SR_source_in_view_at_start"] == 50.0
    assert f["SR_source_not_in_view_at_start"] == pytest.approx(100 / 3)


def test_a_pickup_without_a_visible_frame_is_not_a_search_failure():
    t = table()
    t.loc[2, "frames_source_visible"] = 0  # picked up blind (e.g. seen only in the reset frame)
    f = failure_modes(t)
    assert f["never_seen"] == 20.0 and f["picked_not_delivered"] == 20.0


def test_undelivered_episodes_split_by_how_near_they_came():
    t = pd.concat([table()] * 2, ignore_index=True)  # episodes 2 and 7 are the undelivered ones
    t["delivery_gap_min"] = math.nan
    t.loc[[2, 7], "delivery_gap_min"] = [0.3, 0.9]
    t["delivery_dz_at_min"] = [math.nan, math.nan, 0.3, 0.0, 0.0, math.nan, math.nan, -0.2, 0.0, 0.0]
    t["held_at_end"] = [math.nan, math.nan, 1.0, 1.0, 1.0, math.nan, math.nan, 0.0, 1.0, 1.0]
    t["frames_destination_visible_after_pickup"] = [math.nan, math.nan, 4, 1, 2, math.nan, math.nan, 0, 3, 3]
    f = failure_modes(t)
    assert f["undelivered_destination_seen"] == 50.0
    assert f["undelivered_gap_median_m"] == pytest.approx(0.6)
    assert (f["undelivered_near"], f["undelivered_height_bound"], f["undelivered_dropped"]) == (50.0, 50.0, 50.0)
    assert "undelivered_near" not in failure_modes(table())  # an older table: no delivery columns, no split


def test_episodes_not_picked_up_split_by_where_their_estimate_was():
    t = pd.concat([table()] * 3, ignore_index=True)  # episodes 1, 6 and 11 are seen and not picked up
    t["source_estimate_error_last"] = 0.05
    t.loc[[1, 6, 11], "source_estimate_error_last"] = [0.1, 1.4, math.nan]  # right, a false lead, no estimate
    t["source_false_lead_frac"] = 0.0
    t.loc[[1, 6, 11], "source_false_lead_frac"] = [0.2, 0.8, math.nan]
    f = failure_modes(t)
    assert (f["not_picked_estimate_right"], f["not_picked_false_lead"]) == (50.0, 50.0)
    assert f["not_picked_false_lead_steps"] == pytest.approx(50.0)
    assert "not_picked_false_lead" not in failure_modes(table())  # an older table: no estimate columns
    assert "not_picked_false_lead_at_destination" not in f  # (nor the destination column)
    t["source_estimate_to_destination_last"] = 2.0
    t.loc[[1, 6, 11], "source_estimate_to_destination_last"] = [0.1, 0.1, math.nan]  # 6, the false lead: there
    assert failure_modes(t)["not_picked_false_lead_at_destination"] == 100.0


def test_when_the_estimate_came_right():
    t = pd.concat([table()] * 3, ignore_index=True)  # episodes 1, 6 and 11 are seen and not picked up
    t["ep_length"] = 200
    t["source_estimate_right_step"] = [math.nan, 50.0, 30.0, 10.0, 20.0] * 3
    t.loc[11, "source_estimate_right_step"] = math.nan  # never came right
    t.loc[6, "source_estimate_right_step"] = 150.0
    t["source_estimate_first_step"] = math.nan
    f = failure_modes(t)
    assert f["not_picked_ever_right"] == pytest.approx(200 / 3)
    assert f["not_picked_steps_left_when_right"] == pytest.approx(100.0)  # 150 and 50 left
    # the picked ones: pickup - right = 10, 10, 40 each of three times
    assert f["picked_steps_right_to_pickup"] == pytest.approx(10.0)
    assert math.isnan(f["not_picked_first_wrong"])  # none had an estimate
    t["source_estimate_first_step"] = t["source_estimate_right_step"]  # every estimate right from its first step
    t.loc[[1, 2], "source_estimate_first_step"] = [20.0, 5.0]  # these two began elsewhere (6: right at once)
    t.loc[11, "source_estimate_first_step"] = 40.0  # never right: its first was wrong
    f = failure_modes(t)
    assert f["not_picked_first_wrong"] == pytest.approx(200 / 3)  # 1 and 11 of 1, 6, 11
    assert f["picked_first_wrong"] == pytest.approx(100 / 9)  # episode 2 of the nine picked up
    assert "not_picked_ever_right" not in failure_modes(table())


def test_empty_table_and_missing_row_are_clear_errors(tmp_path, capsys):
    with pytest.raises(ValueError, match="no episodes"):
        failure_modes(table().iloc[:0])
    with pytest.raises(FileNotFoundError, match="no test evaluation of row 'nope'"):
        episodes_path("nope", agents_out=tmp_path)
    for given, needle in (([str(tmp_path / "missing.csv")], "no such file"),
                          ([str(tmp_path / "other.csv")], "not an episodes.csv of objdis eval"),
                          ([str(tmp_path / "empty.csv")], "no episodes"),
                          ([f"out={tmp_path / 'x.csv'}"], "name an agent row or an episodes.csv")):
        pd.DataFrame({"x": [1]}).to_csv(tmp_path / "other.csv", index=False)
        table().iloc[:0].to_csv(tmp_path / "empty.csv", index=False)
        capsys.readouterr()
        assert main(["diagnose", "failure-modes", *given]) == 2
        err = capsys.readouterr().err
        assert err.startswith("objdis: error: ") and err.count("\n") == 1 and needle in err, err


def test_main_writes_the_table(tmp_path, capsys):
    src = tmp_path / "episodes.csv"
    table().to_csv(src, index=False)
    out = tmp_path / "modes" / "modes.csv"
    assert main(["diagnose", "failure-modes", str(src), f"out={out}"]) == 0
    printed = {line.split()[0]: line.split()[1:] for line in capsys.readouterr().out.splitlines()[1:]}
    assert printed["delivered"] == ["40.0"] and printed["never_seen"] == ["20.0"]  # a measure a line
    written = pd.read_csv(out, index_col="agent")
    assert written.loc[str(src), "delivered"] == 40.0


def test_a_row_name_reads_its_latest_test_evaluation(tmp_path):
    for folder in ("eval-20261201-test", "eval-20261205-test", "eval-20261209-val"):
        d = tmp_path / "mvole-gt" / folder / "latest"
        d.mkdir(parents=True)
        table().to_csv(d / "episodes.csv", index=False)
    assert episodes_path("mvole-gt", agents_out=tmp_path) == (
        tmp_path / "mvole-gt" / "eval-20261205-test" / "latest" / "episodes.csv")
