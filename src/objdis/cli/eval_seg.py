"""`objdis eval-seg`: the trained segmenter on the segmentation split and on ObjDis test-episode frames
(objdis.experiments.seg_eval)."""

from __future__ import annotations

import typer

from objdis import formats
from objdis.config import load_config
from objdis.runs import run_folder


def run_eval_seg(overrides: list[str], progress: bool = True) -> dict:
    from objdis.cli.settings import eval_seg_settings, segmenter_for
    from objdis.experiments.seg_eval import evaluate_segmenter
    from objdis.task.dataset import load_tasks

    cfg = load_config(overrides)
    run_cfg, seg, ev, env_cfg = eval_seg_settings(cfg)  # every key checked before any work
    segmenter = segmenter_for(cfg, ev.threshold)
    shipped = bool(segmenter.header.get("dropped"))  # a shipped file (seg_model.ship) is written once: its own
    choose = ev.choose_threshold and ev.threshold is None and not shipped  # threshold is kept, not chosen again
    if shipped and ev.threshold is None:
        typer.echo(f"{seg.checkpoint} is a shipped segmenter: its mask threshold {segmenter.threshold:g} is used")
    tasks = load_tasks(ev.dataset_dir, "test")[: ev.episodes] if ev.episodes else []
    with run_folder(cfg, "eval-seg") as run:
        report = evaluate_segmenter(segmenter, run, str(cfg.paths.seg), str(cfg.paths.queries), ev.split,
                                    ev.frames, env_cfg, tasks, ev.seed, ev.min_pixels, progress, choose, ev.val_frames)
    if choose:
        from objdis.perception.seg_model import set_threshold

        set_threshold(seg.checkpoint, report["threshold"], report.get("presence_threshold"))
        presence = report.get("presence_threshold")
        typer.echo(f"mask threshold {report['threshold']:g} (best mean IoU on the val split)"
                   + (f", presence threshold {presence:g} (the lowest with <= 5% false alarms on val, else the fewest)"
                      if presence is not None else "") + f", recorded in {seg.checkpoint}")
    s = report["summary"]
    for name in dict.fromkeys(s["set"]):
        row = s[(s["set"] == name) & (s["group"] == "all")].iloc[0]
        typer.echo(f"{name}: {int(row['pairs'])} visible pairs, mean IoU {formats.fixed(row['mean_iou'], 3)}, "
                   f"precision {formats.fixed(row['precision'], 3)}, recall {formats.fixed(row['recall'], 3)}, "
                   f"miss rate {formats.percent(row['miss_rate_pct'])}, "
                   f"false alarms {formats.percent(row['false_alarm_pct'])} of {int(row['absent_pairs'])} absent")
    typer.echo(f"wrote {', '.join(str(f) for f in report['files'])} in {formats.seconds(report['seconds'])}")
    return report
