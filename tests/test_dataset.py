"""The task dataset (tiny profile: kitchens 1, 21, 26, 6 placements per category): validity of every
stored pose and placement, determinism, the fixed val/test layout, the sampler, format errors, resume."""

from __future__ import annotations

import json
import math
import re
import shutil

import mujoco
import numpy as np
import pytest

from objdis.cli.gen_dataset import run_gen_dataset
from objdis.data.head_camera import HeadCamera
from objdis.errors import DataError, UserError
from objdis.hashing import sha256_file
from objdis.sim import objects as ob
from objdis.sim import robot as rb
from objdis.sim.renderer import Renderer
from objdis.sim.scene import load_scene
from objdis.sim.world import World
from objdis.task import dataset as ds

TINY = ["profile=tiny"]
KITCHENS = [1, 21, 26]


def generate(out, *extra):
    return run_gen_dataset([*TINY, f"dataset.out={out}", *extra], progress=False)


@pytest.fixture(scope="module")
def tiny_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("tasks") / "tasks"
    generate(out)
    return out


@pytest.fixture(scope="module")
def kitchens(tiny_dir):
    return {k: ds.load_kitchen(tiny_dir, k) for k in KITCHENS}


def fresh_world(scene_id: int) -> tuple[World, object]:
    scene = load_scene(scene_id, "tiny")
    w = World(scene.fresh_model(), list(scene.object_names))
    w.reset()
    return w, scene


def start_state(x, y, yaw_deg, horizon=30.0):
    return rb.RobotState(x, y, math.radians(yaw_deg), rb.ARM_START_HEIGHT, rb.ARM_START_HAND, horizon)


# --------------------------------------------------------------------------- contents
def test_manifest_and_counts(tiny_dir, kitchens):
    m = ds.read_manifest(tiny_dir)
    assert m["format"] == "objdis-tasks" and m["version"] == 1 and m["kitchens"] == KITCHENS
    assert set(m["files"]) == {f"kitchens/{k}.json" for k in KITCHENS} | {"val.jsonl", "test.jsonl"}
    for rel, sha in m["files"].items():
        assert sha256_file(tiny_dir / rel) == sha
    for k, kd in kitchens.items():
        c = m["counts"]["kitchens"][str(k)]
        assert c["start_poses"] == len(kd.start_poses) == 20
        assert set(kd.pools) == set(ob.CATEGORIES)
        assert all(len(p) == 6 for p in kd.pools.values())  # tiny kitchens fill their pools
        assert all(kd.instances[c] in ob.SCENE_INSTANCES for c in ob.CATEGORIES)
        layout = load_scene(k, "tiny").layout
        assert kd.instances == {c: layout.object(c).instance_index for c in ob.CATEGORIES}


def test_reachable_and_start_poses_collision_free(kitchens):
    for k, kd in kitchens.items():
        w, scene = fresh_world(k)
        grid = kd.reachable_poses
        assert np.allclose(grid[:, :2] / 0.25, np.round(grid[:, :2] / 0.25))
        assert set(grid[:, 2]) <= set(range(0, 360, 45))
        free = scene.layout.free_region()
        origin = scene.layout.room_bounds[0]
        for x, y, _ in grid:
            i, j = int((y - origin[1]) // 0.05), int((x - origin[0]) // 0.05)
            assert free[i, j], (k, x, y)  # connected to the spawn point
        for x, y, yaw, horizon in kd.start_poses:
            assert horizon == 30.0
            hits, near = w.check_state(start_state(x, y, yaw))
            assert not hits and not near, (k, x, y, yaw, hits)
            assert any((grid == (x, y, yaw)).all(1))
        for x, y, yaw in grid[:: max(1, len(grid) // 40)]:
            assert not w.check_state(start_state(x, y, yaw))[0]


def test_every_placement_placeable_without_overlap_and_stable(kitchens):
    """As an episode starts: the other objects at their kitchen placement, the object placed, 1 s of
    physics."""
    for k, kd in kitchens.items():
        w, scene = fresh_world(k)
        (x0, y0), _ = scene.layout.room_bounds
        for cat, pool in kd.pools.items():
            i = w.object_index[cat]
            inst = ob.instance(cat, kd.instances[cat])
            for p in pool:
                w.reset()
                w.set_robot(start_state(x0 - 20, y0 - 20, 0))  # out of the way
                w.place_object(cat, p.position, p.quat)
                mujoco.mj_forward(w.model, w.data)
                d = w.data
                for c in range(d.ncon):
                    r1, r2 = w.geom_role[d.contact.geom[c]]
                    if i in (r1, r2):
                        assert d.contact.dist[c] > -0.0011, (k, cat, p, r1, r2)
                w.settle(1.0)
                now = w.object_position(cat)
                assert np.linalg.norm(now - np.array(p.position)) < 0.01, (k, cat, p)
                assert w.data.xmat[w.object_body[i]][8] > math.cos(math.radians(15))
                rec = scene.layout.receptacle(p.receptacle)
                assert rec.contains(now[:2]) and abs(now[2] - rec.center[2] - inst.bottom_offset) < 0.01


def test_every_placement_seen_from_its_pose(kitchens):
    """Rendered: the object has pixels in the head camera at its stored visible_from pose (224 x 224)."""
    for k, kd in kitchens.items():
        w, scene = fresh_world(k)
        r = Renderer(w.model, 224, 224, scene.geom_instance)
        try:
            for cat, pool in kd.pools.items():
                for p in pool:
                    w.reset()
                    w.place_object(cat, p.position, p.quat)
                    x, y, yaw = kd.reachable_poses[p.visible_from]
                    w.set_robot(start_state(x, y, yaw))
                    assert math.hypot(x - p.position[0], y - p.position[1]) <= 2.5
                    seg = r.render_ego(w.data, w.camera_id, rgb=False, depth=False)["segmentation"]
                    assert (seg == w.object_index[cat] + 1).sum() > 0, (k, cat, p)
        finally:
            r.close()


def test_grasp_hint_picks_the_object_up(kitchens):
    for k, kd in kitchens.items():
        w, _ = fresh_world(k)
        for cat, pool in kd.pools.items():
            for p in pool:
                w.reset()
                w.place_object(cat, p.position, p.quat)
                x, y, yaw, h, *hand = p.grasp
                assert math.hypot(x - p.position[0], y - p.position[1]) <= 1.0 and yaw % 45 == 0
                assert round(h / 0.05) * 0.05 == pytest.approx(h)
                st = rb.RobotState(x, y, math.radians(yaw), h, tuple(hand), 30.0)
                assert not w.check_state(st)[0]
                w.set_robot(st)
                assert w.try_pickup(cat), (k, cat, p)


def test_head_camera_matches_mujoco(kitchens):
    w, scene = fresh_world(1)
    poses = kitchens[1].reachable_poses[:16]
    cam = HeadCamera.from_world(w, 30.0)
    pos, fwd, right, up = cam.frames(poses)
    for n, (x, y, yaw) in enumerate(poses):
        w.set_robot(start_state(x, y, yaw))
        T = w.camera_pose()  # OpenGL: x right, y up, looking along -z
        np.testing.assert_allclose(T[:3, 3], pos[n], atol=1e-9)
        np.testing.assert_allclose(T[:3, 0], right[n], atol=1e-9)
        np.testing.assert_allclose(T[:3, 1], up[n], atol=1e-9)
        np.testing.assert_allclose(-T[:3, 2], fwd[n], atol=1e-9)
    # the arm's image box holds every pixel the start arm covers
    r = Renderer(w.model, 96, 96, scene.geom_instance)
    try:
        seg = r.render_ego(w.data, w.camera_id, rgb=False, depth=False)["segmentation"]
    finally:
        r.close()
    rows, cols = np.nonzero(seg == -1)
    assert len(rows) > 0
    x = (cols + 0.5 - 48) / 48
    y = (48 - rows - 0.5) / 48
    x0, y0, x1, y1 = cam.arm_box
    assert (x >= x0).all() and (x <= x1).all() and (y >= y0).all() and (y <= y1).all()
    assert -0.7 < x0 < 0 < x1 < 0.7 and y1 < 0  # bottom centre, not the whole image


# --------------------------------------------------------------------------- fixed sets and sampler
def test_fixed_sets_layout(tiny_dir, kitchens):
    for split, scene in (("val", 21), ("test", 26)):
        tasks = ds.load_tasks(tiny_dir, split)
        assert len(tasks) == 90 * 2 + 42 == 222
        assert [t.task_id for t in tasks] == [f"{split}-{scene:02d}-{n:04d}" for n in range(222)]
        assert all(re.fullmatch(rf"{split}-\d\d-\d{{4}}", t.task_id) for t in tasks)
        pairs: dict[tuple[str, str], int] = {}
        for t in tasks:
            pairs[(t.source, t.destination)] = pairs.get((t.source, t.destination), 0) + 1
        assert len(pairs) == 132 and all(s != d for s, d in pairs)
        for (s, d), n in pairs.items():
            assert n == (1 if {"Egg", "Spatula"} & {s, d} else 2)
        order = [(ob.CATEGORIES.index(t.source), ob.CATEGORIES.index(t.destination)) for t in tasks]
        assert order == sorted(order)
        kd = kitchens[scene]
        for t in tasks:
            a, b = np.array(t.source_placement.position), np.array(t.destination_placement.position)
            assert math.hypot(*(a - b)[:2]) > 1.0
            assert tuple(a) in {p.position for p in kd.pools[t.source]}
            assert tuple(b) in {p.position for p in kd.pools[t.destination]}
            pose = (t.agent.x, t.agent.y, t.agent.yaw, t.agent.horizon)
            assert any((kd.start_poses == pose).all(1))
            assert min(math.hypot(t.agent.x - q[0], t.agent.y - q[1]) for q in (a, b)) >= 0.6
    with pytest.raises(ValueError, match="TaskSampler"):
        ds.load_tasks(tiny_dir, "train")


def test_env_accepts_fixed_tasks(tiny_dir):
    from objdis.task.env import ObjDisEnv

    env = ObjDisEnv(kitchen_size="tiny", width=32, height=32)
    try:
        for t in ds.load_tasks(tiny_dir, "test")[::37]:
            _, info = env.reset(options={"task": t})
            assert np.abs(info["source_position"] - t.source_placement.position).max() < 0.01
            assert np.abs(info["destination_position"] - t.destination_placement.position).max() < 0.01
    finally:
        env.close()


def test_sampler(tiny_dir, kitchens):
    sampler = ds.TaskSampler(tiny_dir, split="train")
    assert sampler.kitchens == [1]
    rng = np.random.default_rng(0)
    seen = set()
    for _ in range(100):
        t = sampler.sample(rng)
        assert t.scene == 1 and t.source != t.destination
        a, b = np.array(t.source_placement.position), np.array(t.destination_placement.position)
        assert math.hypot(*(a - b)[:2]) > 1.0
        seen.add(t.source)
    assert len(seen) >= 8
    a = [ds.TaskSampler(tiny_dir).sample(np.random.default_rng(5)) for _ in range(2)]
    assert a[0] == a[1]  # the draw depends on the generator only
    few = ds.TaskSampler(tiny_dir, categories=("Apple", "Mug", "Pot"))
    for _ in range(20):
        t = few.sample(rng)
        assert {t.source, t.destination} <= {"Apple", "Mug", "Pot"}
    with pytest.raises(ValueError, match="categories"):
        ds.TaskSampler(tiny_dir, categories=("Apple",))
    assert ds.TaskSampler(tiny_dir, split="val").kitchens == [21]
    with pytest.raises(ValueError, match="has no val kitchens"):
        ds.TaskSampler(tmp_copy_without(tiny_dir, 21), split="val")


def tmp_copy_without(src, scene):
    dst = src.parent / f"no{scene}"
    if dst.exists():
        shutil.rmtree(dst)
    shutil.copytree(src, dst)
    m = json.loads((dst / "manifest.json").read_text())
    m["kitchens"] = [k for k in m["kitchens"] if k != scene]
    (dst / "manifest.json").write_text(json.dumps(m))
    return dst


# --------------------------------------------------------------------------- files
def test_format_and_version_errors(tiny_dir, tmp_path):
    with pytest.raises(ValueError, match="gen-dataset dataset=tasks"):
        ds.read_manifest(tmp_path / "nothing")
    bad = tmp_path / "copy"
    shutil.copytree(tiny_dir, bad)
    m = json.loads((bad / "manifest.json").read_text())
    (bad / "manifest.json").write_text(json.dumps({**m, "version": 2}))
    with pytest.raises(ValueError) as e:
        ds.TaskSampler(bad)
    assert str(e.value) == (f"dataset at {bad} is version 2, this objdis reads 1: "
                            "regenerate with objdis gen-dataset dataset=tasks")
    (bad / "manifest.json").write_text(json.dumps({**m, "format": "something-else"}))
    with pytest.raises(ValueError, match="not an 'objdis-tasks' file"):
        ds.load_tasks(bad, "val")
    (bad / "manifest.json").write_text(json.dumps(m))
    (bad / "kitchens" / "1.json").unlink()
    with pytest.raises(ValueError,
                       match=r"kitchens/1.json is missing; create it with objdis gen-dataset dataset=tasks"):
        ds.load_kitchen(bad, 1)
    with open(bad / "test.jsonl", "a") as f:
        f.write("\n")
    with pytest.raises(ValueError, match="sha256"):
        ds.load_tasks(bad, "test")
    with pytest.raises(ValueError, match="not in the dataset"):
        ds.load_kitchen(tiny_dir, 5)


def test_deterministic_and_worker_independent(tiny_dir, tmp_path):
    other = tmp_path / "again"
    generate(other, "dataset.workers=2")  # spawned workers, same bytes as in-process
    names = sorted(p.relative_to(tiny_dir).as_posix() for p in tiny_dir.rglob("*") if p.is_file())
    assert names == sorted(p.relative_to(other).as_posix() for p in other.rglob("*") if p.is_file())
    for n in names:
        assert (tiny_dir / n).read_bytes() == (other / n).read_bytes(), n


def test_resume_skips_up_to_date_kitchens(tiny_dir, tmp_path):
    d = tmp_path / "resume"
    shutil.copytree(tiny_dir, d)
    before = {p.name: p.read_bytes() for p in (d / "kitchens").iterdir()}
    report = generate(d)
    assert report.generated == [] and report.skipped == KITCHENS
    # a kitchen made with other settings is remade; the rest are kept
    k21 = json.loads((d / "kitchens" / "21.json").read_text())
    k21["settings"]["placements_per_category"] = 5
    (d / "kitchens" / "21.json").write_text(json.dumps(k21))
    report = generate(d)
    assert report.generated == [21] and report.skipped == [1, 26]
    assert {p.name: p.read_bytes() for p in (d / "kitchens").iterdir()} == before
    # ... and so is one made from another kitchen, robot or generator (fingerprint)
    k26 = json.loads((d / "kitchens" / "26.json").read_text())
    (d / "kitchens" / "26.json").write_text(json.dumps({**k26, "fingerprint": "0" * 64}))
    assert generate(d).generated == [26]
    assert (d / "kitchens" / "26.json").read_bytes() == before["26.json"]
    assert ds.TaskSampler(d).kitchen_size == "tiny"


def test_bad_input_is_a_user_error(tmp_path):
    with pytest.raises(UserError, match="not one of the task kitchens"):
        generate(tmp_path / "x", "dataset.kitchens=[1005]")
    with pytest.raises(UserError, match="not a scene id|unknown"):
        generate(tmp_path / "x", "dataset.kitchens=[77]")
    with pytest.raises(UserError, match="unknown dataset"):
        generate(tmp_path / "x", "dataset.name=bogus")
    with pytest.raises(UserError):
        generate(tmp_path / "x", "dataset=nonexistent")


# --------------------------------------------------------------------------- hand-edited or corrupt files
def edited_copy(src, dst, edit):
    shutil.copytree(src, dst)
    m = json.loads((dst / "manifest.json").read_text())
    edit(m)
    (dst / "manifest.json").write_text(json.dumps(m))
    return dst


@pytest.mark.parametrize("field,edit", [
    ("kitchens", lambda m: m.update(kitchens="1, 21, 26")),
    ("kitchens", lambda m: m.update(kitchens=[26, 1])),
    ("kitchens", lambda m: m.update(kitchens=[1, 1005])),
    ("kitchens", lambda m: m.pop("kitchens")),
    ("files", lambda m: m.update(files=["kitchens/1.json"])),
    ("settings.kitchen.kitchen_size", lambda m: m["settings"]["kitchen"].update(kitchen_size="huge")),
    ("settings.kitchen.kitchen_size", lambda m: m.pop("settings")),
    ("settings.tasks.min_distance", lambda m: m["settings"]["tasks"].update(min_distance="far")),
    ("counts.test", lambda m: m["counts"].update(test=-1)),
])
def test_a_hand_edited_manifest_names_the_file_and_the_field(tiny_dir, tmp_path, field, edit):
    bad = edited_copy(tiny_dir, tmp_path / "bad", edit)
    for read in (lambda: ds.read_manifest(bad), lambda: ds.load_tasks(bad, "test"), lambda: ds.TaskSampler(bad)):
        with pytest.raises(DataError) as e:
            read()
        assert str(bad / "manifest.json") in str(e.value) and f"field {field!r}" in str(e.value), str(e.value)


def test_data_errors_are_user_errors_and_value_errors():
    assert issubclass(DataError, UserError) and issubclass(DataError, ValueError)


def test_a_bad_task_line_or_kitchen_field_names_the_file(tiny_dir, tmp_path):
    bad = tmp_path / "bad"
    shutil.copytree(tiny_dir, bad)
    lines = (bad / "test.jsonl").read_text().splitlines()
    task = json.loads(lines[1])
    task["source"] = "Banana"
    (bad / "test.jsonl").write_text("\n".join([lines[0], json.dumps(task), *lines[2:]]) + "\n")
    k1 = json.loads((bad / "kitchens" / "1.json").read_text())
    del k1["pools"]
    (bad / "kitchens" / "1.json").write_text(json.dumps(k1))
    m = json.loads((bad / "manifest.json").read_text())  # the edits pass the checksums: a careful hand-edit
    m["files"]["test.jsonl"] = sha256_file(bad / "test.jsonl")
    m["files"]["kitchens/1.json"] = sha256_file(bad / "kitchens" / "1.json")
    (bad / "manifest.json").write_text(json.dumps(m))
    with pytest.raises(DataError, match=re.escape(f"{bad / 'test.jsonl'}:2: not a task")):
        ds.load_tasks(bad, "test")
    with pytest.raises(DataError, match=re.escape(f"{bad / 'kitchens' / '1.json'}: a kitchen file with a bad field")):
        ds.load_kitchen(bad, 1)
    m["files"].pop("val.jsonl")
    (bad / "manifest.json").write_text(json.dumps(m))
    with pytest.raises(DataError, match="has no entry for val.jsonl"):
        ds.load_tasks(bad, "val")


def test_too_few_placements_for_the_fixed_sets_is_a_user_error(tmp_path):
    with pytest.raises(UserError, match="the fixed val set: kitchen 21: no Apple and Bread placements"):
        generate(tmp_path / "x", "dataset.min_distance=50")


def test_env_refuses_a_dataset_of_other_kitchens(tiny_dir):
    from objdis.config import load_config
    from objdis.task.make import env_config

    with pytest.raises(UserError, match="made for tiny kitchens but the env loads full ones"):
        env_config(load_config([f"env.dataset_dir={tiny_dir}"]))
    assert env_config(load_config(["profile=tiny", f"env.dataset_dir={tiny_dir}"])).dataset_dir == str(tiny_dir)
    with pytest.raises(UserError, match="has no val kitchens"):
        env_config(load_config(["profile=tiny", "env.split=val", f"env.dataset_dir={tmp_copy_without(tiny_dir, 21)}"]))


def test_task_subset_is_seeded_ordered_and_spread():
    from objdis.task.dataset import task_subset

    tasks = list(range(1000))  # stands in for the split's tasks: only their order matters
    assert task_subset(tasks, None) == tasks
    assert task_subset(tasks, 5) == [0, 1, 2, 3, 4]
    assert task_subset(tasks, 2000, seed=3) == tasks
    a, b = task_subset(tasks, 300, seed=0), task_subset(tasks, 300, seed=0)
    assert a == b and a == sorted(a) and len(set(a)) == 300
    assert a != task_subset(tasks, 300, seed=1)
    # spread over the split: every fifth of it (a test kitchen's share) holds some of the subset
    assert all(any(k * 200 <= t < (k + 1) * 200 for t in a) for k in range(5))
