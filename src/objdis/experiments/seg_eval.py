"""How good the trained segmenter is (`objdis eval-seg`), on two sets of frames:

1. **The segmentation split** (test by default): every frame with each task category in view (a
   positive pair, with a seeded query crop of the category's query instances) and one category absent
   from it (a negative pair: any predicted pixel is a false alarm).
2. **ObjDis test-episode frames**: the privileged expert runs the first ``episodes`` test tasks at 224;
   every step's gripper-free frame is scored for the current target (the source before pickup, the
   destination after) with the episode's query image, against the env's instance mask. The paper's
   "misses the object in 70.5% of frames where it is visible" is counted on frames where the target has
   at least ``min_pixels`` (20) pixels at 224 (the original's mask gate); all visible frames are kept.

Writes pairs_seg.csv and pairs_objdis.csv (one row per pair; a seg pair also lists the other categories in
view, ``in_view``), summary.csv (by set, category and size), false_alarms.csv (the seg split's absent pairs:
how often an absent query is marked, by what else is in view) and seg_eval.png.
"""

from __future__ import annotations

import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import pandas as pd
from tqdm import tqdm

from objdis.experiments.charts import caption, grouped_bars, side_by_side
from objdis.media import write_png
from objdis.perception.seg_data import load_split
from objdis.perception.seg_metrics import SIZE_LABELS, pair_counts, pair_rows, size_bin, summarise
from objdis.sim import objects as ob
from objdis.task.env import EnvConfig, ObjDisEnv
from objdis.task.policies import make_policy
from objdis.task.queries import QueryBank

QUERY_STREAM = 4242
IN_VIEW_SEP = "|"  # pairs_seg.csv's in_view: the other categories in view of the pair's frame, so joined
NOTHING, ANY = "(nothing)", "(any)"  # false_alarms.csv's in_view groups besides the categories
BATCH = 8
THRESHOLDS = (0.5, 0.6, 0.7, 0.8, 0.9, 0.95, 0.98, 0.99)
PRESENCE_THRESHOLDS = (0.5, 0.6, 0.7, 0.8, 0.9, 0.95, 0.98)  # a segmenter with a presence output: these too
MAX_FALSE_ALARM_PCT = 5.0  # the presence threshold: the lowest whose val false alarms are at most this


def split_pairs(data, seed: int) -> list[tuple[int, int]]:
    """(frame, category index): every category in view of each frame, and one absent one (seeded)."""
    pairs = []
    for f in range(len(data)):
        rng = np.random.default_rng([seed, QUERY_STREAM, f])
        present = np.flatnonzero(data.pixels[f] > 0)
        absent = np.flatnonzero(data.pixels[f] == 0)
        pairs += [(f, int(c)) for c in present]
        if len(absent):
            pairs.append((f, int(absent[rng.integers(len(absent))])))
    return pairs


def pair_batches(segmenter, data, bank, pairs, seed: int, desc: str, progress: bool, parts: bool = False):
    """(chunk, object probabilities (B, H, W), true masks (B, H, W)) per batch of pairs; with ``parts`` the
    second item is (ungated probabilities, presence probabilities or None): ``Segmenter.parts``."""
    for b in tqdm(range(0, len(pairs), BATCH), desc=desc, unit="batch", disable=not progress):
        chunk = pairs[b:b + BATCH]
        qs = np.stack([bank.sample(ob.CATEGORIES[c], np.random.default_rng([seed, QUERY_STREAM, f, c]))
                       for f, c in chunk])
        frames = data.rgb[[f for f, _ in chunk]]
        target = segmenter.target_map(qs, [ob.CATEGORIES[c] for _, c in chunk])
        prob = segmenter.parts(frames, target) if parts else segmenter.probabilities(frames, target)
        yield chunk, prob, np.stack([data.labels[f] == c + 1 for f, c in chunk])


def reads_depth(segmenter) -> bool:
    """Whether the segmenter reads each frame's depth (a depth input: its frames RGB-D)."""
    return bool(getattr(segmenter, "depth_input", False))


def has_presence(segmenter) -> bool:
    """Whether the segmenter's network has a presence output (a Mask R-CNN or an older file has none)."""
    return getattr(getattr(segmenter, "model", None), "presence", None) is not None


def choose_threshold(segmenter, root: str, queries_dir: str, frames: int | None, seed: int,
                     progress: bool = True) -> tuple[float, pd.DataFrame]:
    """The object-probability threshold with the best mean IoU on the val split's pairs (visible objects
    with >= 20 px), and the table of every threshold tried (THRESHOLDS). A segmenter with a presence output
    first gets its presence threshold (``segmenter.model.presence_threshold``, set here): the lowest of
    PRESENCE_THRESHOLDS whose val pairs give false alarms on at most MAX_FALSE_ALARM_PCT of the absent ones
    (else the one with the fewest), at the pixel threshold best for it; the table has one row per pair."""
    data = load_split(root, "val", limit=frames, depth=reads_depth(segmenter))
    bank = QueryBank(queries_dir)
    presence_grid = PRESENCE_THRESHOLDS if has_presence(segmenter) else (None,)
    counts = {(pt, t): [] for pt in presence_grid for t in THRESHOLDS}
    for _, (prob, presence), true in pair_batches(segmenter, data, bank, split_pairs(data, seed), seed,
                                              "seg val (threshold)", progress, parts=True):
        for pt, t in counts:
            pred = prob > t if pt is None else (prob > t) & (presence >= pt)[:, None, None]
            counts[(pt, t)].append(pair_rows(*pair_counts(pred, true)))
    rows = []
    for pt, t in counts:
        df = pd.concat(counts[(pt, t)], ignore_index=True)
        s = summarise(df[(df["true"] >= 20) | (df["true"] == 0)]).iloc[0]
        rows.append({"presence_threshold": pt, "threshold": t, "mean_iou": s["mean_iou"], "precision": s["precision"],
                     "recall": s["recall"], "miss_rate_pct": s["miss_rate_pct"],
                     "false_alarm_pct": s["false_alarm_pct"]})
    table = pd.DataFrame(rows)
    if presence_grid != (None,):
        best = table.loc[table.groupby("presence_threshold")["mean_iou"].idxmax()]
        ok = best[best["false_alarm_pct"] <= MAX_FALSE_ALARM_PCT]
        pick = ok.iloc[0] if len(ok) else best.loc[best["false_alarm_pct"].idxmin()]
        segmenter.model.presence_threshold = float(pick["presence_threshold"])
        return float(pick["threshold"]), table
    return float(table.loc[table["mean_iou"].idxmax(), "threshold"]), table.drop(columns="presence_threshold")


def score_split(segmenter, root: str, queries_dir: str, split: str, frames: int | None, seed: int,
                progress: bool = True) -> pd.DataFrame:
    """One row per (frame, category) pair of the split: positives for every category in view and one
    absent category per frame."""
    data = load_split(root, split, limit=frames, depth=reads_depth(segmenter))
    bank = QueryBank(queries_dir)
    rows = []
    pairs = split_pairs(data, seed)
    for chunk, prob, true in pair_batches(segmenter, data, bank, pairs, seed, f"seg {split}", progress):
        df = pair_rows(*pair_counts(prob > segmenter.threshold, true))
        df["frame"] = [f for f, _ in chunk]
        df["kitchen"] = data.kitchens[[f for f, _ in chunk]]
        df["category"] = [ob.CATEGORIES[c] for _, c in chunk]
        df["in_view"] = [IN_VIEW_SEP.join(ob.CATEGORIES[d] for d in np.flatnonzero(data.pixels[f] > 0) if d != c)
                         for f, c in chunk]
        rows.append(df)
    out = pd.concat(rows, ignore_index=True)
    out["size"] = size_bin(out["true"])
    out["set"] = f"seg-{split}"
    return out


def score_episodes(segmenter, env_cfg: EnvConfig, queries_dir: str, tasks, seed: int, min_pixels: int,
                   progress: bool = True) -> pd.DataFrame:
    """One row per step of the expert's episodes on ``tasks`` where the current target is visible."""
    from objdis.perception.stage import scene_frame, scene_sensors

    sensors = tuple(dict.fromkeys((*env_cfg.sensors, *scene_sensors(segmenter), "query_source", "query_destination",
                                   "source_mask", "destination_mask", "pickup")))
    env = ObjDisEnv(replace(env_cfg, width=224, height=224, sensors=sensors, queries_dir=queries_dir))
    policy = make_policy("expert", seed)
    rows = []
    try:
        for k, task in enumerate(tqdm(tasks, desc="objdis episodes", unit="episode", disable=not progress)):
            obs, info = env.reset(seed=seed + k, options={"task": task})
            policy.reset(env, obs, info)
            maps = [segmenter.target_map(obs[f"query_{r}"][None], [info[r]]) for r in ("source", "destination")]
            while True:
                role = 1 if int(obs["pickup"][0]) else 0
                true = obs[("source_mask", "destination_mask")[role]].astype(bool)
                if true.any():
                    pred = segmenter.predict(scene_frame(segmenter, obs)[None], maps[role])[0, 0]
                    df = pair_rows(*pair_counts(pred[None], true[None]))
                    df["episode"], df["step"] = k, int(info["step"])
                    df["category"] = info[("source", "destination")[role]]
                    df["role"] = ("source", "destination")[role]
                    rows.append(df)
                obs, _, term, trunc, info = env.step(policy.act(obs, info))
                if term or trunc:
                    break
    finally:
        env.close()
    out = pd.concat(rows, ignore_index=True) if rows else pair_rows([], [], [])
    out["size"] = size_bin(out["true"])
    out["gated"] = out["true"] >= min_pixels
    out["set"] = "objdis-test"
    return out


def false_alarms_by_context(seg_rows: pd.DataFrame) -> pd.DataFrame:
    """false_alarms.csv: over the absent pairs (the query's category not in view), the share with a predicted
    pixel (false_alarm_pct) for each query category and "all", by what is in view: NOTHING (no task category),
    ANY (one or more), and each category (the pairs whose frame shows it). A query marked more often beside
    one category than beside none is mistaken for it."""
    absent = seg_rows[seg_rows["true"] == 0]
    seen = absent["in_view"].fillna("").astype(str).map(lambda s: [c for c in s.split(IN_VIEW_SEP) if c])
    nothing = seen.map(len) == 0
    rows = []
    for query in [*ob.CATEGORIES, "all"]:
        mine = absent["category"] == query if query != "all" else np.ones(len(absent), bool)
        groups = [(NOTHING, mine & nothing), (ANY, mine & ~nothing)]
        groups += [(c, mine & seen.map(lambda v, c=c: c in v)) for c in ob.CATEGORIES if c != query]
        for name, sel in groups:
            n = int(sel.sum())
            rows.append({"query": query, "in_view": name, "pairs": n,
                         "false_alarm_pct": 100 * float(absent.loc[sel, "false_alarm"].mean()) if n else np.nan})
    return pd.DataFrame(rows)


def summary_table(seg_rows: pd.DataFrame, ep_rows: pd.DataFrame | None) -> pd.DataFrame:
    """summary.csv: for each set (the seg split; ObjDis frames >= min_pixels; all visible ObjDis frames),
    by category and by size, plus "all"."""
    parts = []
    sets = [(seg_rows["set"].iloc[0], seg_rows)]
    if ep_rows is not None and len(ep_rows):
        sets += [("objdis-test >=20px", ep_rows[ep_rows["gated"]]), ("objdis-test all visible", ep_rows)]
    for name, rows in sets:
        for by in ("category", "size"):
            t = summarise(rows, by).rename(columns={by: "group"})
            t.insert(0, "by", by)
            t.insert(0, "set", name)
            parts.append(t)
    out = pd.concat(parts, ignore_index=True)
    return out.drop_duplicates(subset=["set", "group"], keep="first")


def plot(summary: pd.DataFrame, path: Path, title: str) -> Path:
    """seg_eval.png: mean IoU and miss rate by category, the miss-object rate by object size; one bar per set."""
    sets = list(dict.fromkeys(summary["set"]))
    cats = list(ob.CATEGORIES) + ["all"]

    def series(groups, column):
        out = {}
        for name in sets:
            t = summary[summary["set"] == name].set_index("group")
            out[name] = [float(t[column].get(g, float("nan"))) for g in groups]
        return out

    panels = [
        grouped_bars("mean IoU, visible pairs", cats, series(cats, "mean_iou"), 1.0),
        grouped_bars("miss rate % (visible, no mask)", cats, series(cats, "miss_rate_pct"), 100.0,
                     reference=(70.5, "paper 70.5% (its ObjDis frames)")),
        grouped_bars("no predicted pixel on the object %, by px at 224", list(SIZE_LABELS),
                     series(list(SIZE_LABELS), "miss_object_pct"), 100.0, width=420),
    ]
    img = side_by_side(panels)
    write_png(path, np.concatenate([caption(title, img.shape[1]), img], 0))
    return path


def evaluate_segmenter(segmenter, run: Path, seg_root: str, queries_dir: str, split: str, frames: int | None,
                       env_cfg: EnvConfig | None, tasks, seed: int, min_pixels: int, progress: bool = True,
                       choose: bool = False, val_frames: int | None = None) -> dict:
    """Score both sets, write the CSVs and the plot into ``run``; the summary and the files. ``choose``:
    first pick the mask threshold on the val split (thresholds.csv) and use it."""
    t0 = time.perf_counter()
    files = []
    if choose:
        segmenter.threshold, table = choose_threshold(segmenter, seg_root, queries_dir, val_frames, seed, progress)
        table.to_csv(run / "thresholds.csv", index=False)
        files.append(run / "thresholds.csv")
    seg_rows = score_split(segmenter, seg_root, queries_dir, split, frames, seed, progress)
    seg_rows.to_csv(run / "pairs_seg.csv", index=False)
    files.append(run / "pairs_seg.csv")
    ep_rows = None
    if tasks:
        ep_rows = score_episodes(segmenter, env_cfg, queries_dir, tasks, seed, min_pixels, progress)
        ep_rows.to_csv(run / "pairs_objdis.csv", index=False)
        files.append(run / "pairs_objdis.csv")
    false_alarms_by_context(seg_rows).to_csv(run / "false_alarms.csv", index=False)
    files.append(run / "false_alarms.csv")
    summary = summary_table(seg_rows, ep_rows)
    summary.to_csv(run / "summary.csv", index=False)
    trained = segmenter.header.get("trained", {})
    trained = trained or {}
    title = (f"conditional segmenter ({trained.get('epochs', '?')} epochs, {trained.get('frames', '?')} frames, "
             f"mask threshold {segmenter.threshold:g}); paper: misses 70.5% of visible ObjDis frames")
    files += [run / "summary.csv", plot(summary, run / "seg_eval.png", title)]
    return {"summary": summary, "files": files, "seconds": time.perf_counter() - t0, "threshold": segmenter.threshold,
            "presence_threshold": segmenter.model.presence_threshold if has_presence(segmenter) else None}
