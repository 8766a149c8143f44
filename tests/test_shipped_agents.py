"""Slow: every policy shipped under docs/results/cpu/ loads and runs on a few test tasks; the shipped
segmenter loads and predicts (not slow).

Needs the full datasets (`make datasets`): the shipped policies carry the query-feature table of the
default query bank and refuse another. Run with `make test-slow`.
"""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import pytest

from objdis.cli.main import main

ROOT = Path(__file__).resolve().parents[1]
SHIPPED = sorted((ROOT / "docs" / "results" / "cpu").glob("*.pt"))
POLICIES = [p for p in SHIPPED if not p.name.startswith("segmenter")]


@pytest.mark.slow
def test_some_policy_is_shipped():
    assert POLICIES, "docs/results/cpu/ holds no policy: objdis agents run (make agents-cpu) ships them there"


@pytest.mark.slow
@pytest.mark.parametrize("policy", POLICIES, ids=[p.stem for p in POLICIES])
def test_shipped_policy_evaluates(policy, tmp_path):
    for needed in ("data/tasks/test.jsonl", "data/queries"):
        assert (ROOT / needed).exists(), f"{needed} is missing: run `make datasets` first"
    assert policy.stat().st_size <= 8 * 2**20, f"{policy.name} is over 8 MB"
    rc = main(["eval", f"checkpoint={policy}", "split=test", "episodes=3", "eval.subset_seed=0",
               "eval.workers=1", "env.max_steps=30", f"paths.data={ROOT / 'data'}", f"out_dir={tmp_path}",
               *masks_segmenter(policy)])
    assert rc == 0
    folders = list(tmp_path.glob("eval-*-test/latest"))
    assert len(folders) == 1
    eps = pd.read_csv(folders[0] / "episodes.csv")
    assert len(eps) == 3 and eps["ep_length"].between(1, 30).all()


def masks_segmenter(policy: Path) -> list[str]:
    """A predicted-mask policy's masks: the segmenter file its row was trained and evaluated with (the agents'
    mask_segmenter, else their segmenter), as `objdis agents` passes it."""
    from objdis.config import load_config
    from objdis.policy import checkpoint

    _, header = checkpoint.load(policy)
    if header["perception"]["masks"] != "predicted":
        return []
    a = load_config(["agents=cpu"]).agents
    return [f"segmenter.checkpoint={ROOT / (a.mask_segmenter or a.segmenter)}"]


SEGMENTERS = sorted((ROOT / "docs" / "results" / "cpu").glob("segmenter*.pt"))


@pytest.mark.parametrize("segmenter", SEGMENTERS, ids=[p.stem for p in SEGMENTERS])
def test_the_shipped_segmenters_load_with_their_threshold_and_predict(segmenter):
    """Not slow: no dataset needed. The files the cpu agents read (agents.segmenter: query features and masks;
    agents.mask_segmenter: the predicted-mask rows' masks; agents.category_segmenter: the segmentation table's
    detector, conditioned on the category's name), each at most 50 MB, the predicted-mask rows' at most 25."""
    import numpy as np

    from objdis.config import load_config
    from objdis.perception.seg_model import Segmenter

    assert segmenter.stat().st_size <= 50 * 2**20
    a = load_config(["agents=cpu"]).agents
    rel = str(segmenter.relative_to(ROOT))
    assert rel in (a.segmenter, a.mask_segmenter, a.category_segmenter)
    if rel == a.mask_segmenter:  # the Lite0 trunks in fp16 (17.5 MiB): room under docs/results' 200 MB cap
        assert segmenter.stat().st_size <= 25 * 2**20
    seg = Segmenter(segmenter)
    assert seg.header["dropped"] and seg.header["threshold"] == seg.threshold and seg.header["trained"]["epochs"] >= 1
    rng = np.random.default_rng(0)
    assert seg.condition == ("category" if rel == a.category_segmenter else "query")
    target = seg.target_map(rng.integers(0, 255, (1, 96, 96, 3), dtype=np.uint8), ["Apple"])
    masks = seg.predict(rng.integers(0, 255, (1, 224, 224, 3), dtype=np.uint8), target)
    assert masks.shape == (1, 1, 224, 224) and masks.dtype == bool
