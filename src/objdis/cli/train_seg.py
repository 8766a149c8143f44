"""`objdis train-seg`: train (or resume) the conditional segmenter (objdis.train.seg_trainer)."""

from __future__ import annotations

import typer

from objdis import formats
from objdis.config import load_config, to_yaml
from objdis.runs import atomic_write_text


def run_train_seg(overrides: list[str], progress: bool = True) -> dict:
    from pathlib import Path

    from objdis.cli.settings import train_seg_settings
    from objdis.train.seg_trainer import train_segmenter

    cfg = load_config(overrides)
    s = train_seg_settings(cfg)  # every key typed and range-checked before any work
    out = Path(s.out)
    if out.exists() and not out.is_dir():
        from objdis.errors import UserError

        raise UserError(f"train_seg.out: {out} is a file, not a run folder")
    result = train_segmenter(s, progress=progress)
    atomic_write_text(out / "config.yaml", to_yaml(cfg))
    last = result["history"][-1] if result["history"] else {}
    if last:
        typer.echo(f"segmenter: {result['epochs']} epochs, {last['frames']} frames, "
                   f"{formats.seconds(last['seconds'])} of training; "
                   f"val mean IoU {formats.fixed(last['mean_iou'], 3)}, "
                   f"miss rate {formats.percent(last['miss_rate_pct'])}")
    typer.echo(f"wrote {out / 'model.pt'}, {out / 'metrics.csv'}")
    return result
