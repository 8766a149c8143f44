"""`objdis report [report.dir=...] [report.names=[...]] [report.earlier=...]`: every experiment's and sweep's
results in ``out_dir`` (and an earlier report's folder) collected into one Markdown report with its pictures
(objdis.experiments.report)."""

from __future__ import annotations

from pathlib import Path

import typer

from objdis.config import build, conf_dir, load_config
from objdis.errors import UserError
from objdis.runs import atomic_write_text


def run_report(overrides: list[str]) -> None:
    from objdis.cli.settings import run_settings
    from objdis.experiments.report import ReportSettings, build_report

    cfg = load_config(overrides)
    run_settings(cfg)
    s = build(ReportSettings, cfg.get("report"), "report")
    out_dir = Path(str(cfg.out_dir))
    if not any(out_dir.glob("*/results.csv")) and not s.earlier:
        raise UserError(f"no results in {out_dir}: run objdis experiment <name> or objdis ablate sweep=<name> first "
                        "(or name an earlier report's folder: report.earlier=...)")
    text, copied = build_report(out_dir, conf_dir(), s)
    path = atomic_write_text(Path(s.dir) / "report.md", text)
    typer.echo(f"wrote {path} and {len(copied)} files beside it")
