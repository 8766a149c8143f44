"""How a segmenter's presence output decides (`objdis diagnose presence`): on the val (or test) split's pairs of
eval-seg (every category in view of a frame, and one absent category), the presence probability of the pairs
whose object is in view against the absent ones, overall (the area under the ROC curve) and by category, and
what each presence threshold keeps: by category, the share of visible pairs (>= ``min_pixels``) it passes
and the share of absent pairs it lets through.

A single threshold can keep the false alarms low by turning whole categories away (the small ones, whose
presence probability stays low even when they are in view): this table shows whether it does.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from objdis.experiments.seg_eval import has_presence, pair_batches, reads_depth, split_pairs
from objdis.perception.seg_data import load_split
from objdis.sim import objects as ob
from objdis.task.queries import QueryBank

THRESHOLDS = (0.1, 0.3, 0.5, 0.7, 0.9)


def roc_auc(score: np.ndarray, positive: np.ndarray) -> float:
    """The area under the ROC curve of ``score`` for the ``positive`` pairs (ties count half); NaN without both
    kinds."""
    pos, neg = score[positive], score[~positive]
    if not len(pos) or not len(neg):
        return float("nan")
    ranks = pd.Series(np.concatenate([pos, neg])).rank().to_numpy()
    return float((ranks[:len(pos)].sum() - len(pos) * (len(pos) + 1) / 2) / (len(pos) * len(neg)))


def pair_scores(segmenter, root: str, queries_dir: str, split: str, frames: int | None, seed: int,
                progress: bool = True) -> pd.DataFrame:
    """One row per pair: category, object pixels, presence probability, the largest object probability."""
    if not has_presence(segmenter):
        raise ValueError("the segmenter has no presence output (train_seg.presence_weight > 0 trains one)")
    data = load_split(root, split, limit=frames, depth=reads_depth(segmenter))
    rows = []
    for chunk, (prob, presence), true in pair_batches(segmenter, data, QueryBank(queries_dir), split_pairs(data, seed),
                                                  seed, f"seg {split} (presence)", progress, parts=True):
        rows.append(pd.DataFrame({"category": [ob.CATEGORIES[c] for _, c in chunk],
                                  "pixels": true.reshape(len(true), -1).sum(1), "presence": presence,
                                  "max_probability": prob.reshape(len(prob), -1).max(1)}))
    return pd.concat(rows, ignore_index=True)


def by_category(pairs: pd.DataFrame, min_pixels: int, thresholds=THRESHOLDS) -> pd.DataFrame:
    """Per category and "all": pairs, mean presence of visible / absent pairs, AUC, and for each threshold the
    share (%) of visible pairs passed (``pass@t``) and of absent pairs let through (``fa@t``)."""
    out = []
    groups = [*((c, pairs[pairs["category"] == c]) for c in ob.CATEGORIES), ("all", pairs)]
    for name, df in groups:
        vis, absent = df[df["pixels"] >= min_pixels], df[df["pixels"] == 0]
        if not len(vis) and not len(absent):
            continue
        row = {"category": name, "visible_pairs": len(vis), "absent_pairs": len(absent),
               "presence_visible": vis["presence"].mean(), "presence_absent": absent["presence"].mean(),
               "auc": roc_auc(df["presence"].to_numpy(), (df["pixels"] > 0).to_numpy())}
        for t in thresholds:
            row[f"pass@{t:g}"] = 100 * float((vis["presence"] >= t).mean()) if len(vis) else np.nan
            row[f"fa@{t:g}"] = 100 * float((absent["presence"] >= t).mean()) if len(absent) else np.nan
        out.append(row)
    return pd.DataFrame(out)


def summary_lines(pairs: pd.DataFrame, table: pd.DataFrame) -> list[str]:
    present = (pairs["pixels"] > 0).to_numpy()
    lines = [f"{len(pairs)} pairs ({int(present.sum())} with the object in view): presence AUC "
             f"{roc_auc(pairs['presence'].to_numpy(), present):.3f}; the largest object probability's AUC "
             f"{roc_auc(pairs['max_probability'].to_numpy(), present):.3f}"]
    with pd.option_context("display.width", 250, "display.max_columns", 40):
        lines += table.round(2).to_string(index=False).splitlines()
    return lines
