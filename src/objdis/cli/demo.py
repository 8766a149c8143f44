"""`objdis demo`: one episode to an H.264 mp4 and a PNG strip (objdis.experiments.demo)."""

from __future__ import annotations

import typer

from objdis.config import load_config
from objdis.runs import run_folder


def _segmenter(cfg):
    from objdis.cli.settings import SegmenterSettings
    from objdis.config import build
    from objdis.errors import UserError
    from objdis.perception.seg_model import Segmenter

    s = build(SegmenterSettings, cfg.get("segmenter"), "segmenter")
    try:
        return Segmenter(s.checkpoint, s.device)
    except ValueError as e:
        raise UserError(f"segmenter.checkpoint: {e}") from None


def run_demo(overrides: list[str]) -> None:
    from objdis.cli.settings import demo_settings
    from objdis.experiments.demo import demo_task, record_episode, summary, write_demo
    from objdis.task.make import make_env
    from objdis.task.policies import make_policy

    cfg = load_config(overrides)
    _, ds = demo_settings(cfg)  # every key typed and range-checked, env.dataset_dir read, before any work
    # the demo renders what the robot sees at demo.render px (readable even under profile=tiny)
    cfg.env.width = cfg.env.height = ds.render
    extra = ["rgb", "depth", "segmentation"]
    segmenter = None
    if ds.masks == "predicted":  # the segmenter's masks drive the estimator and are drawn
        segmenter = _segmenter(cfg)
        extra += ["rgb_gripper_free", "query_source", "query_destination"]
        if cfg.env.queries_dir is None:
            cfg.env.queries_dir = cfg.paths.queries
    cfg.env.sensors = list(dict.fromkeys(list(cfg.env.sensors) + extra))
    env = make_env(cfg)
    if ds.estimate or segmenter is not None:  # m-VOLE's location estimate drawn in the pictures
        from objdis.perception.stage import LocationEstimates, predicted_masks

        env = LocationEstimates(env, mask_source=predicted_masks(segmenter) if segmenter is not None else None)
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
