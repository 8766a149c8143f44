"""How far m-VOLE's location estimate is from the object: the expert drives, the estimator watches.

    objdis diagnose locator-accuracy [episodes=200] [gate=on|off] [width=224]
        [weighting=count|recency|mode] [mode_radius=0.3] [noise=0] [restart=none|<m>] [restart_roles=source|both]
        [segmenter=<model.pt>] [threshold=<p>] [pred_gate=off|on] [arm_occlusion=on|off] [forget=0]
        [corruption=missing|partial|confusion p=<p>]
        [corrupt_gate=off|on] [split=test|val] [dataset=data/tasks]

runs the privileged expert on a seeded sample of the test set (`data/tasks`; ``split=val``: the val set, where
an estimator option is chosen without looking at the test tasks), with the estimator on
GT masks, no depth noise and LoCoBot motion noise of the given multiplier on the odometry (default 0,
exact; `objdis.task.motion_noise`, the paper's Fig. 5 x axis), and reports the distance from the
aggregated estimate to the true object (body origin) in the agent frame over every step after the
first sighting: the source until pickup, the destination after. ``restart``: the estimator's restart
distance (LocatorConfig.restart_m); ``segmenter``: predicted masks from a trained model instead of
the GT masks (``threshold``: a pixel's object probability, default the file's; no gate; ``pred_gate=on``: the
gate judged by their own pixels and depth, perception.gate.predicted); ``corruption``: one of the paper's mask
ablations on whichever masks (objdis.perception.corruption, its parameter ``p``), what the estimator reads in
`objdis ablate sweep=mask_dropout|partial_masks|confusion` (``corrupt_gate=on``: the corrupted masks through the
gate judged by their own pixels and depth, perception.gate.corrupted). Writes outputs/locator-accuracy/<time>/steps.csv
and prints the summary (the command, objdis.cli.diagnose, reads its arguments and calls :func:`run`, then
:func:`summary_lines`).
"""

from __future__ import annotations

import math
import time
from dataclasses import replace

import numpy as np
import pandas as pd

from objdis.perception.corruption import MaskCorruption
from objdis.perception.gate import MaskGate
from objdis.perception.geometry import belief_of
from objdis.perception.locator import LocatorConfig
from objdis.perception.stage import LocationEstimates, estimate_error
from objdis.task.dataset import load_tasks
from objdis.task.env import EnvConfig, ObjDisEnv
from objdis.task.policies import make_policy


def distances(env: LocationEstimates, obs: dict, info: dict) -> list[tuple[str, float]]:
    """(role, metres) for each target whose estimate exists this step."""
    x, y, yaw = (float(v) for v in info["agent_pose"][:3])
    pose = (x, y, math.radians(yaw))
    belief = belief_of(obs["relative_agent_pose"])
    role, loc = ("destination", env.locators[1]) if info["picked_up"] else ("source", env.locators[0])
    error = estimate_error(loc.estimate_agent(belief), pose, info[f"{role}_position"])
    return [] if math.isnan(error) else [(role, error)]


def task_sample(n_tasks: int, episodes: int, seed: int) -> list[int]:
    """The seeded sample of task indices the expert drives (sorted; all of them when fewer)."""
    return sorted(np.random.default_rng(seed).choice(n_tasks, min(episodes, n_tasks), replace=False).tolist())


def with_predicted_sensors(ec: EnvConfig, queries: str, segmenter, arm_occlusion: bool = True) -> EnvConfig:
    """``ec`` with what ``segmenter`` reads: the gripper-free frame (and its depth for a segmenter with a depth
    input, or to cut its masks behind the arm) and the query images from ``queries``."""
    from objdis.perception.settings import segmenter_sensors

    sensors = segmenter_sensors(segmenter, arm_occlusion)
    return replace(ec, queries_dir=queries, sensors=tuple(dict.fromkeys((*ec.sensors, *sensors))))


def run(episodes: int = 200, gate: bool = True, width: int = 224, seed: int = 0, dataset: str = "data/tasks",
        weighting: str = "count", motion_noise: float = 0.0, restart_m: float | None = None,
        segmenter: str | None = None, queries: str = "data/queries", restart_roles: str = "source",
        pred_gate: bool = False, threshold: float | None = None, mode_radius_m: float = 0.3,
        corruption: MaskCorruption | None = None, corrupt_gate: bool = False, split: str = "test",
        frame_point: str = "mean", arm_occlusion: bool = True, forget_after: int = 0, confirm_frames: int = 1):
    """The steps table; ``segmenter``: a model.pt whose predicted masks replace the GT masks (ungated, as the
    original's; ``pred_gate``: through the gate judged by their own pixels and depth; ``arm_occlusion``: cut
    where the arm hides the object, perception.arm_occlusion)."""
    tasks = load_tasks(dataset, split)
    idx = task_sample(len(tasks), episodes, seed)
    ec = EnvConfig(width=width, height=width, motion_noise=motion_noise)
    masks = None
    if segmenter is not None:
        from objdis.perception.seg_model import open_segmenter
        from objdis.perception.stage import predicted_masks

        seg = open_segmenter(segmenter, threshold=threshold)
        ec = with_predicted_sensors(ec, queries, seg, arm_occlusion)
        masks = predicted_masks(seg, arm_occlusion)
    env = LocationEstimates(ObjDisEnv(ec), LocatorConfig(weighting=weighting, restart_m=restart_m,
                                                          restart_roles=restart_roles, mode_radius_m=mode_radius_m,
                                                          frame_point=frame_point, forget_after=forget_after,
                                                          confirm_frames=confirm_frames),
                            gate=MaskGate(enabled=gate), mask_source=masks,
                            seen_gate=MaskGate(enabled=gate, predicted=True) if masks and pred_gate else None,
                            corruption=corruption, seed=seed,
                            corrupted_gate=MaskGate(enabled=gate, corrupted=True) if corrupt_gate else None)
    policy = make_policy("expert", seed)
    rows = []
    t0 = time.perf_counter()
    try:
        for n, i in enumerate(idx):
            obs, info = env.reset(seed=seed + i, options={"task": tasks[i]})
            policy.reset(env, obs, info)
            start = {r: info[f"{r}_position"].copy() for r in ("source", "destination")}
            step, first, pickup = 0, len(rows), np.nan
            while True:
                if info["picked_up"] and np.isnan(pickup):
                    pickup = step
                # moved_m: how far the target is from where the episode began (pushed, or carried)
                rows += [{"task": i, "step": step, "role": r, "distance_m": d,
                          "moved_m": float(np.linalg.norm(info[f"{r}_position"] - start[r]))}
                         for r, d in distances(env, obs, info)]
                obs, _, term, trunc, info = env.step(policy.act(obs, info))
                step += 1
                if term or trunc:
                    break
            for row in rows[first:]:  # the step the source was first held (NaN: never picked up)
                row["pickup_step"] = pickup
            if (n + 1) % 20 == 0:
                print(f"{n + 1}/{len(idx)} episodes, {time.perf_counter() - t0:.0f} s", flush=True)
    finally:
        env.close()
    return pd.DataFrame(rows)


def description(gate: bool = True, width: int = 224, weighting: str = "count", mode_radius_m: float = 0.3,
                threshold: float | None = None, motion_noise: float = 0.0, restart_m: float | None = None,
                restart_roles: str = "source", segmenter: str | None = None, pred_gate: bool = False,
                corruption: MaskCorruption | None = None, corrupt_gate: bool = False, split: str = "test",
                frame_point: str = "mean", arm_occlusion: bool = True, forget_after: int = 0,
                confirm_frames: int = 1) -> str:
    """What a run measured, in words (the summary lines' parenthesis)."""
    corruption = corruption or MaskCorruption()
    masks = (f"predicted: {segmenter}{' (gated by their own depth)' if pred_gate else ''}"
             f"{'' if arm_occlusion else ' (not cut behind the arm)'}" if segmenter else "GT")
    return (f"gate {'on' if gate else 'off'}, {width} px, "
            f"{weighting}{f' ({mode_radius_m:g} m)' if weighting == 'mode' else ''}"
            f"{', frame median' if frame_point == 'median' else ''}"
            f"{f', forgotten after {forget_after} clear looks' if forget_after else ''}"
            f"{f', born on {confirm_frames} agreeing frames' if confirm_frames > 1 else ''}"
            f"{f', threshold {threshold:g}' if threshold is not None else ''}, "
            f"motion noise {motion_noise:g}, restart {restart_m} ({restart_roles}), masks {masks}"
            f"{f', corruption {corruption.kind} p={corruption.p:g}' if corruption.kind != 'none' else ''}"
            f"{' (gated by their own depth)' if corrupt_gate else ''}{f', {split} tasks' if split != 'test' else ''}")


PICKUP_STEPS = 5  # the source's last steps before its pickup: where the arm reaches for the estimate


def before_pickup(steps: pd.DataFrame, last: int = PICKUP_STEPS) -> pd.DataFrame:
    """The source's rows of the ``last`` steps before its pickup (``pickup_step``: the step it was first held), in
    the episodes that picked it up."""
    if "pickup_step" not in steps:
        return steps.iloc[:0]
    src = steps[(steps.role == "source") & steps.pickup_step.notna()]
    return src[(src.step < src.pickup_step) & (src.step >= src.pickup_step - last)]


def summary_lines(steps: pd.DataFrame, what: str) -> list[str]:
    """One line a role of the steps table: its steps and episodes, the distance's median and p90, and how often
    (and how far off) the target had moved from where the episode began (``what``: :func:`description`); then
    the source's distance over its last PICKUP_STEPS steps before the pickup (what the arm reaches for)."""
    lines = []
    for role, g in steps.groupby("role"):
        d = g.distance_m
        moved = g.moved_m > 0.02
        lines.append(f"{role}: {len(d)} steps in {g.task.nunique()} episodes | median {100 * d.median():.1f} cm, "
                     f"p90 {100 * d.quantile(0.9):.1f} cm; target moved > 2 cm on {100 * moved.mean():.0f}% of steps "
                     f"(p90 {100 * d[moved].quantile(0.9):.1f} cm there, "
                     f"{100 * d[~moved].quantile(0.9):.1f} cm elsewhere) ({what})")
    near = before_pickup(steps)
    if len(near):
        d = near.distance_m
        lines.append(f"source at the pickup (its last {PICKUP_STEPS} steps, {near.task.nunique()} episodes): "
                     f"median {100 * d.median():.1f} cm, p90 {100 * d.quantile(0.9):.1f} cm")
    return lines
