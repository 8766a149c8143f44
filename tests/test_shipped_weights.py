"""Layer 1: the weights kept in git are the ones docs/results/<profile>/weights.json lists (size and sha256),
each behind a result of the current tables (objdis.experiments.agents.weights)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from objdis.experiments.agents import weights
from objdis.experiments.agents.settings import AgentRow, AgentsSettings

ROOT = Path(__file__).resolve().parents[1]
MANIFESTS = sorted((ROOT / "docs" / "results").glob(f"*/{weights.MANIFEST}"))


def test_every_results_folder_with_weights_has_a_manifest():
    with_weights = {p.parent for p in (ROOT / "docs" / "results").glob(f"*/*{weights.SUFFIX}")}
    assert with_weights, "docs/results holds no weights"
    assert with_weights == {m.parent for m in MANIFESTS}


@pytest.mark.parametrize("path", MANIFESTS, ids=[m.parent.name for m in MANIFESTS])
def test_the_weights_in_git_are_the_listed_ones_and_each_is_behind_a_result(path):
    assert weights.mismatches(path) == [], "rewrite it: objdis agents table (after shipping)"
    d = weights.read(path)
    assert d["unneeded"] == [] and all(f["behind"] for f in d["files"])
    assert d["total_bytes"] == sum(f["bytes"] for f in d["files"])


def _settings(tmp_path) -> AgentsSettings:
    rows = {"a-bc": AgentRow(train=("model=mdm",)), "a": AgentRow(train=("model=mdm",), after="a-bc"),
            "expert": AgentRow(policy="expert")}
    return AgentsSettings(ship_dir=str(tmp_path), rows=rows, segmenter=str(tmp_path / "segmenter.pt"))


def test_the_manifest_lists_what_each_file_is_behind_and_catches_a_changed_or_unlisted_file(tmp_path):
    for name, size in (("a-bc.pt", 10), ("a.pt", 20), ("segmenter.pt", 30), ("old.pt", 5)):
        (tmp_path / name).write_bytes(bytes(range(size)))
    m = weights.manifest(_settings(tmp_path))
    by_file = {f["file"]: f for f in m["files"]}
    assert by_file["a-bc.pt"]["behind"] == ["row a-bc", "the start of row a"]
    assert by_file["segmenter.pt"]["behind"] == ["every row's query features"]
    assert m["unneeded"] == ["old.pt"] and m["total_bytes"] == 65 and m["limit_bytes"] == weights.LIMIT_BYTES
    path = tmp_path / weights.MANIFEST
    path.write_text(json.dumps(m))
    assert weights.mismatches(path) == []
    (tmp_path / "a.pt").write_bytes(bytes(reversed(range(20))))  # same size, other bytes
    (tmp_path / "new.pt").write_bytes(b"x")
    (tmp_path / "old.pt").unlink()
    assert weights.mismatches(path) == ["a.pt: its sha256 is not the listed one", "old.pt: listed but missing",
                                        "new.pt: not listed"]
    path.write_text("{}")
    with pytest.raises(ValueError, match="objdis agents table"):
        weights.mismatches(path)
