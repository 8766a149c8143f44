"""Whether a threshold makes a segmenter's masks usable by the estimator: true detections against false alarms
on ObjDis task frames (the test tasks, or val), the expert driving.

    objdis diagnose mask-operating-point segmenter=<model.pt> [episodes=12] [every=2]
        [thresholds=0.5,0.9,0.95,0.98,0.99,0.995] [min_pixels=20] [seed=0] [split=test|val] [record=false]
        [dataset=data/tasks]

runs the privileged expert on a seeded sample of the task split (`data/tasks`; ``split=val`` to choose a
threshold without looking at the test tasks; ``record=true`` then writes the threshold with the most detections
per false alarm, both roles pooled, into the trained model file) and, every ``every``-th step, the
segmenter's object probabilities for the source's and the destination's query on the gripper-free frame. At each
threshold a frame counts as a **false alarm** when its target is not visible (fewer than ``min_pixels`` GT
pixels) and the mask has at least ``min_pixels`` pixels, and as a **detection** when its target is visible and
the mask has at least ``min_pixels`` pixels overlapping it with IoU > 0.1. The estimator aggregates every mask
it is given (the count-weighted mean of `objdis.perception.locator`), so where false-alarm frames are about as
many as detection frames no aggregate finds the object: their ratio is the number to read. The source's frames
count only before its pickup (the policy reads the source's mask and estimate only then; once held, the gripper
hides it from the GT mask while the gripper-free frame still shows it, so a correct mask would read as a false
alarm); the destination's count throughout (its estimate aggregates from its first sighting on). Writes
outputs/mask-operating-point/<time>/frames.csv and prints one line a role and threshold (the command,
objdis.cli.diagnose, reads its arguments and calls :func:`run`, :func:`operating_points`, :func:`summary_lines`
and, with record=true, :func:`record_threshold`).
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pandas as pd

ROLES = ("source", "destination")


def frame_rows(probabilities: np.ndarray, gt: np.ndarray, thresholds: tuple[float, ...]) -> dict:
    """One frame's pixel counts and IoU with the GT mask at each threshold."""
    g = gt.astype(bool)
    row = {"gt_px": int(g.sum())}
    for t in thresholds:
        m = probabilities > t
        row[f"px@{t:g}"] = int(m.sum())
        row[f"iou@{t:g}"] = float((m & g).sum() / max(int((m | g).sum()), 1))
    return row


def operating_points(frames: pd.DataFrame, thresholds: tuple[float, ...], min_pixels: int = 20) -> pd.DataFrame:
    """role x threshold: frames with the target visible / absent, the detection and false-alarm rates, and
    detection frames per false-alarm frame."""
    out = []
    if "picked_up" in frames:  # (a frames.csv without the column: every frame counts)
        frames = frames[~((frames["role"] == "source") & frames["picked_up"].astype(bool))]
    for role, f in frames.groupby("role", sort=False):
        visible = f["gt_px"] >= min_pixels
        for t in thresholds:
            px, iou = f[f"px@{t:g}"], f[f"iou@{t:g}"]
            detected = int(((px >= min_pixels) & (iou > 0.1) & visible).sum())
            alarms = int(((px >= min_pixels) & ~visible).sum())
            out.append({"role": role, "threshold": t, "visible": int(visible.sum()), "absent": int((~visible).sum()),
                        "detections": detected, "false_alarms": alarms,
                        "detection_rate": detected / max(int(visible.sum()), 1),
                        "false_alarm_rate": alarms / max(int((~visible).sum()), 1),
                        "detections_per_false_alarm": detected / alarms if alarms else float("inf")})
    return pd.DataFrame(out)


def best_threshold(points: pd.DataFrame) -> float:
    """The threshold with the most detection frames per false-alarm frame, both roles' frames pooled (the
    estimator aggregates each role's masks alike); ties: the lower threshold (more of the object kept)."""
    pooled = points.groupby("threshold")[["detections", "false_alarms"]].sum()
    ratio = pooled["detections"] / pooled["false_alarms"].clip(lower=1)
    return float(ratio[ratio == ratio.max()].index.min())


def run(segmenter: str, episodes: int = 12, every: int = 2, thresholds: tuple[float, ...] = (0.5, 0.9),
        seed: int = 0, dataset: str = "data/tasks", queries: str = "data/queries", split: str = "test") -> pd.DataFrame:
    from objdis.experiments.locator_accuracy import task_sample, with_predicted_sensors
    from objdis.perception.seg_model import open_segmenter
    from objdis.perception.stage import target_map
    from objdis.task.dataset import load_tasks
    from objdis.task.env import EnvConfig, ObjDisEnv
    from objdis.task.policies import make_policy

    tasks = load_tasks(dataset, split)
    idx = task_sample(len(tasks), episodes, seed)
    ec = with_predicted_sensors(EnvConfig(width=224, height=224), queries)
    env, seg, policy = ObjDisEnv(ec), open_segmenter(segmenter), make_policy("expert", seed)
    rows, t0 = [], time.perf_counter()
    try:
        for n, i in enumerate(idx):
            obs, info = env.reset(seed=seed + i, options={"task": tasks[i]})
            policy.reset(env, obs, info)
            maps = {r: target_map(seg, obs, info, r) for r in ROLES}
            step = 0
            while True:
                if step % every == 0:
                    for role in ROLES:
                        p = seg.probabilities(obs["rgb_gripper_free"][None], maps[role])[0]
                        rows.append({"task": i, "step": step, "role": role, "category": info[role],
                                     "picked_up": bool(info["picked_up"]),
                                     **frame_rows(p, obs[f"{role}_mask"], thresholds)})
                obs, _, term, trunc, info = env.step(policy.act(obs, info))
                step += 1
                if term or trunc:
                    break
            print(f"{n + 1}/{len(idx)} episodes, {time.perf_counter() - t0:.0f} s", flush=True)
    finally:
        env.close()
    return pd.DataFrame(rows)


def summary_lines(points: pd.DataFrame) -> list[str]:
    """One line a role and threshold of :func:`operating_points`."""
    return [f"{r.role} @ {r.threshold:g}: detections {100 * r.detection_rate:.1f}% of {r.visible} visible frames, "
            f"false alarms {100 * r.false_alarm_rate:.1f}% of {r.absent} absent; "
            f"{r.detections_per_false_alarm:.2f} detection frames per false-alarm frame" for r in points.itertuples()]


def record_threshold(segmenter: str | Path, points: pd.DataFrame) -> float:
    """Write :func:`best_threshold` of ``points`` into the trained model file ``segmenter`` (the mask threshold
    the segmenter keeps, and ships with); returns it."""
    from objdis.perception.seg_model import set_threshold

    best = best_threshold(points)
    set_threshold(segmenter, best)
    return best
