"""`objdis demo`: one episode to an mp4 and a PNG strip."""

from __future__ import annotations

import cv2
import numpy as np
import typer

from objdis.config import load_config
from objdis.errors import UserError
from objdis.runs import atomic_write_bytes, make_run_dir
from objdis.sim import robot as rb
from objdis.sim.topdown import composite


def demo_task(cfg, env):
    """The task the config names (scene / source / destination), the rest sampled from the seed."""
    from objdis.task.spec import Task

    env.np_random = np.random.default_rng(int(cfg.seed))
    sampled = env.sample_task()
    try:
        return Task(
            int(cfg.scene) if cfg.scene is not None else sampled.scene,
            str(cfg.source) if cfg.source is not None else sampled.source,
            str(cfg.destination) if cfg.destination is not None else sampled.destination,
        )
    except ValueError as e:
        raise UserError(str(e)) from None


def random_policy(rng: np.random.Generator) -> int:
    """Random actions biased to driving (so a short demo explores)."""
    p = np.full(len(rb.ACTIONS), 0.3 / 8)
    p[rb.ACTION_INDEX["MoveAhead"]] = 0.4
    p[rb.ACTION_INDEX["RotateRight"]] = p[rb.ACTION_INDEX["RotateLeft"]] = 0.15
    return int(rng.choice(len(rb.ACTIONS), p=p / p.sum()))


def write_video(path, frames: list[np.ndarray], fps: int) -> None:
    """mp4 (MPEG-4 part 2, OpenCV's built-in encoder), written beside and renamed into place."""
    tmp = path.with_name(f".{path.name}.tmp.mp4")
    h, w = frames[0].shape[:2]
    vw = cv2.VideoWriter(str(tmp), cv2.VideoWriter_fourcc(*"mp4v"), fps, (w, h))
    if not vw.isOpened():
        raise RuntimeError("OpenCV could not open an mp4 writer")
    for f in frames:
        vw.write(np.ascontiguousarray(f[..., ::-1]))
    vw.release()
    tmp.replace(path)


def run_demo(overrides: list[str]) -> None:
    from objdis.cli.settings import demo_settings
    from objdis.task.make import make_env
    from objdis.task.policies import make_policy

    cfg = load_config(overrides)
    demo_settings(cfg)  # every key typed and range-checked, env.dataset_dir read, before any work
    sensors = list(dict.fromkeys(list(cfg.env.sensors) + ["rgb", "depth", "segmentation"]))
    cfg.env.sensors = sensors
    env = make_env(cfg)
    try:
        task = demo_task(cfg, env)
        obs, info = env.reset(seed=int(cfg.seed), options={"task": task})
        run = make_run_dir(cfg, "demo")
        policy = make_policy(str(cfg.demo.policy), int(cfg.seed))
        policy.reset(env, obs, info)
        h = int(cfg.demo.view_height)
        views, rewards = [], []
        frames = env.last_frames
        views.append(composite(env.world, env.renderer, frames, task.source, task.destination, h, "step 0"))
        for t in range(int(cfg.demo.steps)):
            a = policy.act(obs, info)
            obs, r, term, trunc, info = env.step(a)
            rewards.append(r)
            ok = "ok" if info["action_success"] else info["failure_reason"]
            views.append(composite(env.world, env.renderer, env.last_frames, task.source, task.destination, h,
                                   f"step {t + 1} {rb.ACTIONS[a]} {ok}"))
            if term or trunc:
                break
        write_video(run / "episode.mp4", views, int(cfg.demo.fps))
        k = max(1, int(cfg.demo.strip_frames))
        idx = np.linspace(0, len(views) - 1, k).round().astype(int)
        strip = np.concatenate([views[i] for i in idx], axis=0)
        ok, png = cv2.imencode(".png", strip[..., ::-1])
        atomic_write_bytes(run / "strip.png", png.tobytes())
        typer.echo(f"scene {task.scene}: bring {task.source} to {task.destination} ({cfg.demo.policy}); {len(views) - 1} steps, "
                   f"{'success' if info['success'] else 'no success'}, return {sum(rewards):.2f}, "
                   f"moved objects: {list(info['moved_objects'])}")
        typer.echo(f"wrote {run / 'episode.mp4'}")
        typer.echo(f"wrote {run / 'strip.png'}")
    finally:
        env.close()
