"""`objdis ablate sweep=<name> [launcher=basic|joblib|submitit_local|submitit_slurm] [overrides]`: a sweep of
conf/sweep/ as a Hydra multirun (objdis.cli.sweep_app), then its results.csv and pictures
(objdis.experiments.sweeps) in ``<out_dir>/<name>/``. Rerun after an interruption: finished jobs are skipped."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import typer
from omegaconf import OmegaConf

from objdis.config import build, conf_dir, load_config
from objdis.errors import UserError
from objdis.runs import atomic_write_text

LAUNCHERS = {"basic": None, "joblib": "hydra_plugins.hydra_joblib_launcher",
             "submitit_local": "hydra_plugins.hydra_submitit_launcher",
             "submitit_slurm": "hydra_plugins.hydra_submitit_launcher"}


def sweep_names() -> list[str]:
    return sorted(p.stem for p in (conf_dir() / "sweep").glob("*.yaml"))


def read_sweep(name: str):
    """(SweepSettings, the grid's keys) of conf/sweep/<name>.yaml."""
    from objdis.experiments.sweeps import SweepSettings

    path = conf_dir() / "sweep" / f"{name}.yaml"
    if not path.is_file():
        raise UserError(f"sweep={name}: no such sweep; sweeps: {', '.join(sweep_names())}")
    raw = OmegaConf.load(path)
    grid = raw.get("hydra", {}).get("sweeper", {}).get("params", {})
    if not grid:
        raise UserError(f"{path}: hydra.sweeper.params lists no grid")
    return build(SweepSettings, raw.get("sweep"), "sweep"), {str(k): str(v) for k, v in grid.items()}


def first_value(override: str) -> str:
    """``key=a,b,c`` (a sweep over a, b, c) as ``key=a``: one point of it, to check the key and value kind."""
    key, _, value = override.partition("=")
    if "," in value and not value.startswith(("[", "{", "'", '"')):
        return f"{key}={value.split(',')[0]}"
    return override


def run_ablate(overrides: list[str]) -> None:
    from objdis.cli.settings import check_config
    from objdis.experiments.sweeps import gather, pictures
    from objdis.media import write_png

    own = {k: v for k, _, v in (o.partition("=") for o in overrides) if k in ("sweep", "launcher")}
    rest = [o for o in overrides if o.partition("=")[0] not in ("sweep", "launcher")]
    if "sweep" not in own:
        raise UserError(f"name the sweep: objdis ablate sweep=<name>; sweeps: {', '.join(sweep_names())}")
    s, grid = read_sweep(own["sweep"])
    launcher = own.get("launcher", "basic")
    if launcher not in LAUNCHERS:
        raise UserError(f"launcher={launcher}: use one of {', '.join(LAUNCHERS)}")
    if LAUNCHERS[launcher]:
        try:
            __import__(LAUNCHERS[launcher])
        except ImportError:
            extra = "slurm" if launcher.startswith("submitit") else "joblib"
            raise UserError(f"launcher={launcher} needs Hydra's launcher plugin: pip install 'objdis[{extra}]'") \
                from None
    from objdis.cli.agents import agents_settings

    ours = [o for o in rest if not o.startswith(("hydra.", "hydra/"))]
    a = agents_settings(load_config([first_value(o) for o in ours]))
    from objdis.cli.shorthands import eval_shorthands

    points = [first_value(f"{k}={v}") for k, v in grid.items()] + [first_value(o) for o in ours]
    checked = eval_shorthands([f"profile={a.profile}", *a.eval.overrides(), *s.eval, *points])
    cfg = check_config(load_config(checked))  # every override of the jobs, checked before any runs
    out = Path(str(cfg.out_dir)) / s.name
    passed = sorted({o.partition("=")[0].lstrip("+~") for o in ours} - set(grid))  # not in the job folders' names
    cmd = [sys.executable, "-m", "objdis.cli.sweep_app", "--multirun", f"+sweep={s.name}",
           f"hydra.sweep.dir={out / 'runs'}", "hydra.sweep.subdir=${hydra.job.override_dirname}",
           f"hydra.job.config.override_dirname.exclude_keys=[{','.join(['sweep', *passed])}]", *rest]
    if launcher != "basic":
        cmd.insert(4, f"hydra/launcher={launcher}")
    typer.echo(f"sweep {s.name}: {' x '.join(grid)} -> {out}")
    rc = subprocess.run(cmd, env={**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}).returncode
    table = gather(out / "runs", list(grid))
    if table.empty:
        typer.echo(f"objdis: sweep {s.name}: no job finished (exit {rc}); see {out / 'runs'}", err=True)
        raise typer.Exit(1)
    files = [atomic_write_text(out / "results.csv", table.to_csv(index=False))]
    for metric, img in pictures(table, s).items():
        files.append(write_png(out / f"{metric}.png", img))
    typer.echo(f"sweep {s.name}: {len(table)} jobs done; wrote {', '.join(str(f) for f in files)}")
    if rc != 0:
        typer.echo(f"sweep {s.name}: some jobs failed (exit {rc}); rerun the command to retry them", err=True)
        raise typer.Exit(1)
