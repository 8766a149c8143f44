"""Run folders and atomic writes: nothing half-written is ever left behind."""

from __future__ import annotations

import os
import tempfile
import time
from pathlib import Path

from omegaconf import DictConfig

from objdis.config import to_yaml


def atomic_write_bytes(path: str | Path, data: bytes) -> Path:
    """Write to a temporary file beside `path`, then rename over it (atomic on POSIX)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        umask = os.umask(0)
        os.umask(umask)
        os.fchmod(fd, 0o666 & ~umask)  # what a plain open() would give, not mkstemp's 0600
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return path


def atomic_write_text(path: str | Path, text: str) -> Path:
    return atomic_write_bytes(path, text.encode())


def make_run_dir(cfg: DictConfig, command: str) -> Path:
    """outputs/<command>/<YYYYmmdd-HHMMSS>[-k]/ with the resolved config saved as config.yaml."""
    root = Path(cfg.out_dir) / command
    stamp = time.strftime("%Y%m%d-%H%M%S")
    run = root / stamp
    k = 1
    while run.exists():
        run = root / f"{stamp}-{k}"
        k += 1
    run.mkdir(parents=True)
    atomic_write_text(run / "config.yaml", to_yaml(cfg))
    return run
