"""Reading the segmentation frames (:mod:`objdis.data.seg_frames` writes them) and turning them into the
conditional segmenter's training pairs: (scene, query, mask).

A *pair* is a frame and a category: positive when the category covers at least ``min_pixels`` pixels of
the frame (its mask is the target), negative when the category is absent (the target is empty: the
model must learn to say "not here"). Categories with 1..min_pixels-1 pixels are neither. The query is a
crop of that category's QUERY instances (the query bank), never the instance in the frame.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from objdis import manifests
from objdis.data.seg_frames import FORMAT, VERSION
from objdis.errors import DataError
from objdis.perception.scene_input import rgbd
from objdis.sim import objects as ob

COMMAND = "objdis gen-dataset dataset=seg"


@dataclass
class SegSplit:
    """One split's frames in memory: rgb (N, S, S, 3) uint8, or (N, S, S, 4) RGB-D when loaded with its depth
    (objdis.perception.scene_input), labels (N, S, S) uint8 (0 none, 1 + the category's index), and per frame its
    kitchen and the pixel count of each category in view."""

    name: str
    rgb: np.ndarray
    labels: np.ndarray
    kitchens: np.ndarray
    pixels: np.ndarray  # (N, 12) int: pixel count of each task category

    def __len__(self) -> int:
        return len(self.rgb)

    def mask(self, frame: int, category: str) -> np.ndarray:
        return self.labels[frame] == 1 + ob.CATEGORIES.index(category)

    def pairs(self, min_pixels: int = 1) -> list[tuple[int, int]]:
        """Every positive (frame, category index) with at least ``min_pixels`` pixels."""
        f, c = np.nonzero(self.pixels >= min_pixels)
        return list(zip(f.tolist(), c.tolist(), strict=True))


def read_manifest(root: str | Path) -> dict:
    return manifests.read_manifest(root, FORMAT, VERSION, "segmentation frames", COMMAND)


def load_split(root: str | Path, split: str, limit: int | None = None, verify: bool = True,
               depth: bool = False) -> SegSplit:
    """The frames of ``split`` (train | val | test), the first ``limit`` if given; DataError naming the
    file when a shard is missing or does not match the manifest. ``depth``: RGB-D frames, each frame's depth
    as a fourth channel (a dataset made with ``dataset.depth=true``; DataError for one without)."""
    root = Path(root)
    m = read_manifest(root)
    kitchens = m.get("splits", {}).get(split)
    if kitchens is None:
        raise DataError(f"{root}/manifest.json has no split {split!r}: regenerate with {COMMAND}")
    rgb, labels, kid, pixels = [], [], [], []
    n = 0
    for k in kitchens:
        if limit is not None and n >= limit:
            break
        npz, meta = root / "shards" / f"{k}.npz", root / "shards" / f"{k}.json"
        if not npz.is_file() or not meta.is_file():
            raise DataError(f"segmentation shard {npz} is missing: rerun {COMMAND} (it resumes)")
        raw = npz.read_bytes()
        if verify and hashlib.sha256(raw).hexdigest() != m["files"].get(f"shards/{k}.npz"):
            raise DataError(f"{npz} does not match {root}/manifest.json (changed or half-written): rerun {COMMAND}")
        d = json.loads(meta.read_text())
        with np.load(npz) as z:
            r, lab = z["rgb"], z["labels"]
            if depth:
                if "depth" not in z.files:
                    raise DataError(f"{root} has no depth (a segmenter with train_seg.depth_input reads it): "
                                    f"regenerate it with {COMMAND} dataset.depth=true")
                r = rgbd(r, z["depth"].astype(np.float32) / 1000.0)
        if len(r) != len(d["frames"]):
            raise DataError(f"{npz} holds {len(r)} frames, its index {len(d['frames'])}: rerun {COMMAND}")
        rgb.append(r)
        labels.append(lab)
        kid += [k] * len(r)
        pixels += [[f["pixels"].get(c, 0) for c in ob.CATEGORIES] for f in d["frames"]]
        n += len(r)
    if not rgb:
        raise DataError(f"split {split!r} of {root} has no frames: regenerate with {COMMAND}")
    rgb_a, lab_a = np.concatenate(rgb), np.concatenate(labels)
    pix = np.array(pixels, int).reshape(-1, len(ob.CATEGORIES))
    if limit is not None:
        rgb_a, lab_a, pix, kid = rgb_a[:limit], lab_a[:limit], pix[:limit], kid[:limit]
    return SegSplit(split, rgb_a, lab_a, np.array(kid, int), pix)


# --------------------------------------------------------------------------- training pairs
@dataclass(frozen=True)
class PairSampling:
    """How a frame becomes a training pair (the original: random crop and flip, no colour jitter)."""

    crop: int | None = None  # px side of a random square crop of the frame (None: the whole frame)
    target_crop_share: float = 0.8  # share of crops placed so they contain the target's centre
    negative_share: float = 0.2  # share of pairs whose category is absent from the frame
    min_pixels: int = 4  # a positive covers at least this many pixels (at the frame's size)
    query_size: int = 224  # px of the query image given to the query trunk
    hard_negative_share: float = 0.0  # share of negatives drawn among the absent categories that look like one in
    # view (CONFUSABLE; beyond the paper: a Pan query beside a Pot), where the frame has such a category


# Categories that look alike at the robot's distance (shape, colour or both): an absent one of these beside a
# present one is a hard negative.
CONFUSABLE = (("Pot", "Pan"), ("Mug", "Cup"), ("Apple", "Tomato"), ("Potato", "Bread"), ("Potato", "Egg"),
              ("Egg", "Apple"), ("SoapBottle", "Cup"), ("Spatula", "Pan"), ("Lettuce", "Apple"))


def confusable_with(present: np.ndarray) -> set[int]:
    """Indices of the categories CONFUSABLE with any of the ``present`` category indices."""
    names = {ob.CATEGORIES[int(c)] for c in present}
    out = set()
    for a, b in CONFUSABLE:
        if a in names:
            out.add(ob.CATEGORIES.index(b))
        if b in names:
            out.add(ob.CATEGORIES.index(a))
    return out


def _negatives(pix: np.ndarray, s: PairSampling, rng: np.random.Generator) -> tuple[list[int], list[int]]:
    """(the absent categories in random order, those of them confusable with one in view, in random order);
    the second is empty, and no draw is spent on it, when ``hard_negative_share`` is 0."""
    neg = [int(c) for c in rng.permutation(np.flatnonzero(pix == 0))]
    if not s.hard_negative_share:
        return neg, []
    hard = confusable_with(np.flatnonzero(pix > 0))
    return neg, [c for c in neg if c in hard]


def _pick_negative(neg: list[int], hard: list[int], s: PairSampling, rng: np.random.Generator) -> int:
    """Take one absent category out of ``neg`` (and ``hard``): a hard one with ``hard_negative_share``."""
    if hard and rng.random() < s.hard_negative_share:
        c = hard.pop()
        neg.remove(c)
    else:
        c = neg.pop()
        if c in hard:
            hard.remove(c)
    return c


def resize_query(query: np.ndarray, size: int) -> np.ndarray:
    if query.shape[0] == size:
        return query
    interp = cv2.INTER_AREA if query.shape[0] > size else cv2.INTER_LINEAR
    return cv2.resize(query, (size, size), interpolation=interp)


def draw_pair(split: SegSplit, frame: int, queries, s: PairSampling, rng: np.random.Generator
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    """(scene (c, c, 3) uint8, query (q, q, 3) uint8, target (c, c) uint8, category index) for one frame:
    a random positive of the frame (or, with ``negative_share`` or when it has none, an absent category),
    cropped and flipped at random."""
    pix = split.pixels[frame]
    pos = np.flatnonzero(pix >= s.min_pixels)
    neg = np.flatnonzero(pix == 0)
    if len(pos) and (not len(neg) or rng.random() >= s.negative_share):
        c = int(pos[rng.integers(len(pos))])
    elif len(neg) and s.hard_negative_share:
        negs, hard = _negatives(pix, s, rng)
        c = _pick_negative(negs, hard, s, rng)
    else:
        c = int(neg[rng.integers(len(neg))]) if len(neg) else int(rng.integers(len(ob.CATEGORIES)))
    rgb, (target,) = _crop_and_flip(split.rgb[frame], [(split.labels[frame] == c + 1).astype(np.uint8)], s, rng)
    return rgb, _query(queries, c, s, rng), target, c


def draw_pairs(split: SegSplit, frame: int, queries, s: PairSampling, rng: np.random.Generator, k: int
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """One frame with ``k`` queries (``train_seg.queries_per_scene``; not the original's, which draws one):
    (scene (c, c, 3), queries (k, q, q, 3), targets (k, c, c), category indices (k,)). Each slot is one of
    the frame's positives not drawn yet, or with ``negative_share`` (or when none is left) an absent category
    not drawn yet; the crop is placed on the first slot's object as :func:`draw_pair` places it. The same
    scene then has to give a different mask for each query: the query, not objectness, decides the mask."""
    pix = split.pixels[frame]
    pos = list(rng.permutation(np.flatnonzero(pix >= s.min_pixels)))
    neg, hard = _negatives(pix, s, rng)
    cats = []
    for _ in range(k):
        if pos and (not neg or rng.random() >= s.negative_share):
            cats.append(int(pos.pop()))
        elif neg:
            cats.append(_pick_negative(neg, hard, s, rng))
        else:  # every category drawn or in the 1..min_pixels-1 band: repeat one at random
            cats.append(int(rng.choice(cats)) if cats else int(rng.integers(len(ob.CATEGORIES))))
    masks = [(split.labels[frame] == c + 1).astype(np.uint8) for c in cats]
    rgb, targets = _crop_and_flip(split.rgb[frame], masks, s, rng)
    return (rgb, np.stack([_query(queries, c, s, rng) for c in cats]), np.stack(targets),
            np.array(cats, dtype=np.int64))


def _crop_and_flip(rgb: np.ndarray, targets: list[np.ndarray], s: PairSampling, rng: np.random.Generator
                   ) -> tuple[np.ndarray, list[np.ndarray]]:
    """The random crop (placed on targets[0]'s object with ``target_crop_share``) and horizontal flip,
    the same for the scene and every target."""
    size = rgb.shape[0]
    if s.crop is not None and s.crop < size:
        hi = size - s.crop
        ys, xs = np.nonzero(targets[0])
        if len(ys) and rng.random() < s.target_crop_share:
            k = int(rng.integers(len(ys)))
            y0 = int(np.clip(ys[k] - rng.integers(s.crop), 0, hi))
            x0 = int(np.clip(xs[k] - rng.integers(s.crop), 0, hi))
        else:
            y0, x0 = int(rng.integers(hi + 1)), int(rng.integers(hi + 1))
        rgb = rgb[y0:y0 + s.crop, x0:x0 + s.crop]
        targets = [t[y0:y0 + s.crop, x0:x0 + s.crop] for t in targets]
    if rng.random() < 0.5:
        rgb, targets = rgb[:, ::-1], [t[:, ::-1] for t in targets]
    return np.ascontiguousarray(rgb), [np.ascontiguousarray(t) for t in targets]


def _query(queries, c: int, s: PairSampling, rng: np.random.Generator) -> np.ndarray:
    """A query image of category ``c`` (one of its query instances), at ``query_size``, flipped at random."""
    query = resize_query(queries.sample(ob.CATEGORIES[c], rng), s.query_size)
    if rng.random() < 0.5:
        query = query[:, ::-1]
    return np.ascontiguousarray(query)
