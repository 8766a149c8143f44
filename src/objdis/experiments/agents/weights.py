"""The weights kept in git beside the table: ship_dir/weights.json lists every weight file of ship_dir (the rows'
fp16 policies and the shipped segmenters) with its size, its sha256 and the results it is behind, and the total
against the repository's cap (docs/results at HEAD <= 200 MB). `objdis agents table` rewrites it with the
table; tests/test_shipped_weights.py checks that the files in git are the ones it lists.

A weight file no table result needs any more leaves HEAD (git keeps it; the records keep its sha256).
"""

from __future__ import annotations

import json
from pathlib import Path

from objdis.experiments.agents.files import shipped
from objdis.experiments.agents.settings import AgentsSettings
from objdis.hashing import file_sha256

MANIFEST = "weights.json"
FORMAT, VERSION = "objdis-weights", 1
SUFFIX = ".pt"
LIMIT_BYTES = 200_000_000  # the cap on docs/results at HEAD, all profiles' weights and records together


def behind(s: AgentsSettings) -> dict[Path, list[str]]:
    """Each weight file the settings name and the results it is behind: a trained row's shipped policy (its
    row, and the rows that go on from it), the segmenters (every row's query features, the predicted-mask rows'
    masks, the segmentation table's category arm)."""
    out: dict[Path, list[str]] = {}

    def add(path: str | Path | None, what: str) -> None:
        if path:
            out.setdefault(Path(path), []).append(what)

    for name, row in s.rows.items():
        if row.policy is None:
            add(shipped(s, name), f"row {name}")
        if row.after:
            add(shipped(s, row.after), f"the start of row {name}")
    add(s.query_table, "every row's query features (the table)")
    add(s.segmenter, "every row's query features" if not s.query_table else "the agents' segmenter")
    add(s.mask_segmenter, "the predicted-mask rows' masks")
    add(s.category_segmenter, "the segmentation table's category arm")
    return out


def manifest(s: AgentsSettings) -> dict:
    """The manifest of ship_dir: every weight file there (named by the settings or not: one named by nothing is
    listed as behind nothing, for the next table to drop) with its bytes, sha256 and results."""
    root = Path(s.ship_dir)
    needs = {p.resolve(): what for p, what in behind(s).items()}
    files = []
    for path in sorted(root.glob(f"*{SUFFIX}")):
        files.append({"file": path.name, "bytes": path.stat().st_size, "sha256": file_sha256(path),
                      "behind": needs.get(path.resolve(), [])})
    total = sum(f["bytes"] for f in files)
    return {"format": FORMAT, "version": VERSION, "files": files, "total_bytes": total,
            "limit_bytes": LIMIT_BYTES, "unneeded": [f["file"] for f in files if not f["behind"]]}


def read(path: str | Path) -> dict:
    """A weights.json; ValueError saying what is wrong."""
    d = json.loads(Path(path).read_text())
    if not isinstance(d, dict) or d.get("format") != FORMAT or d.get("version") != VERSION:
        raise ValueError(f"{path} is not an {FORMAT!r} version {VERSION} manifest: rewrite it with objdis agents table")
    return d


def mismatches(path: str | Path) -> list[str]:
    """How ship_dir's weight files differ from its manifest at ``path``: a listed file missing or changed (size,
    sha256), a weight file not listed. Empty when they agree."""
    d = read(path)
    root = Path(path).parent
    listed = {f["file"]: f for f in d["files"]}
    problems = []
    for name, f in listed.items():
        p = root / name
        if not p.is_file():
            problems.append(f"{name}: listed but missing")
        elif p.stat().st_size != f["bytes"]:
            problems.append(f"{name}: {p.stat().st_size} bytes, listed as {f['bytes']}")
        elif file_sha256(p) != f["sha256"]:
            problems.append(f"{name}: its sha256 is not the listed one")
    problems += [f"{p.name}: not listed" for p in sorted(root.glob(f"*{SUFFIX}")) if p.name not in listed]
    return problems
