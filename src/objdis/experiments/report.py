"""`objdis report`: every experiment's and sweep's results (``<out_dir>/<name>/results.csv`` and its PNGs)
collected into one Markdown report, the files copied beside it so the folder stands alone (e.g. committed
under docs/results/).

Each section: what it is (the config's first comment line), how it was run (experiment.json / the sweep's
command), the table (numbers to one decimal; ``*_low`` / ``*_high`` columns folded into ``mean [low, high]``)
and its pictures, then its reading when ``report.readings`` names a Markdown file of them: the text before
its first ``## <name>`` heading goes under the title, each section's text under that name's pictures.

A report's folder holds each section's results.csv, run.json and pictures, so it can feed a later report:
with ``report.earlier=<that folder>`` a name with no results in ``out_dir`` is taken from it, and its section
says so (e.g. a new sweep added to a committed report without re-running the experiments before it).
"""

from __future__ import annotations

import json
import math
import platform
import shutil
from dataclasses import dataclass
from pathlib import Path

import pandas as pd

HIDDEN = ("policy_sha256", "job", "profile")  # in the CSV, not in the report's tables


@dataclass(frozen=True)
class ReportSettings:
    dir: str  # the report's folder: report.md, <name>/results.csv, <name>/*.png
    title: str = "objdis results"
    names: tuple[str, ...] = ()  # experiments and sweeps in this order (empty: all with results, PAPER_ORDER)
    readings: str | None = None  # a Markdown file: an introduction, then "## <name>" sections (the readings)
    earlier: str | None = None  # an earlier report's folder: the names with no results in out_dir come from it


def parse_readings(text: str) -> tuple[str, dict[str, str]]:
    """(the introduction, name -> reading) of a readings file: "## <name>" headings split it."""
    intro, sections, name = [], {}, None
    for line in text.splitlines():
        if line.startswith("## "):
            name = line[3:].strip()
            if name in sections:
                raise ValueError(f"two readings for {name!r}")
            sections[name] = []
        elif name is None:
            intro.append(line)
        else:
            sections[name].append(line)
    return "\n".join(intro).strip(), {k: "\n".join(v).strip() for k, v in sections.items()}


def hardware() -> str:
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    import os

    return f"{cpu}, {os.cpu_count()} logical cores, {platform.system()} {platform.release()}"


def command_line(m: dict) -> str:
    """A section's Command line from its run.json: the command, this run's minutes, and for a grid its jobs'
    evaluations summed over the runs that did them (a resumed sweep's first run did some)."""
    said = f"Command: `{m['command']}`"
    if "seconds" not in m:
        return said
    if "job_seconds" not in m:
        return said + f" ({m['seconds'] / 60:.0f} min)"
    untimed = int(m.get("jobs_untimed", 0))
    return said + (f" (this run {m['seconds'] / 60:.0f} min; its jobs' evaluations {m['job_seconds'] / 60:.0f} min, "
                   f"summed over the runs that did them" + (f", {untimed} more untimed" if untimed else "") + ")")


def describe_config(conf: Path, group: str, name: str) -> str:
    """The config's opening comment (what the experiment is), without the '#'."""
    path = conf / group / f"{name}.yaml"
    if not path.is_file():
        return ""
    lines = [ln[1:].strip() for ln in path.read_text().splitlines()[1:] if ln.startswith("#")]
    return " ".join(lines)


def fold_intervals(t: pd.DataFrame) -> pd.DataFrame:
    """``X``, ``X_low``, ``X_high`` -> one column ``X`` written ``mean [low, high]``; other floats to 1 decimal."""
    out = pd.DataFrame(index=t.index)
    for c in t.columns:
        if c.endswith(("_low", "_high")) or c in HIDDEN or c.endswith(("_ci95", "_ci95_low", "_ci95_high")):
            continue
        if f"{c}_low" in t.columns and f"{c}_high" in t.columns:
            out[c] = [f"{_f(m)} [{_f(lo)}, {_f(hi)}]" for m, lo, hi in zip(t[c], t[f"{c}_low"], t[f"{c}_high"],
                                                                            strict=True)]
        elif pd.api.types.is_float_dtype(t[c]):
            out[c] = [_f(v) for v in t[c]]
        else:
            out[c] = t[c].astype(str)
    return out


def _f(v) -> str:
    return "-" if v is None or (isinstance(v, float) and math.isnan(v)) else f"{float(v):.1f}"


def markdown_table(t: pd.DataFrame) -> str:
    cols = list(t.columns)
    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    lines += ["| " + " | ".join(str(v).replace("|", "/") for v in row) + " |" for row in t.itertuples(index=False)]
    return "\n".join(lines)


SWEEP_COLUMNS = ("PU_mean", "PU_ci95_low", "PU_ci95_high", "SR_mean", "SR_ci95_low", "SR_ci95_high", "SRwD_mean",
                 "SRwD_ci95_low", "SRwD_ci95_high", "ep_length_mean", "n")


def sweep_view(t: pd.DataFrame, grid_keys: list[str], metrics: tuple[str, ...] = ()) -> pd.DataFrame:
    """A sweep's jobs as grid values + PU / SR / SRwD (with intervals), EpLen, episodes, and the sweep's own
    continuous metrics (e.g. belief_error_final)."""
    extra = [f"{m}_mean" for m in metrics if f"{m}_mean" in t.columns and f"{m}_mean" not in SWEEP_COLUMNS]
    keep = [k for k in grid_keys if k in t.columns] + [c for c in SWEEP_COLUMNS if c in t.columns] + extra
    v = t[keep].rename(columns=lambda c: c.removesuffix("_mean").replace("_ci95", ""))
    return v.rename(columns={"ep_length": "EpLen", "n": "episodes"})


# the paper's tables, then its figures, in the order it reports them (what `report.names` is when left empty)
PAPER_ORDER = ("table_main", "table_episode_lengths", "table_depth_noise", "table_segmentation", "table_zero_shot",
               "table_reward_ablation", "table_qualitative", "motion_noise", "mask_dropout", "partial_masks",
               "confusion", "trajectory_divergence")


def paper_order(names) -> list[str]:
    """``names`` in PAPER_ORDER; any other (a user's own experiment) after them, tables first, by name."""
    rank = {n: i for i, n in enumerate(PAPER_ORDER)}
    return sorted(names, key=lambda n: (rank.get(n, len(rank)), not n.startswith("table_"), n))


def build_report(out_dir: Path, conf: Path, s: ReportSettings) -> tuple[str, list[Path]]:
    """(the report's Markdown, the files copied into s.dir)."""
    from objdis.errors import UserError

    earlier = Path(s.earlier) if s.earlier else None
    if earlier is not None and not earlier.is_dir():
        raise UserError(f"report.earlier={s.earlier}: no such folder (an earlier report's, or null)")
    sources = {p.parent.name: p.parent for p in sorted(out_dir.glob("*/results.csv"))}
    for p in sorted(earlier.glob("*/results.csv")) if earlier is not None else []:
        sources.setdefault(p.parent.name, p.parent)
    order = list(s.names) or paper_order(sources)
    missing = [n for n in order if n not in sources]
    if s.names and missing:
        raise UserError(f"report.names: no results for {missing[0]!r} in {out_dir}"
                        + (f" or {earlier}" if earlier is not None else "")
                        + " (run objdis experiment / objdis ablate for it first)")
    intro, readings = "", {}
    if s.readings:
        path = Path(s.readings)
        if not path.is_file():
            raise UserError(f"report.readings={s.readings}: no such file (a Markdown file of readings, or null)")
        try:
            intro, readings = parse_readings(path.read_text())
        except ValueError as e:
            raise UserError(f"report.readings={s.readings}: {e}") from None
        stray = next((n for n in readings if n not in order), None)
        if stray is not None:
            raise UserError(f"report.readings={s.readings}: a reading for {stray!r}, which has no results in "
                            f"{out_dir}{' or is not in report.names' if s.names else ''}: "
                            "run it first or drop the reading")
    dest = Path(s.dir)
    copied: list[Path] = []
    parts = [f"# {s.title}", "", f"Machine: {hardware()}.", ""] + ([intro, ""] if intro else [])
    for name in order:
        src = sources[name]
        table = pd.read_csv(src / "results.csv")
        group = "experiment" if (conf / "experiment" / f"{name}.yaml").is_file() else "sweep"
        (dest / name).mkdir(parents=True, exist_ok=True)
        meta = src / "run.json"
        for f in [src / "results.csv", *([meta] if meta.is_file() else []), *sorted(src.glob("*.png"))]:
            if src.resolve() != (dest / name).resolve():
                shutil.copyfile(f, dest / name / f.name)
            copied.append(dest / name / f.name)
        parts += [f"## {name}", "", describe_config(conf, group, name), ""]
        if earlier is not None and src.parent == earlier:
            parts += [f"From the earlier report (`{earlier}`): not run again for this one.", ""]
        if meta.is_file():
            parts += [command_line(json.loads(meta.read_text())), ""]
        profile = table["profile"].iloc[0] if "profile" in table.columns and len(table) else None
        if profile:
            parts += [f"Profile: `{profile}`.", ""]
        if group == "sweep":
            from omegaconf import OmegaConf

            raw = OmegaConf.load(conf / "sweep" / f"{name}.yaml")
            keys = [str(k) for k in raw.hydra.sweeper.params]
            view = sweep_view(table, keys, tuple(raw.sweep.get("metrics", ())))
        else:
            view = table
        parts += [markdown_table(fold_intervals(view)), ""]
        parts += [f"![{name} {p.stem}]({name}/{p.name})" for p in sorted(src.glob("*.png"))] + [""]
        if readings.get(name):
            parts += ["**Reading.**", "", readings[name], ""]  # (on its own line: a reading may be a list)
    return "\n".join(parts), copied
