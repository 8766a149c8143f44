"""Whether a threshold makes a segmenter's masks usable by the estimator: true detections against false alarms
on ObjDis task frames (the test tasks, or val), the expert driving.

    objdis diagnose mask-operating-point segmenter=<model.pt> [episodes=12] [every=2]
        [thresholds=0.5,0.9,0.95,0.98,0.99,0.995] [min_pixels=20] [seed=0] [split=test|val] [record=false]
        [dataset=data/tasks]

runs the privileged expert on a seeded sample of the task split (`data/tasks`; ``split=val`` to choose a
threshold without looking at the test tasks; ``record=true`` then writes the threshold with the most detections
per false alarm, both roles pooled, into the trained model file) and, every ``every``-th step, the
segmenter's object probabilities for the source's and the destination's query on the gripper-free frame, cut
where the arm hides the scene as the estimator reads them (perception.arm_occlusion). At each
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

A segmenter with a presence output is scored on its masks before the presence gate (``px@t`` of the ungated
object probability) with each frame's presence probability beside them (``presence``), so every pair of a
presence threshold (``presence_thresholds``) and a pixel threshold is an operating point: a frame judged absent
has no mask. ``record=true`` then writes both thresholds of the best pair.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pandas as pd

from objdis.perception.stage import ROLES

PRESENCE_THRESHOLDS = (0.1, 0.3, 0.5, 0.7, 0.9)  # a presence output's grid (the CLI's presence_thresholds)
TARGET_RATIO = 5.0  # detection frames per false-alarm frame a role's masks should give (the perception issue)


def frame_rows(probabilities: np.ndarray, gt: np.ndarray, thresholds: tuple[float, ...]) -> dict:
    """One frame's pixel counts and IoU with the GT mask at each threshold."""
    g = gt.astype(bool)
    row = {"gt_px": int(g.sum())}
    for t in thresholds:
        m = probabilities > t
        row[f"px@{t:g}"] = int(m.sum())
        row[f"iou@{t:g}"] = float((m & g).sum() / max(int((m | g).sum()), 1))
    return row


def operating_points(frames: pd.DataFrame, thresholds: tuple[float, ...], min_pixels: int = 20,
                     presence_thresholds: tuple[float | None, ...] = (None,)) -> pd.DataFrame:
    """role x presence threshold x threshold: frames with the target visible / absent, the detection and
    false-alarm rates, and detection frames per false-alarm frame (presence threshold None: every frame's mask
    as it is; a frames.csv without presence has only that)."""
    out = []
    if "picked_up" in frames:  # (a frames.csv without the column: every frame counts)
        frames = frames[~((frames["role"] == "source") & frames["picked_up"].astype(bool))]
    for role, f in frames.groupby("role", sort=False):
        visible = f["gt_px"] >= min_pixels
        for pt in presence_thresholds:
            kept = np.ones(len(f), bool) if pt is None else (f["presence"] >= pt).to_numpy()
            for t in thresholds:
                px, iou = f[f"px@{t:g}"], f[f"iou@{t:g}"]
                marked = (px >= min_pixels) & kept
                detected = int((marked & (iou > 0.1) & visible).sum())
                alarms = int((marked & ~visible).sum())
                out.append({"role": role, "presence_threshold": pt, "threshold": t, "visible": int(visible.sum()),
                            "absent": int((~visible).sum()), "detections": detected, "false_alarms": alarms,
                            "detection_rate": detected / max(int(visible.sum()), 1),
                            "false_alarm_rate": alarms / max(int((~visible).sum()), 1),
                            "detections_per_false_alarm": detected / alarms if alarms else float("inf")})
    return pd.DataFrame(out)


def best_point(points: pd.DataFrame) -> tuple[float | None, float]:
    """(presence threshold, threshold) with the most detection frames per false-alarm frame, both roles' frames
    pooled (the estimator aggregates each role's masks alike); ties: the lower thresholds (more of the object
    kept)."""
    p = points.assign(presence_threshold=points["presence_threshold"].fillna(-1.0))
    pooled = p.groupby(["presence_threshold", "threshold"])[["detections", "false_alarms"]].sum()
    ratio = pooled["detections"] / pooled["false_alarms"].clip(lower=1)
    pt, t = min(ratio[ratio == ratio.max()].index)
    return (None if pt < 0 else float(pt)), float(t)


def best_role_point(points: pd.DataFrame, role: str, min_ratio: float = TARGET_RATIO) -> tuple[float | None, float]:
    """One role's (presence threshold, threshold): the most detections among the pairs with at least
    ``min_ratio`` detection frames per false-alarm frame (the perception issue's bar; of those, the fewest false
    alarms), else the best ratio; ties: the lower thresholds."""
    p = points[points["role"] == role].assign(presence_threshold=lambda d: d["presence_threshold"].fillna(-1.0))
    ratio = p["detections"] / p["false_alarms"].clip(lower=1)
    ok = p[ratio >= min_ratio]
    if len(ok):
        pick = ok[ok["detections"] == ok["detections"].max()]
        pick = pick[pick["false_alarms"] == pick["false_alarms"].min()]
    else:
        pick = p[ratio == ratio.max()]
    pt, t = min(zip(pick["presence_threshold"], pick["threshold"], strict=True))
    return (None if pt < 0 else float(pt)), float(t)


def best_threshold(points: pd.DataFrame) -> float:
    """The pixel threshold of :func:`best_point`."""
    return best_point(points if "presence_threshold" in points else points.assign(presence_threshold=None))[1]


def run(segmenter: str, episodes: int = 12, every: int = 2, thresholds: tuple[float, ...] = (0.5, 0.9),
        seed: int = 0, dataset: str = "data/tasks", queries: str = "data/queries", split: str = "test") -> pd.DataFrame:
    """frames.csv: every ``every``-th step of the expert's episodes, a row per role (with a presence output: the
    ungated masks' counts and the frame's presence probability)."""
    from objdis.experiments.locator_accuracy import task_sample, with_predicted_sensors
    from objdis.experiments.seg_eval import has_presence
    from objdis.perception.seg_model import open_segmenter
    from objdis.perception.stage import behind_arm, scene_frame, target_map
    from objdis.task.dataset import load_tasks
    from objdis.task.env import EnvConfig, ObjDisEnv
    from objdis.task.policies import make_policy

    tasks = load_tasks(dataset, split)
    idx = task_sample(len(tasks), episodes, seed)
    seg = open_segmenter(segmenter)
    ec = with_predicted_sensors(EnvConfig(width=224, height=224), queries, seg)
    env, policy = ObjDisEnv(ec), make_policy("expert", seed)
    presence = has_presence(seg)
    rows, t0 = [], time.perf_counter()
    try:
        for n, i in enumerate(idx):
            obs, info = env.reset(seed=seed + i, options={"task": tasks[i]})
            policy.reset(env, obs, info)
            maps = {r: target_map(seg, obs, info, r) for r in ROLES}
            step = 0
            while True:
                if step % every == 0:
                    seen = ~behind_arm(obs)  # scored as the estimator reads them: cut where the arm hides the scene
                    for role in ROLES:
                        extra = {}
                        frame = scene_frame(seg, obs)[None]
                        if presence:
                            p, pr = seg.parts(frame, maps[role])
                            p, extra = p[0], {"presence": float(pr[0])}
                        else:
                            p = seg.probabilities(frame, maps[role])[0]
                        rows.append({"task": i, "step": step, "role": role, "category": info[role],
                                     "picked_up": bool(info["picked_up"]), **extra,
                                     **frame_rows(p * seen, obs[f"{role}_mask"], thresholds)})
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
    def at(r) -> str:
        pt = getattr(r, "presence_threshold", None)
        return f"{r.threshold:g}" if pt is None or pd.isna(pt) else f"presence {pt:g}, {r.threshold:g}"

    return [f"{r.role} @ {at(r)}: detections {100 * r.detection_rate:.1f}% of {r.visible} visible frames, "
            f"false alarms {100 * r.false_alarm_rate:.1f}% of {r.absent} absent; "
            f"{r.detections_per_false_alarm:.2f} detection frames per false-alarm frame" for r in points.itertuples()]


def record_threshold(segmenter: str | Path, points: pd.DataFrame) -> tuple[float | None, float, dict]:
    """Write :func:`best_point` of ``points`` into the trained model file ``segmenter`` (the thresholds the
    segmenter keeps, and ships with) and, for a segmenter with a presence output (points over presence
    thresholds), each role's :func:`best_role_point` (the perception stage applies it to that role's masks);
    returns (presence threshold or None, threshold, the roles' pairs)."""
    from objdis.perception.seg_model import set_threshold

    if "presence_threshold" not in points:
        points = points.assign(presence_threshold=None)
    pt, t = best_point(points)
    roles = ({r: best_role_point(points, r) for r in ROLES if r in set(points["role"])}
             if points["presence_threshold"].notna().any() else None)
    set_threshold(segmenter, t, pt, roles)
    return pt, t, roles or {}
