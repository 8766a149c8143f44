"""The agents' pipeline, train -> ship -> evaluate -> table, that `objdis agents run|table` (and `objdis
experiment`, `objdis ablate`) drive: each selected row trained (resuming its run) unless shipped, shipped,
evaluated unless its records say it is, then the table rebuilt. The train-policy and eval commands it runs come
from the CLI as :class:`Steps` (objdis.cli.agents.steps): experiments does not import cli."""

from __future__ import annotations

import functools
import json
import math
from collections.abc import Callable, Collection, Mapping
from dataclasses import dataclass
from pathlib import Path

from objdis.config import load_config
from objdis.errors import UserError
from objdis.experiments.agents.files import (
    done_marker,
    eval_summary,
    shipped,
    shipped_eval,
    shipped_metrics,
    shipped_train,
)
from objdis.experiments.agents.overrides import command, eval_overrides, train_overrides
from objdis.experiments.agents.records import (
    eval_done,
    eval_folder_done,
    eval_key,
    eval_record,
    shipped_eval_row,
    trained_frames,
)
from objdis.experiments.agents.rendering import curve_groups, curve_records, markdown, write_readme_table
from objdis.experiments.agents.settings import AgentsSettings, RowPicks
from objdis.experiments.agents.tables import results_table
from objdis.experiments.agents.weights import MANIFEST, manifest
from objdis.runs import atomic_write_bytes, atomic_write_text

TRAINERS = {"dagger": "staged imitation (DAgger)", "bc": "behaviour cloning", "ppo": "PPO"}


@dataclass(frozen=True)
class Steps:
    """What the pipeline runs and reports through, given by the CLI."""
    train: Callable[[list[str]], object]  # `objdis train-policy <overrides>`
    evaluate: Callable[[list[str]], object]  # `objdis eval <overrides>`
    train_settings: Callable[[list[str], bool], object]  # the train_policy settings of `objdis train-policy
    #   <overrides>`; True: every setting and dataset checked (the row is about to train), False: only read
    say: Callable[[str], object] = print  # a line of progress for the user


def run_pipeline(s: AgentsSettings, action: str, extra: list[str], steps: Steps, picks: Mapping[str, RowPicks],
                 columns: Collection[str] | None = (), eval_extra: list[str] | None = None) -> None:
    """``action``: run (every step of the selected rows, then the table) or table (only the table); ``extra``: the
    overrides passed on to each step; ``eval_extra``: those passed on to the evaluations (default ``extra``; the
    CLI leaves out_dir out: a row's evaluation goes to agents.out/<row>); ``picks``: every row's RowPicks
    (objdis.cli.agents.row_picks); ``columns``:
    the eval summary columns the caller reads (None: every column; empty: the agents table's, which every record
    holds); a row whose shipped record is partial, without them, is evaluated again (an experiment reading e.g.
    EpLen PU)."""
    eval_extra = list(extra) if eval_extra is None else eval_extra
    if s.segmenter and action == "run":
        ship_segmenter(Path(agents_segmenter(s, extra, trained=True)), Path(s.segmenter), s.profile, steps.say)
    if s.mask_segmenter and action == "run" and not Path(s.mask_segmenter).is_file():
        if not s.mask_segmenter_from:
            raise UserError(f"agents.mask_segmenter: {s.mask_segmenter} does not exist: set "
                            "agents.mask_segmenter_from to the trained model.pt to ship it from")
        ship_segmenter(Path(s.mask_segmenter_from), Path(s.mask_segmenter), s.profile, steps.say)
    seg = agents_segmenter(s, extra)
    trained = [name for name in s.rows if s.rows[name].train]  # their run folders: the table's and the curves'
    read = functools.cache(lambda name: train_run(s, name, extra, steps.train_settings, check=False))
    runs, trainers = RowsRead(trained, lambda n: read(n)[0]), RowsRead(trained, lambda n: read(n)[2])
    for name in s.selected() if action == "run" else ():
        if s.rows[name].train and not trained_and_shipped(s, name, extra, steps):
            continue
        said = command("eval", eval_overrides(s, name, seg), eval_extra)
        if not s.evaluate:
            steps.say(f"{name}: not evaluated (agents.evaluate=false); its evaluation: {said}")
            continue
        if not eval_done(s, name, columns):
            steps.say(f"{name}: {said}")
            steps.evaluate(eval_extra + eval_overrides(s, name, seg))
            atomic_write_text(done_marker(s, name), json.dumps(eval_key(s, name), indent=1))
        else:
            where = eval_summary(s, name) if eval_folder_done(s, name) else shipped_eval(s, name)
            steps.say(f"{name}: evaluated already ({where})")
        if eval_folder_done(s, name) and shipped_eval_row(s, name, columns=None) is None:
            # the record in git (of that folder's summary): a fresh clone's table keeps the row
            atomic_write_text(shipped_eval(s, name), eval_record(s, name, eval_summary(s, name), said))
    write_table(s, runs, trainers, eval_extra, picks, seg, steps.say)


class RowsRead(Mapping):
    """A mapping of row names to ``get(name)``, each read when first asked for (and then kept by ``get``): a row's
    train settings are a composition (~0.25 s) and a table reads only its evaluated rows' of ~20."""

    def __init__(self, names: list[str], get: Callable[[str], object]):
        self._names, self._get = names, get

    def __getitem__(self, name: str):
        if name not in self._names:
            raise KeyError(name)
        return self._get(name)

    def __contains__(self, name: object) -> bool:
        return name in self._names

    def __iter__(self):
        return iter(self._names)

    def __len__(self) -> int:
        return len(self._names)


def train_run(s: AgentsSettings, name: str, extra: list[str], train_settings: Callable[[list[str], bool], object],
              check: bool = True):
    """(train_policy.out, the frames the run ends at, trainer description) of a trained row; ``check``: every
    setting and dataset checked (the row is about to train), else only read (for the table)."""
    t = train_settings(train_overrides(s, name) + extra, check)
    per_update = t.ppo.rollout * t.num_envs
    target = max(1, math.ceil(t.frames / per_update)) * per_update
    trainer = TRAINERS.get(t.trainer, t.trainer)
    if t.init_from:
        trainer += f", from {Path(str(t.init_from)).stem}"
    return Path(str(t.out)), target, trainer


def trained_and_shipped(s: AgentsSettings, name: str, extra: list[str], steps: Steps) -> bool:
    """Train the row (resuming its run) unless it is shipped already, then ship it; False when it is not
    done training (agents.train=false, or stopped by train_policy.max_minutes: the same command goes on)."""
    if shipped(s, name).is_file():  # written once: remove it and its metrics to train and ship anew
        steps.say(f"{name}: shipped already ({shipped(s, name)}): not trained again")
        return True
    after = s.rows[name].after
    if after is not None and not shipped(s, after).is_file() and s.train:
        raise UserError(f"agents row {name} goes on from {after}, which is not shipped yet ({shipped(s, after)}): "
                        f"run objdis agents run 'agents.only=[{after},{name}]'")
    out, target, _ = train_run(s, name, extra, steps.train_settings, check=s.train)  # (train=false: nothing starts)
    if trained_frames(out) < target:
        if not s.train:
            steps.say(f"{name}: not trained ({trained_frames(out):,} of {target:,} frames) and "
                      "agents.train=false: skipped")
            return False
        steps.say(f"{name}: {command('train-policy', train_overrides(s, name), extra)}")
        steps.train(train_overrides(s, name) + extra)
        if trained_frames(out) < target:  # stopped by max_minutes: resume=true goes on next time
            steps.say(f"{name}: training stopped at {trained_frames(out):,} of {target:,} frames; "
                      "run the command again to go on")
            return False
    ship(s, name, out, command("train-policy", train_overrides(s, name), extra), steps.say)
    return True


def agents_segmenter(s: AgentsSettings, extra: list[str], trained: bool = False) -> str:
    """The segmenter file the rows read: agents.segmenter (the shipped one) if set, else segmenter.checkpoint
    with this profile and out_dir (``trained``: always the latter, the file a shipped one is made from)."""
    if s.segmenter and not trained:
        return s.segmenter
    return str(load_config([f"profile={s.profile}", *extra]).segmenter.checkpoint)


def ship(s: AgentsSettings, name: str, out: Path, command_line: str, say: Callable[[str], object] = print) -> None:
    """ship_dir/<row>.pt: the run's fp16 policy.pt, <row>.metrics.csv: its training's metrics (the table's
    frames and time, the learning curves), and <row>.train.json: ``command_line``, the command that trained
    it (the table's), copied once."""
    target = shipped(s, name)
    target.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_bytes(shipped_metrics(s, name), (out / "metrics.csv").read_bytes())
    atomic_write_text(shipped_train(s, name), json.dumps({"train_command": command_line}, indent=1))
    atomic_write_bytes(target, (out / "policy.pt").read_bytes())  # last: it marks the row shipped
    say(f"{name}: shipped {out / 'policy.pt'} -> {target} ({target.stat().st_size / 2**20:.1f} MB)")


def ship_segmenter(trained: Path, target: Path, profile: str, say: Callable[[str], object] = print) -> None:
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
    say(f"shipped the segmenter {trained} -> {target} ({target.stat().st_size / 2**20:.1f} MB)")


def write_table(s: AgentsSettings, runs: dict, trainers: dict, extra: list[str], picks: Mapping[str, RowPicks],
                segmenter: str | None = None, say: Callable[[str], object] = print) -> None:
    """ship_dir's results.csv, README.md's table, weights.json and learning_curves.png, rebuilt from the rows'
    records."""
    from objdis.experiments.charts import one_above_another
    from objdis.experiments.curves import learning_curves
    from objdis.media import write_png

    table = results_table(s, runs, trainers, extra, segmenter)
    ship_dir = Path(s.ship_dir)
    ship_dir.mkdir(parents=True, exist_ok=True)
    if table.empty:
        say("no row is evaluated yet: no table written")
        return
    atomic_write_text(ship_dir / "results.csv", table.to_csv(index=False))
    readme = ship_dir / "README.md"
    atomic_write_text(readme, write_readme_table(readme, markdown(s, table, picks)))
    trained = curve_records(s, list(table["row"]), runs)
    weights = manifest(s)
    atomic_write_text(ship_dir / MANIFEST, json.dumps(weights, indent=1) + "\n")
    files = [ship_dir / "results.csv", readme, ship_dir / MANIFEST]
    if trained:
        write_png(ship_dir / "learning_curves.png", one_above_another(
            [learning_curves(runs_of, stage) for stage, runs_of in curve_groups(s, trained, picks).items()]))
        files.append(ship_dir / "learning_curves.png")
    say(f"wrote {', '.join(str(f) for f in files)}")
    say(f"weights in {ship_dir}: {len(weights['files'])} files, {weights['total_bytes'] / 1e6:.1f} MB "
        f"(the cap on docs/results: {weights['limit_bytes'] / 1e6:.0f} MB)"
        + (f"; behind no result: {', '.join(weights['unneeded'])}" if weights["unneeded"] else ""))
