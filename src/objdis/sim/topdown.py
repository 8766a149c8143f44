"""Pictures for people: a top-down view of the kitchen with the robot, and image colourisations."""

from __future__ import annotations

import math

import cv2
import numpy as np

from objdis.sim.renderer import Renderer
from objdis.sim.world import World

SOURCE_BGR = (40, 200, 40)
DESTINATION_BGR = (230, 120, 20)
ROBOT_BGR = (20, 20, 230)


def project(world: World, camera_id: int, width: int, height: int, points: np.ndarray) -> np.ndarray:
    """World points (N, 3) to pixel coordinates (N, 2) of a fixed perspective camera."""
    d, m = world.data, world.model
    R = d.cam_xmat[camera_id].reshape(3, 3)
    pc = (np.asarray(points, float) - d.cam_xpos[camera_id]) @ R  # camera frame: x right, y up, -z forward
    f = 0.5 * height / math.tan(math.radians(m.cam_fovy[camera_id]) / 2)
    depth = np.maximum(-pc[:, 2], 1e-6)
    return np.stack([width / 2 + f * pc[:, 0] / depth, height / 2 - f * pc[:, 1] / depth], axis=1)


def topdown_view(world: World, renderer: Renderer, size: int, source: str | None, destination: str | None) -> np.ndarray:
    """RGB image (size, size, 3) from the scene's `topdown` camera with the robot, hand and targets marked."""
    cam = world.model.camera("topdown").id
    img = renderer.render_view(world.data, cam, size, size)
    size = img.shape[0]
    img = np.ascontiguousarray(img[..., ::-1])  # to BGR for OpenCV
    st = world.state
    floor = 0.05
    pts = [(st.x, st.y, floor), (st.x + 0.35 * math.cos(st.yaw), st.y + 0.35 * math.sin(st.yaw), floor)]
    pts.append(tuple(world.hand_position()))
    names = [(source, SOURCE_BGR), (destination, DESTINATION_BGR)]
    for n, _ in names:
        if n is not None:
            pts.append(tuple(world.object_position(n)))
    px = project(world, cam, size, size, np.array(pts)).round().astype(int)
    r = max(3, size // 60)
    cv2.circle(img, tuple(px[0]), 2 * r, ROBOT_BGR, 2, cv2.LINE_AA)
    cv2.arrowedLine(img, tuple(px[0]), tuple(px[1]), ROBOT_BGR, 2, cv2.LINE_AA, tipLength=0.3)
    cv2.circle(img, tuple(px[2]), r, (0, 140, 255), -1, cv2.LINE_AA)
    k = 3
    for n, colour in names:
        if n is not None:
            cv2.circle(img, tuple(px[k]), 2 * r, colour, 2, cv2.LINE_AA)
            k += 1
    return img[..., ::-1].copy()


def colorize_depth(depth: np.ndarray, max_m: float = 6.0) -> np.ndarray:
    d = np.clip(np.squeeze(depth) / max_m, 0, 1)
    bgr = cv2.applyColorMap((255 * (1 - d)).astype(np.uint8), cv2.COLORMAP_TURBO)
    return bgr[..., ::-1].copy()


def colorize_segmentation(seg: np.ndarray) -> np.ndarray:
    """Stable pseudo-colours per instance value (0 dark grey, arm white)."""
    seg = np.asarray(seg, np.int64)
    rng = np.random.default_rng(7)
    palette = rng.integers(40, 255, size=(4097, 3), dtype=np.uint8)
    palette[0] = (40, 40, 40)
    out = palette[np.clip(seg, 0, 4096)]
    out[seg < 0] = (255, 255, 255)
    return out


def label(img: np.ndarray, text: str) -> np.ndarray:
    out = np.ascontiguousarray(img.copy())
    cv2.putText(out, text, (4, 14), cv2.FONT_HERSHEY_SIMPLEX, 0.4, (0, 0, 0), 3, cv2.LINE_AA)
    cv2.putText(out, text, (4, 14), cv2.FONT_HERSHEY_SIMPLEX, 0.4, (255, 255, 255), 1, cv2.LINE_AA)
    return out


def fit(img: np.ndarray, height: int) -> np.ndarray:
    h, w = img.shape[:2]
    if h == height:
        return img
    return cv2.resize(img, (max(1, round(w * height / h)), height), interpolation=cv2.INTER_NEAREST)


def composite(world: World, renderer: Renderer, frames: dict[str, np.ndarray], source: str, destination: str,
              height: int = 320, caption: str = "") -> np.ndarray:
    """Egocentric RGB (and depth, segmentation when present) beside the top-down view, one row."""
    panels = []
    if "rgb" in frames:
        panels.append(label(fit(frames["rgb"], height), caption or "egocentric RGB"))
    if "depth" in frames:
        panels.append(label(fit(colorize_depth(frames["depth"]), height), "depth"))
    if "segmentation" in frames:
        panels.append(label(fit(colorize_segmentation(frames["segmentation"]), height), "segmentation"))
    panels.append(label(fit(topdown_view(world, renderer, height, source, destination), height), "top-down"))
    return np.concatenate(panels, axis=1)
