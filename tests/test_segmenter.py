"""Layer 2-3: the project's ResNet18 (torchvision's names and shapes) and the conditional segmenter."""

from __future__ import annotations

import pytest
import torch

from objdis.perception.resnet import ResNet18, load_imagenet_weights, normalise
from objdis.perception.segmenter import ConditionalSegmenter, mask_of


def test_resnet18_has_torchvisions_state_dict_layout():
    """Facts of torchvision's resnet18 state dict: 122 entries (BatchNorm counters included), the
    downsample branches of layers 2-4, the 1000-way fc; 11.69 M parameters."""
    sd = ResNet18().state_dict()
    assert len(sd) == 122
    shapes = {k: tuple(v.shape) for k, v in sd.items()}
    assert shapes["conv1.weight"] == (64, 3, 7, 7)
    assert shapes["layer1.0.conv1.weight"] == (64, 64, 3, 3)
    assert shapes["layer2.0.downsample.0.weight"] == (128, 64, 1, 1)
    assert shapes["layer3.0.downsample.1.running_mean"] == (256,)
    assert shapes["layer4.1.bn2.running_var"] == (512,)
    assert shapes["fc.weight"] == (1000, 512)
    assert "layer1.0.downsample.0.weight" not in shapes
    assert sum(p.numel() for p in ResNet18().parameters()) == 11_689_512


def test_a_torchvision_format_state_dict_loads_from_a_local_file(tmp_path):
    torch.manual_seed(0)
    donor = ResNet18()
    for p in donor.parameters():
        p.data.normal_()
    path = tmp_path / "resnet18_imagenet.pth"
    torch.save(donor.state_dict(), path)
    model = ResNet18()
    load_imagenet_weights(model, path)
    assert torch.equal(model.conv1.weight, donor.conv1.weight)
    bad = dict(donor.state_dict())
    bad["conv1.weight"] = torch.zeros(64, 3, 3, 3)
    torch.save(bad, tmp_path / "bad.pth")
    with pytest.raises(ValueError, match="wrong shapes"):
        load_imagenet_weights(ResNet18(), tmp_path / "bad.pth")
    with pytest.raises(ValueError, match="no weights file"):
        load_imagenet_weights(ResNet18(), tmp_path / "missing.pth")


@pytest.mark.parametrize("scene_px,query_px,fusion", [(224, 224, "spatial"), (128, 224, "spatial"), (64, 64, "spatial"),
                                                      (128, 224, "global"), (128, 96, "gated")])
def test_segmenter_gives_logits_at_the_scene_size(scene_px, query_px, fusion):
    net = ConditionalSegmenter(query_fusion=fusion).eval()
    scene = torch.randn(2, 3, scene_px, scene_px)
    query = torch.randn(2, 3, query_px, query_px)
    with torch.no_grad():
        logits = net(scene, query)
        assert logits.shape == (2, 2, scene_px, scene_px)
        again = net(scene, query_map=net.query_map(query))  # the query trunk once per episode
    assert torch.allclose(logits, again)
    assert mask_of(logits).shape == (2, scene_px, scene_px)


def test_normalise_is_imagenet_mean_std():
    white = torch.full((1, 2, 2, 3), 255, dtype=torch.uint8)
    x = normalise(white)
    assert x.shape == (1, 3, 2, 2)
    assert torch.allclose(x[0, :, 0, 0],
                          (1 - torch.tensor([0.485, 0.456, 0.406])) / torch.tensor([0.229, 0.224, 0.225]))


@pytest.mark.parametrize("fusion", ["spatial", "gated"])
def test_segmenter_learns_which_square_the_query_names(fusion):
    """A synthetic conditional task: two coloured squares per scene, the query is a patch of one
    colour; the mask must follow the query, not a fixed colour. A few steps of Adam cut the loss."""
    torch.manual_seed(0)
    n, px = 8, 64
    scenes, queries, targets = [], [], []
    colours = torch.tensor([[1.0, -1.0, -1.0], [-1.0, -1.0, 1.0]])
    for i in range(n):
        s = torch.zeros(3, px, px)
        t = torch.zeros(px, px, dtype=torch.long)
        which = i % 2
        for c, (y, x) in enumerate(((8, 8), (36, 36)) if i % 4 < 2 else ((36, 8), (8, 36))):
            s[:, y:y + 20, x:x + 20] = colours[c].view(3, 1, 1)
            if c == which:
                t[y:y + 20, x:x + 20] = 1
        scenes.append(s)
        queries.append(colours[which].view(3, 1, 1).expand(3, px, px).clone())
        targets.append(t)
    scene, query, target = torch.stack(scenes), torch.stack(queries), torch.stack(targets)
    net = ConditionalSegmenter(dropout=0.0, query_fusion=fusion)
    opt = torch.optim.Adam(net.parameters(), lr=1e-3)
    losses = []
    for _ in range(40):
        opt.zero_grad()
        loss = torch.nn.functional.cross_entropy(net(scene, query), target)
        loss.backward()
        opt.step()
        losses.append(float(loss.detach()))
    assert losses[-1] < 0.5 * losses[0]
    # conditioned: the queried square is segmented, the other one (same shape, other colour) is not
    net.eval()
    with torch.no_grad():
        pred = mask_of(net(scene, query))
    squares = (scene.abs().sum(dim=1) > 0)
    on_target = pred[target == 1].float().mean()
    on_other = pred[squares & (target == 0)].float().mean()
    assert on_target > 0.8 and on_other < 0.2, (float(on_target), float(on_other))


def test_gated_skips_start_as_the_plain_skips():
    """The gates start at 1 (zero weights and bias): the query changes the masks only through what it learns."""
    net = ConditionalSegmenter(query_fusion="gated")
    v = torch.randn(3, 512)
    for gate in net.gates.values():
        assert torch.equal(2 * torch.sigmoid(gate(v)), torch.ones(3, gate.out_features))
