"""`objdis train-policy model=mvole mask=gt trainer=dagger ...`: train (or resume) a policy
(objdis.train.policy_trainer). Under `torchrun --nproc-per-node K` it is DD-PPO over K ranks."""

from __future__ import annotations

from pathlib import Path

import typer

from objdis import formats
from objdis.config import load_config, to_yaml
from objdis.errors import UserError
from objdis.runs import atomic_write_text


def run_train_policy(overrides: list[str], progress: bool = True, max_updates: int | None = None,
                     in_process: bool = False) -> dict:
    from dataclasses import replace

    from objdis.cli.settings import query_features, train_policy_settings
    from objdis.cli.shorthands import policy_shorthands
    from objdis.train.distributed import init_distributed, shutdown
    from objdis.train.policy_trainer import Trainer

    overrides = policy_shorthands(list(overrides))
    cfg = load_config(overrides)
    _, s, spec, stack = train_policy_settings(cfg)  # every key typed and range-checked before any work
    out = Path(s.out)
    if out.exists() and not out.is_dir():
        raise UserError(f"train_policy.out: {out} is a file, not a run folder")
    if not s.resume and (out / "checkpoint.pt").exists():
        raise UserError(f"train_policy.out: {out} already holds a run (checkpoint.pt): resume=true continues "
                        "it; or choose another train_policy.out")
    extractor = query_features(cfg)
    info = init_distributed(s.device)
    try:
        if not progress:
            s = replace(s, progress=False)
        result = Trainer(s, spec, stack, extractor, info, in_process=in_process).run(max_updates)
    finally:
        shutdown(info)
    if info.is_main:
        atomic_write_text(out / "config.yaml", to_yaml(cfg))
        recent = result["recent"]
        sr = sum(e["success"] for e in recent) / len(recent) if recent else float("nan")
        typer.echo(f"{spec.describe()}; trainer {s.trainer}: {result['frames']:,} frames in "
                   f"{formats.seconds(result['seconds'])}, {result['episodes']} episodes, recent success "
                   f"{formats.percent(100 * sr)} (last {len(recent)} episodes)")
        typer.echo(f"wrote {out / 'policy.pt'}, {out / 'checkpoint.pt'}, {out / 'metrics.csv'}")
    return result
