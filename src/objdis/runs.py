"""Run folders and atomic writes: nothing half-written is ever left behind.

A command's outputs go to ``<out_dir>/<command>/<YYYYmmdd-HHMMSS>[-k]/`` with the resolved config as
``config.yaml``; ``<out_dir>/<command>/latest`` links to the newest run that finished. A run that
fails before writing anything but its config leaves no folder behind: :func:`run_folder` removes it
when its block raises. Commands that call :func:`make_run_dir` directly are finished by the CLI's
entry point (:func:`finish_open_runs`: ``latest`` on success, removal when empty), and any folder
still holding nothing but its config when the process exits is removed then.
"""

from __future__ import annotations

import atexit
import contextlib
import os
import shutil
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path

from omegaconf import DictConfig

from objdis.config import to_yaml
from objdis.errors import UserError

LATEST = "latest"
CONFIG_FILE = "config.yaml"
_OPEN: list[Path] = []  # run folders of this process not finished yet (by run_folder or finish_open_runs)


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
    """outputs/<command>/<YYYYmmdd-HHMMSS>[-k]/ with the resolved config saved as config.yaml.

    Prefer :func:`run_folder`, which also removes the folder of a run that fails before its first
    output and points ``latest`` at the run once it finishes."""
    out = Path(cfg.out_dir)
    if out.exists() and not out.is_dir():
        raise UserError(f"out_dir: {out} is a file, not a folder for run outputs")
    root = out / command
    stamp = time.strftime("%Y%m%d-%H%M%S")
    run = root / stamp
    k = 1
    while True:
        try:
            run.mkdir(parents=True)  # exist_ok=False: two runs started in the same second get -1, -2, ...
            break
        except FileExistsError:
            run = root / f"{stamp}-{k}"
            k += 1
    atomic_write_text(run / CONFIG_FILE, to_yaml(cfg))
    _OPEN.append(run)
    return run


def finish_open_runs(succeeded: bool) -> None:
    """Finish the run folders made by :func:`make_run_dir` that no :func:`run_folder` finished: point
    ``latest`` at each when the command ``succeeded``, and remove any that holds nothing but its config."""
    while _OPEN:
        run = _OPEN.pop()
        if not discard_if_empty(run) and succeeded:
            point_latest(run)


atexit.register(finish_open_runs, False)  # the net under library use: only removes empty folders


def point_latest(run: Path) -> Path:
    """Make ``<run's parent>/latest`` a relative symlink to ``run``, replaced atomically."""
    link = run.parent / LATEST
    tmp = run.parent / f".{LATEST}.{os.getpid()}.tmp"
    if tmp.is_symlink() or tmp.exists():
        tmp.unlink()
    os.symlink(run.name, tmp)
    os.replace(tmp, link)
    return link


def discard_if_empty(run: Path) -> bool:
    """Remove ``run`` when it holds nothing but its config.yaml (and its command's folder when that is
    left empty); True when removed."""
    if run.is_dir() and {p.name for p in run.iterdir()} <= {CONFIG_FILE}:
        shutil.rmtree(run)
        with contextlib.suppress(OSError):  # not empty: other runs of the command
            run.parent.rmdir()
        return True
    return False


@contextlib.contextmanager
def run_folder(cfg: DictConfig, command: str) -> Iterator[Path]:
    """A new run folder for the ``with`` block (see :func:`make_run_dir`). When the block raises
    (a bug, Ctrl-C) before anything but config.yaml was written, the folder is removed; when it
    finishes, ``<command>/latest`` points at it."""
    run = make_run_dir(cfg, command)
    try:
        yield run
    except BaseException:
        discard_if_empty(run)
        raise
    finally:
        if run in _OPEN:
            _OPEN.remove(run)
    point_latest(run)
