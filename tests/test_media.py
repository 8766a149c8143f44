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
