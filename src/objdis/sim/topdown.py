"""Pictures for people: a top-down view of the kitchen with the robot, and image colourisations."""

from __future__ import annotations

import math

import cv2
import numpy as np

from objdis.sim.renderer import Renderer
from objdis.sim.world import World

# Colours (RGB) shared by the map, the segmentation panel and the legend.
SOURCE_RGB = (40, 200, 40)
DESTINATION_RGB = (30, 140, 255)
ROBOT_RGB = (230, 30, 30)
HAND_RGB = (255, 150, 0)
ARM_RGB = (255, 255, 255)
BAR_RGB = (24, 24, 28)


def camera_frame(world: World, camera_id: int, points: np.ndarray) -> np.ndarray:
    """World points (N, 3) in a camera's frame (x right, y up, looking along -z)."""
    d = world.data
    return (np.asarray(points, float) - d.cam_xpos[camera_id]) @ d.cam_xmat[camera_id].reshape(3, 3)


def project(world: World, camera_id: int, width: int, height: int, points: np.ndarray) -> np.ndarray:
    """World points (N, 3) to pixel coordinates (N, 2) of a fixed perspective camera."""
    pc = camera_frame(world, camera_id, points)
    f = 0.5 * height / math.tan(math.radians(world.model.cam_fovy[camera_id]) / 2)
    depth = np.maximum(-pc[:, 2], 1e-6)
    return np.stack([width / 2 + f * pc[:, 0] / depth, height / 2 - f * pc[:, 1] / depth], axis=1)


ESTIMATE_RGB = (255, 230, 0)


def draw_cross(img: np.ndarray, px, size: int, colour=ESTIMATE_RGB) -> None:
    x, y = int(round(px[0])), int(round(px[1]))
    for dx, dy in ((1, 1), (1, -1)):
        cv2.line(img, (x - dx * size, y - dy * size), (x + dx * size, y + dy * size), (0, 0, 0), 4, cv2.LINE_AA)
        cv2.line(img, (x - dx * size, y - dy * size), (x + dx * size, y + dy * size), colour, 2, cv2.LINE_AA)


def mark_in_camera(img: np.ndarray, world: World, point: np.ndarray) -> np.ndarray:
    """The head camera's picture with a cross where `point` (world) projects, if it is in front."""
    out = np.ascontiguousarray(img.copy())
    pts = np.asarray(point, float)[None]
    if camera_frame(world, world.camera_id, pts)[0, 2] >= -1e-3:  # behind the camera
        return out
    h, w = out.shape[:2]
    u, v = project(world, world.camera_id, w, h, pts)[0]
    if 0 <= u < w and 0 <= v < h:
        draw_cross(out, (u, v), max(4, h // 28))
    return out


def topdown_view(world: World, renderer: Renderer, size: int, source: str | None, destination: str | None,
                 estimate: np.ndarray | None = None) -> np.ndarray:
    """RGB image (size, size, 3) from the scene's `topdown` camera with the robot, hand and targets marked."""
    cam = world.model.camera("topdown").id
    img = np.ascontiguousarray(renderer.render_view(world.data, cam, size, size))  # RGB: colours are RGB
    size = img.shape[0]
    st = world.state
    floor = 0.05
    pts = [(st.x, st.y, floor), (st.x + 0.35 * math.cos(st.yaw), st.y + 0.35 * math.sin(st.yaw), floor)]
    pts.append(tuple(world.hand_position()))
    names = [(source, SOURCE_RGB), (destination, DESTINATION_RGB)]
    for n, _ in names:
        if n is not None:
            pts.append(tuple(world.object_position(n)))
    px = project(world, cam, size, size, np.array(pts)).round().astype(int)
    r = max(3, size // 60)
    cv2.circle(img, tuple(px[0]), 2 * r, ROBOT_RGB, 2, cv2.LINE_AA)
    cv2.arrowedLine(img, tuple(px[0]), tuple(px[1]), ROBOT_RGB, 2, cv2.LINE_AA, tipLength=0.3)
    cv2.circle(img, tuple(px[2]), r, HAND_RGB, -1, cv2.LINE_AA)
    k = 3
    for n, colour in names:
        if n is not None:
            cv2.circle(img, tuple(px[k]), 2 * r, colour, 2, cv2.LINE_AA)
            k += 1
    if estimate is not None:
        draw_cross(img, project(world, cam, size, size, np.asarray(estimate, float)[None])[0], r + 2)
    return img


def colorize_depth(depth: np.ndarray, max_m: float = 6.0) -> np.ndarray:
    d = np.clip(np.squeeze(depth) / max_m, 0, 1)
    bgr = cv2.applyColorMap((255 * (1 - d)).astype(np.uint8), cv2.COLORMAP_TURBO)
    return bgr[..., ::-1].copy()  # OpenCV's colour maps are BGR


def colorize_segmentation(seg: np.ndarray, source_id: int | None = None,
                          destination_id: int | None = None) -> np.ndarray:
    """Instances in greys (structure dark), the source green, the destination blue, the arm white.

    source_id / destination_id are segmentation values (object index + 1)."""
    seg = np.asarray(seg, np.int64)
    rng = np.random.default_rng(7)
    grey = rng.integers(90, 190, size=4097).astype(np.uint8)
    palette = np.repeat(grey[:, None], 3, axis=1)
    palette[0] = (40, 40, 40)
    out = palette[np.clip(seg, 0, 4096)]
    out[seg < 0] = ARM_RGB
    if source_id is not None:
        out[seg == source_id] = SOURCE_RGB
    if destination_id is not None:
        out[seg == destination_id] = DESTINATION_RGB
    return out


def text_bar(width: int, text: str, height: int | None = None, colour=(235, 235, 235), bg=BAR_RGB,
             items: list[tuple[tuple[int, int, int], str]] | None = None) -> np.ndarray:
    """A solid bar (height ~ width-independent, from the panel size) with text that always fits:
    the font shrinks until the text is inside the bar. `items`: (swatch colour, text) pairs drawn
    as a legend after `text`."""
    height = height or 22
    bar = np.empty((height, width, 3), np.uint8)
    bar[:] = bg
    font = cv2.FONT_HERSHEY_SIMPLEX
    parts = [(None, text)] if text else []
    parts += [(c, t) for c, t in (items or [])]
    sw = height // 2  # swatch size

    def total(scale):
        w = 6
        for c, t in parts:
            w += (sw + 4 if c is not None else 0) + cv2.getTextSize(t, font, scale, 1)[0][0] + 12
        return w

    scale = 0.5 * height / 22
    while scale > 0.25 and total(scale) > width:
        scale *= 0.9
    x = 6
    y = height // 2 + int(cv2.getTextSize("Ag", font, scale, 1)[0][1] / 2)
    for c, t in parts:
        if c is not None:
            cv2.rectangle(bar, (x, (height - sw) // 2), (x + sw, (height + sw) // 2), tuple(int(v) for v in c), -1)
            x += sw + 4
        cv2.putText(bar, t, (x, y), font, scale, colour, 1, cv2.LINE_AA)
        x += cv2.getTextSize(t, font, scale, 1)[0][0] + 12
    return bar


def fit(img: np.ndarray, height: int) -> np.ndarray:
    h, w = img.shape[:2]
    if h == height:
        return img
    interp = cv2.INTER_AREA if h > height else cv2.INTER_NEAREST
    return cv2.resize(img, (max(1, round(w * height / h)), height), interpolation=interp)


def titled(img: np.ndarray, title: str, bar: int) -> np.ndarray:
    return np.concatenate([text_bar(img.shape[1], title, bar), img], axis=0)


def predicted_panel(rgb: np.ndarray, predicted: np.ndarray, true: np.ndarray) -> np.ndarray:
    """The segmenter's view: the (gripper-free) frame dimmed, the predicted mask in the estimate's
    colour, the true mask's outline in white."""
    out = (rgb.astype(np.float32) * 0.55).astype(np.uint8)
    out[predicted] = (0.35 * out[predicted] + 0.65 * np.array(ESTIMATE_RGB)).astype(np.uint8)
    edge = true & ~cv2.erode(true.astype(np.uint8), np.ones((3, 3), np.uint8)).astype(bool)
    out[edge] = 255
    return out


def composite(world: World, renderer: Renderer, frames: dict[str, np.ndarray], source: str, destination: str,
              height: int = 320, caption: str = "", estimate: np.ndarray | None = None,
              predicted: np.ndarray | None = None, target_id: int | None = None) -> np.ndarray:
    """One picture of a step: a caption bar, then egocentric RGB (and depth, segmentation when
    present, and the segmenter's `predicted` mask of the current target, segmentation value
    `target_id`) beside the top-down map, each under its title, then a legend bar."""
    bar = max(16, height // 10)
    src_id = world.object_index[source] + 1 if source in world.object_index else None
    dst_id = world.object_index[destination] + 1 if destination in world.object_index else None
    panels = []
    if "rgb" in frames:
        rgb = frames["rgb"] if estimate is None else mark_in_camera(frames["rgb"], world, estimate)
        panels.append(titled(fit(rgb, height), "egocentric RGB", bar))
    if "depth" in frames:
        panels.append(titled(fit(colorize_depth(frames["depth"]), height), "depth (near red, far blue)", bar))
    if "segmentation" in frames:
        seg = colorize_segmentation(frames["segmentation"], src_id, dst_id)
        panels.append(titled(fit(seg, height), "segmentation", bar))
    if predicted is not None:
        view = frames.get("rgb_gripper_free", frames.get("rgb"))
        true = frames["segmentation"] == target_id if "segmentation" in frames else np.zeros_like(predicted)
        panels.append(titled(fit(predicted_panel(view, predicted, true), height), "predicted mask (true: outline)",
                             bar))
    mapview = topdown_view(world, renderer, height, source, destination, estimate)
    panels.append(titled(fit(mapview, height), "top-down map", bar))
    body = np.concatenate(panels, axis=1)
    width = body.shape[1]
    top = text_bar(width, caption or f"{source} -> {destination}", bar)
    legend = text_bar(width, "", bar, items=[(SOURCE_RGB, f"source ({source})"),
                                            (DESTINATION_RGB, f"destination ({destination})"),
                                            (ROBOT_RGB, "robot + heading"), (HAND_RGB, "hand"), (ARM_RGB, "arm (seg.)")]
                      + ([(ESTIMATE_RGB, "estimate")] if estimate is not None else []))
    return np.concatenate([top, body, legend], axis=0)
