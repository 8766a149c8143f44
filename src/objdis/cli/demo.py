"""`objdis demo`: one episode to an H.264 mp4 and a PNG strip (objdis.experiments.demo)."""

from __future__ import annotations

import typer

from objdis.config import load_config
from objdis.runs import run_folder


def run_demo(overrides: list[str]) -> None:
    from objdis.cli.settings import demo_settings, perception_settings, segmenter_for
    from objdis.experiments.demo import demo_task, record_episode, summary, write_demo
    from objdis.perception.settings import wrap
    from objdis.task.make import make_env
    from objdis.task.policies import make_policy

    cfg = load_config(overrides)
    _, ds = demo_settings(cfg)  # every key typed and range-checked, env.dataset_dir read, before any work
    # the demo renders what the robot sees at demo.render px (readable even under profile=tiny)
    cfg.env.width = cfg.env.height = ds.render
    ps = perception_settings(cfg)
    segmenter = segmenter_for(cfg) if ps.masks == "predicted" else None  # its masks are drawn in their own panel
    if segmenter is not None and cfg.env.queries_dir is None:
        cfg.env.queries_dir = cfg.paths.queries
    cfg.env.sensors = list(dict.fromkeys([*cfg.env.sensors, "rgb", "depth", "segmentation", *ps.sensors()]))
    env = make_env(cfg)
    if ds.estimate or segmenter is not None:  # m-VOLE's location estimate drawn in the pictures
        env = wrap(env, ps, segmenter, int(cfg.seed))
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
