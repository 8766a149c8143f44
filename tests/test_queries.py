"""Query images (tiny profile: tiny segmentation kitchens, 2 crops per category): the crops, the bank,
and that query instances never appear in task kitchens."""

from __future__ import annotations

import json
import shutil

import cv2
import numpy as np
import pytest

from objdis.cli.gen_dataset import run_gen_dataset
from objdis.data.queries import query_instance, query_layout, square_crop_box
from objdis.errors import UserError
from objdis.sim import objects as ob
from objdis.sim import scenes
from objdis.sim.kitchen import generate_kitchen
from objdis.task.queries import QueryBank


@pytest.fixture(scope="module")
def query_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("queries") / "queries"
    run_gen_dataset(["dataset=queries", "profile=tiny", f"dataset.out={out}"], progress=False)
    return out


def test_crops_are_whole_centred_objects(query_dir):
    m = json.loads((query_dir / "manifest.json").read_text())
    assert m["format"] == "objdis-queries" and m["version"] == 1
    assert m["counts"] == {c: 2 for c in ob.CATEGORIES}
    assert len(m["images"]) == 24
    train = set(scenes.scenes_in("seg", "train"))
    for im in m["images"]:
        assert (query_dir / im["file"]).is_file() and im["file"].startswith(im["category"] + "/")
        assert im["scene"] in train
        assert im["instance"] in ob.QUERY_INSTANCES and im["instance"] not in ob.SCENE_INSTANCES
        assert 0.5 <= im["distance"] <= 0.9 and 20 <= im["elevation"] <= 45
        x0, y0, x1, y1 = im["object_bbox"]  # the object's pixels in the 224 x 224 crop
        assert 0 < x0 < x1 < 224 and 0 < y0 < y1 < 224
        assert abs((x0 + x1) / 2 - 112) <= 6 and abs((y0 + y1) / 2 - 112) <= 6  # centred
        assert max(x1 - x0, y1 - y0) >= 150  # the object fills the crop, less the margin
    bank = QueryBank(query_dir)
    assert bank.categories == ob.CATEGORIES
    rng = np.random.default_rng(0)
    for c in ob.CATEGORIES:
        img = bank.sample(c, rng)
        assert img.shape == (224, 224, 3) and img.dtype == np.uint8
        assert img.std() > 5  # a picture, not a flat colour
    a = bank.sample("Apple", rng)
    a[:] = 0
    assert bank.sample("Apple", np.random.default_rng(0)).any()  # samples are copies


def test_a_categorys_crops_show_both_query_instances(query_dir):
    """The tiny set's two crops per category: crop k shows query instance QUERY_INSTANCES[k % 2]."""
    m = json.loads((query_dir / "manifest.json").read_text())
    for c in ob.CATEGORIES:
        ims = sorted((im for im in m["images"] if im["category"] == c), key=lambda im: im["file"])
        assert [im["file"] for im in ims] == [f"{c}/0.png", f"{c}/1.png"]
        assert [im["instance"] for im in ims] == list(ob.QUERY_INSTANCES), c
        a, b = (cv2.imread(str(query_dir / im["file"])) for im in ims)
        assert a.shape == b.shape and np.abs(a.astype(int) - b).mean() > 5, c  # two different pictures
    assert [query_instance(k) for k in range(4)] == [4, 5, 4, 5]


def test_bank_errors(query_dir, tmp_path):
    with pytest.raises(ValueError, match="gen-dataset dataset=queries"):
        QueryBank(tmp_path / "missing")
    with pytest.raises(ValueError, match="no query images of 'Plate'"):
        QueryBank(query_dir).sample("Plate", np.random.default_rng(0))
    bad = tmp_path / "bad"
    shutil.copytree(query_dir, bad)
    m = json.loads((bad / "manifest.json").read_text())
    (bad / "manifest.json").write_text(json.dumps({**m, "version": 2}))
    with pytest.raises(ValueError,
                       match="version 2, this objdis reads 1: regenerate with objdis gen-dataset dataset=queries"):
        QueryBank(bad)
    (bad / "manifest.json").write_text(json.dumps(m))
    (bad / m["images"][0]["file"]).unlink()
    with pytest.raises(ValueError, match="is missing"):
        QueryBank(bad)


def test_square_crop_box():
    mask = np.zeros((100, 120), bool)
    mask[30:50, 40:80] = True  # 40 wide, 20 high
    x0, y0, x1, y1 = square_crop_box(mask, 10)
    assert x1 - x0 == y1 - y0 == 60 and (x0 + x1) / 2 == 60 and (y0 + y1) / 2 == 40
    edge = np.zeros((100, 120), bool)
    edge[0:10, 40:50] = True
    assert square_crop_box(edge, 10) is None  # cut by the border: not the whole object
    assert square_crop_box(np.zeros((10, 10), bool), 2) is None
    near = np.zeros((100, 120), bool)
    near[2:12, 50:60] = True  # fits, shifted inside the image
    assert square_crop_box(near, 10) == (40, 0, 70, 30)


def test_query_instances_never_in_task_kitchens():
    assert not set(ob.QUERY_INSTANCES) & set(ob.SCENE_INSTANCES)
    for sid in scenes.TASK_SCENES[::6]:
        for size in ("full", "tiny"):
            layout = generate_kitchen(sid, size)
            for o in layout.objects:
                if o.category in ob.CATEGORIES:
                    assert o.instance_index in ob.SCENE_INSTANCES
    layout = generate_kitchen(1001, "tiny")
    q = query_layout(layout, ob.QUERY_INSTANCES[1])
    for a, b in zip(layout.objects, q.objects, strict=True):
        if a.category in ob.CATEGORIES:
            old, new = ob.instance(a.category, a.instance_index), ob.instance(b.category, b.instance_index)
            assert b.instance_index == ob.QUERY_INSTANCES[1] and b.pos[:2] == a.pos[:2]
            assert b.pos[2] - new.bottom_offset == pytest.approx(a.pos[2] - old.bottom_offset)
        else:
            assert a == b
    with pytest.raises(ValueError, match="not a query instance"):
        query_layout(layout, ob.SCENE_INSTANCES[0])


def test_bad_query_kitchens(tmp_path):
    with pytest.raises(UserError, match="segmentation|seg kitchens"):
        run_gen_dataset(["dataset=queries", "profile=tiny", f"dataset.out={tmp_path}", "dataset.kitchens=[1100]"],
                        progress=False)


@pytest.mark.parametrize("images", [None, "x", [{"file": "a.png"}], [3]])
def test_a_hand_edited_query_manifest_is_a_clear_error(tmp_path, images):
    import json

    from objdis.task.queries import FORMAT, VERSION, QueryBank

    (tmp_path / "manifest.json").write_text(json.dumps({"format": FORMAT, "version": VERSION, "images": images}))
    with pytest.raises(ValueError, match="'images' must be a list"):
        QueryBank(tmp_path)
