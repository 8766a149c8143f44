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
from dataclasses import asdict
from pathlib import Path

import numpy as np
import pandas as pd
import torch
import torch.nn.functional as F
from tqdm import tqdm

from objdis.errors import UserError
from objdis.perception import lite0, seg_model
from objdis.perception.resnet import load_imagenet_weights, normalise
from objdis.perception.scene_input import scene_tensor
from objdis.perception.seg_data import PairSampling, draw_pair, draw_pairs, load_split
from objdis.perception.seg_metrics import pair_counts, pair_rows, summarise
from objdis.perception.segmenter import (
    QUERY_CHANNELS,
    ConditionalSegmenter,
    mask_of,
    object_probability,
)
from objdis.runs import atomic_write_bytes, atomic_write_text
from objdis.sim.objects import CATEGORIES
from objdis.task.queries import QueryBank
from objdis.train.settings import PACKAGE_WEIGHTS, SegTrainSettings

CHECKPOINT = "checkpoint.pt"
METRICS = "metrics.csv"


def dice_loss(logits: torch.Tensor, target: torch.Tensor, smooth: float = 1.0) -> torch.Tensor:
    """Mean over pairs of 1 - (2 |P Y| + s) / (|P| + |Y| + s), P the object class's softmax probability of each
    pixel (logits (N, 2, H, W)), Y the target mask (N, H, W); s = 1 keeps an empty target defined: it then
    asks for P = 0 everywhere (1 - 1 / (|P| + 1))."""
    p = object_probability(logits.float()).flatten(1)
    y = target.float().flatten(1)
    return (1 - (2 * (p * y).sum(1) + smooth) / (p.sum(1) + y.sum(1) + smooth)).mean()


def _batch(split, queries, idx, s: SegTrainSettings, epoch: int, device) -> tuple[torch.Tensor, ...]:
    """Scenes (B, 3, c, c) ((B, 4, c, c) with the depth input) and, for B x K pairs (K = queries_per_scene,
    scene-major), queries (B K, 3, q, q) (category indices for the category model), targets (B K, c, c) and
    category indices (B K,)."""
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
    x = scene_tensor(torch.from_numpy(np.stack(scenes))).to(device)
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
            x = scene_tensor(torch.from_numpy(np.stack(scenes))).to(device)
            q = torch.tensor(cs, device=device) if s.condition == "category" else \
                normalise(torch.from_numpy(np.stack(qs))).to(device)
            pred = mask_of(model(x, q)).cpu().numpy()
            rows.append(pair_rows(*pair_counts(pred, np.stack(ts))))
    set_train_mode(model, s)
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
              header.get("backbone", "resnet18"), bool(header.get("presence", False)),
              bool(header.get("similarity", False)))
    ours = (s.condition, s.query_fusion, float(s.dropout), s.backbone, s.presence_weight > 0, s.query_similarity)
    if theirs != ours:
        raise UserError(f"train_seg.init_from: {s.init_from} is a segmenter of condition, query_fusion, dropout, "
                        f"backbone, presence, query_similarity = "
                        f"{theirs}, this run's are {ours}: set them to the file's, or start without init_from")
    if source.depth_input and not s.depth_input:
        raise UserError(f"train_seg.init_from: {s.init_from} reads depth (depth_input) and this run does not: set "
                        "train_seg.depth_input=true")
    missing, unexpected = model.load_state_dict(source.state_dict(), strict=False)
    if unexpected or any(not k.startswith("depth.") for k in missing):
        raise UserError(f"train_seg.init_from: {s.init_from}'s weights do not fit this run's segmenter "
                        f"(missing {missing[:3]}, unexpected {unexpected[:3]})")


def trunk_network(trunk: torch.nn.Module) -> torch.nn.Module:
    """The pretrained network of a trunk: Lite0's without its adapters, ResNet18 itself."""
    return getattr(trunk, "net", trunk)


def set_train_mode(model: ConditionalSegmenter, s: SegTrainSettings) -> None:
    """``model.train()``, except the frozen query network and, with ``frozen_bn``, the trunks' BatchNorm layers,
    which stay in eval mode (their running statistics fixed)."""
    model.train()
    if s.freeze_query_trunk:
        trunk_network(model.query).eval()
    if s.frozen_bn:
        for trunk in (model.scene, model.query):
            for m in trunk.modules():
                if isinstance(m, torch.nn.BatchNorm2d):
                    m.eval()


def param_groups(model: ConditionalSegmenter, head, s: SegTrainSettings) -> list[dict]:
    """Adam's parameter groups, in the order of :func:`group_scales`: the rest (decoder, adapters, query head) at
    lr, the trunks' pretrained networks at ``trunk_lr_scale`` x lr, the depth convolution at ``depth_lr_scale`` x
    lr (in the rest's group when 1); frozen parameters left out."""
    nets = {id(p) for t in (model.scene, model.query) for p in trunk_network(t).parameters()}
    rest = [*model.parameters(), *(head.parameters() if head is not None else ())]
    scales = group_scales(s)
    if len(scales) == 1:  # one group, as runs without the options have (their checkpoints resume)
        return [{"params": [p for p in rest if p.requires_grad]}]
    apart = {id(p) for p in model.depth.parameters()} if len(scales) == 3 and model.depth is not None else set()
    groups = [[p for p in rest if id(p) not in nets and id(p) not in apart and p.requires_grad],
              [p for p in rest if id(p) in nets and p.requires_grad],
              [p for p in rest if id(p) in apart and p.requires_grad]]
    return [{"params": params, "lr": s.lr * scale} for params, scale in zip(groups[:len(scales)], scales, strict=True)]


def group_scales(s: SegTrainSettings) -> list[float]:
    """Each of Adam's parameter groups' learning rate as a multiple of lr: [1] (one group), or the rest's, the
    trunks' and, with ``depth_lr_scale``, the depth convolution's."""
    if s.depth_lr_scale != 1.0:
        return [1.0, s.trunk_lr_scale, s.depth_lr_scale]
    return [1.0] if s.trunk_lr_scale == 1.0 else [1.0, s.trunk_lr_scale]


def set_epoch_lr(opt: torch.optim.Optimizer, s: SegTrainSettings, epoch: int) -> None:
    """Each parameter group's learning rate for 0-based ``epoch``: its base (lr times its group's scale,
    :func:`group_scales`) times lr_drop_factor once ``epoch`` reaches lr_drop_epoch."""
    drop = s.lr_drop_factor if s.lr_drop_epoch and epoch >= s.lr_drop_epoch else 1.0
    for group, scale in zip(opt.param_groups, group_scales(s), strict=True):
        group["lr"] = s.lr * scale * drop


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


def build_model(s: SegTrainSettings, out: Path, device) -> ConditionalSegmenter:
    """The run's network on ``device`` in training mode: its ImageNet weights or init_from's (a new run), the
    frozen query network and BatchNorm as ``s`` says."""
    model = ConditionalSegmenter(dropout=s.dropout, query_fusion=s.query_fusion, condition=s.condition,
                                 backbone=s.backbone, presence=s.presence_weight > 0, similarity=s.query_similarity,
                                 depth_input=s.depth_input)
    if s.imagenet_weights:
        load_weights(model, s)
    if s.init_from and not (out / CHECKPOINT).exists():
        start_from(model, s)
    model.to(device)
    if s.freeze_query_trunk:
        for param in trunk_network(model.query).parameters():
            param.requires_grad_(False)
    set_train_mode(model, s)
    return model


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
    train = load_split(s.data_dir, "train", depth=s.depth_input)
    val = load_split(s.data_dir, "val", limit=s.val_frames, depth=s.depth_input)
    try:
        queries = QueryBank(s.queries_dir)
    except ValueError as e:
        raise UserError(str(e)) from None
    torch.manual_seed(s.seed)
    model = build_model(s, out, device)
    head = torch.nn.Linear(QUERY_CHANNELS, len(CATEGORIES)).to(device) if s.query_class_weight else None
    opt = torch.optim.Adam(param_groups(model, head, s), lr=s.lr)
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
        set_epoch_lr(opt, s, epoch)
        order = np.random.default_rng([s.seed, epoch]).permutation(len(train))
        bar = tqdm(total=steps_per_epoch, initial=step, desc=f"epoch {epoch + 1}/{s.epochs}", unit="batch",
                   disable=not progress)
        t_epoch, seen, loss_sum = time.perf_counter(), 0, 0.0
        while step < steps_per_epoch:
            idx = order[step * s.batch_size:(step + 1) * s.batch_size]
            x, q, y, c = _batch(train, queries, idx, s, epoch, device)
            qmap = model.query_map(q)
            features = model.scene_features(x)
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
                loss = loss + s.query_class_weight * F.cross_entropy(head(qmap[:, :QUERY_CHANNELS].mean(dim=(2, 3))), c)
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
        trained = {"epochs": epoch, "frames": epoch * len(train), "data": str(s.data_dir), "settings": asdict(s),
                   "val": metrics}
        seg_model.save(out / seg_model.MODEL_FILE, model, s.query_size, trained)
        if metrics["mean_iou"] >= max(h["mean_iou"] for h in history):  # the best epoch's model so far, kept
            seg_model.save(out / seg_model.BEST_FILE, model, s.query_size, trained)
        _save_checkpoint(out, model, opt, epoch, step, history, s, spent + time.perf_counter() - t_run, head)
        last_ck = time.perf_counter()
        if progress:
            print(f"epoch {epoch}: loss {history[-1]['train_loss']:.4f}, val mean IoU {metrics['mean_iou']:.3f}, "
                  f"miss {metrics['miss_rate_pct']:.1f}%, false alarms {metrics['false_alarm_pct']:.1f}%")
    return {"epochs": epoch, "history": history, "out": str(out)}
