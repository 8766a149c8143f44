"""The query-feature table: the frozen 512-d feature of every image of the query bank, computed once.

The policy reads the query image as a frozen ResNet18 feature (layer4 + average pooling, the original).
Its extractor here is never a hub download:

| extractor  | what                                                                                   |
|------------|----------------------------------------------------------------------------------------|
| segmenter  | the query trunk of the trained conditional segmenter (``segmenter.checkpoint``): the   |
|            | default, the one trunk in this project that has learnt what the query images show      |
| random     | a ResNet18 initialised from a fixed seed and never trained (tests, and the control     |
|            | that asks how much the trained trunk adds)                                             |
| table      | a table file written before (``policy.query_table``: a cached ``<tag>.pt``, e.g. the   |
|            | shipped docs/results/cpu/query-features.pt): the same features without the segmenter   |
|            | file they came from (the table keeps that file's tag; its bank must be this one)       |

Row i is the bank's image i in its manifest's order (`QueryBank.entries`); the env tells which row an
episode drew (`ObjDisEnv.query_rows`). The table is cached beside the query images as
``<queries>/features/<tag>.pt`` (tag: the extractor and, for the segmenter, the first 12 hex digits of its
file's sha256) and copied into every policy's weights, so evaluating a trained policy needs only its
checkpoint and the query bank it was trained with (checked by the bank's fingerprint).
"""

from __future__ import annotations

import hashlib
import io
from pathlib import Path

import numpy as np
import torch

from objdis.perception.resnet import ResNet18, normalise
from objdis.perception.seg_data import resize_query
from objdis.runs import atomic_write_bytes
from objdis.task.queries import QueryBank

FORMAT = "objdis-query-features"
VERSION = 1
EXTRACTORS = ("segmenter", "random", "table")
RANDOM_SEED = 0
FEATURE_SIZE = 224  # px the random trunk reads the query images at (the segmenter: its own query size)


def file_digest(path: str | Path, n: int = 12) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()[:n]


def bank_fingerprint(bank: QueryBank) -> str:
    """A digest of the bank's rows (category and file of each, in order): a table fits one bank."""
    text = "\n".join(f"{c}/{bank.files[c][k]}" for c, k in bank.entries())
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def extractor_tag(extractor: str, segmenter_checkpoint: str | None) -> str:
    if extractor == "random":
        return f"random-seed{RANDOM_SEED}"
    if segmenter_checkpoint is None or not Path(segmenter_checkpoint).is_file():
        raise FileNotFoundError(f"the query features come from the segmenter's query trunk, and "
                                f"{segmenter_checkpoint} does not exist: train it (objdis train-seg) or use "
                                "policy.query_extractor=random")
    return f"segmenter-{file_digest(segmenter_checkpoint)}"


def _trunk(extractor: str, segmenter_checkpoint: str | None) -> tuple[ResNet18, int]:
    if extractor == "random":
        with torch.random.fork_rng():
            torch.manual_seed(RANDOM_SEED)
            trunk = ResNet18()
        return trunk.eval(), FEATURE_SIZE
    from objdis.perception.seg_model import load

    model, header = load(segmenter_checkpoint)
    if model.condition != "query":
        raise ValueError(f"{segmenter_checkpoint} is a category model (no query trunk): the policy's query features "
                         "come from a conditional segmenter's; set segmenter.checkpoint to one")
    return model.query.eval(), int(header["query_size"])


@torch.no_grad()
def compute_table(bank: QueryBank, extractor: str, segmenter_checkpoint: str | None = None,
                  batch: int = 16) -> torch.Tensor:
    """(rows, 512) float32 features of every image of ``bank``."""
    trunk, size = _trunk(extractor, segmenter_checkpoint)
    images = [resize_query(bank.image(c, k), size) for c, k in bank.entries()]
    out = [trunk.embedding(normalise(torch.from_numpy(np.stack(images[i:i + batch]))))
           for i in range(0, len(images), batch)]
    return torch.cat(out).float()


def table_path(queries_dir: str | Path, tag: str) -> Path:
    return Path(queries_dir) / "features" / f"{tag}.pt"


def read_table(path: str | Path, bank: QueryBank) -> dict:
    """A table file (``policy.query_table``) for ``bank``; FileNotFoundError / ValueError saying what to do when
    it is missing, no table, or of another bank."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"policy.query_table: {path} does not exist (a query-feature table: "
                                "<queries>/features/<tag>.pt, or docs/results/<profile>/query-features.pt)")
    try:
        d = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as e:  # noqa: BLE001 - a truncated or foreign file
        raise ValueError(f"policy.query_table: {path} is not a readable table ({type(e).__name__})") from None
    if not isinstance(d, dict) or d.get("format") != FORMAT or d.get("version") != VERSION:
        raise ValueError(f"policy.query_table: {path} is not an {FORMAT!r} version {VERSION} table")
    if d.get("bank") != bank_fingerprint(bank):
        raise ValueError(f"policy.query_table: {path} is the table of another query bank (fingerprint "
                         f"{d.get('bank')}, this bank's {bank_fingerprint(bank)}): use the bank it was made for, "
                         "or compute a table from its segmenter (policy.query_extractor=segmenter)")
    return {**d, "features": d["features"].float()}


def load_or_compute(queries_dir: str | Path, extractor: str, segmenter_checkpoint: str | None = None,
                    table: str | Path | None = None) -> dict:
    """The table for the bank at ``queries_dir``: read from its cache, or computed and cached (atomically);
    ``extractor="table"``: read from the file ``table``. Returns {"features": (rows, 512) tensor, "tag",
    "extractor", "bank": fingerprint, "rows"}."""
    if extractor not in EXTRACTORS:
        raise ValueError(f"unknown query extractor {extractor!r}; use {' or '.join(EXTRACTORS)}")
    bank = QueryBank(queries_dir)
    if extractor == "table":
        if table is None:
            raise FileNotFoundError("policy.query_extractor=table reads policy.query_table: set it to a table file")
        return read_table(table, bank)
    tag = extractor_tag(extractor, segmenter_checkpoint)
    fp = bank_fingerprint(bank)
    path = table_path(queries_dir, tag)
    if path.is_file():
        try:
            d = torch.load(path, map_location="cpu", weights_only=True)
            if d.get("format") == FORMAT and d.get("version") == VERSION and d.get("bank") == fp:
                return {**d, "features": d["features"].float()}
        except Exception:  # noqa: BLE001 - a broken cache is recomputed
            pass
    feats = compute_table(bank, extractor, segmenter_checkpoint).half().float()  # as a cached read gives it
    d = {"format": FORMAT, "version": VERSION, "tag": tag, "extractor": extractor, "bank": fp,
         "rows": int(feats.shape[0]), "features": feats.half()}
    buf = io.BytesIO()
    torch.save(d, buf)
    atomic_write_bytes(path, buf.getvalue())
    return {**d, "features": feats}
