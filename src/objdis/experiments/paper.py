"""The paper's published numbers (Ehsani et al., m-VOLE), to put beside ours in every report.

Transcribed from ``../shared/reference/paper-results.md``: test split, unseen kitchens, 20M frames unless
noted; PU / SR / SRwD in percent. Keys are our names: a model (conf/model/) and its masks (gt | pred).
"""

from __future__ import annotations

METRICS = ("PU", "SR", "SRwD")

# Table "Quantitative Results": paper row -> (model, masks, PU, SR, SRwD). ArmPointNav reads the GT target
# vector; it sits among the GT-mask rows, as ours (which keeps the mask channel) does.
MAIN = {
    1: ("nomask", "pred", 0.0, 0.0, 0.0),
    2: ("mdm", "pred", 16.6, 1.62, 0.09),
    3: ("locmdm", "pred", 20.3, 3.24, 1.08),
    4: ("mvole", "pred", 38.7, 11.6, 4.59),
    5: ("mdm", "gt", 50.5, 17.1, 8.74),
    6: ("locmdm", "gt", 57.3, 21.6, 9.01),
    7: ("armpointnav", "gt", 76.6, 58.3, 28.5),
    8: ("mvole", "gt", 81.2, 59.6, 31.0),
}

PAPER_NAMES = {"nomask": "No Mask", "mdm": "MDM", "locmdm": "Loc-MDM", "mvole": "m-VOLE", "armpointnav": "ArmPointNav"}


def main_row(row: int) -> dict:
    """{"model", "masks", "PU", "SR", "SRwD"} of the main table's row 1..8."""
    if row not in MAIN:
        raise KeyError(f"the paper's main table has rows 1-8, not {row!r}")
    model, masks, *values = MAIN[row]
    return {"model": model, "masks": masks, **dict(zip(METRICS, values, strict=True))}

# Depth noise (Redwood), evaluated with noise, trained without: model -> (PU, SR, SRwD) with noise, and the
# relative drops the paper prints (percent). The paper's MDM and Loc-MDM rows are at 100M / 114M frames.
DEPTH_NOISE = {
    "mdm": ((20.5, 3.5, 2.07), (-40.0, -71.5, -72.6)),
    "locmdm": ((25.3, 4.05, 1.89), (-27.3, -64.8, -75.1)),
    "mvole": ((36.3, 6.13, 2.52), (-6.2, -47.7, -45.0)),
}

# Segmentation ablation (m-VOLE, predicted masks): policy input -> (PU, SR, SRwD)
SEGMENTATION = {"detector": (31.3, 8.7, 3.87), "conditional": (38.7, 11.6, 4.59)}

# Zero-shot: policies trained on Apple, Bread, Tomato, Lettuce, Pot, Mug; (model, object set) -> (PU, SR, SRwD)
ZERO_SHOT_TRAIN = ("Apple", "Bread", "Tomato", "Lettuce", "Pot", "Mug")
ZERO_SHOT = {
    ("locmdm", "novel"): (9.52, 0.9, 0.0),
    ("mvole", "novel"): (26.2, 5.24, 3.33),
    ("locmdm", "seen"): (29.3, 5.67, 2.33),
    ("mvole", "seen"): (49.3, 18.7, 10.7),
}

# Reward ablation (m-VOLE, GT mask): (exploration, arm control, object visibility) -> (PU, SR, SRwD)
REWARD_ABLATION = {
    (True, False, True): (0.9, 0.0, 0.0),
    (False, True, True): (47.8, 15.4, 5.86),
    (True, True, False): (79.4, 53.6, 30.1),
    (True, True, True): (81.2, 59.6, 31.0),
}

# Episode lengths: model -> (EpLen PU, EpLen success, SRwD)
EPISODE_LENGTHS = {"armpointnav": (46.3, 78.8, 28.5), "mvole": (49.3, 87.1, 31.0)}

# Qualitative numbers (percent)
QUALITATIVE = {"source_visible_frames": 43.9, "destination_visible_frames": 10.5, "segmenter_miss_rate": 70.5,
               "source_initially_visible": 13.9}
