"""A trained conditional segmenter on disk (``model.pt``) and in use: the predicted-mask input.

File (format "objdis-segmenter", version 1): a torch dict with the architecture keys (dropout, query_fusion,
condition, backbone, presence, similarity, depth_input; a file without the last four is a ResNet18 one without
presence output, similarity or depth input), the presence threshold, the query size it was trained with, the mask
threshold (None: 0.5, the argmax), ``state_dict`` (float32, or float16 when written with ``half=True``) and ``trained``
(epochs, frames, data, settings, validation metrics). A shipped file (:func:`ship`: fp16, the trunks' unused
ImageNet classifiers left out) lists what it left out in ``dropped``.

:class:`Segmenter` runs it: :meth:`query_map` once per episode and role (the query trunk), then
:meth:`predict` per step on a batch of gripper-free frames (the scene trunk and decoder), on the CPU or a
GPU, with the trunks' BatchNorm folded into their convolutions (objdis.perception.folding). Frames are
whatever size they come at (a multiple of 32; the env's 224); a segmenter with a depth input (``depth_input``)
takes each frame's depth too (``depth=``, metres; or RGB-D frames, objdis.perception.scene_input).
"""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np
import torch

from objdis.perception.backbone import unused_prefix
from objdis.perception.folding import fold_batchnorm
from objdis.perception.resnet import normalise
from objdis.perception.scene_input import rgbd, scene_tensor
from objdis.perception.seg_data import resize_query
from objdis.perception.segmenter import ConditionalSegmenter, mask_of, object_probability
from objdis.runs import atomic_write_bytes

FORMAT = "objdis-segmenter"
VERSION = 1
MODEL_FILE = "model.pt"  # a training run's last epoch
BEST_FILE = "best.pt"  # its epoch of the best val mean IoU (what eval-seg and the ship read when chosen)
COMMAND = "objdis train-seg"


def save(path: str | Path, model: ConditionalSegmenter, query_size: int, trained: dict, half: bool = False,
         threshold: float | None = None) -> None:
    """Write ``model`` atomically (float16 weights with ``half``; ``threshold``: the mask threshold its users
    apply, None: 0.5)."""
    state = {k: (v.half() if half and v.is_floating_point() else v).cpu() for k, v in model.state_dict().items()}
    fc = model.fuse[2]
    buf = io.BytesIO()
    torch.save({"format": FORMAT, "version": VERSION, "dropout": float(fc.p), "query_fusion": model.query_fusion,
                "condition": model.condition, "backbone": model.backbone, "presence": model.presence is not None,
                "similarity": bool(model.similarity), "depth_input": model.depth_input,
                "presence_threshold": float(model.presence_threshold),
                "query_size": int(query_size), "threshold": threshold, "state_dict": state, "trained": trained}, buf)
    atomic_write_bytes(path, buf.getvalue())


def set_threshold(path: str | Path, threshold: float, presence_threshold: float | None = None,
                  roles: dict[str, tuple[float | None, float]] | None = None) -> None:
    """Record the mask threshold (and the presence output's) in the model file (rewritten atomically): its
    later users apply them. ``roles``: (presence threshold, mask threshold) for a role's masks (the source's, the
    destination's in the perception stage), which then replace the file's pair for that role."""
    d = torch.load(path, map_location="cpu", weights_only=False)
    d["threshold"] = float(threshold)
    if presence_threshold is not None:
        d["presence_threshold"] = float(presence_threshold)
    if roles is not None:
        d["role_thresholds"] = {r: [None if pt is None else float(pt), float(t)] for r, (pt, t) in roles.items()}
    buf = io.BytesIO()
    torch.save(d, buf)
    atomic_write_bytes(path, buf.getvalue())


def unused_prefixes(model: ConditionalSegmenter) -> list[str]:
    """State-dict prefixes the segmenter never runs: each trunk's ImageNet classifier."""
    return [p for p in (unused_prefix(n, m) for n, m in model.named_children()) if p]


def ship(source: str | Path, target: str | Path) -> dict:
    """Write the model at ``source`` to ``target`` for the repository: fp16 weights, the unused ``fc`` layers
    left out (listed in ``dropped``), the header (threshold, training record) kept. Returns the header;
    ValueError when the file is no segmenter or has no threshold yet (eval-seg chooses it)."""
    model, header = load(source)
    if header.get("threshold") is None:
        raise ValueError(f"{source} has no mask threshold yet and the shipped file keeps it: choose one with "
                         "objdis eval-seg first (on the val split; it records it in the file)")
    dropped = unused_prefixes(model)
    state = {k: (v.half() if v.is_floating_point() else v).cpu() for k, v in model.state_dict().items()
             if not any(k.startswith(p) for p in dropped)}
    buf = io.BytesIO()
    torch.save({**header, "state_dict": state, "dropped": dropped, "shipped_from": str(source)}, buf)
    atomic_write_bytes(target, buf.getvalue())
    return header


def load(path: str | Path, device: str = "cpu") -> tuple[ConditionalSegmenter, dict]:
    """(model in eval mode on ``device``, the file's header); ValueError saying what is wrong and what to
    do when the file is missing or not a segmenter of this version."""
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"no segmentation model at {path}: train one with {COMMAND} (or set segmenter.checkpoint)")
    try:
        d = torch.load(path, map_location="cpu", weights_only=False)
    except Exception as e:  # noqa: BLE001 - a corrupt or foreign file
        raise ValueError(f"{path} is not a readable model file ({type(e).__name__}): retrain with {COMMAND}") from None
    if not isinstance(d, dict) or d.get("format") != FORMAT:
        raise ValueError(f"{path} is not an objdis segmentation model (a {FORMAT!r} file from {COMMAND})")
    if d.get("version") != VERSION:
        raise ValueError(f"{path} is segmentation model version {d.get('version')}, this objdis reads {VERSION}")
    model = ConditionalSegmenter(dropout=d["dropout"], query_fusion=d["query_fusion"],
                                 condition=d.get("condition", "query"), backbone=d.get("backbone", "resnet18"),
                                 presence=bool(d.get("presence", False)), similarity=bool(d.get("similarity", False)),
                                 depth_input=bool(d.get("depth_input", False)))
    model.presence_threshold = float(d.get("presence_threshold", 0.5))
    dropped = tuple(d.get("dropped", ()))  # a shipped file: these unused layers keep their fresh init
    try:
        missing, unexpected = model.load_state_dict(
            {k: v.float() if v.is_floating_point() else v for k, v in d["state_dict"].items()}, strict=not dropped)
    except RuntimeError as e:
        raise ValueError(f"{path}: the weights do not fit the segmenter ({str(e).splitlines()[0]})") from None
    absent = [k for k in missing if not k.startswith(dropped)]
    if unexpected or absent:
        raise ValueError(f"{path}: the weights do not fit the segmenter (missing {absent[:3]}, unexpected "
                         f"{unexpected[:3]}): retrain with {COMMAND}")
    header = {k: v for k, v in d.items() if k != "state_dict"}
    return model.to(device).eval(), header


class Segmenter:
    """Predicted masks from a trained model: query maps once per episode, masks per step, batched."""

    def __init__(self, path: str | Path | None, device: str = "cpu", query_size: int = 224,
                 query_fusion: str = "spatial", threshold: float | None = None, backbone: str = "resnet18",
                 presence: bool = False, depth_input: bool = False):
        """The model at ``path``; ``path=None``: a freshly initialised one (for timing: its speed does not
        depend on its weights). ``threshold``: the object probability a pixel needs (None: the file's
        ``threshold``, written by eval-seg's choice on the val split, else 0.5, the original's argmax)."""
        self.device = torch.device(device)
        if path is None:
            model = ConditionalSegmenter(query_fusion=query_fusion, backbone=backbone, presence=presence,
                                         depth_input=depth_input)
            model = model.to(self.device).eval()
            self.model, self.header = model, {"query_size": query_size, "query_fusion": query_fusion, "trained": None}
        else:
            self.model, self.header = load(path, device)
        fold_batchnorm(self.model)  # inference only: the trunks' BatchNorm inside their convolutions
        self.query_size = int(self.header["query_size"])
        self.condition = self.model.condition  # query (an image of the object) | category (its name)
        self.depth_input = self.model.depth_input  # its frames need their depth (the env's depth_gripper_free)
        self.threshold = float(threshold if threshold is not None else self.header.get("threshold") or 0.5)
        # per role (presence threshold, mask threshold) chosen on the robot's frames (mask_operating_point); an
        # explicit ``threshold`` overrides them all
        self.role_thresholds = {} if threshold is not None else dict(self.header.get("role_thresholds") or {})

    @torch.no_grad()
    def query_map(self, queries: np.ndarray) -> torch.Tensor:
        """(B, 512, h, w) query-trunk maps of (B, q, q, 3) uint8 query images (any q: resized)."""
        q = np.stack([resize_query(np.asarray(im), self.query_size) for im in queries])
        return self.model.query_map(normalise(torch.from_numpy(q)).to(self.device))

    @torch.no_grad()
    def category_map(self, categories: list[str]) -> torch.Tensor:
        """(B, 512, 1, 1) maps of the category model for category names."""
        from objdis.sim.objects import CATEGORIES

        index = torch.tensor([CATEGORIES.index(c) for c in categories], device=self.device)
        return self.model.query_map(index)

    def target_map(self, queries: np.ndarray, categories: list[str]) -> torch.Tensor:
        """The map of what to segment: the query images' (query model) or the categories' (category model)."""
        return self.category_map(categories) if self.condition == "category" else self.query_map(queries)

    def scenes(self, frames: np.ndarray, depth: np.ndarray | None = None) -> torch.Tensor:
        """The model's scene input of (B, H, W, 3) uint8 gripper-free frames and, for a model with a depth input,
        their depth (B, H, W[, 1]) in metres (or (B, H, W, 4) RGB-D frames, depth None); ValueError when the
        model needs depth and none came."""
        frames = np.asarray(frames)
        if self.depth_input and frames.shape[-1] == 3:
            if depth is None:
                raise ValueError("this segmenter reads each frame's depth (it was trained with "
                                 "train_seg.depth_input=true): give the frames' depth (the env's depth_gripper_free)")
            frames = rgbd(frames, depth)
        elif not self.depth_input:
            frames = frames[..., :3]
        return scene_tensor(torch.from_numpy(np.ascontiguousarray(frames))).to(self.device)

    @torch.no_grad()
    def predict(self, frames: np.ndarray, *query_maps: torch.Tensor, roles: tuple[str, ...] | None = None,
                depth: np.ndarray | None = None, exclusive: bool = False) -> np.ndarray:
        """(B, R, H, W) bool masks for (B, H, W, 3) uint8 gripper-free frames and R query maps (B, ...)
        each (e.g. source and destination): the scene trunk runs once per frame, the decoder per query.
        ``roles``: the maps' roles, each map's masks at its role's thresholds where the file records them.
        ``depth``: the frames' depth (m), for a segmenter with a depth input (:meth:`scenes`).
        ``exclusive``: a pixel marked for a query is kept only where that query's object probability is the
        highest of the queries' (:meth:`_exclusive`)."""
        f = self.model.scene_features(self.scenes(frames, depth))
        roles = roles or (None,) * len(query_maps)
        masks = np.stack([self._masks(f, q.to(self.device), *self.thresholds_of(r))
                          for q, r in zip(query_maps, roles, strict=True)], 1)
        return self._exclusive(f, query_maps, masks) if exclusive and len(query_maps) > 1 else masks

    def _exclusive(self, f: dict, query_maps: tuple, masks: np.ndarray) -> np.ndarray:
        """``masks`` (B, R, H, W) with each marked pixel kept only where its query scores it highest: the queries
        compete for the pixels (beyond the paper: a source query that marks the destination object, as an Apple
        query a Potato, loses it to the destination's own query). The probabilities are the decoder's before the
        presence output, so a query judged absent still claims what it scores higher; only frames with a mark
        are decoded again."""
        busy = np.nonzero(masks.reshape(len(masks), -1).any(axis=1))[0]
        if not len(busy):
            return masks
        idx = torch.as_tensor(busy, device=self.device)
        sub = {k: v[idx] for k, v in f.items()}
        probs = np.stack([object_probability(self.model.decode_parts(sub, q.to(self.device)[idx])[0]).cpu().numpy()
                          for q in query_maps], 1)
        masks[busy] &= probs >= probs.max(axis=1, keepdims=True)
        return masks

    def thresholds_of(self, role: str | None) -> tuple[float | None, float]:
        """(presence threshold, mask threshold) for ``role``'s masks: the role's recorded pair, else the file's."""
        if role in self.role_thresholds:
            pt, t = self.role_thresholds[role]
            return pt, float(t)
        return None, self.threshold

    def _masks(self, f: dict, q: torch.Tensor, presence_threshold: float | None = None,
               threshold: float | None = None) -> np.ndarray:
        """(B, H, W) bool masks of one role; with a presence output only the pairs judged present are
        decoded (the up-convolutions are most of the decoder's cost), the others get an empty mask.
        ``presence_threshold`` / ``threshold``: None, the model's and the segmenter's."""
        x, gate, presence = self.model.bottleneck(f, q)
        absent = (self.model.judged_absent(presence) if presence_threshold is None or presence is None
                  else torch.sigmoid(presence) < presence_threshold)
        threshold = self.threshold if threshold is None else threshold
        b, (h, w) = x.shape[0], f["conv1"].shape[-2:]
        out = np.zeros((b, 2 * h, 2 * w), bool)
        keep = torch.arange(b, device=x.device) if absent is None else torch.nonzero(~absent)[:, 0]
        if len(keep):
            sub = {k: v[keep] for k, v in f.items()}
            logits = self.model.upsample(x[keep], sub, None if gate is None else {k: g[keep] for k, g in gate.items()})
            out[keep.cpu().numpy()] = mask_of(logits, threshold).cpu().numpy()
        return out

    @torch.no_grad()
    def parts(self, frames: np.ndarray, query_maps: torch.Tensor, depth: np.ndarray | None = None
              ) -> tuple[np.ndarray, np.ndarray | None]:
        """((B, H, W) object probabilities not gated by presence, (B,) presence probabilities or None without a
        presence output): what choosing both thresholds needs."""
        f = self.model.scene_features(self.scenes(frames, depth))
        logits, presence = self.model.decode_parts(f, query_maps.to(self.device))
        return (object_probability(logits).cpu().numpy(),
                None if presence is None else torch.sigmoid(presence).cpu().numpy())

    @torch.no_grad()
    def probabilities(self, frames: np.ndarray, query_maps: torch.Tensor, depth: np.ndarray | None = None
                      ) -> np.ndarray:
        """(B, H, W) float32 object probabilities, 0 where the presence output judges the pair absent."""
        x = self.scenes(frames, depth)
        return object_probability(self.model(x, query_map=query_maps.to(self.device))).cpu().numpy()


def check_file(path: str | Path) -> None:
    """ValueError saying what to do when ``path`` is no segmenter this machine can run (missing; a Mask R-CNN
    without torchvision). Cheap: the weights are not loaded."""
    from objdis.perception import maskrcnn

    if not Path(path).is_file():
        raise ValueError(f"no segmentation model at {path}: train one with {COMMAND} (or set segmenter.checkpoint)")
    if maskrcnn.is_maskrcnn_file(path):
        maskrcnn.detection_builder()


def open_segmenter(path: str | Path, device: str = "cpu", threshold: float | None = None,
                   role_thresholds: tuple[tuple[str, float | None, float], ...] = ()):
    """The segmenter of a model file: a Mask R-CNN (objdis.perception.maskrcnn) or a trained conditional or
    category segmenter (:class:`Segmenter`); both give masks with the same interface. ``role_thresholds``:
    (role, presence, pixel) pairs that replace the file's for those roles (a trained segmenter only: ValueError
    for a Mask R-CNN file, which has no per-role pairs)."""
    from objdis.perception import maskrcnn

    if Path(path).is_file() and maskrcnn.is_maskrcnn_file(path):
        if role_thresholds:
            raise ValueError(f"{path} is a Mask R-CNN file: it has no per-role thresholds to override (drop "
                             "segmenter.source_thresholds / destination_thresholds)")
        return maskrcnn.MaskRCNNSegmenter(path, device, threshold)
    seg = Segmenter(path, device, threshold=threshold)
    for role, presence, pixel in role_thresholds:
        seg.role_thresholds[role] = [presence, pixel]
    return seg
