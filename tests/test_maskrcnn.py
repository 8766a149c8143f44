"""The optional Mask R-CNN input (segmentation ablation): a category's mask from the detections, the file
format, and one line with the way to install torchvision where it does not import (here)."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from objdis.cli.main import main
from objdis.perception import maskrcnn
from objdis.perception.maskrcnn import MaskRCNNSegmenter
from objdis.perception.seg_model import check_file, open_segmenter
from objdis.sim.objects import CATEGORIES


def torchvision_imports() -> bool:
    try:
        maskrcnn.detection_builder()
    except ValueError:
        return False
    return True


class FakeDetector:
    """A torchvision-style detector: per frame, detections of Apple (0.9, 0.3) and Mug (0.8) as boxes of ones."""

    def __call__(self, images):
        assert all(x.dtype == torch.float32 and x.shape[0] == 3 and float(x.max()) <= 1 for x in images)
        out = []
        for x in images:
            h, w = x.shape[1:]
            masks = torch.zeros(3, 1, h, w)
            masks[0, 0, :4, :4] = 0.9   # Apple, score 0.9
            masks[1, 0, 4:8, :4] = 0.7  # Apple, score 0.3: below the score threshold
            masks[2, 0, :4, 4:8] = 0.4  # Mug, score 0.8, mask probability under 0.5
            out.append({"labels": torch.tensor([1 + CATEGORIES.index("Apple")] * 2 + [1 + CATEGORIES.index("Mug")]),
                        "scores": torch.tensor([0.9, 0.3, 0.8]), "masks": masks})
        return out


def test_a_categorys_mask_is_its_confident_detections_masks():
    seg = MaskRCNNSegmenter(None, model=FakeDetector())
    frames = np.zeros((2, 8, 8, 3), np.uint8)
    masks = seg.predict(frames, seg.target_map(None, ["Apple", "Apple"]), seg.category_map(["Mug", "Bread"]))
    assert masks.shape == (2, 2, 8, 8) and masks.dtype == bool
    expected = np.zeros((8, 8), bool)
    expected[:4, :4] = True
    np.testing.assert_array_equal(masks[0, 0], expected)  # the 0.3-score Apple is not counted
    assert not masks[0, 1].any() and not masks[1, 1].any()  # the Mug's mask is under 0.5; no Bread detected
    prob = seg.probabilities(frames, seg.category_map(["Mug", "Apple"]))
    assert prob[0].max() == pytest.approx(0.4) and prob[1].max() == pytest.approx(0.9)
    with pytest.raises(ValueError, match="not trained on 'Plate'"):
        seg.category_map(["Plate"])


def test_a_packed_file_is_recognised(tmp_path):
    torch.save({"backbone.body.conv1.weight": torch.zeros(1)}, tmp_path / "sd.pt")
    maskrcnn.pack(tmp_path / "sd.pt", tmp_path / "maskrcnn.pt", score_threshold=0.6)
    d = torch.load(tmp_path / "maskrcnn.pt", weights_only=False)
    assert d["format"] == maskrcnn.FORMAT and d["labels"] == list(CATEGORIES) and d["score_threshold"] == 0.6
    assert maskrcnn.is_maskrcnn_file(tmp_path / "maskrcnn.pt") and not maskrcnn.is_maskrcnn_file(tmp_path / "sd.pt")
    (tmp_path / "junk.pt").write_bytes(b"junk")
    assert not maskrcnn.is_maskrcnn_file(tmp_path / "junk.pt")


@pytest.mark.skipif(torchvision_imports(), reason="torchvision imports here: the missing-extra message cannot show")
def test_without_torchvision_a_maskrcnn_file_is_one_line_with_the_extra_to_install(tmp_path, capsys):
    torch.save({}, tmp_path / "sd.pt")
    maskrcnn.pack(tmp_path / "sd.pt", tmp_path / "maskrcnn.pt")
    for attempt in (lambda: check_file(tmp_path / "maskrcnn.pt"), lambda: open_segmenter(tmp_path / "maskrcnn.pt")):
        with pytest.raises(ValueError, match=r"pip install 'objdis\[maskrcnn\]'"):
            attempt()
    rc = main(["demo", "profile=tiny", "perception.masks=predicted", "segmenter_model=maskrcnn",
               f"segmenter.checkpoint={tmp_path / 'maskrcnn.pt'}", f"out_dir={tmp_path}"])
    err = capsys.readouterr().err
    assert rc == 2 and "objdis[maskrcnn]" in err and "segmenter_model=category" in err
    assert "Traceback" not in err and err.count("\n") == 1
