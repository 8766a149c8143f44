"""The write side of the datasets: generators whose files :mod:`objdis.task` reads.

| module        | what                                                                              |
|---------------|-----------------------------------------------------------------------------------|
| ``tasks``     | the task dataset: kitchen files (in parallel), the fixed val/test sets, manifest  |
| ``placements``| one kitchen's reachable poses, start poses and placement pools (the checks)       |
| ``head_camera``| the head camera's geometry for many base poses at once, and what it can see       |
| ``grasp``     | a base pose and arm configuration that puts the magnet on an object               |
| ``queries``   | the query crops of each category's query instances                                |

Every stored number goes through :func:`r5`, so the files are byte-identical on any machine.
"""

from __future__ import annotations


def r5(x) -> float:
    """A float rounded to 5 decimals, -0.0 folded to 0.0 (stable JSON text)."""
    return round(float(x), 5) + 0.0
