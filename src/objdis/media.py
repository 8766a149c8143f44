"""Videos and pictures for people: H.264 mp4 (plays in browsers and previews), PNG, written atomically.

The H.264 encoder is the ffmpeg binary that ships inside the `imageio-ffmpeg` wheel (no system
ffmpeg, nothing downloaded at run time). Without it, OpenCV's built-in MPEG-4 part 2 encoder is the
fallback (most browsers do not play that: the caller is told which codec was written).
"""

from __future__ import annotations

import subprocess
from pathlib import Path

import cv2
import numpy as np

from objdis.runs import atomic_write_bytes


def ffmpeg_exe() -> str | None:
    try:
        import imageio_ffmpeg
    except ImportError:
        return None
    try:
        return imageio_ffmpeg.get_ffmpeg_exe()
    except RuntimeError:
        return None


def _even(frames: list[np.ndarray]) -> list[np.ndarray]:
    """H.264 with yuv420p needs even sides: pad by one black row / column where needed."""
    h, w = frames[0].shape[:2]
    ph, pw = h % 2, w % 2
    if not (ph or pw):
        return frames
    return [np.pad(f, ((0, ph), (0, pw), (0, 0))) for f in frames]


def write_video(path: str | Path, frames: list[np.ndarray], fps: int, codec: str = "h264") -> str:
    """Write RGB frames (all the same size) to an mp4; returns the codec used ("h264" or "mp4v").

    The file is written beside `path` and renamed into place, so a reader never sees half a video."""
    path = Path(path)
    if not frames:
        raise ValueError("write_video needs at least one frame")
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp.mp4")
    exe = ffmpeg_exe() if codec == "h264" else None
    try:
        if exe is not None:
            frames = _even(frames)
            h, w = frames[0].shape[:2]
            cmd = [exe, "-y", "-loglevel", "error", "-f", "rawvideo", "-pix_fmt", "rgb24", "-s", f"{w}x{h}",
                   "-r", str(int(fps)), "-i", "-", "-c:v", "libx264", "-pix_fmt", "yuv420p", "-crf", "20",
                   "-movflags", "+faststart", str(tmp)]
            data = b"".join(np.ascontiguousarray(f, dtype=np.uint8).tobytes() for f in frames)
            r = subprocess.run(cmd, input=data, capture_output=True)
            if r.returncode != 0:
                raise RuntimeError(f"ffmpeg failed ({r.returncode}): {r.stderr.decode(errors='replace').strip()}")
            used = "h264"
        else:
            h, w = frames[0].shape[:2]
            vw = cv2.VideoWriter(str(tmp), cv2.VideoWriter_fourcc(*"mp4v"), fps, (w, h))
            if not vw.isOpened():
                raise RuntimeError("OpenCV could not open an mp4 writer")
            for f in frames:
                vw.write(np.ascontiguousarray(f[..., ::-1]))
            vw.release()
            used = "mp4v"
        tmp.replace(path)
    finally:
        if tmp.exists():
            tmp.unlink()
    return used


def write_png(path: str | Path, rgb: np.ndarray) -> Path:
    ok, png = cv2.imencode(".png", np.ascontiguousarray(rgb[..., ::-1]))
    if not ok:
        raise RuntimeError(f"could not encode {path} as PNG")
    return atomic_write_bytes(path, png.tobytes())


def read_png(path: str | Path) -> np.ndarray:
    """An RGB (H, W, 3) uint8 picture from a PNG file (as write_png wrote it)."""
    bgr = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if bgr is None:
        raise ValueError(f"{path} is not a readable PNG")
    return np.ascontiguousarray(bgr[..., ::-1])
