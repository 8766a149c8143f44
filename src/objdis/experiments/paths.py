"""The true and the believed path of an episode on the top-down map (the paper's trajectory-divergence figure).

Under motion noise the robot moves exactly and only its odometry drifts (objdis.task.motion_noise): the env's
info gives each step's true base position (``agent_pose``) and the believed one (``belief_position``).
`objdis eval eval.paths=K` re-runs its first K tasks (same task and seed, in this process) and writes

| file            | what                                                                                   |
|-----------------|----------------------------------------------------------------------------------------|
| paths.csv       | one row per episode and step: true_x, true_y, believed_x, believed_y (world, m), error |
| paths_<k>.png   | the kitchen from above at the episode's end, the true path (white) and the believed    |
|                 | path (orange, dashed), their starts and ends marked, the final drift in the caption    |

A sweep over ``env.motion_noise`` with ``eval.paths=1`` (conf/sweep/trajectory_divergence.yaml) puts the
pictures of its jobs side by side (:func:`side_by_side`).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import cv2
import numpy as np
import pandas as pd

from objdis.task.spec import Task

TRUE_RGB = (255, 255, 255)
BELIEVED_RGB = (255, 140, 0)
COLUMNS = ("episode", "step", "true_x", "true_y", "believed_x", "believed_y", "error")


def record_paths(env, policy, task: Task, seed: int, max_steps: int, episode: int = 0) -> tuple[pd.DataFrame, dict]:
    """Run ``policy`` on ``task`` and keep each step's true and believed base position: (paths, last info)."""
    obs, info = env.reset(seed=seed, options={"task": task})
    policy.reset(env, obs, info)
    rows = [_row(episode, 0, info)]
    for step in range(1, max_steps + 1):
        obs, _, terminated, truncated, info = env.step(policy.act(obs, info))
        rows.append(_row(episode, step, info))
        if terminated or truncated:
            break
    return pd.DataFrame(rows, columns=list(COLUMNS)), info


def _row(episode: int, step: int, info: dict) -> tuple:
    tx, ty = (float(v) for v in info["agent_pose"][:2])
    bx, by = (float(v) for v in info["belief_position"])
    return episode, step, tx, ty, bx, by, float(np.hypot(bx - tx, by - ty))


def dashed(img: np.ndarray, pts: np.ndarray, colour, thickness: int, dash: int = 8) -> None:
    """A dashed polyline through ``pts`` (N, 2) px: ``dash`` px drawn, ``dash`` px left out, along its length."""
    pts = np.asarray(pts, float)
    length = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(pts, axis=0).T))])
    if len(pts) < 2 or length[-1] == 0:
        return
    at = np.arange(0.0, length[-1] + 1.0, 1.0)  # the line resampled every px
    line = np.stack([np.interp(at, length, pts[:, 0]), np.interp(at, length, pts[:, 1])], axis=1)
    for start in range(0, len(at), 2 * dash):
        piece = line[start:start + dash + 1].round().astype(np.int32)
        if len(piece) > 1:
            cv2.polylines(img, [piece], False, colour, thickness, cv2.LINE_AA)


def draw_paths(world, renderer, size: int, paths: pd.DataFrame, task: Task, caption: str = "") -> np.ndarray:
    """The top-down map (the scene as it is now: the episode's end) with the true and believed paths."""
    from objdis.sim.topdown import project, text_bar, topdown_view

    img = topdown_view(world, renderer, size, task.source, task.destination)
    cam = world.model.camera("topdown").id
    h, w = img.shape[:2]
    floor = np.full((len(paths), 1), 0.05)
    true = project(world, cam, w, h, np.hstack([paths[["true_x", "true_y"]].to_numpy(), floor]))
    believed = project(world, cam, w, h, np.hstack([paths[["believed_x", "believed_y"]].to_numpy(), floor]))
    t = max(2, size // 160)
    cv2.polylines(img, [true.round().astype(np.int32)], False, TRUE_RGB, t, cv2.LINE_AA)
    dashed(img, believed, BELIEVED_RGB, t, dash=max(6, size // 40))
    r = max(3, size // 70)
    for pts, colour in ((true, TRUE_RGB), (believed, BELIEVED_RGB)):
        cv2.circle(img, tuple(int(v) for v in pts[0].round()), r, colour, -1, cv2.LINE_AA)  # start: a dot
        cv2.drawMarker(img, tuple(int(v) for v in pts[-1].round()), colour, cv2.MARKER_SQUARE, 2 * r, t)  # end
    bar = max(16, size // 12)
    final = float(paths["error"].iloc[-1])
    top = text_bar(w, caption or f"{task.source} -> {task.destination}: {len(paths) - 1} steps, "
                                 f"final drift {final:.2f} m", bar)
    legend = text_bar(w, "", bar, items=[(TRUE_RGB, "true path"), (BELIEVED_RGB, "believed (odometry)")])
    return np.concatenate([top, img, legend], axis=0)


def write_paths(env_source, policy, tasks: Sequence[Task], run: Path, seed: int, size: int) -> list[Path]:
    """paths.csv and paths_<k>.png of the first tasks, re-run in this process (see evaluate_policy)."""
    if not tasks:
        return []
    from objdis.media import write_png
    from objdis.runs import atomic_write_text
    from objdis.train.evaluate import rerun_tasks

    def each(env, agent, k, task, task_seed):
        base = env.unwrapped
        paths, _ = record_paths(env, agent, task, task_seed, base.cfg.max_steps, episode=k)
        return paths, write_png(run / f"paths_{k:03d}.png", draw_paths(base.world, base.renderer, size, paths, task))

    done = rerun_tasks(env_source, policy, tasks, seed, each)
    table = atomic_write_text(run / "paths.csv", pd.concat([paths for paths, _ in done]).to_csv(index=False))
    return [table] + [png for _, png in done]


def side_by_side(pictures: list[tuple[str, np.ndarray]], height: int = 360) -> np.ndarray:
    """Pictures (caption, RGB) in one row, each scaled to ``height`` under its caption."""
    from objdis.sim.topdown import fit, text_bar

    bar = max(16, height // 12)
    panels = []
    for caption, img in pictures:
        body = fit(img, height)
        panels.append(np.concatenate([text_bar(body.shape[1], caption, bar), body], axis=0))
    return np.concatenate(panels, axis=1)
