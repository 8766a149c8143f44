"""BatchNorm folded into the convolution before it, for inference: a trunk in eval mode computes
``bn(conv(x))`` as one convolution with the weights scaled per output channel and a bias, so the BN pass over
every map disappears. The trunks' results do not change beyond float rounding (~1e-5); on one CPU thread the
EfficientNet-Lite0 scene trunk at 224 px took 34.0 ms folded against 40.6 ms (docs/benchmarks.md).

Only :class:`objdis.perception.seg_model.Segmenter` (the predicted-mask input) folds; training and the model
files keep their BatchNorm layers.
"""

from __future__ import annotations

import torch
from torch import nn

from objdis.perception.lite0 import EfficientNetLite0, MBConv
from objdis.perception.resnet import BasicBlock, ResNet18

# (convolution, its BatchNorm) attribute pairs of each module kind that has them
PAIRS = {EfficientNetLite0: (("_conv_stem", "_bn0"), ("_conv_head", "_bn1")),
         MBConv: (("_expand_conv", "_bn0"), ("_depthwise_conv", "_bn1"), ("_project_conv", "_bn2")),
         ResNet18: (("conv1", "bn1"),),
         BasicBlock: (("conv1", "bn1"), ("conv2", "bn2"))}


@torch.no_grad()
def fold_into(conv: nn.Conv2d, bn: nn.BatchNorm2d) -> None:
    """``conv`` becomes ``bn(conv(.))`` with ``bn``'s running statistics (eval mode)."""
    scale = bn.weight / torch.sqrt(bn.running_var + bn.eps)
    bias = conv.bias if conv.bias is not None else torch.zeros_like(bn.running_mean)
    conv.weight = nn.Parameter(conv.weight * scale.view(-1, 1, 1, 1), requires_grad=False)
    conv.bias = nn.Parameter(bn.bias + (bias - bn.running_mean) * scale, requires_grad=False)


def fold_batchnorm(model: nn.Module) -> int:
    """Fold every BatchNorm of the project's trunks inside ``model`` into its convolution (the BN replaced by an
    identity); the number folded. For a model in eval mode only: training would need the BN's batch statistics."""
    if model.training:
        raise ValueError("fold_batchnorm is for a model in eval mode (its BatchNorm running statistics)")
    folded = 0
    for module in list(model.modules()):
        for conv_name, bn_name in PAIRS.get(type(module), ()):
            conv, bn = getattr(module, conv_name, None), getattr(module, bn_name, None)
            if isinstance(conv, nn.Conv2d) and isinstance(bn, nn.BatchNorm2d):
                fold_into(conv, bn)
                setattr(module, bn_name, nn.Identity())
                folded += 1
        if isinstance(module, BasicBlock) and isinstance(module.downsample, nn.Sequential):
            conv, bn = module.downsample
            if isinstance(bn, nn.BatchNorm2d):
                fold_into(conv, bn)
                module.downsample[1] = nn.Identity()
                folded += 1
    return folded
