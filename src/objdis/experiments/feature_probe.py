"""How well a frozen trunk's features tell the 12 categories apart on this project's images, with no training:
the measurement that decides EfficientNet-Lite0's input normalisation.

    objdis diagnose feature-probe [frames=800] [min_pixels=150] [size=96] [segmenter=<model.pt>] [threads=2]
        [data=data/seg] [queries=data/queries]

Each category's mean feature over its query images (the query bank's crops) is its prototype; every object of
at least ``min_pixels`` pixels in a seg test frame is cropped (its mask's bounding box, 10% margin, square,
resized to ``size``) and labelled with the nearest prototype (cosine). Prints the accuracy (chance 1/12) of:

- ``lite0-tflite``: the shipped ImageNet Lite0, its head's 1280-d pooled feature, input (x - 127.5) / 128;
- ``lite0-imagenet``: the same weights given ImageNet mean/std input instead;
- ``lite0-random``: Lite0 with no pretrained weights (what the features owe to ImageNet);
- ``segmenter`` (with ``segmenter=<model.pt>``): a trained segmenter's query trunk, its 512-d embedding.

The normalisation whose features separate the categories better is the one the weights were trained with. The
command (objdis.cli.diagnose) reads its arguments and prints the lines of :func:`probe`.
"""

from __future__ import annotations

from collections.abc import Iterator

import cv2
import numpy as np
import torch

from objdis.perception import lite0
from objdis.perception.resnet import normalise
from objdis.perception.seg_data import load_split
from objdis.sim.objects import CATEGORIES
from objdis.task.queries import QueryBank


def crops(split, min_pixels: int, size: int) -> tuple[np.ndarray, np.ndarray]:
    """(N, size, size, 3) uint8 crops of every object with >= ``min_pixels`` pixels, and their category indices."""
    out, labels = [], []
    for f in range(len(split)):
        for c in np.flatnonzero(split.pixels[f] >= min_pixels):
            ys, xs = np.nonzero(split.labels[f] == c + 1)
            cy, cx = (ys.min() + ys.max()) / 2, (xs.min() + xs.max()) / 2
            half = max(ys.max() - ys.min(), xs.max() - xs.min()) * 0.55 + 2
            h, w = split.labels[f].shape
            y0, y1 = int(max(cy - half, 0)), int(min(cy + half, h))
            x0, x1 = int(max(cx - half, 0)), int(min(cx + half, w))
            out.append(cv2.resize(split.rgb[f][y0:y1, x0:x1], (size, size), interpolation=cv2.INTER_AREA))
            labels.append(int(c))
    return np.stack(out), np.array(labels)


@torch.no_grad()
def embed(fn, images: np.ndarray, batch: int = 64) -> torch.Tensor:
    feats = [fn(normalise(torch.from_numpy(images[i:i + batch]))) for i in range(0, len(images), batch)]
    return torch.nn.functional.normalize(torch.cat(feats), dim=1)


def accuracy(fn, queries: np.ndarray, query_labels: np.ndarray, objects: np.ndarray, labels: np.ndarray) -> float:
    q = embed(fn, queries)
    protos = torch.nn.functional.normalize(torch.stack([q[query_labels == c].mean(0) for c in range(len(CATEGORIES))]),
                                           dim=1)
    pred = (embed(fn, objects) @ protos.T).argmax(1).numpy()
    return float((pred == labels).mean())


def lite0_feature(model: lite0.EfficientNetLite0, tflite: bool):
    def fn(x: torch.Tensor) -> torch.Tensor:
        if not tflite:  # the ImageNet-normalised input fed as it is, bypassing the trunk's own mapping
            x = (x - model.input_shift) / model.input_scale
        return model.maps(x)["stride32"].mean(dim=(2, 3))
    return fn


def probe(frames: int = 800, min_pixels: int = 150, size: int = 96, data: str = "data/seg",
          queries: str = "data/queries", segmenter: str | None = None) -> Iterator[str]:
    """The probe's report, a line at a time: what was cropped, then each feature's nearest-prototype accuracy
    (each computed as its line is asked for). ``segmenter``: a trained model.pt whose query trunk is probed too."""
    split = load_split(data, "test", limit=frames)
    objects, labels = crops(split, min_pixels, size)
    bank = QueryBank(queries)
    entries = bank.entries()
    images = np.stack([cv2.resize(bank.image(c, k), (size, size), interpolation=cv2.INTER_AREA) for c, k in entries])
    query_labels = torch.tensor([CATEGORIES.index(c) for c, _ in entries])
    pretrained = lite0.EfficientNetLite0().eval()
    lite0.load_pretrained(pretrained)
    torch.manual_seed(0)
    probes = {"lite0-tflite": lite0_feature(pretrained, True), "lite0-imagenet": lite0_feature(pretrained, False),
              "lite0-random": lite0_feature(lite0.EfficientNetLite0().eval(), True)}
    if segmenter is not None:
        from objdis.perception.seg_model import load

        model, _ = load(segmenter)
        probes["segmenter"] = model.query.embedding
    yield (f"{len(objects)} object crops (>= {min_pixels} px) of {len(split)} seg test frames, {len(images)} query "
           f"images, {size} px; chance {1 / len(CATEGORIES):.1%}")
    for name, fn in probes.items():
        yield f"{name}: nearest-prototype accuracy {accuracy(fn, images, query_labels, objects, labels):.1%}"
