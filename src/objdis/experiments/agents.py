"""The trained agents of the paper's main table: the rows as data (``conf/agents/<profile>.yaml``),
what is done for each (trained, shipped, evaluated), and the results table beside the paper's numbers.

`objdis agents run` (objdis.cli.agents) drives the commands; this module decides and tabulates:

| step      | done when                                                                  | where                       |
|-----------|----------------------------------------------------------------------------|-----------------------------|
| train     | the run's metrics.csv reached its frames (train-policy's updates)          | train_policy.out of the row |
| segmenter | agents.segmenter exists (written once, fp16, from the trained              | ship_dir                    |
|           | segmenter.checkpoint)                                                      |                             |
| ship      | ship_dir/<row>.pt exists (written once: a retrained row is not copied over | ship_dir                    |
|           | it), with its training's metrics.csv as ship_dir/<row>.metrics.csv: a      |                             |
|           | shipped row is not trained again (a fresh clone)                           |                             |
| eval      | <out>/<row>/done.json names the same policy file (sha256) and tasks or the | <out>/<row>/eval-*/latest/  |
|           | shipped ship_dir/<row>.eval.json does (its summary row, kept in git: a     | or ship_dir                 |
|           | fresh clone's table)                                                       |                             |
| table     | always rebuilt: results.csv, learning_curves.png, README.md's table        | ship_dir                    |
"""

from __future__ import annotations

import json
import math
from collections.abc import Collection, Mapping
from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd

from objdis import formats
from objdis.errors import FieldError, UserError
from objdis.experiments import paper
from objdis.hashing import file_sha256 as sha256

TABLE_START, TABLE_END = "<!-- agents-table: start (objdis agents table writes this block) -->", \
    "<!-- agents-table: end -->"


@dataclass(frozen=True)
class AgentRow:
    paper_row: int | None = None  # 1-8: the paper's main-table row this reproduces
    train: tuple[str, ...] = ()  # train-policy overrides (model=, mask=, trainer=, ...)
    recipe: str | None = None  # a named override list of AgentsSettings.recipes, put before train
    policy: str | None = None  # random | expert: a row that is only evaluated
    note: str = ""  # where the row differs from the paper's protocol
    label: str | None = None  # the name in tables and charts (None: from its model and masks, e.g. m-VOLE (GT mask))
    after: str | None = None  # the row this one's training goes on from (its shipped policy: init_from): a stage
    #                           of one recipe, so the table counts that row's frames and time in this one's

    def __post_init__(self):
        if (self.policy is None) == (not self.train and self.recipe is None):
            raise FieldError("train", "give a row either train overrides (or a recipe) or policy (random | expert)")
        if self.policy is not None and self.policy not in ("random", "expert"):
            raise FieldError("policy", f"must be random or expert, got {self.policy!r}")
        if self.paper_row is not None and self.paper_row not in paper.MAIN:
            raise FieldError("paper_row", f"must be one of the paper's rows 1-8, got {self.paper_row!r}")


@dataclass(frozen=True)
class RowPicks:
    """What a row's training picks by name: the model=, mask=, trainer= and reward= that its train-policy
    overrides give last (its recipe's, then its own train; None: not given, the profile's). Read off the
    overrides by the CLI (objdis.cli.agents.row_picks), the one parser of override strings: below it the rows'
    overrides are only passed on, and what the tables and charts need of them comes as these."""
    model: str | None = None
    mask: str | None = None  # gt | pred
    trainer: str | None = None
    reward: str | None = None


@dataclass(frozen=True)
class AgentsEval:
    split: str = "test"
    episodes: int | None = 300
    subset_seed: int | None = 0
    workers: int = 2
    sample: bool = True  # trained policies sample their actions (false: the most likely one)

    def overrides(self) -> list[str]:
        return [f"split={self.split}", f"episodes={'null' if self.episodes is None else self.episodes}",
                f"eval.subset_seed={'null' if self.subset_seed is None else self.subset_seed}",
                f"eval.workers={self.workers}", *([] if self.sample else ["eval.sample=false"])]


@dataclass(frozen=True)
class AgentsSettings:
    profile: str = "cpu"
    ship_dir: str = "docs/results/cpu"
    out: str = "outputs/agents/cpu"
    only: tuple[str, ...] | None = None
    train: bool = True
    segmenter: str | None = None  # the shipped segmenter (written once from segmenter.checkpoint) every row
    #                               reads: the query features and the predicted masks (null: segmenter.checkpoint)
    mask_segmenter: str | None = None  # beyond that, the predicted-mask rows' masks from this shipped segmenter
    #   (null: segmenter's); their query features stay segmenter's (policy.query_segmenter): the ones the GT-mask
    #   policies they go on from learnt with
    mask_segmenter_from: str | None = None  # the trained model.pt mask_segmenter is shipped from (once)
    category_segmenter: str | None = None  # the segmentation table's category arm (segmenter_model=category) reads
    category_segmenter_from: str | None = None  # this shipped file, written once from that trained model.pt
    eval: AgentsEval = field(default_factory=AgentsEval)
    recipes: dict[str, tuple[str, ...]] = field(default_factory=dict)  # name -> train-policy overrides that
    #                                                                     several rows share (a row's recipe)
    rows: dict[str, AgentRow] = field(default_factory=dict)

    def __post_init__(self):
        if not self.rows:
            raise FieldError("rows", "list at least one row")
        names = list(self.rows)
        for k, (name, row) in enumerate(self.rows.items()):
            if row.after is not None and row.after not in names[:k]:
                raise FieldError(f"rows.{name}.after", f"must name a row listed before it, got {row.after!r}")
            if row.recipe is not None and row.recipe not in self.recipes:
                raise FieldError(f"rows.{name}.recipe", f"no recipe {row.recipe!r}; recipes: "
                                 f"{', '.join(self.recipes) or 'none'}")
        for name in self.only or ():
            if name not in self.rows:
                raise FieldError("only", f"no row {name!r}; rows: {', '.join(self.rows)}")
        if self.mask_segmenter and not self.segmenter:
            raise FieldError("mask_segmenter", "needs agents.segmenter (the file of the rows' query features)")

    def selected(self) -> list[str]:
        return [n for n in self.rows if self.only is None or n in self.only]


# ---------------------------------------------------------------------------------- commands of a row
def predicted(s: AgentsSettings, name: str) -> bool:
    """The row's policy reads predicted masks (mask=pred)."""
    return "mask=pred" in row_overrides(s, name)


def train_overrides(s: AgentsSettings, name: str) -> list[str]:
    seg = [f"segmenter.checkpoint={s.segmenter}"] if s.segmenter else []
    if s.mask_segmenter and predicted(s, name):
        seg = [f"segmenter.checkpoint={s.mask_segmenter}", f"policy.query_segmenter={s.segmenter}"]
    start = [f"init_from={shipped(s, after)}"] if (after := s.rows[name].after) else []
    return [f"profile={s.profile}", *row_overrides(s, name), *start, *seg, "resume=true"]


def row_overrides(s: AgentsSettings, name: str) -> list[str]:
    """The row's own train-policy overrides: its recipe's, then its train (which win where both set a key)."""
    row = s.rows[name]
    return [*(s.recipes[row.recipe] if row.recipe else ()), *row.train]


def shipped(s: AgentsSettings, name: str) -> Path:
    return Path(s.ship_dir) / f"{name}.pt"


def shipped_metrics(s: AgentsSettings, name: str) -> Path:
    return Path(s.ship_dir) / f"{name}.metrics.csv"


def training_record(s: AgentsSettings, name: str, run: Path | None) -> Path | None:
    """The metrics.csv of the training behind the row: the shipped one beside a shipped policy (the run folder
    may be gone, or retrained since), else the run folder's; None when neither exists."""
    if shipped(s, name).is_file() and shipped_metrics(s, name).is_file():
        return shipped_metrics(s, name)
    if run is not None and (run / "metrics.csv").is_file():
        return run / "metrics.csv"
    return None


def eval_overrides(s: AgentsSettings, name: str, segmenter: str | None = None) -> list[str]:
    """The row's eval overrides; ``segmenter``: the segmenter file of a predicted-mask row, given explicitly
    (its default path follows out_dir, which the eval's own out_dir would move)."""
    row = s.rows[name]
    who = f"policy={row.policy}" if row.policy else f"checkpoint={shipped(s, name)}"
    segmenter = s.mask_segmenter or segmenter
    seg = [f"segmenter.checkpoint={segmenter}"] if segmenter and predicted(s, name) else []
    return [f"profile={s.profile}", who, *s.eval.overrides(), *seg, f"out_dir={Path(s.out) / name}"]


def command(verb: str, overrides: list[str], extra: list[str] = ()) -> str:
    """The shell command a user types for the step (the extra overrides passed to `objdis agents`)."""
    return " ".join(["objdis", verb, *overrides, *extra])


def shipped_train(s: AgentsSettings, name: str) -> Path:
    """ship_dir/<row>.train.json: the command that trained the shipped policy, written beside it when shipped."""
    return Path(s.ship_dir) / f"{name}.train.json"


def train_command(s: AgentsSettings, name: str, extra: list[str] = ()) -> str:
    """The command behind the row's shipped policy (its record), else the one this call would run: the table
    says what ran, not what the latest ``objdis agents``/``objdis experiment`` call was given."""
    record = _read_json(shipped_train(s, name))
    if shipped(s, name).is_file() and isinstance(record, dict) and record.get("train_command"):
        return record["train_command"]
    return command("train-policy", train_overrides(s, name), extra)


def eval_command(s: AgentsSettings, name: str, extra: list[str] = (), segmenter: str | None = None) -> str:
    """The command of the row's evaluation when its shipped record is of that evaluation (same file and tasks),
    else the one this call would run."""
    record = _read_json(shipped_eval(s, name))
    if isinstance(record, dict) and record.get("eval_command") and record.get("key") == eval_key(s, name):
        return record["eval_command"]
    return command("eval", eval_overrides(s, name, segmenter), extra)


# ---------------------------------------------------------------------------------- done checks
def trained_frames(run: Path) -> int:
    """The frames a train-policy run folder has reached (0 without metrics)."""
    metrics = run / "metrics.csv"
    if not metrics.is_file():
        return 0
    t = pd.read_csv(metrics)
    return int(t["frames"].iloc[-1]) if len(t) else 0


def eval_key(s: AgentsSettings, name: str) -> dict:
    """What an evaluation of the row depends on: the policy file's hash (or the scripted policy) and tasks."""
    row = s.rows[name]
    who = row.policy if row.policy else sha256(shipped(s, name))
    key = {"policy": who, "eval": s.eval.overrides(), "profile": s.profile}
    if s.mask_segmenter and predicted(s, name):  # (its masks' file is not the policy's: a change re-evaluates)
        key["masks"] = sha256(Path(s.mask_segmenter)) if Path(s.mask_segmenter).is_file() else "missing"
    return key


def eval_done(s: AgentsSettings, name: str, columns: Collection[str] | None = ()) -> bool:
    """The row is evaluated for its shipped file and tasks: its eval folder says so, or its shipped record
    holding the summary ``columns`` the caller reads (see :func:`shipped_eval_row`)."""
    return eval_folder_done(s, name) or shipped_eval_row(s, name, columns) is not None


def eval_folder_done(s: AgentsSettings, name: str) -> bool:
    """The row's eval folder (out of git) holds the evaluation of its shipped file and tasks."""
    marker = Path(s.out) / name / "done.json"
    return marker.is_file() and eval_summary(s, name) is not None and _read_json(marker) == eval_key(s, name)


def eval_summary(s: AgentsSettings, name: str) -> Path | None:
    return latest_eval_file(Path(s.out), name, s.eval.split, "summary.csv")


def latest_eval_file(out: Path, name: str, split: str, filename: str) -> Path | None:
    """``filename`` of the row's latest evaluation on ``split`` under ``out`` (<out>/<row>/eval-*-<split>/latest/)."""
    found = sorted((out / name).glob(f"eval-*-{split}/latest/{filename}"))
    return found[-1] if found else None


def shipped_eval(s: AgentsSettings, name: str) -> Path:
    """ship_dir/<row>.eval.json: the key of the row's evaluation and its summary row, kept beside the policy."""
    return Path(s.ship_dir) / f"{name}.eval.json"


def eval_record(s: AgentsSettings, name: str, summary: Path, command_line: str) -> str:
    """The shipped record of an evaluation just done (the JSON text of ship_dir/<row>.eval.json)."""
    row = {k: (None if isinstance(v, float) and math.isnan(v) else v)
           for k, v in pd.read_csv(summary).iloc[0].to_dict().items()}
    return json.dumps({"key": eval_key(s, name), "eval_command": command_line, "summary": row}, indent=1)


def shipped_eval_row(s: AgentsSettings, name: str, columns: Collection[str] | None = ()) -> dict | None:
    """The summary row of the shipped record when it is of the same policy file and tasks and serves a caller
    reading the summary ``columns`` (None: every column), else None. A record written by an evaluation holds
    every column; one marked ``partial`` (the agents table's columns only, not written by an evaluation) serves
    only callers whose columns it holds."""
    record = _read_json(shipped_eval(s, name))
    if not isinstance(record, dict) or record.get("key") != eval_key(s, name):
        return None
    if record.get("partial") and (columns is None or not set(columns) <= set(record["summary"])):
        return None
    return {k: (math.nan if v is None else v) for k, v in record["summary"].items()}


def eval_row(s: AgentsSettings, name: str) -> dict | None:
    """The row's evaluation summary (one row of summary.csv as a dict) of its shipped file and tasks: its eval
    folder's when that is of them, else the shipped record's (a fresh clone); None when not evaluated."""
    if not (shipped(s, name).is_file() or s.rows[name].policy):
        return None
    if eval_folder_done(s, name):
        return pd.read_csv(eval_summary(s, name)).iloc[0].to_dict()
    return shipped_eval_row(s, name)


def _read_json(path: Path):
    try:
        return json.loads(path.read_text())
    except (json.JSONDecodeError, FileNotFoundError):
        return None


# ---------------------------------------------------------------------------------- the table
def results_table(s: AgentsSettings, train_runs: dict[str, Path], trainers: dict[str, str],
                  extra: list[str] = (), segmenter: str | None = None) -> pd.DataFrame:
    """One row per selected agent with an evaluation: ours (PU/SR/SRwD with 95% intervals, EpLen), the
    training's frames and time, the trainer, the paper's numbers and the exact commands."""
    rows = []
    for name in s.rows:
        e = eval_row(s, name)
        if e is None:
            continue
        row = s.rows[name]
        r = {"row": name, "paper_row": row.paper_row, "trainer": trainers.get(name, "-" if row.policy else "?"),
             "episodes": int(e["n"])}
        for m in paper.METRICS:
            r.update({m: e[f"{m}_mean"], f"{m}_low": e[f"{m}_ci95_low"], f"{m}_high": e[f"{m}_ci95_high"]})
        r["EpLen"] = e["ep_length_mean"]
        r["frames"], r["train_minutes"] = training_cost(s, name, train_runs)
        ref = paper.main_row(row.paper_row) if row.paper_row else {}
        for m in paper.METRICS:
            r[f"paper_{m}"] = ref.get(m, math.nan)
        r["note"] = row.note
        r["train_command"] = train_command(s, name, extra) if row.train else ""
        r["eval_command"] = eval_command(s, name, extra, segmenter)
        rows.append(r)
    return pd.DataFrame(rows)


def training_cost(s: AgentsSettings, name: str, train_runs: dict[str, Path]) -> tuple[int, float]:
    """(frames, minutes of collection + updates) of the row's training, with those of the rows it goes on from
    (``after``); (0, nan) when the row has no training record."""
    record = training_record(s, name, train_runs.get(name))
    if record is None:
        return 0, math.nan
    t = pd.read_csv(record)
    frames, minutes = int(t["frames"].iloc[-1]), float((t["collect_s"] + t["update_s"]).sum()) / 60
    if (after := s.rows[name].after) is not None:
        before = training_cost(s, after, train_runs)
        frames, minutes = frames + before[0], minutes + before[1]
    return frames, minutes


def curve_records(s: AgentsSettings, evaluated: list[str], train_runs: dict[str, Path]) -> dict[str, Path]:
    """Row name -> the metrics.csv of its training, for the learning curves: only rows in the table (evaluated,
    so their training finished and was shipped), never a run folder that is still training or was given up."""
    return {n: r for n in evaluated if n in train_runs and (r := training_record(s, n, train_runs[n])) is not None}


def curve_groups(s: AgentsSettings, records: dict[str, Path], picks: Mapping[str, RowPicks]) \
        -> dict[str, dict[str, Path]]:
    """The learning curves' panels, one row of them a stage: rows grouped by their recipe, or their trainer=
    where they have none (the first stages), so that runs of one frames axis share a chart."""
    groups: dict[str, dict[str, Path]] = {}
    for name, record in records.items():
        recipe = s.rows[name].recipe
        trainer = picks[name].trainer or "the profile's trainer"
        groups.setdefault(recipe or f"trainer={trainer}", {})[name] = record
    return groups


def label(s: AgentsSettings, name: str, picks: Mapping[str, RowPicks]) -> str:
    """The row's name in tables and charts: its own label, its policy, or its model and masks (``picks``: every
    row's, as objdis.cli.agents.row_picks reads them)."""
    row = s.rows[name]
    if row.label:
        return row.label
    if row.policy:
        return row.policy
    model, masks = _model_and_masks(name, picks[name])
    shown = paper.PAPER_NAMES.get(model, model)
    if model != "nomask":
        shown = f"{shown} ({'GT mask' if masks == 'gt' else 'predicted mask'})"
    # a row of no paper row that a paper row of the same model and masks goes on from: its first stage
    stage_of = None if row.paper_row else next(
        (n for n, r in s.rows.items()
         if r.after == name and r.paper_row and _model_and_masks(n, picks[n]) == (model, masks)), None)
    return f"{shown}: the first stage of {stage_of}" if stage_of else shown


def _model_and_masks(name: str, picks: RowPicks) -> tuple[str, str]:
    """The row's model (its name when it picks none) and masks ("" when it picks none)."""
    return picks.model or name, picks.mask or ""


def markdown(s: AgentsSettings, table: pd.DataFrame, picks: Mapping[str, RowPicks]) -> str:
    """The results as a Markdown table (ours with 95% intervals | the paper's), then each row's commands."""
    head = ("| # | agent | trainer | frames | train time | PU | SR | SRwD | EpLen | paper PU / SR / SRwD | note |\n"
            "|---|---|---|---|---|---|---|---|---|---|---|\n")
    lines = []
    for _, r in table.iterrows():
        ours = [formats.rate_ci(r[m], r[f"{m}_low"], r[f"{m}_high"]) for m in paper.METRICS]
        num = _row_number(r["paper_row"])
        ref = " / ".join(formats.fixed(r[f"paper_{m}"], 1) for m in paper.METRICS) if num else "-"
        trained = bool(r["frames"])
        lines.append(f"| {num or '-'} | {label(s, r['row'], picks)} | {r['trainer']} | "
                     f"{f'{r.frames:,}' if trained else '-'} | "
                     f"{f'{r.train_minutes:.0f} min' if trained else '-'} | {ours[0]} | {ours[1]} | {ours[2]} | "
                     f"{r['EpLen']:.1f} | {ref} | {r['note']} |")
    cmds = ["", f"Evaluated on {int(table['episodes'].iloc[0]) if len(table) else 0} {s.eval.split} tasks "
            f"(subset seed {s.eval.subset_seed}), the same for every row. Train time: collection + updates "
            "(no start-up or checkpoint writes). Commands:", ""]
    for _, r in table.iterrows():
        if r["train_command"]:
            cmds.append(f"- `{r['row']}` train: `{r['train_command']}`")
        cmds.append(f"- `{r['row']}` eval: `{r['eval_command']}`")
    return head + "\n".join(lines) + "\n" + "\n".join(cmds) + "\n"


def _row_number(v) -> int | None:
    return None if v is None or (isinstance(v, float) and math.isnan(v)) else int(v)


def write_readme_table(readme: Path, block: str) -> str:
    """README.md's text with ``block`` between the table markers (appended when the markers are absent)."""
    text = readme.read_text() if readme.is_file() else "# Agents\n\n"
    wrapped = f"{TABLE_START}\n{block}{TABLE_END}"
    if TABLE_START in text and TABLE_END in text:
        before, rest = text.split(TABLE_START, 1)
        after = rest.split(TABLE_END, 1)[1]
        return before + wrapped + after
    if (TABLE_START in text) != (TABLE_END in text):
        raise UserError(f"{readme}: one of the agents-table markers is missing: restore both or remove both")
    return text.rstrip("\n") + "\n\n" + wrapped + "\n"
