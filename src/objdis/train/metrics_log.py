"""A training run's log: metrics.csv (one row per update, the columns fixed by the first row) and the same
scalars as TensorBoard event files under tb/ (x axis: frames). A resumed run keeps the rows up to its
checkpoint's update and drops the later ones, so no update is counted twice."""

from __future__ import annotations

import csv
import io
import math
from pathlib import Path

from objdis.runs import atomic_write_text


class MetricsLog:
    """metrics.csv (one row per update, columns fixed by the first row) and TensorBoard scalars."""

    def __init__(self, out: Path, resume_update: int | None):
        self.path = out / "metrics.csv"
        self.columns: list[str] | None = None
        if resume_update is not None and self.path.is_file():  # keep the rows up to the checkpoint
            with open(self.path, newline="") as f:
                rows = list(csv.DictReader(f))
            kept = [r for r in rows if int(r["update"]) <= resume_update]
            if rows:
                self.columns = list(rows[0].keys())
                buf = io.StringIO()
                w = csv.DictWriter(buf, self.columns)
                w.writeheader()
                w.writerows(kept)
                atomic_write_text(self.path, buf.getvalue())
        elif self.path.exists():
            self.path.unlink()
        self.tb = None
        try:
            from torch.utils.tensorboard import SummaryWriter

            self.tb = SummaryWriter(str(out / "tb"), purge_step=None if resume_update is None else resume_update + 1)
        except ImportError:  # tensorboard is a dependency; a stripped install still gets the CSV
            self.tb = None

    def write(self, row: dict) -> None:
        if self.columns is None:
            self.columns = list(row.keys())
            with open(self.path, "w", newline="") as f:
                csv.DictWriter(f, self.columns).writeheader()
        with open(self.path, "a", newline="") as f:
            csv.DictWriter(f, self.columns, extrasaction="ignore").writerow(row)
        if self.tb is not None:
            for k, v in row.items():
                if k not in ("update", "frames") and isinstance(v, int | float) and not math.isnan(v):
                    self.tb.add_scalar(k, v, row["frames"])

    def close(self) -> None:
        if self.tb is not None:
            self.tb.close()
