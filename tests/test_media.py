"""Videos are H.264 (browser-playable) with imageio-ffmpeg, MPEG-4 part 2 from OpenCV otherwise."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from objdis.media import ffmpeg_exe, write_png, write_video


def frames(n=6, h=37, w=50):
    rng = np.random.default_rng(0)
    return [rng.integers(0, 255, (h, w, 3), dtype=np.uint8) for _ in range(n)]


def codec_of(path) -> str:
    cap = cv2.VideoCapture(str(path))
    fourcc = int(cap.get(cv2.CAP_PROP_FOURCC))
    n = int(cap.get(cv2.CAP_PROP_FRAME_COUNT))
    cap.release()
    return "".join(chr((fourcc >> 8 * i) & 0xFF) for i in range(4)).lower(), n


@pytest.mark.skipif(ffmpeg_exe() is None, reason="imageio-ffmpeg not installed")
def test_h264_video_with_odd_sides(tmp_path):
    p = tmp_path / "v.mp4"
    assert write_video(p, frames(), 5) == "h264"
    fourcc, n = codec_of(p)
    assert fourcc in ("avc1", "h264") and n == 6
    assert not list(tmp_path.glob(".*tmp*"))


def test_opencv_fallback(tmp_path):
    p = tmp_path / "v.mp4"
    assert write_video(p, frames(h=36, w=48), 5, codec="mp4v") == "mp4v"
    fourcc, n = codec_of(p)
    assert fourcc in ("mp4v", "fmp4") and n == 6  # MPEG-4 part 2 (ffmpeg names it FMP4)


def test_png_round_trip(tmp_path):
    img = frames(1)[0]
    write_png(tmp_path / "a.png", img)
    back = cv2.imread(str(tmp_path / "a.png"))[..., ::-1]
    assert np.array_equal(back, img)


def test_a_line_charts_legend_wraps_into_rows_and_the_plot_keeps_its_size():
    from objdis.experiments.line_chart import line_chart

    x = np.arange(5.0)
    one = line_chart("t", {"a": (x, x)}, "frames")
    many = line_chart("t", {f"armpointnav-gt-bc-mix40k-{i}": (x, x * i) for i in range(8)}, "frames")
    assert one.shape == (320, 460, 3) and many.shape[1] == 460 and many.shape[0] > 320
    rows = (many.shape[0] - 320) // 14 + 1
    assert rows >= 4  # eight ~170 px names on a 392 px line: two a row
    right = many[:44 + 14 * (rows - 1) - 2, 460 - 12:]  # the legend band, past the plot's right edge: empty
    assert (right == 255).all()


def test_a_line_charts_intervals_are_whiskers_that_widen_the_axis():
    from objdis.experiments.bar_chart import PALETTE
    from objdis.experiments.line_chart import line_chart

    x, y = np.array([0.0, 1.0]), np.array([2.0, 3.0])
    colour = np.array(PALETTE[0], np.uint8)

    def ink(img):  # pixels of the series' colour
        return int((img == colour).all(axis=-1).sum())

    plain = line_chart("t", {"a": (x, y)}, "x", y_min=0.0, y_max=10.0)
    whiskers = line_chart("t", {"a": (x, y)}, "x", y_min=0.0, y_max=10.0,
                          intervals={"a": (y - 2.0, y + 2.0)})
    assert ink(whiskers) > ink(plain) + 100  # two whiskers of 4 units (~94 px each), with caps
    unknown = line_chart("t", {"a": (x, y)}, "x", y_min=0.0, y_max=10.0,
                         intervals={"a": (np.full(2, np.nan), np.full(2, np.nan)), "b": (y, y)})
    assert np.array_equal(unknown, plain)  # NaN bounds and other labels' intervals draw nothing
    # with a free axis the top grows to hold the whiskers: the line sits lower
    free, wide = (line_chart("t", {"a": (x, y)}, "x", intervals=iv) for iv in (None, {"a": (y - 1, y + 30.0)}))
    assert not np.array_equal(free, wide)


def test_a_bar_charts_legend_wraps_too_and_its_bars_keep_their_height():
    from objdis.experiments.bar_chart import grouped_bars

    one = grouped_bars("t", ["g"], {"a": [50.0]}, 100.0)
    many = grouped_bars("t", ["g"], {f"a long series name {i}": [50.0] for i in range(6)}, 100.0)
    assert one.shape == (380, 560, 3) and many.shape[1] == 560 and many.shape[0] > 380
    extra = many.shape[0] - 380

    def bar_rows(img):  # rows of the plot a bar colours (not white, not grid grey), below the legend band
        painted = (img[:, 48:550] != 255).any(axis=2) & ~(img[:, 48:550] == (210, 210, 210)).all(axis=2)
        return int(painted[60 + extra:-80].any(axis=1).sum())

    assert abs(bar_rows(many) - bar_rows(one)) <= 1


def test_a_bar_charts_group_names_get_the_room_they_need():
    from objdis.experiments.bar_chart import grouped_bars

    short = grouped_bars("t", ["a", "b"], {"s": [1.0, 2.0]}, 2.0)
    long = grouped_bars("t", ["a", "ArmPointNav (GT mask), the first stage"], {"s": [1.0, 2.0]}, 2.0)
    assert short.shape == (380, 560, 3) and long.shape[0] > 380
    assert (long[380:] != 255).any()  # past where the short chart ends, the long name goes on


def test_learning_curves_draw_the_imitation_agreement_panel_only_for_runs_that_log_it(tmp_path):
    import pandas as pd

    from objdis.experiments.line_chart import learning_curves

    base = {"frames": [1, 2], "success_recent": [0.1, 0.2], "return_recent": [1.0, 2.0], "loss": [2.0, 1.0]}
    pd.DataFrame(base).to_csv(tmp_path / "ppo.csv", index=False)
    pd.DataFrame({**base, "accuracy": [0.5, 0.7]}).to_csv(tmp_path / "bc.csv", index=False)
    assert learning_curves({"p": tmp_path / "ppo.csv"}).shape[1] == 3 * 460
    assert learning_curves({"b": tmp_path / "bc.csv"}).shape[1] == 4 * 460
