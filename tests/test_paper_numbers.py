"""The paper's numbers in objdis.experiments.paper are the ones in ../shared/reference/paper-results.md."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from objdis.experiments import paper

RESULTS = Path(__file__).resolve().parents[2] / "shared" / "reference" / "paper-results.md"


def table(title: str) -> list[list[str]]:
    text = RESULTS.read_text()
    block = text.split(f"## {title}", 1)[1].split("\n## ", 1)[0]
    rows = [[c.strip() for c in line.strip().strip("|").split("|")] for line in block.splitlines()
            if line.startswith("|") and not line.startswith("|---")]
    return rows[1:]


@pytest.fixture(autouse=True)
def _needs_the_reference():
    if not RESULTS.is_file():  # CI checks the repository out beside ../shared; a user's clone may not be
        pytest.skip(f"{RESULTS} is not beside the repository")


def test_main_table_matches_the_reference():
    rows = table("Main results")
    assert len(rows) == 8
    for cells in rows:
        n = int(cells[0])
        assert [float(x) for x in cells[4:7]] == list(paper.MAIN[n][2:]), n
        assert paper.PAPER_NAMES[paper.MAIN[n][0]].replace("-", " ") == cells[1].replace("-", " ")
        assert paper.main_row(n)["SR"] == float(cells[5])
    with pytest.raises(KeyError):
        paper.main_row(9)


def test_other_tables_match_the_reference():
    depth = {r[0].split()[0]: r for r in table("Depth noise")}
    for model, name in (("mdm", "MDM"), ("locmdm", "Loc-MDM"), ("mvole", "m-VOLE")):
        values = [float(re.match(r"[\d.]+", c).group()) for c in depth[name][1:4]]
        drops = [float(re.search(r"\(([-\d.]+)%\)", c).group(1)) for c in depth[name][1:4]]
        assert (tuple(values), tuple(drops)) == paper.DEPTH_NOISE[model]
    zs = table("Zero-shot")
    names = {"Loc-MDM": "locmdm", "m-VOLE": "mvole"}
    for r in zs:
        key = (names[r[0]], "novel" if r[1] == "NovelObj" else "seen")
        assert tuple(float(x) for x in r[2:5]) == paper.ZERO_SHOT[key]
    for r in table("Reward ablation"):
        key = tuple(x == "yes" for x in r[:3])
        assert tuple(float(x) for x in r[3:6]) == paper.REWARD_ABLATION[key]
    seg = table("Segmentation ablation")
    assert tuple(float(x) for x in seg[0][1:4]) == paper.SEGMENTATION["detector"]
    assert tuple(float(x) for x in seg[1][1:4]) == paper.SEGMENTATION["conditional"]
