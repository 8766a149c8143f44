"""An evaluation's finished chunks kept on disk while it runs, so that an interrupted evaluation (a session's
end, Ctrl-C, SIGKILL) goes on where it stopped when the same command runs again.

A predicted-mask row's 300 test tasks take about 50 minutes on 2 cores; without this a cut at minute 45
would lose them all. The episode loop (`objdis.train.evaluate.evaluate_tasks`) splits the tasks into chunks
whose episodes and policy seed depend only on the chunk's index, so a chunk's rows from the interrupted run are
the rows this run would compute. Each finished chunk is written atomically to
``<command folder>/.partial/<key>/chunk-<i>.pkl``; the key is a hash of everything the rows depend on: the
env (its config and stack), the policy and the sha256 of its file, the segmenter file's sha256, the tasks,
the seed, the number of workers (the chunking), the random prefix and the source of the objdis package (a
code change starts afresh). The folder is removed once the run's files are written.
"""

from __future__ import annotations

import hashlib
import pickle
import shutil
from functools import lru_cache
from pathlib import Path

from objdis.hashing import file_sha256
from objdis.runs import atomic_write_bytes

PARTIAL = ".partial"


@lru_cache(maxsize=1)
def code_fingerprint() -> str:
    """sha256 of the objdis package's Python source (paths and contents)."""
    import objdis

    root = Path(objdis.__file__).parent
    h = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        h.update(str(path.relative_to(root)).encode() + b"\0" + path.read_bytes() + b"\0")
    return h.hexdigest()


def evaluation_key(env_config, policy, tasks, seed: int, workers: int, random_prefix: int) -> str | None:
    """The hash the chunks of this evaluation are kept under; None when some part has no stable text (an
    object printed by its address): then nothing is kept."""
    files = [file_sha256(p) if Path(p).is_file() else "missing"
             for p in (getattr(policy, "path", None),
                       getattr(getattr(env_config, "segmenter", None), "checkpoint", None))
             if p]
    text = repr((env_config, policy, [repr(t) for t in tasks], int(seed), int(workers), int(random_prefix),
                 files, code_fingerprint()))
    if " at 0x" in text:
        return None
    return hashlib.sha256(text.encode()).hexdigest()[:20]


class ChunkStore:
    """The finished chunks of one evaluation under ``folder``; with ``folder`` None it keeps nothing."""

    def __init__(self, folder: Path | None):
        self.folder = folder

    @classmethod
    def for_run(cls, run: Path, key: str | None) -> ChunkStore:
        """The store of the evaluation ``key`` beside the run folder ``run`` (in its command's folder)."""
        return cls(run.parent / PARTIAL / key if key else None)

    def load(self) -> dict[int, list]:
        """job index -> its (index, row) pairs, from the chunks a previous run of the same key finished (an
        unreadable one is left out: it runs again)."""
        out: dict[int, list] = {}
        if self.folder is None or not self.folder.is_dir():
            return out
        for path in sorted(self.folder.glob("chunk-*.pkl")):
            try:
                out[int(path.stem.split("-", 1)[1])] = pickle.loads(path.read_bytes())
            except Exception:  # noqa: BLE001 - a truncated or foreign file: that chunk runs again
                continue
        return out

    def put(self, index: int, pairs: list) -> None:
        if self.folder is not None:
            atomic_write_bytes(self.folder / f"chunk-{index:04d}.pkl", pickle.dumps(pairs))

    def clear(self) -> None:
        """Remove the chunks (the run's files are written), and ``.partial`` when left empty."""
        if self.folder is None or not self.folder.exists():
            return
        shutil.rmtree(self.folder)
        try:
            self.folder.parent.rmdir()
        except OSError:  # other evaluations' chunks
            pass
