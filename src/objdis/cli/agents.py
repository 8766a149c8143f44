"""`objdis agents run|table [agents=cpu|tiny] [agents.only=[mvole-gt]] [other overrides]`: the main table's
agents trained, shipped, evaluated and tabulated (objdis.experiments.agents). Overrides other than
``agents``/``agents.*`` go to every train-policy and eval the command runs (e.g. paths.tasks=...)."""

from __future__ import annotations

import json
import math
from collections.abc import Collection
from pathlib import Path

import typer

from objdis.config import build, load_config
from objdis.errors import UserError
from objdis.experiments import agents as ag
from objdis.runs import atomic_write_bytes, atomic_write_text

TRAINERS = {"dagger": "staged imitation (DAgger)", "bc": "behaviour cloning", "ppo": "PPO"}


def agents_settings(cfg) -> ag.AgentsSettings:
    return build(ag.AgentsSettings, cfg.get("agents"), "agents")


PICKED = ("model", "mask", "trainer", "reward")  # the keys of agents.RowPicks


def row_picks(s: ag.AgentsSettings) -> dict[str, ag.RowPicks]:
    """Each row's model=, mask=, trainer= and reward=, the last its overrides give (agents.row_overrides: its
    recipe's, then its own): what the table and the charts name it by. The one place the rows' overrides are
    read; below the CLI they are only passed on."""
    picks = {}
    for name in s.rows:
        given = dict(o.partition("=")[::2] for o in ag.row_overrides(s, name))  # (a key given twice: the last)
        picks[name] = ag.RowPicks(**{k: given.get(k) for k in PICKED})
    return picks


def split_overrides(overrides: list[str]) -> tuple[list[str], list[str]]:
    """(the agents command's own overrides, those passed on to each step)."""
    own = [o for o in overrides if o.split("=", 1)[0].lstrip("+~") == "agents"
           or o.split("=", 1)[0].lstrip("+~").startswith("agents.")]
    return own, [o for o in overrides if o not in own]


def train_run(s: ag.AgentsSettings, name: str, extra: list[str], check: bool = True):
    """(train_policy.out, the frames the run ends at, trainer description) of a trained row; ``check``: every
    setting and dataset checked (the row is about to train), else only read (for the table)."""
    from objdis.cli.settings import train_policy_settings
    from objdis.cli.shorthands import policy_shorthands

    cfg = load_config(policy_shorthands(ag.train_overrides(s, name) + extra))
    t = train_policy_settings(cfg)[1] if check else cfg.train_policy
    per_update = t.ppo.rollout * t.num_envs
    target = max(1, math.ceil(t.frames / per_update)) * per_update
    trainer = TRAINERS.get(t.trainer, t.trainer)
    if t.init_from:
        trainer += f", from {Path(str(t.init_from)).stem}"
    return Path(str(t.out)), target, trainer


def run_agents(overrides: list[str], action: str, columns: Collection[str] | None = ()) -> None:
    """``columns``: the eval summary columns the caller reads (None: every column; empty: the agents table's,
    which every record holds); a row whose shipped record is partial, without them, is evaluated again (an
    experiment reading e.g. EpLen PU)."""
    overrides = list(overrides)
    own, extra = split_overrides(overrides)
    cfg = load_config(overrides)
    s = agents_settings(cfg)
    if action not in ("run", "table"):
        raise UserError(f"objdis agents {action}: unknown action; use run or table")
    eval_extra = [o for o in extra if o.split("=", 1)[0] != "out_dir"]  # the eval folder is agents.out/<row>
    if s.segmenter and action == "run":
        ship_segmenter(Path(agents_segmenter(s, extra, trained=True)), Path(s.segmenter), s.profile)
    if s.mask_segmenter and action == "run" and not Path(s.mask_segmenter).is_file():
        if not s.mask_segmenter_from:
            raise UserError(f"agents.mask_segmenter: {s.mask_segmenter} does not exist: set "
                            "agents.mask_segmenter_from to the trained model.pt to ship it from")
        ship_segmenter(Path(s.mask_segmenter_from), Path(s.mask_segmenter), s.profile)
    seg = agents_segmenter(s, extra)
    runs, trainers = {}, {}
    for name in s.rows:  # every trained row's run folder, for the table and the learning curves
        if s.rows[name].train:
            runs[name], _, trainers[name] = train_run(s, name, extra, check=False)
    for name in s.selected() if action == "run" else ():
        if s.rows[name].train and not trained_and_shipped(s, name, extra):
            continue
        said = ag.command("eval", ag.eval_overrides(s, name, seg), eval_extra)
        if not ag.eval_done(s, name, columns):
            from objdis.cli.evaluate import run_eval

            typer.echo(f"{name}: {said}")
            run_eval(eval_extra + ag.eval_overrides(s, name, seg))
            atomic_write_text(Path(s.out) / name / "done.json", json.dumps(ag.eval_key(s, name), indent=1))
        else:
            where = ag.eval_summary(s, name) if ag.eval_folder_done(s, name) else ag.shipped_eval(s, name)
            typer.echo(f"{name}: evaluated already ({where})")
        if ag.eval_folder_done(s, name) and ag.shipped_eval_row(s, name, columns=None) is None:
            # the record in git (of that folder's summary): a fresh clone's table keeps the row
            atomic_write_text(ag.shipped_eval(s, name), ag.eval_record(s, name, ag.eval_summary(s, name), said))
    write_table(s, runs, trainers, eval_extra, seg)


def trained_and_shipped(s: ag.AgentsSettings, name: str, extra: list[str]) -> bool:
    """Train the row (resuming its run) unless it is shipped already, then ship it; False when it is not
    done training (agents.train=false, or stopped by train_policy.max_minutes: the same command goes on)."""
    if ag.shipped(s, name).is_file():  # written once: remove it and its metrics to train and ship anew
        typer.echo(f"{name}: shipped already ({ag.shipped(s, name)}): not trained again")
        return True
    after = s.rows[name].after
    if after is not None and not ag.shipped(s, after).is_file() and s.train:
        raise UserError(f"agents row {name} goes on from {after}, which is not shipped yet ({ag.shipped(s, after)}): "
                        f"run objdis agents run 'agents.only=[{after},{name}]'")
    out, target, _ = train_run(s, name, extra, check=s.train)  # (agents.train=false: nothing starts)
    if ag.trained_frames(out) < target:
        if not s.train:
            typer.echo(f"{name}: not trained ({ag.trained_frames(out):,} of {target:,} frames) and "
                       "agents.train=false: skipped")
            return False
        from objdis.cli.train_policy import run_train_policy

        typer.echo(f"{name}: {ag.command('train-policy', ag.train_overrides(s, name), extra)}")
        run_train_policy(ag.train_overrides(s, name) + extra)
        if ag.trained_frames(out) < target:  # stopped by max_minutes: resume=true goes on next time
            typer.echo(f"{name}: training stopped at {ag.trained_frames(out):,} of {target:,} frames; "
                       "run the command again to go on")
            return False
    ship(s, name, out, ag.command("train-policy", ag.train_overrides(s, name), extra))
    return True


def agents_segmenter(s: ag.AgentsSettings, extra: list[str], trained: bool = False) -> str:
    """The segmenter file the rows read: agents.segmenter (the shipped one) if set, else segmenter.checkpoint
    with this profile and out_dir (``trained``: always the latter, the file a shipped one is made from)."""
    if s.segmenter and not trained:
        return s.segmenter
    return str(load_config([f"profile={s.profile}", *extra]).segmenter.checkpoint)


def ship(s: ag.AgentsSettings, name: str, out: Path, command_line: str) -> None:
    """ship_dir/<row>.pt: the run's fp16 policy.pt, <row>.metrics.csv: its training's metrics (the table's
    frames and time, the learning curves), and <row>.train.json: ``command_line``, the command that trained
    it (the table's), copied once."""
    target = ag.shipped(s, name)
    target.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_bytes(ag.shipped_metrics(s, name), (out / "metrics.csv").read_bytes())
    atomic_write_text(ag.shipped_train(s, name), json.dumps({"train_command": command_line}, indent=1))
    atomic_write_bytes(target, (out / "policy.pt").read_bytes())  # last: it marks the row shipped
    typer.echo(f"{name}: shipped {out / 'policy.pt'} -> {target} ({target.stat().st_size / 2**20:.1f} MB)")


def ship_segmenter(trained: Path, target: Path, profile: str) -> None:
    """agents.segmenter: the trained segmenter, fp16 without its unused layers, written once (its threshold
    chosen by eval-seg first: the shipped file keeps it)."""
    from objdis.perception import seg_model

    if target.is_file():
        return
    if not trained.is_file():
        raise UserError(f"the agents read the shipped segmenter {target}, which is not there yet, and there is no "
                        f"trained one at {trained} to ship: run objdis train-seg profile={profile} resume=true, "
                        f"then objdis eval-seg profile={profile} (it chooses the mask threshold)")
    target.parent.mkdir(parents=True, exist_ok=True)
    try:
        seg_model.ship(trained, target)
    except ValueError as e:
        raise UserError(f"{e} (objdis eval-seg profile={profile})") from None
    typer.echo(f"shipped the segmenter {trained} -> {target} ({target.stat().st_size / 2**20:.1f} MB)")


def write_table(s: ag.AgentsSettings, runs: dict, trainers: dict, extra: list[str],
                segmenter: str | None = None) -> None:
    from objdis.experiments.charts import one_above_another
    from objdis.experiments.curves import learning_curves
    from objdis.media import write_png

    table = ag.results_table(s, runs, trainers, extra, segmenter)
    ship_dir = Path(s.ship_dir)
    ship_dir.mkdir(parents=True, exist_ok=True)
    if table.empty:
        typer.echo("no row is evaluated yet: no table written")
        return
    atomic_write_text(ship_dir / "results.csv", table.to_csv(index=False))
    readme = ship_dir / "README.md"
    picks = row_picks(s)
    atomic_write_text(readme, ag.write_readme_table(readme, ag.markdown(s, table, picks)))
    trained = ag.curve_records(s, list(table["row"]), runs)
    files = [ship_dir / "results.csv", readme]
    if trained:
        write_png(ship_dir / "learning_curves.png", one_above_another(
            [learning_curves(runs_of, stage) for stage, runs_of in ag.curve_groups(s, trained, picks).items()]))
        files.append(ship_dir / "learning_curves.png")
    typer.echo(f"wrote {', '.join(str(f) for f in files)}")

