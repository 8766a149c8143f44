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
