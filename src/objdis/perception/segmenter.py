"""The conditional segmentation network (the original's): given the scene (the gripper-free frame)
and a query image of the object, a 2-class mask of the query's object in the scene.

Two separate ResNet18 trunks (scene, query). The query's spatial layer4 map is concatenated with the
scene's (1024 channels) -> 1x1 conv to 64 -> LeakyReLU -> Dropout(0.5); then five up-convolutions,
each a 3x3 conv to out x 4 channels, PixelShuffle(2) and LeakyReLU, with the scene trunk's maps added
as skips (their channel counts match): 64 -> 256 (+ layer3), 256 -> 128 (+ layer2), 128 -> 64
(+ layer1), 64 -> 64 (+ conv1), 64 -> 2 (no activation): logits at the input size, mask = argmax,
trained with per-pixel 2-class cross entropy. When the scene is not the query's size (e.g. 128 px
scenes, 224 px queries) the query map is average-pooled to the scene's layer4 size.

``query_fusion="global"`` (not the original's; an option) averages the query map to one 512-d vector
broadcast over the scene's layer4: the fusion then does not depend on the scene's size, so a model
trained on crops sees the same query input on whole frames.

``query_fusion="gated"`` (not the original's; an option) keeps the global vector and makes the fusion
multiplicative: the bottleneck sees [scene, query, scene x query], and each skip is scaled per channel by
2 sigmoid(W q + b) (W, b start at 0: a gate of 1, the plain skip). The original's fusion is additive (a 1x1
conv of the concatenation) and its skips carry the scene alone, so the query can only choose the object at
layer4's resolution while every scale adds object evidence of any category: its masks fire on other objects.

``condition="category"`` (the detector stand-in of the paper's segmentation ablation; not conditional on an
image) replaces the query trunk by a learnt 512-d embedding of each of the 12 categories: the model knows
the categories at training time, as a detector does, and its "query" is the category's index.

``backbone`` (:mod:`objdis.perception.backbone`): the trunks, the paper's ResNet18 or an ImageNet-pretrained
EfficientNet-Lite0 behind 1x1 adapters (beyond the paper); the decoder's widths are the trunk's skip widths
(``backbone.WIDTHS``: the paper's 256 / 128 / 64 / 64 for ResNet18, half of them for Lite0).

``presence=True`` (beyond the paper) adds a presence output: from the fused bottleneck before its dropout
(its spatial mean and max, a two-layer MLP) the logit that the query's object is in the frame at all.
:meth:`decode` then gives a pair it judges absent (probability below ``presence_threshold``) no object
pixel, so a false alarm needs the pixels and the frame-level judgement to agree; :meth:`decode_parts`
returns both outputs (training).

``similarity=True`` (beyond the paper; with a query condition) compares the query with the scene where both
trunks' pretrained features live: the cosine similarity of the query's pooled native map at 1/32 (and 1/16)
with the scene's native map at each location (``backbone.NATIVE``: Lite0's maps before their adapters,
ResNet18's layer4 / layer3). The two similarity maps (the 1/16 one max-pooled to 1/32) join the bottleneck's
input, and their maxima and means the presence output's: where the object is, and whether it is there at all,
read off a matching the ImageNet features make from the start. The query map then carries the pooled native
vectors after its 512 channels (broadcast over its grid), so it is still computed once per episode.

``depth_input=True`` (beyond the paper) gives the scene trunk the frame's depth as well: a fourth scene channel
(:mod:`objdis.perception.scene_input`) through a zero-initialised convolution shaped as the trunk's stem, added to
the stem's map (``backbone.depth_stem``): Pot and Pan, an apple and a tomato differ most in height and shape.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn

from objdis.perception.backbone import NATIVE, NATIVE_WIDTHS, WIDTHS, depth_stem, make_trunk
from objdis.perception.seg_options import BACKBONES, CONDITIONS, QUERY_FUSIONS

SKIPS = ("layer3", "layer2", "layer1", "conv1", None)
QUERY_CHANNELS = 512
SIMILARITY_MAPS = 2  # the query-scene similarity at 1/16 and 1/32 (similarity=True)


class CategoryEmbedding(nn.Module):
    """The category model's stand-in for the query trunk: ``features(index)`` -> {"layer4": (B, 512, 1, 1)}."""

    def __init__(self, categories: int):
        super().__init__()
        self.embedding = nn.Embedding(categories, QUERY_CHANNELS)

    def features(self, index: torch.Tensor) -> dict[str, torch.Tensor]:
        return {"layer4": self.embedding(index.long())[:, :, None, None]}


class UpConv(nn.Module):
    def __init__(self, cin: int, cout: int, activate: bool = True):
        super().__init__()
        self.conv = nn.Conv2d(cin, cout * 4, 3, 1, 1)
        self.shuffle = nn.PixelShuffle(2)
        self.activate = activate

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        y = self.shuffle(self.conv(x))
        return F.leaky_relu(y) if self.activate else y


class ConditionalSegmenter(nn.Module):
    def __init__(self, dropout: float = 0.5, query_fusion: str = "spatial", condition: str = "query",
                 backbone: str = "resnet18", presence: bool = False, similarity: bool = False,
                 depth_input: bool = False):
        super().__init__()
        if similarity and condition != "query":
            raise ValueError("similarity compares a query image's features with the scene's: condition='query' only")
        self.similarity = similarity
        if backbone not in BACKBONES:
            raise ValueError(f"backbone must be one of {BACKBONES}, got {backbone!r}")
        if query_fusion not in QUERY_FUSIONS:
            raise ValueError(f"query_fusion must be one of {QUERY_FUSIONS}, got {query_fusion!r}")
        if condition not in CONDITIONS:
            raise ValueError(f"condition must be one of {CONDITIONS}, got {condition!r}")
        self.query_fusion = query_fusion
        self.condition = condition
        self.backbone = backbone
        self.scene = make_trunk(backbone)
        self.depth = depth_stem(backbone) if depth_input else None
        if condition == "category":
            from objdis.sim.objects import CATEGORIES

            self.query = CategoryEmbedding(len(CATEGORIES))
        else:
            self.query = make_trunk(backbone)
        gated = query_fusion == "gated"
        extra = SIMILARITY_MAPS if similarity else 0
        self.fuse = nn.Sequential(nn.Conv2d((1536 if gated else 1024) + extra, 64, 1), nn.LeakyReLU(),
                                  nn.Dropout(dropout))
        widths = WIDTHS[backbone]
        self.gates = nn.ModuleDict({k: nn.Linear(QUERY_CHANNELS, widths[k]) for k in SKIPS if k}) if gated else None
        for g in (self.gates or {}).values():
            nn.init.zeros_(g.weight)
            nn.init.zeros_(g.bias)
        outs = tuple(widths[k] for k in SKIPS if k) + (2,)  # each up-convolution ends at its skip's width
        cins = (64,) + outs[:-1]
        self.up = nn.ModuleList(UpConv(ci, co, activate=i < len(outs) - 1)
                                for i, (ci, co) in enumerate(zip(cins, outs, strict=True)))
        cues = 2 * 64 + (2 * SIMILARITY_MAPS if similarity else 0)
        self.presence = nn.Sequential(nn.Linear(cues, 64), nn.LeakyReLU(), nn.Linear(64, 1)) if presence else None
        self.presence_threshold = 0.5  # the probability below which decode() gives a pair no object pixel

    def query_map(self, query: torch.Tensor) -> torch.Tensor:
        """(B, 512, h, w): the query trunk's layer4 (compute once per episode, reuse every step); for the
        category model ``query`` is (B,) category indices and the map is (B, 512, 1, 1). With ``similarity``
        the pooled native maps at 1/16 and 1/32 follow the 512 channels, broadcast over the grid."""
        f = self.query.features(query)
        if not self.similarity:
            return f["layer4"]
        grid = f["layer4"].shape[-2:]
        pooled = [f[k].mean(dim=(2, 3), keepdim=True).expand(-1, -1, *grid) for k in NATIVE[self.backbone]]
        return torch.cat([f["layer4"], *pooled], dim=1)

    @property
    def depth_input(self) -> bool:
        return self.depth is not None

    def scene_features(self, scene: torch.Tensor) -> dict[str, torch.Tensor]:
        """The scene trunk's maps of (B, 3, H, W) scenes (objdis.perception.scene_input.scene_tensor), (B, 4, H, W)
        with the depth input; ValueError when the channels do not fit the model."""
        want = 4 if self.depth is not None else 3
        if scene.shape[1] != want:
            raise ValueError(f"this segmenter reads {want}-channel scenes ({'RGB + depth' if want == 4 else 'RGB'}), "
                             f"got {scene.shape[1]} channels")
        if self.depth is None:
            return self.scene.features(scene)
        return self.scene.features(scene[:, :3], self.depth(scene[:, 3:]))

    def forward(self, scene: torch.Tensor, query: torch.Tensor | None = None,
                query_map: torch.Tensor | None = None) -> torch.Tensor:
        """(B, 2, H, W) logits for normalised scenes (B, 3, H, W) (or (B, 4, H, W) with the depth input), H and W
        multiples of 32, and queries (B, 3, h, w), or their precomputed `query_map`."""
        q = self.query_map(query) if query_map is None else query_map
        return self.decode(self.scene_features(scene), q)

    def decode(self, features: dict[str, torch.Tensor], query_map: torch.Tensor) -> torch.Tensor:
        """The logits from the scene trunk's maps (`self.scene.features`) and a query map: one scene's
        features serve several queries (m-VOLE's source and destination masks of the same frame). With a
        presence output, a pair judged absent gets no object pixel (its object logit pushed far down)."""
        logits, presence = self.decode_parts(features, query_map)
        absent = self.judged_absent(presence)
        if absent is None:
            return logits
        return torch.where(absent[:, None, None, None] & (torch.arange(2, device=logits.device) == 1)[:, None, None],
                           torch.full_like(logits, -1e4), logits)

    def decode_parts(self, features: dict[str, torch.Tensor], query_map: torch.Tensor
                     ) -> tuple[torch.Tensor, torch.Tensor | None]:
        """(logits (B, 2, H, W), presence logits (B,) or None without a presence output), ungated."""
        x, gate, presence = self.bottleneck(features, query_map)
        return self.upsample(x, features, gate), presence

    def bottleneck(self, features: dict[str, torch.Tensor], query_map: torch.Tensor):
        """(the fused 1/32 map (B, 64, h, w), the skips' per-channel gates or None, presence logits (B,) or None):
        everything before the up-convolutions, so a caller can decode only the pairs judged present."""
        f, q = features, query_map
        sims = self.similarities(f, q) if self.similarity else None
        q = q[:, :QUERY_CHANNELS]
        gate = None
        if self.query_fusion == "gated":
            v = q.mean(dim=(2, 3))
            qb = v[:, :, None, None].expand(-1, -1, *f["layer4"].shape[-2:])
            y = self.fuse[1](self.fuse[0](torch.cat([f["layer4"], qb, f["layer4"] * qb, *self._pooled(sims, f)], 1)))
            gate = {k: (2 * torch.sigmoid(g(v)))[:, :, None, None] for k, g in self.gates.items()}
        else:
            if self.query_fusion == "global":
                q = q.mean(dim=(2, 3), keepdim=True).expand(-1, -1, *f["layer4"].shape[-2:])
            elif q.shape[-2:] != f["layer4"].shape[-2:]:
                q = F.adaptive_avg_pool2d(q, f["layer4"].shape[-2:])
            y = self.fuse[1](self.fuse[0](torch.cat([f["layer4"], q, *self._pooled(sims, f)], dim=1)))
        presence = None  # read before the bottleneck's dropout
        if self.presence is not None:
            cues = [y.mean(dim=(2, 3)), y.amax(dim=(2, 3))]
            if sims is not None:
                cues += [s.amax(dim=(2, 3)) for s in sims] + [s.mean(dim=(2, 3)) for s in sims]
            presence = self.presence(torch.cat(cues, 1))[:, 0]
        return self.fuse[2](y), gate, presence

    def similarities(self, features: dict[str, torch.Tensor], query_map: torch.Tensor) -> list[torch.Tensor]:
        """[(B, 1, h16, w16), (B, 1, h32, w32)]: the cosine similarity of the query's pooled native vectors (the
        query map's channels after the 512) with the scene's native maps at 1/16 and 1/32."""
        widths = NATIVE_WIDTHS[self.backbone]
        start = QUERY_CHANNELS
        out = []
        for key, width in zip(NATIVE[self.backbone], widths, strict=True):
            v = query_map[:, start:start + width].mean(dim=(2, 3))
            start += width
            out.append(F.cosine_similarity(features[key], v[:, :, None, None], dim=1, eps=1e-6)[:, None])
        return out

    @staticmethod
    def _pooled(sims: list[torch.Tensor] | None, features: dict[str, torch.Tensor]) -> list[torch.Tensor]:
        """The similarity maps at layer4's grid (the finer one max-pooled to it); none without similarity."""
        if sims is None:
            return []
        return [F.adaptive_max_pool2d(s, features["layer4"].shape[-2:]) for s in sims]

    def upsample(self, x: torch.Tensor, features: dict[str, torch.Tensor], gate: dict | None) -> torch.Tensor:
        """The five up-convolutions with the (gated) skips: the logits at the input size."""
        for up, skip in zip(self.up, SKIPS, strict=True):
            x = up(x)
            if skip is not None:
                x = x + (features[skip] if gate is None else features[skip] * gate[skip])
        return x

    def judged_absent(self, presence: torch.Tensor | None) -> torch.Tensor | None:
        """(B,) bool: the pairs whose presence probability is below ``presence_threshold`` (None: no output)."""
        return None if presence is None else torch.sigmoid(presence) < self.presence_threshold


def object_probability(logits: torch.Tensor) -> torch.Tensor:
    """(B, H, W): the softmax probability of the object class."""
    return torch.softmax(logits, dim=1)[:, 1]


def mask_of(logits: torch.Tensor, threshold: float = 0.5) -> torch.Tensor:
    """(B, H, W) bool: where the object's probability exceeds ``threshold`` (0.5: where the object
    class wins, the original's argmax). A model trained with the object class weighted w in the loss
    marks pixels whose true posterior is about 1 / (1 + w): a threshold chosen on the val split undoes
    that (`objdis eval-seg`)."""
    if threshold == 0.5:
        return logits.argmax(dim=1) == 1
    return object_probability(logits) > threshold
