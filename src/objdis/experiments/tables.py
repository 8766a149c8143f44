"""The paper's tables from our runs, beside its numbers (`objdis experiment <name>`, conf/experiment/).

An experiment's jobs are a table with one row per evaluation: its grid values (``eval.agent``, a noise
preset, ...) and the eval summary's columns (``PU_mean``, ``PU_ci95_low``, ...). A builder turns them into
``results.csv`` (ours with 95% intervals, the paper's, the profile, and each agent's trainer, frames and
minutes of training from the agents table) and a picture:

| table            | jobs                                           | results                                  |
|------------------|------------------------------------------------|------------------------------------------|
| main             | the agents' evaluations (rows 1-8, random, expert) | PU / SR / SRwD, EpLen, paper's           |
| episode_lengths  | the agents' evaluations of ArmPointNav, m-VOLE | EpLen PU, EpLen success, SRwD, paper's   |
| depth_noise      | eval.agent x depth_noise=none,redwood          | with noise, the relative drop, paper's   |
| zero_shot        | eval.agent x object_set=seen,novel             | PU / SR / SRwD per object set, paper's   |
| reward_ablation  | the agents' evaluations of the reward rows     | PU / SR / SRwD per reward, paper's       |
| segmentation     | eval.agent x segmenter_model=category,conditional | PU / SR / SRwD per mask source, paper's |
| qualitative      | the agents' evaluations (GT and predicted m-VOLE) | the paper's numbers in its text: frames |
|                  |                                                | with the source / destination visible,   |
|                  |                                                | the segmenter's misses, initially visible |
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from objdis.errors import FieldError
from objdis.experiments import paper

TABLES = ("main", "episode_lengths", "depth_noise", "zero_shot", "reward_ablation", "qualitative", "segmentation")
QUALITATIVE = (  # (the paper's key, our summary column, what it is, which masks' rows)
    ("source_visible_frames", "frac_source_visible_mean", "frames with the source visible", None),
    ("destination_visible_frames", "frac_destination_visible_mean", "frames with the destination visible", None),
    ("segmenter_miss_rate", "frac_source_missed_mean", "visible-source frames with no mask (predicted masks)",
     "pred"),
    ("source_initially_visible", "source_initially_visible_mean", "episodes whose source is visible at the start",
     None),
)
# -> the paper's (exploration, arm, visibility)
REWARDS = {"no_arm_control": (True, False, True), "no_exploration": (False, True, True),
           "no_visibility": (True, True, False), "original": (True, True, True)}
METRICS = paper.METRICS
RATE_COLUMNS = ("n", *(f"{m}_{k}" for m in METRICS for k in ("mean", "ci95_low", "ci95_high")))
AGENT_COLUMNS = {  # table (source=agents) -> the eval summary columns its builder reads
    "main": (*RATE_COLUMNS, "ep_length_mean"),
    "reward_ablation": RATE_COLUMNS,
    "episode_lengths": (*RATE_COLUMNS, "eplen_pickup_mean", "eplen_success_mean"),
    "qualitative": tuple(column for _, column, _, _ in QUALITATIVE),
}


@dataclass(frozen=True)
class ExperimentSettings:
    name: str
    table: str  # the builder (TABLES)
    title: str = ""
    source: str = "grid"  # grid: the experiment's own multirun | agents: the agents pipeline's evaluations
    rows: tuple[str, ...] = ()  # source=agents: the agents rows it reads (empty: all; objdis agents run trains them)
    strips: int = 0  # source=agents: each row's first K tasks also drawn over time (strip_<row>.png: the paper's
    #                  qualitative figure: egocentric frames with mask and estimate, the top-down map)

    def __post_init__(self):
        if self.table not in TABLES:
            raise FieldError("table", f"must be one of {', '.join(TABLES)}, got {self.table!r}")
        if self.source not in ("grid", "agents"):
            raise FieldError("source", f"must be grid or agents, got {self.source!r}")


def summary_columns(table: str) -> tuple[str, ...] | None:
    """The eval summary columns the table's builder reads from the agents' evaluations (None: not known, so
    every column): a shipped record holding them serves it without evaluating the row again."""
    return AGENT_COLUMNS.get(table)


def agents_jobs(a, rows: tuple[str, ...], picks) -> pd.DataFrame:
    """The agents pipeline's evaluations of ``rows`` as jobs (eval.agent + the summary, the row's paper row, label
    and reward preset: ``picks``, every row's agents.RowPicks, as objdis.cli.agents.row_picks reads them)."""
    from objdis.experiments import agents as ag

    out = []
    for name in rows:
        summary = ag.eval_row(a, name)
        if summary is not None:
            out.append({"eval.agent": name, **summary, "paper_row": a.rows[name].paper_row,
                        "label": ag.label(a, name, picks), "reward": picks[name].reward or "original"})
    return pd.DataFrame(out)


def ours(r, m: str) -> dict:
    return {m: r[f"{m}_mean"], f"{m}_low": r[f"{m}_ci95_low"], f"{m}_high": r[f"{m}_ci95_high"]}


def our_rates(r) -> dict:
    """PU, SR, SRwD of a job with their 95% intervals."""
    return {k: v for m in METRICS for k, v in ours(r, m).items()}


def paper_rates(ref) -> dict:
    """The paper's PU, SR, SRwD (``ref``: those three; None: NaN)."""
    ref = ref or (math.nan,) * len(METRICS)
    return {f"paper_{m}": ref[i] for i, m in enumerate(METRICS)}


def sr_picture(title: str, groups: list[str], t: pd.DataFrame, legend: tuple[str, str] = ("ours", "paper")) -> dict:
    """{"SR": bars of our SR, each with its 95% interval, beside the paper's (no interval) for each group}."""
    from objdis.experiments.charts import grouped_bars

    return {"SR": grouped_bars(title, groups, {legend[0]: list(t["SR"]), legend[1]: list(t["paper_SR"])}, 100.0, "%",
                               intervals={legend[0]: (list(t["SR_low"]), list(t["SR_high"]))})}


def build_table(e: ExperimentSettings, jobs: pd.DataFrame, profile: str, agents=None) -> tuple[pd.DataFrame, dict]:
    """(results table, {file stem: picture}) of experiment ``e`` from its jobs (``agents``: the AgentsSettings
    the jobs' eval.agent names come from)."""
    result, pictures = BUILDERS[e.table](e, jobs, agents)
    result = with_training(result, agents)
    result.insert(0, "profile", profile)
    return result, pictures


TRAINING = ("trainer", "frames", "train_minutes")


def with_training(result: pd.DataFrame, agents=None) -> pd.DataFrame:
    """The result with how each row's agent was trained (its trainer, frames and minutes of training, from the
    agents table ``<agents.ship_dir>/results.csv``) after the agent's columns; as it was when there is none."""
    if agents is None or "agent" not in result.columns:
        return result
    path = Path(str(agents.ship_dir)) / "results.csv"
    if not path.is_file():
        return result
    trained = pd.read_csv(path).set_index("row")
    if not set(TRAINING) <= set(trained.columns):
        return result
    result = result.copy()
    at = result.columns.get_loc("label" if "label" in result.columns else "agent") + 1
    for i, column in enumerate(TRAINING):
        result.insert(at + i, column, [trained[column].get(a, math.nan) for a in result["agent"]])
    return result


def _main(e: ExperimentSettings, jobs: pd.DataFrame, agents=None):
    rows = []
    for _, r in jobs.iterrows():
        n = _number(r.get("paper_row"))
        ref = tuple(paper.main_row(n)[m] for m in METRICS) if n else None
        rows.append({"agent": r["eval.agent"], "label": r["label"], "paper_row": n, "episodes": int(r["n"]),
                     **our_rates(r), "EpLen": r["ep_length_mean"], **paper_rates(ref)})
    t = pd.DataFrame(rows)
    return t, sr_picture(e.title or "main table: SR (%)", list(t["label"]), t, ("ours SR", "paper SR"))


def _episode_lengths(e: ExperimentSettings, jobs: pd.DataFrame, agents=None):
    from objdis.experiments.charts import grouped_bars

    rows = []
    for _, r in jobs.iterrows():
        model = "armpointnav" if r["eval.agent"].startswith("armpointnav") else "mvole"
        ref = paper.EPISODE_LENGTHS[model]
        rows.append({"agent": r["eval.agent"], "label": r["label"], "EpLen_PU": r["eplen_pickup_mean"],
                     "EpLen_success": r["eplen_success_mean"], **ours(r, "SRwD"),
                     "paper_EpLen_PU": ref[0], "paper_EpLen_success": ref[1], "paper_SRwD": ref[2]})
    t = pd.DataFrame(rows)
    intervals = {f"ours {k}": mean_interval(jobs, f"eplen_{c}") for k, c in (("PU", "pickup"), ("success", "success"))}
    img = grouped_bars(e.title or "episode lengths (steps)", list(t["label"]),
                       {"ours PU": list(t["EpLen_PU"]), "paper PU": list(t["paper_EpLen_PU"]),
                        "ours success": list(t["EpLen_success"]), "paper success": list(t["paper_EpLen_success"])},
                       200.0, "steps", intervals=intervals)
    return t, {"episode_lengths": img}


def mean_interval(jobs: pd.DataFrame, m: str) -> tuple[np.ndarray, np.ndarray]:
    """Per job, the 95% interval of a continuous metric's mean (mean -/+ its ``_ci95`` half-width); NaN where
    the summary has no half-width (a shipped record keeps only the means)."""
    def column(c: str) -> np.ndarray:
        return pd.to_numeric(jobs[c], errors="coerce").to_numpy(float) if c in jobs else np.full(len(jobs), np.nan)

    mean, half = column(f"{m}_mean"), column(f"{m}_ci95")
    return mean - half, mean + half


def _depth_noise(e: ExperimentSettings, jobs: pd.DataFrame, agents=None):
    from objdis.experiments.charts import grouped_bars

    rows = []
    for agent, g in jobs.groupby("eval.agent", sort=False):
        clean = g[g["depth_noise"] == "none"]
        noisy = g[g["depth_noise"] == "redwood"]
        if clean.empty or noisy.empty:
            continue
        c, n = clean.iloc[0], noisy.iloc[0]
        model = agent.split("-")[0]
        ref = paper.DEPTH_NOISE.get(model)
        row = {"agent": agent}
        for i, m in enumerate(METRICS):
            row[f"{m}_clean"] = c[f"{m}_mean"]
            row.update({f"{m}_noisy": n[f"{m}_mean"], f"{m}_noisy_low": n[f"{m}_ci95_low"],
                        f"{m}_noisy_high": n[f"{m}_ci95_high"]})
            row[f"{m}_drop_pct"] = relative_drop(c[f"{m}_mean"], n[f"{m}_mean"])
            row[f"paper_{m}_noisy"] = ref[0][i] if ref else math.nan
            row[f"paper_{m}_drop_pct"] = ref[1][i] if ref else math.nan
        rows.append(row)
    t = pd.DataFrame(rows)
    img = grouped_bars(e.title or "depth noise: relative SR drop (%)", list(t["agent"]),
                       {"ours": list(-t["SR_drop_pct"]), "paper": list(-t["paper_SR_drop_pct"])}, 100.0,
                       "- drop %")
    return t, {"SR_drop": img}


def _zero_shot(e: ExperimentSettings, jobs: pd.DataFrame, agents=None):
    rows = []
    for _, r in jobs.iterrows():
        ref = paper.ZERO_SHOT.get((r["eval.agent"].split("-")[0], r["object_set"]))
        rows.append({"agent": r["eval.agent"], "object_set": r["object_set"], "episodes": int(r["n"]),
                     **our_rates(r), **paper_rates(ref)})
    t = pd.DataFrame(rows)
    groups = [f"{a} {o}" for a, o in zip(t["agent"], t["object_set"], strict=True)]
    return t, sr_picture(e.title or "zero-shot: SR (%)", groups, t)


def _reward_ablation(e: ExperimentSettings, jobs: pd.DataFrame, agents=None):
    rows = []
    for _, r in jobs.iterrows():
        reward = r.get("reward", "original")  # (the row's reward preset: agents_jobs; the original's without one)
        flags = REWARDS.get(reward)
        rows.append({"agent": r["eval.agent"], "reward": reward,
                     **dict(zip(("exploration", "arm_control", "visibility"), flags or (None,) * 3, strict=True)),
                     "episodes": int(r["n"]), **our_rates(r), **paper_rates(paper.REWARD_ABLATION.get(flags))})
    t = pd.DataFrame(rows)
    return t, sr_picture(e.title or "reward ablation: SR (%)", list(t["reward"]), t)


def _qualitative(e: ExperimentSettings, jobs: pd.DataFrame, agents=None):
    from objdis.experiments.charts import grouped_bars

    rows, low, high = [], [], []
    for key, column, what, masks in QUALITATIVE:
        for _, r in jobs.iterrows():
            if masks is not None and not r["eval.agent"].endswith(f"-{masks}"):
                continue
            value = 100.0 * float(r[column]) if column in r and pd.notna(r[column]) else math.nan
            half = r.get(column.replace("_mean", "_ci95"))  # the mean's 95% half-width (a shipped record has none)
            half = 100.0 * float(half) if half is not None and pd.notna(half) else math.nan
            rows.append({"quantity": key, "what": what, "agent": r["eval.agent"], "ours_pct": value,
                         "paper_pct": paper.QUALITATIVE[key]})
            low.append(value - half)
            high.append(value + half)
    t = pd.DataFrame(rows)
    labels = [f"{q} ({a})" for q, a in zip(t["quantity"], t["agent"], strict=True)]
    img = grouped_bars(e.title or "the paper's qualitative numbers (%)", labels,
                       {"ours": list(t["ours_pct"]), "paper": list(t["paper_pct"])}, 100.0, "%", height=460,
                       intervals={"ours": (low, high)})
    return t, {"qualitative": img}


SEGMENTATION_PROTOCOL = {  # how each row's evaluation differs from the paper's (one policy trained per input)
    "conditional": "the policy's own masks: it was trained on the conditional segmenter's",
    "detector": "masks the policy was not trained on: one policy, trained on the conditional segmenter's masks, "
                "evaluated with each (the paper trains one per input)"}


def _segmentation(e: ExperimentSettings, jobs: pd.DataFrame, agents=None):
    rows = []
    for _, r in jobs.iterrows():
        row = "conditional" if r["segmenter_model"] == "conditional" else "detector"  # category or maskrcnn
        rows.append({"agent": r["eval.agent"], "masks": r["segmenter_model"],
                     "paper_input": "MaskRCNN detection" if row == "detector" else "conditional segmentation",
                     "protocol": SEGMENTATION_PROTOCOL[row], "episodes": int(r["n"]),
                     **our_rates(r), **paper_rates(paper.SEGMENTATION[row])})
    t = pd.DataFrame(rows)
    return t, sr_picture(e.title or "segmentation input: SR (%)", list(t["masks"]), t)


def relative_drop(clean: float, noisy: float) -> float:
    """(noisy - clean) / clean in percent; NaN when the clean rate is 0 (no drop to measure)."""
    return 100.0 * (noisy - clean) / clean if clean > 0 else math.nan


def _number(v) -> int | None:
    if v is None or (isinstance(v, float) and (math.isnan(v))):
        return None
    return int(v) if np.isfinite(float(v)) else None


BUILDERS = {"main": _main, "episode_lengths": _episode_lengths, "depth_noise": _depth_noise,
            "zero_shot": _zero_shot, "reward_ablation": _reward_ablation, "qualitative": _qualitative,
            "segmentation": _segmentation}
