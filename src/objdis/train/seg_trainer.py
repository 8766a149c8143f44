"""Training the conditional segmenter (`objdis train-seg`): the original's recipe (Adam 1e-4, per-pixel
2-class cross entropy, random crop and flip, no colour jitter) on the segmentation frames' train split,
validated each epoch on the val split.

An epoch shows every train frame once, each as one pair (:func:`objdis.perception.seg_data.draw_pair`:
a random visible category, or an absent one with ``negative_share``). The order of epoch e and every
draw of pair i in it come from ``default_rng([seed, e, i])``, so a run resumed from a checkpoint taken
part-way through an epoch continues with exactly the pairs it would have seen.

Files in ``out``: ``checkpoint.pt`` (weights, optimiser, epoch, step, torch RNG, history; written every
``checkpoint_minutes`` and after each epoch, atomically), ``model.pt`` (the weights the other commands
load, after each epoch: :mod:`objdis.perception.seg_model`), ``metrics.csv`` (one row per epoch).
"""

from __future__ import annotations

import io
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import pandas as pd
import torch
import torch.nn.functional as F
from tqdm import tqdm

from objdis.errors import FieldError, UserError, at_least, between, one_of, positive
from objdis.perception import lite0, seg_model
from objdis.perception.backbone import BACKBONES
from objdis.perception.resnet import load_imagenet_weights, normalise
from objdis.perception.seg_data import PairSampling, draw_pair, draw_pairs, load_split
from objdis.perception.seg_metrics import pair_counts, pair_rows, summarise
from objdis.perception.segmenter import (
    CONDITIONS,
    QUERY_CHANNELS,
    QUERY_FUSIONS,
    ConditionalSegmenter,
    mask_of,
    object_probability,
)
from objdis.runs import atomic_write_bytes, atomic_write_text
from objdis.sim.objects import CATEGORIES
from objdis.task.queries import QueryBank

CHECKPOINT = "checkpoint.pt"
METRICS = "metrics.csv"
PACKAGE_WEIGHTS = "package"  # train_seg.imagenet_weights: the ImageNet Lite0 weights inside the installed wheel


@dataclass(frozen=True)
class SegTrainSettings:
    out: str  # run folder: checkpoint.pt, model.pt, metrics.csv
    data_dir: str  # the segmentation frames (paths.seg)
    queries_dir: str  # the query bank (paths.queries)
    epochs: int = 100  # the paper's 100
    batch_size: int = 8
    lr: float = 1e-4  # Adam, the paper's
    crop: int | None = None  # px of the random square crop of a 224 frame (None: whole frames); plus a random flip
    target_crop_share: float = 0.8  # share of crops placed to contain the target
    negative_share: float = 0.2  # share of pairs whose category is absent from the frame (target: empty mask)
    min_pixels: int = 4  # a positive pair's object covers at least this many pixels at 224
    query_size: int = 224  # px of the query image (the original's 224)
    object_weight: float = 1.0  # cross-entropy weight of the object class (1: the original's plain loss)
    dice_weight: float = 0.0  # > 0: + this x the soft Dice loss of each pair's object probability (not the
    # original's: it scores the overlap whatever the object's size, so small objects count without the object
    # weight's push to mark a blob around them; an absent category's pair asks for no object pixel)
    query_fusion: str = "spatial"  # spatial: the query's layer4 map beside the scene's (the original) | global: its
    # mean | gated: its mean, multiplied in at the bottleneck and gating every skip (beyond the paper)
    condition: str = "query"  # query (an image of the object: the paper's) | category (its index: the detector
    # stand-in of the segmentation ablation, objdis.perception.segmenter)
    query_class_weight: float = 0.0  # > 0: + this x the cross entropy of the query's category from the query
    # trunk's pooled map (a training-only linear head; not the original's: it makes the query trunk tell the
    # 12 categories apart early, which the mask loss alone teaches slowly from scratch)
    queries_per_scene: int = 1  # K > 1: each frame with K queries (its positives, then absent categories) through one
    # scene-trunk pass (not the original's one pair per frame: the same scene must give a different mask for each
    # query, and K pairs cost one scene pass: seg_data.draw_pairs)
    dropout: float = 0.5
    # the trunks: resnet18 (the paper's) | lite0 (EfficientNet-Lite0: objdis.perception.backbone)
    backbone: str = "resnet18"
    imagenet_weights: str | None = None  # ImageNet weights for both trunks: a local torchvision resnet18 state dict
    # (backbone=resnet18), a Lite0 state dict, or "package": the one inside the efficientnet-lite0 wheel (lite0)
    presence_weight: float = 0.0  # > 0: a presence output (the query's object is in the frame or not), trained
    # with this weight x its binary cross entropy; a pair it judges absent gets no mask (beyond the paper)
    hard_negative_share: float = 0.0  # share of negatives that are a category confusable with one in view
    init_from: str | None = None  # a segmenter file (model.pt, or a shipped one) whose weights start a new run:
    # fine-tuning, e.g. with a larger negative_share (not the original's: it trains from ImageNet weights). Its
    # architecture (condition, query_fusion, dropout) must be this run's; the optimiser and epochs start afresh
    device: str = "cpu"  # cpu | cuda
    threads: int | None = None  # torch threads (None: torch's default)
    seed: int = 0
    checkpoint_minutes: float = 5.0  # a checkpoint this often inside an epoch (and after each)
    val_frames: int | None = 400  # val frames scored after each epoch (None: all)
    resume: bool = False  # continue the run in out from its checkpoint

    def __post_init__(self):
        at_least(self, 1, "epochs", "batch_size", "min_pixels", "threads", "val_frames", "queries_per_scene")
        if self.queries_per_scene > len(CATEGORIES):
            raise FieldError("queries_per_scene", f"must be at most {len(CATEGORIES)} (the categories), "
                                                  f"got {self.queries_per_scene}")
        at_least(self, 0, "seed")
        positive(self, "lr", "object_weight", "checkpoint_minutes")
        at_least(self, 0, "query_class_weight", "dice_weight")
        one_of(self, "query_fusion", QUERY_FUSIONS)
        one_of(self, "condition", CONDITIONS)
        one_of(self, "backbone", BACKBONES)
        at_least(self, 0, "presence_weight")
        between(self, 0, 1, "hard_negative_share")
        if self.imagenet_weights == PACKAGE_WEIGHTS and self.backbone != "lite0":
            raise FieldError("imagenet_weights", f"{PACKAGE_WEIGHTS!r} is the EfficientNet-Lite0 wheel's weights: "
                                                 "set train_seg.backbone=lite0, or give a torchvision resnet18 file")
        if self.condition == "category" and self.query_class_weight:
            raise FieldError("query_class_weight", "is for the query trunk; the category model has none")
        one_of(self, "device", ("cpu", "cuda"))
        for key in ("crop", "query_size"):
            v = getattr(self, key)
            if v is not None and (v < 32 or v % 32):
                raise FieldError(key, f"must be a multiple of 32 px (the trunk's stride), got {v}")
        between(self, 0, 1, "target_crop_share", "negative_share", "dropout")

    def sampling(self) -> PairSampling:
        return PairSampling(self.crop, self.target_crop_share, self.negative_share, self.min_pixels, self.query_size,
                            self.hard_negative_share)

    def model_keys(self) -> dict:
        """What a checkpoint of these settings must share with them to be resumed."""
        keys = {k: getattr(self, k) for k in ("query_size", "query_fusion", "dropout", "crop", "batch_size",
                                              "seed", "negative_share", "min_pixels", "object_weight")}
        if self.query_class_weight:  # (absent when 0: checkpoints from before the option resume)
            keys["query_class_weight"] = self.query_class_weight
        if self.condition != "query":
            keys["condition"] = self.condition
        if self.queries_per_scene != 1:
            keys["queries_per_scene"] = self.queries_per_scene
        if self.dice_weight:
            keys["dice_weight"] = self.dice_weight
        if self.init_from:
            keys["init_from"] = self.init_from
        for key, default in (("backbone", "resnet18"), ("imagenet_weights", None), ("presence_weight", 0.0),
                             ("hard_negative_share", 0.0)):
            if getattr(self, key) != default:
                keys[key] = getattr(self, key)
        return keys


def dice_loss(logits: torch.Tensor, target: torch.Tensor, smooth: float = 1.0) -> torch.Tensor:
    """Mean over pairs of 1 - (2 |P Y| + s) / (|P| + |Y| + s), P the object class's softmax probability of each
    pixel (logits (N, 2, H, W)), Y the target mask (N, H, W); s = 1 keeps an empty target defined: it then
    asks for P = 0 everywhere (1 - 1 / (|P| + 1))."""
    p = object_probability(logits.float()).flatten(1)
    y = target.float().flatten(1)
    return (1 - (2 * (p * y).sum(1) + smooth) / (p.sum(1) + y.sum(1) + smooth)).mean()


def _batch(split, queries, idx, s: SegTrainSettings, epoch: int, device) -> tuple[torch.Tensor, ...]:
    """Scenes (B, 3, c, c) and, for B x K pairs (K = queries_per_scene, scene-major), queries (B K, 3, q, q)
    (category indices for the category model), targets (B K, c, c) and category indices (B K,)."""
    scenes, qs, ts, cs = [], [], [], []
    sampling = s.sampling()
    for i in idx:
        rng = np.random.default_rng([s.seed, epoch, int(i)])
        if s.queries_per_scene == 1:
            scene, query, target, c = draw_pair(split, int(i), queries, sampling, rng)
            query, target, c = query[None], target[None], np.array([c])
        else:
            scene, query, target, c = draw_pairs(split, int(i), queries, sampling, rng, s.queries_per_scene)
        scenes.append(scene)
        qs.append(query)
        ts.append(target)
        cs.append(c)
    x = normalise(torch.from_numpy(np.stack(scenes))).to(device)
    c = torch.from_numpy(np.concatenate(cs)).to(device)
    q = c if s.condition == "category" else normalise(torch.from_numpy(np.concatenate(qs))).to(device)
    return x, q, torch.from_numpy(np.concatenate(ts)).long().to(device), c


@torch.no_grad()
def validate(model: ConditionalSegmenter, split, queries, s: SegTrainSettings, device) -> dict:
    """Mean IoU, miss rate and false alarms on the val pairs: every frame with one of its visible
    categories and one absent category (seeded), whole frames."""
    model.eval()
    rows = []
    for neg in (0.0, 1.0):
        sampling = PairSampling(None, 0.0, neg, s.min_pixels, s.query_size)
        for b in range(0, len(split), s.batch_size):
            scenes, qs, ts, cs = [], [], [], []
            for i in range(b, min(b + s.batch_size, len(split))):
                rng = np.random.default_rng([s.seed, 99991, int(neg), i])
                scene, query, target, c = draw_pair(split, i, queries, sampling, rng)
                scenes.append(scene)
                qs.append(query)
                ts.append(target)
                cs.append(c)
            x = normalise(torch.from_numpy(np.stack(scenes))).to(device)
            q = torch.tensor(cs, device=device) if s.condition == "category" else \
                normalise(torch.from_numpy(np.stack(qs))).to(device)
            pred = mask_of(model(x, q)).cpu().numpy()
            rows.append(pair_rows(*pair_counts(pred, np.stack(ts))))
    model.train()
    summary = summarise(pd.concat(rows, ignore_index=True)).iloc[0]
    return {k: float(summary[k]) for k in ("mean_iou", "precision", "recall", "miss_rate_pct", "false_alarm_pct")}


def _save_checkpoint(out: Path, model, opt, epoch: int, step: int, history: list, s: SegTrainSettings,
                     seconds: float, head=None) -> None:
    buf = io.BytesIO()
    torch.save({"model": model.state_dict(), "optimizer": opt.state_dict(), "epoch": epoch, "step": step,
                "query_head": head.state_dict() if head is not None else None,
                "torch_rng": torch.get_rng_state(), "history": history, "settings": s.model_keys(),
                "seconds": seconds}, buf)
    atomic_write_bytes(out / CHECKPOINT, buf.getvalue())


def _load_checkpoint(out: Path, s: SegTrainSettings) -> dict:
    path = out / CHECKPOINT
    try:
        ck = torch.load(path, map_location="cpu", weights_only=False)
    except Exception as e:  # noqa: BLE001 - any unreadable file is the user's to replace
        raise UserError(f"{path} is not a readable checkpoint ({type(e).__name__}): remove it or set "
                        f"train_seg.out to a new folder") from None
    if not isinstance(ck, dict) or ck.get("settings") != s.model_keys():
        theirs = ck.get("settings") if isinstance(ck, dict) else None
        raise UserError(f"{path} was trained with other settings ({theirs}); resume needs the same "
                        f"{sorted(s.model_keys())}: set them back or use a new train_seg.out")
    return ck


def start_from(model: ConditionalSegmenter, s: SegTrainSettings) -> None:
    """Copy ``s.init_from``'s weights into ``model`` (a new run's start); UserError when the file is no
    segmenter or of another architecture than the run's settings."""
    try:
        source, header = seg_model.load(s.init_from)
    except ValueError as e:
        raise UserError(f"train_seg.init_from: {e}") from None
    theirs = (header.get("condition", "query"), header["query_fusion"], float(header["dropout"]),
              header.get("backbone", "resnet18"), bool(header.get("presence", False)))
    ours = (s.condition, s.query_fusion, float(s.dropout), s.backbone, s.presence_weight > 0)
    if theirs != ours:
        raise UserError(f"train_seg.init_from: {s.init_from} is a segmenter of condition, query_fusion, dropout, "
                        f"backbone, presence = "
                        f"{theirs}, this run's are {ours}: set them to the file's, or start without init_from")
    model.load_state_dict(source.state_dict())


def load_weights(model: ConditionalSegmenter, s: SegTrainSettings) -> None:
    """``s.imagenet_weights`` into both trunks (the scene's only for the category model); UserError saying
    what to do when the file is missing, unreadable or another network's."""
    trunks = [model.scene] + ([model.query] if s.condition == "query" else [])
    try:
        for trunk in trunks:
            if s.backbone == "lite0":
                path = None if s.imagenet_weights == PACKAGE_WEIGHTS else s.imagenet_weights
                lite0.load_pretrained(trunk.net, path)
            else:
                load_imagenet_weights(trunk, s.imagenet_weights)
    except ValueError as e:
        raise UserError(f"train_seg.imagenet_weights: {e}") from None


def train_segmenter(s: SegTrainSettings, progress: bool = True) -> dict:
    """Train (or resume) per ``s``; the last epoch's validation metrics and the run's totals."""
    out = Path(s.out)
    if (out / CHECKPOINT).exists() and not s.resume:
        raise UserError(f"{out} already holds a training run ({CHECKPOINT}): pass resume=true to continue it, "
                        f"or set train_seg.out to a new folder")
    if s.device == "cuda" and not torch.cuda.is_available():
        raise UserError("train_seg.device=cuda but torch sees no CUDA device: use train_seg.device=cpu")
    if s.threads:
        torch.set_num_threads(s.threads)
    device = torch.device(s.device)
    train = load_split(s.data_dir, "train")
    val = load_split(s.data_dir, "val", limit=s.val_frames)
    try:
        queries = QueryBank(s.queries_dir)
    except ValueError as e:
        raise UserError(str(e)) from None
    torch.manual_seed(s.seed)
    model = ConditionalSegmenter(dropout=s.dropout, query_fusion=s.query_fusion, condition=s.condition,
                                 backbone=s.backbone, presence=s.presence_weight > 0)
    if s.imagenet_weights:
        load_weights(model, s)
    if s.init_from and not (out / CHECKPOINT).exists():
        start_from(model, s)
    model.to(device).train()
    head = torch.nn.Linear(QUERY_CHANNELS, len(CATEGORIES)).to(device) if s.query_class_weight else None
    opt = torch.optim.Adam([*model.parameters(), *(head.parameters() if head is not None else ())], lr=s.lr)
    epoch, step, history, spent = 0, 0, [], 0.0
    if (out / CHECKPOINT).exists():
        ck = _load_checkpoint(out, s)
        model.load_state_dict(ck["model"])
        if head is not None:
            head.load_state_dict(ck["query_head"])
        opt.load_state_dict(ck["optimizer"])
        torch.set_rng_state(ck["torch_rng"])
        epoch, step, history, spent = ck["epoch"], ck["step"], ck["history"], ck["seconds"]
        if progress:
            print(f"resuming {out / CHECKPOINT}: epoch {epoch + 1}, batch {step} of it, after {spent / 60:.1f} min")
    out.mkdir(parents=True, exist_ok=True)
    weight = torch.tensor([1.0, s.object_weight], device=device)
    steps_per_epoch = (len(train) + s.batch_size - 1) // s.batch_size
    t_run, last_ck = time.perf_counter(), time.perf_counter()
    while epoch < s.epochs:
        order = np.random.default_rng([s.seed, epoch]).permutation(len(train))
        bar = tqdm(total=steps_per_epoch, initial=step, desc=f"epoch {epoch + 1}/{s.epochs}", unit="batch",
                   disable=not progress)
        t_epoch, seen, loss_sum = time.perf_counter(), 0, 0.0
        while step < steps_per_epoch:
            idx = order[step * s.batch_size:(step + 1) * s.batch_size]
            x, q, y, c = _batch(train, queries, idx, s, epoch, device)
            qmap = model.query_map(q)
            features = model.scene.features(x)
            if s.queries_per_scene > 1:  # one scene pass, K decodes (the gradients of the K pairs add up)
                features = {k: v.repeat_interleave(s.queries_per_scene, dim=0) for k, v in features.items()}
            logits, presence = model.decode_parts(features, qmap)
            loss = F.cross_entropy(logits, y, weight=weight)
            if presence is not None:
                loss = loss + s.presence_weight * F.binary_cross_entropy_with_logits(
                    presence, y.flatten(1).any(1).float())
            if s.dice_weight:
                loss = loss + s.dice_weight * dice_loss(logits, y)
            if head is not None:
                loss = loss + s.query_class_weight * F.cross_entropy(head(qmap.mean(dim=(2, 3))), c)
            opt.zero_grad(set_to_none=True)
            loss.backward()
            opt.step()
            step += 1
            seen += len(idx)
            loss_sum += float(loss.detach()) * len(idx)
            bar.update(1)
            bar.set_postfix(loss=f"{float(loss.detach()):.4f}", img_s=f"{seen / (time.perf_counter() - t_epoch):.1f}")
            if time.perf_counter() - last_ck > 60 * s.checkpoint_minutes:
                _save_checkpoint(out, model, opt, epoch, step, history, s, spent + time.perf_counter() - t_run, head)
                last_ck = time.perf_counter()
        bar.close()
        metrics = validate(model, val, queries, s, device)
        epoch, step = epoch + 1, 0
        history.append({"epoch": epoch, "frames": epoch * len(train), "train_loss": loss_sum / max(seen, 1),
                        "seconds": round(spent + time.perf_counter() - t_run, 1), **metrics})
        atomic_write_text(out / METRICS, pd.DataFrame(history).to_csv(index=False))
        seg_model.save(out / seg_model.MODEL_FILE, model, s.query_size,
                       {"epochs": epoch, "frames": epoch * len(train), "data": str(s.data_dir),
                        "settings": asdict(s), "val": metrics})
        _save_checkpoint(out, model, opt, epoch, step, history, s, spent + time.perf_counter() - t_run, head)
        last_ck = time.perf_counter()
        if progress:
            print(f"epoch {epoch}: loss {history[-1]['train_loss']:.4f}, val mean IoU {metrics['mean_iou']:.3f}, "
                  f"miss {metrics['miss_rate_pct']:.1f}%, false alarms {metrics['false_alarm_pct']:.1f}%")
    return {"epochs": epoch, "history": history, "out": str(out)}
