"""The paper's detector input of the segmentation ablation: torchvision's Mask R-CNN, an optional extra.

torchvision does not import beside the CPU torch pinned here, so Mask R-CNN is an extra (``pip install
'objdis[maskrcnn]'`` where a torchvision matching the installed torch exists) and the built-in detector
stand-in is the category-conditioned segmenter (``segmenter_model=category``). Without torchvision a
command given a Mask R-CNN file says so in one line.

File (format "objdis-maskrcnn", version 1, made by :func:`pack`): a torch dict with ``labels`` (the category
of each class index from 1; objdis.sim.objects.CATEGORIES by default), ``state_dict`` (torchvision's
``maskrcnn_resnet50_fpn`` with ``num_classes = 1 + len(labels)``, e.g. fine-tuned on the seg frames with
torchvision's detection references), ``score_threshold`` (a detection counts from this score) and
``threshold`` (a pixel of a counted detection is in the mask from this mask probability).

:class:`MaskRCNNSegmenter` has the interface of objdis.perception.seg_model.Segmenter for a category
model: the mask of a category is the union of its detections' masks (a detector knows the categories at
training time, as the paper's did); ``segmenter.checkpoint`` names the file (conf/segmenter_model/maskrcnn.yaml).
"""

from __future__ import annotations

import io
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np
import torch

from objdis.runs import atomic_write_bytes

FORMAT = "objdis-maskrcnn"
VERSION = 1
INSTALL = ("pip install 'objdis[maskrcnn]' where a torchvision matching your torch exists (PyPI's does not "
           "import beside the pinned CPU torch); the built-in detector stand-in is segmenter_model=category")


def is_maskrcnn_file(path: str | Path) -> bool:
    """Whether ``path`` is an objdis Mask R-CNN file (read lazily: the weights are not loaded)."""
    try:
        d = torch.load(path, map_location="cpu", weights_only=False, mmap=True)
    except Exception:  # noqa: BLE001 - not a torch zip file: the segmenter's loader says what is wrong
        return False
    return isinstance(d, dict) and d.get("format") == FORMAT


def detection_builder() -> Callable:
    """torchvision's ``maskrcnn_resnet50_fpn``; ValueError with the way to install it when it does not import."""
    try:
        from torchvision.models.detection import maskrcnn_resnet50_fpn
    except Exception as e:  # noqa: BLE001 - ImportError, or torchvision's ops missing beside this torch
        raise ValueError(f"a Mask R-CNN segmenter needs torchvision, which does not import here "
                         f"({type(e).__name__}): {INSTALL}") from None
    return maskrcnn_resnet50_fpn


def pack(state_dict_path: str | Path, out: str | Path, labels: Sequence[str] | None = None,
         score_threshold: float = 0.5, threshold: float = 0.5) -> None:
    """Wrap a torchvision Mask R-CNN state dict (trained elsewhere) as an objdis Mask R-CNN file."""
    from objdis.sim.objects import CATEGORIES

    state = torch.load(state_dict_path, map_location="cpu", weights_only=True)
    buf = io.BytesIO()
    torch.save({"format": FORMAT, "version": VERSION, "labels": list(labels or CATEGORIES), "state_dict": state,
                "score_threshold": float(score_threshold), "threshold": float(threshold)}, buf)
    atomic_write_bytes(out, buf.getvalue())


def category_probability(detection: dict, label: int, score_threshold: float, shape: tuple[int, int]) -> np.ndarray:
    """(H, W) the highest mask probability of ``label``'s detections scoring >= score_threshold (0: none)."""
    keep = (detection["labels"] == label) & (detection["scores"] >= score_threshold)
    if not bool(keep.any()):
        return np.zeros(shape, np.float32)
    return detection["masks"][keep][:, 0].amax(0).float().cpu().numpy()


class MaskRCNNSegmenter:
    """Masks of categories from a Mask R-CNN (``model``: a torchvision-style detector, for tests)."""

    condition = "category"

    def __init__(self, path: str | Path | None, device: str = "cpu", threshold: float | None = None,
                 model: Callable | None = None, labels: Sequence[str] | None = None, score_threshold: float = 0.5):
        self.device = torch.device(device)
        if model is None:
            d = torch.load(path, map_location="cpu", weights_only=False)
            if d.get("version") != VERSION:
                raise ValueError(f"{path} is Mask R-CNN file version {d.get('version')}, this objdis reads {VERSION}")
            labels, score_threshold = d["labels"], d["score_threshold"]
            model = detection_builder()(weights=None, weights_backbone=None, num_classes=1 + len(labels))
            try:
                model.load_state_dict(d["state_dict"])
            except RuntimeError as e:
                raise ValueError(f"{path}: the weights do not fit Mask R-CNN with {len(labels)} classes "
                                 f"({str(e).splitlines()[0]})") from None
            threshold = d["threshold"] if threshold is None else threshold
            model = model.to(self.device).eval()
        from objdis.sim.objects import CATEGORIES

        self.model, self.labels = model, list(labels or CATEGORIES)
        self.score_threshold = float(score_threshold)
        self.threshold = float(0.5 if threshold is None else threshold)
        self.header = {"format": FORMAT, "labels": self.labels, "score_threshold": self.score_threshold,
                       "threshold": self.threshold, "trained": None}

    def category_map(self, categories: list[str]) -> torch.Tensor:
        """(B,) the detector's class index of each category (its 'map': what to keep of the detections)."""
        missing = [c for c in categories if c not in self.labels]
        if missing:
            raise ValueError(f"the Mask R-CNN was not trained on {missing[0]!r} (its labels: {', '.join(self.labels)})")
        return torch.tensor([1 + self.labels.index(c) for c in categories])

    def target_map(self, queries: np.ndarray, categories: list[str]) -> torch.Tensor:
        return self.category_map(categories)

    @torch.no_grad()
    def detect(self, frames: np.ndarray) -> list[dict]:
        x = [torch.from_numpy(np.ascontiguousarray(f)).permute(2, 0, 1).float().div(255).to(self.device)
             for f in frames]  # (torchvision's detectors normalise their input themselves)
        return self.model(x)

    def predict(self, frames: np.ndarray, *maps: torch.Tensor, roles: tuple[str, ...] | None = None) -> np.ndarray:
        """(B, R, H, W) bool masks of (B, H, W, 3) uint8 frames for R label maps (B,) each (``roles``: the maps'
        roles, as `Segmenter.predict` takes them; the detector keeps one threshold for all)."""
        shape = frames.shape[1:3]
        out = self.detect(frames)
        return np.stack([np.stack([category_probability(o, int(m[b]), self.score_threshold, shape) >= self.threshold
                                   for m in maps]) for b, o in enumerate(out)])

    def probabilities(self, frames: np.ndarray, maps: torch.Tensor) -> np.ndarray:
        """(B, H, W) float32 mask probabilities (for choosing a threshold)."""
        shape = frames.shape[1:3]
        return np.stack([category_probability(o, int(maps[b]), self.score_threshold, shape)
                         for b, o in enumerate(self.detect(frames))])
