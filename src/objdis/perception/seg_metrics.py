"""Segmentation quality of (predicted, true) mask pairs: IoU, precision, recall and the miss rate, by
category and by the object's pixel size.

Per pair: ``inter`` = |pred & true|, ``pred`` = |pred|, ``true`` = |true|. For a pair whose object is
visible (``true`` > 0): IoU = inter / |pred | true|, precision = inter / pred (undefined, NaN, when the
model produced no mask), recall = inter / true, **missed** when the model produced no mask at all (the
paper's "misses the object": visible, but no mask), and **missed_object** when no predicted pixel lies on
the object (no mask, or one elsewhere). For a pair whose object is absent, **false_alarm** when the model
produced any mask. Means are over pairs (each frame-object pair weighs the same).
"""

from __future__ import annotations

import numpy as np
import pandas as pd

SIZE_BINS = (0, 20, 100, 400, 1600, np.inf)  # object pixels at 224 x 224
SIZE_LABELS = ("<20 px", "20-100 px", "100-400 px", "400-1600 px", ">=1600 px")


def pair_counts(pred: np.ndarray, true: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(inter, pred, true) pixel counts of (B, H, W) bool masks."""
    pred, true = pred.astype(bool), true.astype(bool)
    axes = tuple(range(1, pred.ndim))
    return (pred & true).sum(axes), pred.sum(axes), true.sum(axes)


def pair_rows(inter, pred, true) -> pd.DataFrame:
    """One row per pair: the counts, iou, precision, recall, missed, missed_object, false_alarm."""
    inter, pred, true = (np.asarray(a, float) for a in (inter, pred, true))
    union = pred + true - inter
    with np.errstate(invalid="ignore", divide="ignore"):
        iou = np.where(true > 0, inter / np.maximum(union, 1), np.nan)
        precision = np.where((true > 0) & (pred > 0), inter / np.maximum(pred, 1), np.nan)
        recall = np.where(true > 0, inter / np.maximum(true, 1), np.nan)
    visible = true > 0
    return pd.DataFrame({
        "inter": inter, "pred": pred, "true": true, "iou": iou, "precision": precision, "recall": recall,
        "missed": np.where(visible, (pred == 0).astype(float), np.nan),
        "missed_object": np.where(visible, (inter == 0).astype(float), np.nan),
        "false_alarm": np.where(~visible, (pred > 0).astype(float), np.nan),
    })


def size_bin(pixels) -> np.ndarray:
    """The SIZE_LABELS entry of each object pixel count (at 224 x 224)."""
    idx = np.digitize(np.asarray(pixels, float), SIZE_BINS[1:-1], right=False)
    return np.asarray(SIZE_LABELS, dtype=object)[idx]


def summarise(rows: pd.DataFrame, by: str | None = None) -> pd.DataFrame:
    """Means of iou, precision, recall, missed (%), missed_object (%) and false_alarm (%) over visible /
    absent pairs, with the pair counts; one row per value of ``by`` (a column of ``rows``) plus "all"."""
    def one(df: pd.DataFrame) -> dict:
        vis = df[df["true"] > 0]
        absent = df[df["true"] == 0]
        return {
            "pairs": len(vis), "mean_iou": vis["iou"].mean(), "precision": vis["precision"].mean(),
            "recall": vis["recall"].mean(), "miss_rate_pct": 100 * vis["missed"].mean(),
            "miss_object_pct": 100 * vis["missed_object"].mean(),
            "absent_pairs": len(absent), "false_alarm_pct": 100 * absent["false_alarm"].mean(),
        }
    out = []
    if by is not None:
        for key, df in rows.groupby(by, sort=False):
            out.append({by: key, **one(df)})
    out.append({**({by: "all"} if by else {}), **one(rows)})
    return pd.DataFrame(out)
