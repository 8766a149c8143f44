"""ResNet18 written in the project (torchvision does not import beside the pinned CPU torch), with
torchvision's parameter names, so an ImageNet state dict saved by torchvision loads from a local
file (`load_imagenet_weights`; nothing is downloaded). `features` returns the maps the conditional
segmenter's skips use: conv1 (1/2), layer1 (1/4), layer2 (1/8), layer3 (1/16), layer4 (1/32)."""

from __future__ import annotations

from pathlib import Path

import torch
from torch import nn

from objdis.perception.weights import load_strict, read_state_dict

IMAGENET_MEAN = (0.485, 0.456, 0.406)
IMAGENET_STD = (0.229, 0.224, 0.225)


class BasicBlock(nn.Module):
    def __init__(self, cin: int, cout: int, stride: int = 1):
        super().__init__()
        self.conv1 = nn.Conv2d(cin, cout, 3, stride, 1, bias=False)
        self.bn1 = nn.BatchNorm2d(cout)
        self.relu = nn.ReLU(inplace=True)
        self.conv2 = nn.Conv2d(cout, cout, 3, 1, 1, bias=False)
        self.bn2 = nn.BatchNorm2d(cout)
        self.downsample = None
        if stride != 1 or cin != cout:
            self.downsample = nn.Sequential(nn.Conv2d(cin, cout, 1, stride, bias=False), nn.BatchNorm2d(cout))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        idt = x if self.downsample is None else self.downsample(x)
        y = self.relu(self.bn1(self.conv1(x)))
        return self.relu(self.bn2(self.conv2(y)) + idt)


class ResNet18(nn.Module):
    """torchvision's resnet18 layout (names included); `fc` is kept so its state dicts load strictly."""

    def __init__(self, num_classes: int = 1000):
        super().__init__()
        self.conv1 = nn.Conv2d(3, 64, 7, 2, 3, bias=False)
        self.bn1 = nn.BatchNorm2d(64)
        self.relu = nn.ReLU(inplace=True)
        self.maxpool = nn.MaxPool2d(3, 2, 1)
        self.layer1 = nn.Sequential(BasicBlock(64, 64), BasicBlock(64, 64))
        self.layer2 = nn.Sequential(BasicBlock(64, 128, 2), BasicBlock(128, 128))
        self.layer3 = nn.Sequential(BasicBlock(128, 256, 2), BasicBlock(256, 256))
        self.layer4 = nn.Sequential(BasicBlock(256, 512, 2), BasicBlock(512, 512))
        self.avgpool = nn.AdaptiveAvgPool2d(1)
        self.fc = nn.Linear(512, num_classes)
        for m in self.modules():
            if isinstance(m, nn.Conv2d):
                nn.init.kaiming_normal_(m.weight, mode="fan_out", nonlinearity="relu")

    def features(self, x: torch.Tensor, stem_extra: torch.Tensor | None = None) -> dict[str, torch.Tensor]:
        """The trunk's maps of an ImageNet-normalised (B, 3, H, W) batch; ``stem_extra``: (B, 64, H/2, W/2) added
        to conv1's map after its BatchNorm (a segmenter's depth input)."""
        c1 = self.bn1(self.conv1(x))
        c1 = self.relu(c1 if stem_extra is None else c1 + stem_extra)  # (B, 64, H/2, W/2)
        l1 = self.layer1(self.maxpool(c1))  # (B, 64, H/4, W/4)
        l2 = self.layer2(l1)  # (B, 128, H/8, W/8)
        l3 = self.layer3(l2)  # (B, 256, H/16, W/16)
        l4 = self.layer4(l3)  # (B, 512, H/32, W/32)
        return {"conv1": c1, "layer1": l1, "layer2": l2, "layer3": l3, "layer4": l4}

    def embedding(self, x: torch.Tensor) -> torch.Tensor:
        """(B, 512): layer4 + average pooling (the frozen query feature of the policy)."""
        return torch.flatten(self.avgpool(self.features(x)["layer4"]), 1)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.fc(self.embedding(x))


def normalise(rgb_uint8: torch.Tensor) -> torch.Tensor:
    """(B, H, W, 3) uint8 RGB -> (B, 3, H, W) float, /255 then ImageNet mean/std (the original)."""
    x = rgb_uint8.permute(0, 3, 1, 2).float() / 255.0
    mean = torch.tensor(IMAGENET_MEAN, device=x.device).view(1, 3, 1, 1)
    std = torch.tensor(IMAGENET_STD, device=x.device).view(1, 3, 1, 1)
    return (x - mean) / std


def load_imagenet_weights(model: ResNet18, path: str | Path) -> None:
    """Load a torchvision-format resnet18 state dict from a local file (e.g. saved with
    `torch.save(torchvision.models.resnet18(weights=...).state_dict(), path)` on a machine that has
    torchvision). ValueError naming the keys when the file is not such a state dict."""
    state = read_state_dict(path, "save one with torchvision on a machine that has it (see above)")
    load_strict(model, state, path, "a torchvision resnet18 state dict")
