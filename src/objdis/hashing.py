"""File hashes: a file's full sha256, and the same once per file version (its size and mtime), for the callers
that hash the same policy or segmenter file many times (the run header at every checkpoint, the agents table
for every record it checks, the resumable evaluation's key). Imports nothing heavy: config-time code uses it."""

from __future__ import annotations

import functools
import hashlib
from pathlib import Path


def sha256_file(path: str | Path) -> str:
    """The file's sha256 (hex), read afresh."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def file_sha256(path: str | Path) -> str:
    """`sha256_file`, computed once per file version: a rewritten file (new size or mtime) is hashed again."""
    p = Path(path).resolve()
    st = p.stat()
    return _cached(str(p), st.st_size, st.st_mtime_ns)


@functools.lru_cache(maxsize=256)
def _cached(path: str, size: int, mtime_ns: int) -> str:
    return sha256_file(path)
