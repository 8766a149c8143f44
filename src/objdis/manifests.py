"""Reading a generated folder's ``manifest.json``: present, valid JSON, of the expected format and version,
or one DataError saying which and the command that makes it again. (The task dataset's reader,
objdis.task.dataset, checks its fields too and words its own messages.)"""

from __future__ import annotations

import json
from pathlib import Path

from objdis.errors import DataError


def read_manifest(root: str | Path, fmt: str, version: int, what: str, command: str) -> dict:
    """The manifest of the folder ``root`` holding ``what`` (e.g. "query images"), made by ``command``."""
    root = Path(root)
    path = root / "manifest.json"
    if not path.is_file():
        raise DataError(f"no {what} at {root} ({path} is missing): create them with {command}")
    try:
        m = json.loads(path.read_text())
    except json.JSONDecodeError as e:
        raise DataError(f"{path} is not valid JSON ({e}): regenerate with {command}") from None
    if not isinstance(m, dict) or m.get("format") != fmt:
        raise DataError(f"{path} is not an {fmt!r} manifest: regenerate with {command}")
    if m.get("version") != version:
        raise DataError(f"{what} at {root} are version {m.get('version')}, this objdis reads {version}: "
                        f"regenerate with {command}")
    return m
