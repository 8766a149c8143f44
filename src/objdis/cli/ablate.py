"""`objdis ablate sweep=<name>` (conf/sweep/) and `objdis experiment <name>` (conf/experiment/): a grid of
evaluations as a Hydra multirun (objdis.cli.sweep_app; launcher=basic|joblib|submitit_local|submitit_slurm),
then its results.csv and pictures in ``<out_dir>/<name>/`` (objdis.experiments.sweeps); an experiment also
builds its table beside the paper's numbers (objdis.experiments.tables). Rerun after an interruption:
finished jobs are skipped. An experiment of the agents' own evaluations (``experiment.source: agents``)
runs `objdis agents run` for its rows instead of a grid."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import typer
from omegaconf import OmegaConf

from objdis.config import build, conf_dir, load_config
from objdis.errors import UserError
from objdis.runs import atomic_write_text

LAUNCHERS = {"basic": None, "joblib": "hydra_plugins.hydra_joblib_launcher",
             "submitit_local": "hydra_plugins.hydra_submitit_launcher",
             "submitit_slurm": "hydra_plugins.hydra_submitit_launcher"}
GROUPS = {"sweep": "sweep", "experiment": "experiment"}  # the command's config group -> conf/<group>/


def names(group: str) -> list[str]:
    return sorted(p.stem for p in (conf_dir() / group).glob("*.yaml"))


def read_grid(group: str, name: str):
    """(the raw config, SweepSettings or None, the grid {key: values}) of conf/<group>/<name>.yaml."""
    from objdis.experiments.sweeps import SweepSettings

    path = conf_dir() / group / f"{name}.yaml"
    if not path.is_file():
        raise UserError(f"{group}={name}: no such {group}; {group}s: {', '.join(names(group))}")
    raw = OmegaConf.load(path)
    grid = raw.get("hydra", {}).get("sweeper", {}).get("params", {})
    if group == "sweep" and not grid:
        raise UserError(f"{path}: hydra.sweeper.params lists no grid")
    s = build(SweepSettings, raw.get("sweep"), "sweep") if grid else None
    return raw, s, {str(k): str(v) for k, v in grid.items()}


def read_sweep(name: str):
    """(SweepSettings, the grid) of conf/sweep/<name>.yaml."""
    _, s, grid = read_grid("sweep", name)
    return s, grid


def first_value(override: str) -> str:
    """``key=a,b,c`` (a sweep over a, b, c) as ``key=a``: one point of it, to check the key and value kind."""
    key, _, value = override.partition("=")
    if "," in value and not value.startswith(("[", "{", "'", '"')):
        return f"{key}={value.split(',')[0]}"
    return override


def check_launcher(launcher: str) -> None:
    if launcher not in LAUNCHERS:
        raise UserError(f"launcher={launcher}: use one of {', '.join(LAUNCHERS)}")
    if LAUNCHERS[launcher]:
        try:
            __import__(LAUNCHERS[launcher])
        except ImportError:
            extra = "slurm" if launcher.startswith("submitit") else "joblib"
            raise UserError(f"launcher={launcher} needs Hydra's launcher plugin: pip install 'objdis[{extra}]'") \
                from None


def check_profile(a, overrides: list[str]) -> None:
    """A sweep or experiment runs at its agents' profile: a ``profile=`` the user gave that is not theirs is a
    one-line error (never a silent switch to the agents' profile)."""
    asked = [first_value(o).partition("=")[2] for o in overrides if o.partition("=")[0] == "profile"]
    if asked and asked[-1] != a.profile:
        raise UserError(f"profile={asked[-1]}: the agents evaluated here (agents.profile) are the {a.profile} "
                        f"profile's, and they set the profile of every job: pass agents={asked[-1]} for that "
                        f"profile's agents (conf/agents/), or leave profile= out")


def run_grid(group: str, name: str, s, grid: dict, rest: list[str], launcher: str, reuse: bool = True):
    """The multirun of ``grid`` (finished jobs skipped; with ``reuse``, the jobs at ``sweep.identity`` take the
    agent's shipped evaluation), gathered: (results table, output folder, exit code)."""
    from objdis.cli.agents import agents_settings
    from objdis.cli.settings import check_config
    from objdis.cli.shorthands import eval_shorthands
    from objdis.experiments.sweeps import gather

    ours = [o for o in rest if not o.startswith(("hydra.", "hydra/"))]
    a = agents_settings(load_config([first_value(o) for o in ours]))
    check_profile(a, ours)
    points = [first_value(f"{k}={v}") for k, v in grid.items()] + [first_value(o) for o in ours]
    checked = eval_shorthands([f"profile={a.profile}", *a.eval.overrides(), *s.eval, *points])
    cfg = check_config(load_config(checked))  # every override of the jobs, checked before any runs
    if "category" in [v.strip() for v in str(grid.get("segmenter_model", "")).split(",")]:
        ship_category_segmenter(a)
    out = Path(str(cfg.out_dir)) / name
    passed = sorted({o.partition("=")[0].lstrip("+~") for o in ours} - set(grid))  # not in the job folders' names
    rest = [o for o in rest if o.partition("=")[0] != "profile"] + [f"profile={a.profile}"]  # the agents' profile
    cmd = [sys.executable, "-m", "objdis.cli.sweep_app", "--multirun", f"+{group}={name}",
           f"hydra.sweep.dir={out / 'runs'}", "hydra.sweep.subdir=${hydra.job.override_dirname}",
           f"hydra.job.config.override_dirname.exclude_keys=[{','.join([group, 'profile', 'sweep.reuse', *passed])}]",
           *rest]
    if launcher != "basic":
        cmd.insert(4, f"hydra/launcher={launcher}")
    if not reuse:
        cmd.append("++sweep.reuse=false")
    typer.echo(f"{group} {name}: {' x '.join(grid)} -> {out}")
    rc = subprocess.run(cmd, env={**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}).returncode
    table = gather(sweep_jobs(out / "runs", list(grid)), grid)
    if table.empty:
        typer.echo(f"objdis: {group} {name}: no job finished (exit {rc}); see {out / 'runs'}", err=True)
        raise typer.Exit(1)
    return table, out, rc


def sweep_jobs(sweep_dir: Path, grid_keys: list[str]):
    """The job folders of a multirun (each with Hydra's .hydra/overrides.yaml), each with its values of the grid
    keys, read off the job's overrides (sweeps.Job)."""
    from objdis.experiments.sweeps import Job

    found = []
    for over in sorted(sweep_dir.glob("*/.hydra/overrides.yaml")):
        items = OmegaConf.to_container(OmegaConf.load(over)) or []
        values = dict(str(o).lstrip("+").split("=", 1) for o in items if "=" in str(o))
        found.append(Job(over.parent.parent, {k: values[k] for k in grid_keys if k in values}))
    return found


def ship_category_segmenter(a) -> None:
    """agents.category_segmenter, written once (fp16) from agents.category_segmenter_from before a grid's category
    arm reads it."""
    from objdis.experiments.agents.pipeline import ship_segmenter

    if not a.category_segmenter or Path(a.category_segmenter).is_file():
        return
    trained = Path(a.category_segmenter_from or "")
    if not a.category_segmenter_from or not trained.is_file():
        raise UserError(f"agents.category_segmenter: {a.category_segmenter} is not there yet, and there is no trained "
                        f"category segmenter at agents.category_segmenter_from ({a.category_segmenter_from}) to ship: "
                        f"run objdis train-seg profile={a.profile} train_seg.condition=category "
                        f"'train_seg.out=${{out_dir}}/train-seg/{a.profile}-category', then objdis eval-seg "
                        f"profile={a.profile} segmenter_model=category (make reproduce-cpu does both)")
    ship_segmenter(trained, Path(a.category_segmenter), a.profile, typer.echo)


def switch(own: dict, key: str, default: str, usage: str) -> bool:
    """A command's own true/false option ``key`` (``default`` when not given); any other value -> ``usage``."""
    value = own.get(key, default).lower()
    if value not in ("true", "false"):
        raise UserError(f"{key}={own[key]}: use {usage}")
    return value == "true"


def reuse_option(own: dict) -> bool:
    return switch(own, "reuse", "true", "reuse=true (the identity points take the agent's shipped evaluation) or "
                  "reuse=false (evaluate them)")


def split_own(overrides: list[str], keys: tuple[str, ...]) -> tuple[dict, list[str]]:
    own = {k: v for k, _, v in (o.partition("=") for o in overrides) if k in keys}
    return own, [o for o in overrides if o.partition("=")[0] not in keys]


def run_ablate(overrides: list[str]) -> None:
    own, rest = split_own(overrides, ("sweep", "launcher", "reuse", "redraw"))
    if "sweep" not in own:
        raise UserError(f"name the sweep: objdis ablate sweep=<name>; sweeps: {', '.join(names('sweep'))}")
    launcher = own.get("launcher", "basic")
    s, grid = read_sweep(own["sweep"])
    if switch(own, "redraw", "false", "redraw=true (the pictures again from results.csv) or leave it out"):
        return redraw(s, rest)
    check_launcher(launcher)
    t0 = time.monotonic()
    table, out, rc = run_grid("sweep", s.name, s, grid, rest, launcher, reuse_option(own))
    files = [atomic_write_text(out / "results.csv", table.to_csv(index=False)), *draw(table, out, s)]
    files.append(write_run(out, ["objdis", "ablate", *overrides], time.monotonic() - t0, table))
    finish(f"sweep {s.name}", len(table), files, rc)


def redraw(s, rest: list[str]) -> None:
    """``redraw=true``: the sweep's pictures drawn again from its results.csv (and its jobs' path pictures where
    its runs/ folder is still there), nothing evaluated; results.csv and run.json stay as the sweep wrote them."""
    import pandas as pd

    out = Path(str(load_config([o for o in rest if not o.startswith(("hydra.", "hydra/"))]).out_dir)) / s.name
    if not (out / "results.csv").is_file():
        raise UserError(f"redraw: {out / 'results.csv'} does not exist: run `objdis ablate sweep={s.name}` first "
                        "(or point out_dir= at the folder above it)")
    files = draw(pd.read_csv(out / "results.csv"), out, s)
    typer.echo(f"sweep {s.name}: redrew {', '.join(str(f) for f in files)}")


def draw(table, out: Path, s) -> list[Path]:
    """The sweep's pictures in ``out``: a line chart per metric, and its jobs' path pictures where runs/ has them."""
    from objdis.experiments.sweeps import path_pictures, pictures
    from objdis.media import write_png

    return [write_png(out / f"{metric}.png", img)
            for metric, img in {**pictures(table, s), **path_pictures(table, out / "runs", s)}.items()]


def write_run(out: Path, command: list[str], seconds: float, jobs=None) -> Path:
    """run.json: the command that made the folder's results and how long this run of it took (a rerun that
    skips finished jobs takes less). With the gathered ``jobs`` table of a grid: ``job_seconds``, its jobs'
    evaluations summed over whichever runs did them (a reused record counts 0), and ``jobs_untimed``, the jobs
    whose done.json holds no time (not in the sum)."""
    meta = {"command": " ".join(command), "seconds": seconds}
    if jobs is not None and "job_seconds" in jobs:  # (a grid's gathered jobs; the agents table's have none)
        known = jobs["job_seconds"].dropna()
        meta |= {"job_seconds": float(known.sum()), "jobs_untimed": int(len(jobs) - len(known))}
    return atomic_write_text(out / "run.json", json.dumps(meta, indent=1))


def finish(what: str, jobs: int, files: list, rc: int) -> None:
    typer.echo(f"{what}: {jobs} jobs done; wrote {', '.join(str(f) for f in files)}")
    if rc != 0:
        typer.echo(f"{what}: some jobs failed (exit {rc}); rerun the command to retry them", err=True)
        raise typer.Exit(1)


def run_experiment(name: str, overrides: list[str]) -> None:
    from objdis.cli.agents import agents_settings, row_picks
    from objdis.experiments import tables

    own, rest = split_own(overrides, ("launcher", "reuse"))
    launcher, reuse = own.get("launcher", "basic"), reuse_option(own)
    t0 = time.monotonic()
    raw, s, grid = read_grid("experiment", name)
    e = build(tables.ExperimentSettings, raw.get("experiment"), "experiment")
    check_launcher(launcher)
    cfg = load_config([first_value(o) for o in rest if not o.startswith(("hydra.", "hydra/"))])
    out = Path(str(cfg.out_dir)) / e.name
    if e.source == "agents":
        from objdis.cli.agents import run_agents

        a = agents_settings(cfg)
        check_profile(a, rest)
        rows = e.rows or tuple(a.rows)
        missing = [r for r in rows if r not in a.rows]
        if missing:
            raise UserError(f"experiment {name}: agents={a.profile} has no row {missing[0]!r}")
        plain = [o for o in rest if not o.startswith(("hydra.", "hydra/"))]  # (launcher settings: grids only)
        run_agents([*plain, f"agents.only=[{','.join(rows)}]"], "run", columns=tables.summary_columns(e.table))
        jobs, rc = tables.agents_jobs(a, rows, row_picks(a)), 0
        strips = {f"strip_{r}": draw_strip(a, r, e.strips, plain, out / "strips" / r) for r in rows if e.strips}
    else:
        jobs, _, rc = run_grid("experiment", e.name, s, grid, rest, launcher, reuse)
        strips = {}
    a = agents_settings(cfg)
    result, pictures = tables.build_table(e, jobs, profile=a.profile, agents=a)
    files = [atomic_write_text(out / "results.csv", result.to_csv(index=False))]
    if grid:
        files.append(atomic_write_text(out / "jobs.csv", jobs.to_csv(index=False)))
    from objdis.media import write_png

    for stem, img in {**pictures, **strips}.items():
        files.append(write_png(out / f"{stem}.png", img))
    files.append(write_run(out, ["objdis", "experiment", name, *overrides], time.monotonic() - t0, jobs))
    finish(f"experiment {e.name}", len(jobs), files, rc)


def draw_strip(a, row: str, episodes: int, overrides: list[str], out: Path):
    """The row's first ``episodes`` test tasks drawn over time (objdis eval eval.videos): their strips, one
    under the other (re-drawn only when missing)."""
    import numpy as np

    from objdis.cli.evaluate import run_eval
    from objdis.experiments import agents as ag
    from objdis.experiments.agents.pipeline import agents_segmenter
    from objdis.media import read_png

    found = sorted(out.glob("eval-*/latest/episode_*.png"))
    if len(found) < episodes:
        seg = agents_segmenter(a, [o for o in overrides if not o.startswith("agents")])
        drop = ("out_dir=", "episodes=", "eval.workers=")
        ov = [o for o in [*overrides, *ag.eval_overrides(a, row, seg)] if not o.startswith(drop)]
        run_eval([*ov, f"episodes={episodes}", f"eval.videos={episodes}", "eval.workers=1", f"out_dir={out}"])
        found = sorted(out.glob("eval-*/latest/episode_*.png"))
    return np.concatenate([read_png(f) for f in found[:episodes]], axis=0)
