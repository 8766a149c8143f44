"""`objdis demo`: one episode to an H.264 mp4 and a PNG strip (objdis.experiments.demo)."""

from __future__ import annotations

import typer

from objdis.config import load_config
from objdis.runs import run_folder


def run_demo(overrides: list[str]) -> None:
    from objdis.cli.settings import demo_settings
    from objdis.experiments.demo import demo_task, record_episode, summary, write_demo
    from objdis.task.make import make_env
    from objdis.task.policies import make_policy

    cfg = load_config(overrides)
    _, ds = demo_settings(cfg)  # every key typed and range-checked, env.dataset_dir read, before any work
    # the demo renders what the robot sees at demo.render px (readable even under profile=tiny)
    cfg.env.width = cfg.env.height = ds.render
    cfg.env.sensors = list(dict.fromkeys(list(cfg.env.sensors) + ["rgb", "depth", "segmentation"]))
    env = make_env(cfg)
    if ds.estimate:  # m-VOLE's location estimate drawn in the pictures (GT masks through the original's gate)
        from objdis.perception.stage import LocationEstimates

        env = LocationEstimates(env)
    try:
        task = demo_task(env, int(cfg.seed), cfg.scene, cfg.source, cfg.destination)
        with run_folder(cfg, "demo") as run:
            ep = record_episode(env, make_policy(ds.policy, int(cfg.seed)), task, int(cfg.seed), ds.view_height,
                                ds.steps)
            video, picture, codec = write_demo(run, ep, ds.fps, ds.strip_frames)
        typer.echo(summary(ep, ds.policy))
        typer.echo(f"wrote {video} ({codec})")
        typer.echo(f"wrote {picture}")
    finally:
        env.close()
