"""One episode for people to watch: every step as a picture (what the robot sees, its depth and
segmentation with the source and destination coloured, the top-down map), an H.264 video and a PNG
strip of a few steps."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import gymnasium as gym
import numpy as np

from objdis.media import write_png, write_video
from objdis.sim import robot as rb
from objdis.sim.topdown import composite
from objdis.task.spec import Task


@dataclass
class DemoEpisode:
    task: Task
    views: list[np.ndarray] = field(default_factory=list)  # one picture per step, the reset's first
    rewards: list[float] = field(default_factory=list)
    info: dict = field(default_factory=dict)  # the last step's


def record_episode(env, policy, task: Task, seed: int, view_height: int, max_steps: int) -> DemoEpisode:
    """Run `policy` on `task` (at most max_steps) and draw every step. The env must render rgb,
    depth and segmentation; `policy` has the `reset(env, obs, info)` / `act(obs, info)` interface."""
    obs, info = env.reset(seed=seed, options={"task": task})
    base = env.unwrapped
    policy.reset(env, obs, info)
    ep = DemoEpisode(task, info=info)
    title = f"{task.source} -> {task.destination}"

    def draw(caption: str) -> None:
        raw = getattr(env, "last_raw", None) or obs  # a policy's env: the observation before its own cut
        predicted, target_id = predicted_target_mask(env, raw)
        ep.views.append(composite(base.world, base.renderer, base.last_frames, task.source, task.destination,
                                  view_height, f"{title}  |  {caption}", estimate_in_world(env, raw),
                                  predicted, target_id))

    draw("step 0")
    for t in range(max_steps):
        a = policy.act(obs, info)
        obs, r, term, trunc, info = env.step(a)
        ep.rewards.append(float(r))
        ok = "ok" if info["action_success"] else f"refused: {info['failure_reason']}"
        held = "  |  holding the source" if info["picked_up"] else ""
        draw(f"step {t + 1}  {rb.ACTIONS[a]}  {ok}{held}")
        if term or trunc:
            break
    ep.info = info
    return ep


def location_stage(env):
    """The LocationEstimates wrapper around the env, or None."""
    from objdis.perception.stage import LocationEstimates

    stage = env
    while isinstance(stage, gym.Wrapper) and not isinstance(stage, LocationEstimates):
        stage = stage.env
    return stage if isinstance(stage, LocationEstimates) else None


def predicted_target_mask(env, obs: dict) -> tuple[np.ndarray | None, int | None]:
    """(the predicted mask of the current target, its segmentation value) when the estimator reads
    predicted masks (the env renders rgb_gripper_free for them), else (None, None)."""
    stage = location_stage(env)
    if stage is None or stage.last_masks is None or "rgb_gripper_free" not in obs:
        return None, None
    role = int(obs["pickup"][0])
    task = env.unwrapped.task
    name = task.destination if role else task.source
    return stage.last_masks[role].astype(bool), env.unwrapped.world.object_index[name] + 1


def estimate_in_world(env, obs: dict) -> np.ndarray | None:
    """Where m-VOLE's estimator (a LocationEstimates wrapper around the env, if any) puts the current
    target, placed in the world from the agent's true pose: the picture shows its error as the agent
    would act on it. None without the wrapper or before the target was seen."""
    from objdis.perception.geometry import belief_of

    stage = location_stage(env)
    if stage is None:
        return None
    loc = stage.locators[1] if int(obs["pickup"][0]) else stage.locators[0]
    est = loc.estimate_agent(belief_of(obs["relative_agent_pose"]))
    return None if est is None else rb.agent_to_world(env.unwrapped.world.state, est)


def strip(views: list[np.ndarray], frames: int) -> np.ndarray:
    """`frames` pictures evenly spread over the episode, first and last included, stacked vertically."""
    idx = np.linspace(0, len(views) - 1, max(1, frames)).round().astype(int)
    return np.concatenate([views[i] for i in idx], axis=0)


def write_demo(run: Path, ep: DemoEpisode, fps: int, strip_frames: int) -> tuple[Path, Path, str]:
    """episode.mp4 and strip.png in `run`; returns their paths and the video codec used."""
    video, picture = run / "episode.mp4", run / "strip.png"
    codec = write_video(video, ep.views, fps)
    write_png(picture, strip(ep.views, strip_frames))
    return video, picture, codec


def summary(ep: DemoEpisode, policy: str) -> str:
    info, t = ep.info, ep.task
    return (f"scene {t.scene}: bring {t.source} to {t.destination} ({policy}); {len(ep.views) - 1} steps, "
            f"{'success' if info.get('success') else 'no success'}, return {sum(ep.rewards):.2f}, "
            f"moved objects: {list(info.get('moved_objects', ()))}")


def demo_task(env, seed: int, scene: int | None, source: str | None, destination: str | None) -> Task:
    """The task a demo names (scene / source / destination), the rest drawn from `seed` like a training
    task. A named category is never drawn for the other role."""
    base = env.unwrapped
    base.np_random = np.random.default_rng(seed)
    sampled = base.sample_task()
    src = source or sampled.source
    dst = destination or sampled.destination
    if src == dst:  # the draw picked the category the user named for the other role
        others = [c for c in base.cfg.categories if c != (source or destination)]
        pick = others[int(np.random.default_rng([seed, 1]).integers(len(others)))]
        src, dst = (src, pick) if source else (pick, dst)
    return Task(sampled.scene if scene is None else int(scene), src, dst)
