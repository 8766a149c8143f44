"""Reading the query images: the :class:`QueryBank` an episode draws its source / destination
pictures from (the original draws one crop per role from ``query_images/<Category>/*.png``).
:mod:`objdis.data.queries` renders them.

Folder (format "objdis-queries", version 1): ``<Category>/<k>.png`` (RGB, k = 0..per_category-1) and
``manifest.json`` (format, version, settings, counts per category, and per image: file, category,
kitchen, instance, camera, the object's bounding box in the crop).
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from objdis.manifests import read_manifest
from objdis.sim import objects as ob

FORMAT = "objdis-queries"
VERSION = 1
COMMAND = "objdis gen-dataset dataset=queries"

class QueryBank:
    """The query crops of a folder: ``sample(category, rng)`` -> (size, size, 3) uint8 RGB."""

    def __init__(self, root: str | Path):
        self.root = Path(root)
        path = self.root / "manifest.json"
        m = read_manifest(self.root, FORMAT, VERSION, "query images", COMMAND)  # a DataError is a ValueError
        self.manifest = m
        self.files: dict[str, list[str]] = {}
        images = m.get("images")
        if not isinstance(images, list) or not all(
                isinstance(im, dict) and isinstance(im.get("category"), str) and isinstance(im.get("file"), str)
                for im in images):
            raise ValueError(f"{path}: 'images' must be a list of {{category, file, ...}} entries: "
                             f"regenerate with {COMMAND}")
        for im in images:
            self.files.setdefault(im["category"], []).append(im["file"])
        for fs in self.files.values():
            for f in fs:
                if not (self.root / f).is_file():
                    raise ValueError(f"query image {self.root / f} is missing: regenerate with {COMMAND}")
        self.categories = tuple(c for c in ob.CATEGORIES if c in self.files)
        # every image's place in the manifest's order: the row of a query-feature table (objdis.policy.query_features)
        order = {(im["category"], im["file"]): i for i, im in enumerate(images)}
        self.rows: dict[str, list[int]] = {c: [order[c, f] for f in fs] for c, fs in self.files.items()}
        self._cache: dict[tuple[str, int], np.ndarray] = {}

    def __len__(self) -> int:
        return sum(len(fs) for fs in self.files.values())

    def entries(self) -> list[tuple[str, int]]:
        """(category, k) of every image, in the manifest's order (row i of a feature table is entry i)."""
        rows = sorted((r, c, k) for c, rs in self.rows.items() for k, r in enumerate(rs))
        return [(c, k) for _, c, k in rows]

    def _check(self, category: str) -> None:
        if category not in self.files:
            raise ValueError(f"no query images of {category!r} at {self.root}; "
                             f"categories: {', '.join(self.categories)}")

    def image(self, category: str, k: int) -> np.ndarray:
        """Crop ``k`` of ``category`` (a fresh copy)."""
        self._check(category)
        key = (category, int(k))
        if key not in self._cache:
            bgr = cv2.imread(str(self.root / self.files[category][k]), cv2.IMREAD_COLOR)
            if bgr is None:
                path = self.root / self.files[category][k]
                raise ValueError(f"cannot read {path}: regenerate with {COMMAND}")
            self._cache[key] = np.ascontiguousarray(bgr[..., ::-1])
        return self._cache[key].copy()

    def sample(self, category: str, rng: np.random.Generator) -> np.ndarray:
        """One crop of ``category`` drawn uniformly with ``rng``."""
        return self.image(category, self.sample_index(category, rng))

    def sample_index(self, category: str, rng: np.random.Generator) -> int:
        """The k of one crop of ``category`` drawn uniformly with ``rng`` (``sample`` draws the same)."""
        self._check(category)
        return int(rng.integers(len(self.files[category])))

    def row(self, category: str, k: int) -> int:
        """Crop ``k`` of ``category``'s row in the manifest's order."""
        self._check(category)
        return self.rows[category][int(k)]
