"""The segmenter's trunks (``train_seg.backbone``): the paper's ResNet18, or an ImageNet-pretrained
EfficientNet-Lite0 (beyond the paper: the weights install with the package; no ResNet18 weights do).

Every trunk gives the decoder five maps, named by the ResNet18 stage they stand for, at the same strides:
conv1 (1/2), layer1 (1/4), layer2 (1/8), layer3 (1/16), layer4 (1/32, 512 channels for every trunk: the query
fusion and the policy's 512-d query feature). Their widths (``WIDTHS``) are the decoder's: its up-convolutions
add each skip to a map of the skip's width. ResNet18's are its own (64, 64, 128, 256); Lite0's native maps at
those strides (16, 24, 40, 112 channels; the 1280-channel head at 1/32) reach half of them (16, 32, 64, 128)
through 1x1 adapters, a decoder of a fifth of the paper's cost (about 0.2 against 1 GMAC a role at 224 px: the
up-convolutions at 1/4 and 1/8 dominate it), cheaper than the trunk itself.
"""

from __future__ import annotations

import torch
from torch import nn

from objdis.perception.lite0 import HEAD, STEM, TAPS, EfficientNetLite0, SameConv
from objdis.perception.resnet import ResNet18
from objdis.perception.seg_options import BACKBONES

WIDTHS = {"resnet18": {"conv1": 64, "layer1": 64, "layer2": 128, "layer3": 256, "layer4": 512},
          "lite0": {"conv1": 16, "layer1": 32, "layer2": 64, "layer3": 128, "layer4": 512}}
LITE0_MAPS = {"conv1": "stride2", "layer1": "stride4", "layer2": "stride8", "layer3": "stride16", "layer4": "stride32"}


class Lite0Trunk(nn.Module):
    """EfficientNet-Lite0 (``net``) with a 1x1 adapter per map: the ResNet18 trunk's interface."""

    def __init__(self):
        super().__init__()
        self.net = EfficientNetLite0()
        native = {**{k: c for k, (_, c) in TAPS.items()}, "stride32": HEAD}
        widths = WIDTHS["lite0"]
        self.adapt = nn.ModuleDict({k: nn.Conv2d(native[m], widths[k], 1) for k, m in LITE0_MAPS.items()})

    def features(self, x: torch.Tensor, stem_extra: torch.Tensor | None = None) -> dict[str, torch.Tensor]:
        """The five maps of an ImageNet-normalised (B, 3, H, W) batch (Lite0 renormalises it itself), and the
        network's own maps at 1/16 and 1/32 before their adapters (``native16``, ``native32``: NATIVE).
        ``stem_extra``: added to the stem's map (:func:`depth_stem`)."""
        maps = self.net.maps(x, stem_extra)
        out = {k: self.adapt[k](maps[m]) for k, m in LITE0_MAPS.items()}
        out["native16"], out["native32"] = maps["stride16"], maps["stride32"]
        return out

    def embedding(self, x: torch.Tensor) -> torch.Tensor:
        """(B, 512): the adapted layer4 map, average-pooled (the policy's frozen query feature)."""
        return torch.flatten(torch.nn.functional.adaptive_avg_pool2d(self.features(x)["layer4"], 1), 1)


# each trunk's own maps at 1/16 and 1/32 in its features (the pretrained feature spaces the segmenter's
# query_similarity compares the query with the scene in): ResNet18's layer3 / layer4, Lite0's before the adapters
NATIVE = {"resnet18": ("layer3", "layer4"), "lite0": ("native16", "native32")}
NATIVE_WIDTHS = {"resnet18": (256, 512), "lite0": (TAPS["stride16"][1], HEAD)}


def make_trunk(backbone: str) -> nn.Module:
    if backbone == "resnet18":
        return ResNet18()
    if backbone == "lite0":
        return Lite0Trunk()
    raise ValueError(f"backbone must be one of {BACKBONES}, got {backbone!r}")


def depth_stem(backbone: str) -> nn.Module:
    """The depth input of a scene trunk (beyond the paper; ``train_seg.depth_input``): a convolution of the
    normalised depth (B, 1, H, W) shaped as the trunk's stem (ResNet18: 7x7/2 to 64, Lite0: 3x3/2 "same" to 32),
    its output added to the stem's map after its BatchNorm. It starts at zero, so a pretrained trunk starts as
    it was; the stem's BatchNorm and its folding stay the RGB trunk's."""
    if backbone == "resnet18":
        conv: nn.Conv2d = nn.Conv2d(1, 64, 7, 2, 3, bias=False)
    elif backbone == "lite0":
        conv = SameConv(1, STEM, 3, 2)
    else:
        raise ValueError(f"backbone must be one of {BACKBONES}, got {backbone!r}")
    nn.init.zeros_(conv.weight)
    return conv


def unused_prefix(name: str, trunk: nn.Module) -> str | None:
    """The state-dict prefix of a trunk's ImageNet classifier, which the segmenter never runs."""
    if isinstance(trunk, ResNet18):
        return f"{name}.fc."
    if isinstance(trunk, Lite0Trunk):
        return f"{name}.net._fc."
    return None
