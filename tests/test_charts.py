"""The charts (matplotlib on the Agg canvas): images of the size asked for, 95% intervals drawn as whiskers
where given and nothing where NaN, long names and empty data drawn without raising."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from matplotlib.colors import to_rgb

from objdis.experiments import charts


def rgb_of(hex_colour: str) -> np.ndarray:
    return np.round(np.array(to_rgb(hex_colour)) * 255).astype(np.uint8)


def dark(img: np.ndarray) -> np.ndarray:
    return (img < 100).all(axis=-1)


def test_a_bar_chart_is_an_rgb_image_of_the_size_asked_for():
    img = charts.grouped_bars("t", ["a", "b"], {"ours": [10.0, 20.0], "paper": [15.0, math.nan]}, 100.0, "%")
    assert img.shape == (380, 560, 3) and img.dtype == np.uint8
    assert charts.grouped_bars("t", ["a"], {"s": [1.0]}, 2.0, width=300, height=200).shape == (200, 300, 3)


def test_a_bars_interval_is_a_whisker_above_its_top_and_a_nan_one_draws_nothing():
    groups, series = ["a", "b"], {"ours": [50.0, 50.0]}
    plain = charts.grouped_bars("t", groups, series, 100.0)
    whisker = charts.grouped_bars("t", groups, series, 100.0, intervals={"ours": ([40.0, math.nan], [80.0, math.nan])})
    unknown = charts.grouped_bars("t", groups, series, 100.0, intervals={"ours": ([math.nan] * 2, [math.nan] * 2),
                                                                         "other": ([1.0], [2.0])})
    assert np.array_equal(unknown, plain)  # NaN bounds, and a series the chart has not, draw nothing
    blue = (whisker == rgb_of(charts.PALETTE[0])).all(axis=-1)
    cols = np.nonzero(blue[int(0.6 * blue.shape[0]):, : blue.shape[1] // 2].any(axis=0))[0]  # group a's bar
    centre = int(round(cols.mean()))
    bar_top = int(np.nonzero(blue[:, cols.min() + 2])[0].min())
    bar_height = int(blue[:, cols.min() + 2].sum())
    above = dark(whisker[:bar_top - 1, centre - 1:centre + 2]).any(axis=1).sum()
    assert above == pytest.approx(0.6 * bar_height, rel=0.15)  # 50 -> 80 above a bar of 0 -> 50
    assert not dark(plain[:bar_top - 1, centre - 1:centre + 2]).any()
    right = dark(whisker[:, blue.shape[1] // 2:]) != dark(plain[:, blue.shape[1] // 2:])
    assert not right.any()  # group b's NaN interval: no whisker


def test_long_names_many_series_and_negative_values_do_not_raise():
    groups = ["ArmPointNav (GT mask), the first stage of the curriculum", "b"]
    series = {f"armpointnav-gt-bc-mix40k-{i}": [float(i), -5.0 * i] for i in range(8)}
    img = charts.grouped_bars("a long title " * 6, groups, series, 100.0, "- drop %",
                              reference=(70.5, "paper 70.5% (its ObjDis frames)"))
    assert img.shape == (380, 560, 3)
    assert charts.grouped_bars("empty", [], {}, 1.0).shape == (380, 560, 3)


def test_a_line_chart_draws_its_points_intervals_in_the_series_colour():
    x, y = np.array([0.0, 0.5, 1.0]), np.array([20.0, 30.0, 40.0])
    plain = charts.line_chart("t", {"a": (x, y)}, "p", 0.0, 100.0)
    whiskers = charts.line_chart("t", {"a": (x, y)}, "p", 0.0, 100.0, intervals={"a": (y - 10, y + 10)})
    unknown = charts.line_chart("t", {"a": (x, y)}, "p", 0.0, 100.0,
                                intervals={"a": (np.full(3, np.nan), np.full(3, np.nan))})
    assert plain.shape == (320, 460, 3) and np.array_equal(unknown, plain)
    changed = (whiskers != plain).any(axis=-1)
    bluish = whiskers[..., 2].astype(int) > whiskers[..., 0] + 40  # the first series' colour, #4678c8, blended
    assert changed.sum() > 150 and (changed <= bluish).all()  # three whiskers of 20 points (~50 px each), caps


def test_a_line_chart_takes_gaps_one_point_and_many_frames():
    frames = np.arange(0, 200_000, 5_000.0)
    y = np.where(frames > 100_000, np.nan, frames)
    series = {"gap": (frames, y), "one": (np.array([3.0]), np.array([1.0])), "none": (np.array([]), np.array([]))}
    assert charts.line_chart("t", series, "frames", width=300, height=240).shape == (240, 300, 3)


def test_the_eval_summary_draws_rates_and_pairs_even_without_intervals_or_episodes():
    summary = pd.Series({"PU_mean": 60.0, "PU_ci95_low": 50.0, "PU_ci95_high": 69.0, "SR_mean": 30.0,
                         "SR_ci95_low": math.nan, "SR_ci95_high": math.nan, "SRwD_mean": math.nan})
    episodes = pd.DataFrame({"source": ["Apple", "Bread"], "destination": ["Bread", "Apple"], "SR": [1, 0]})
    img = charts.summary_plot(summary, episodes, "mvole-gt on test: 2 episodes")
    assert img.shape == (440, 900, 3) and img.std() > 10
    empty = pd.DataFrame({"source": [], "destination": [], "SR": []})
    assert charts.summary_plot(pd.Series(dtype=float), empty, "nothing").shape == (440, 900, 3)


def test_captions_and_panels_keep_their_sizes_and_the_font_is_the_bundled_one():
    from matplotlib import font_manager, rc_context

    a, b = charts.caption("a title", 200), np.zeros((30, 50, 3), np.uint8)
    assert a.shape == (26, 200, 3) and dark(a).any()
    assert charts.side_by_side([a, b]).shape == (30, 250, 3)
    assert charts.one_above_another([a, b]).shape == (56, 200, 3)
    with rc_context(charts.STYLE):
        assert font_manager.findfont(font_manager.FontProperties(family=["sans-serif"])).endswith("DejaVuSans.ttf")


def test_learning_curves_draw_the_imitation_agreement_panel_only_for_runs_that_log_it(tmp_path):
    from objdis.experiments.curves import learning_curves

    base = {"frames": [1, 2], "success_recent": [0.1, 0.2], "return_recent": [1.0, 2.0], "loss": [2.0, 1.0]}
    pd.DataFrame(base).to_csv(tmp_path / "ppo.csv", index=False)
    pd.DataFrame({**base, "accuracy": [0.5, 0.7]}).to_csv(tmp_path / "bc.csv", index=False)
    assert learning_curves({"p": tmp_path / "ppo.csv"}).shape == (320, 3 * 460, 3)
    assert learning_curves({"b": tmp_path / "bc.csv"}).shape == (320, 4 * 460, 3)
