"""Tests of the object catalog (objdis.sim.objects): physics at rest, sizes, determinism, MJCF names."""

from __future__ import annotations

import hashlib
import os
import subprocess
import sys

import mujoco
import numpy as np
import pytest

from objdis.sim import objects as O
from objdis.sim.mjcf_common import DEFAULTS_XML, OBJECT_BIT, ROBOT_BIT, STRUCTURE_BIT
from objdis.sim.world import mujoco_warnings

ALL = O.CATEGORIES + O.DISTRACTOR_CATEGORIES

# Realistic full sizes in cm: (min x, min y, min z), (max x, max y, max z), and mass bounds in kg.
# x is the long horizontal axis where there is one (bread, potato, pan + handle, spatula, egg).
SIZE_CM = {
    "Apple": ((6.5, 6.5, 6.0), (10.5, 10.5, 10.5), (0.10, 0.35)),
    "Bread": ((20, 9, 8), (30, 15, 13), (0.25, 0.8)),
    "Tomato": ((5, 5, 4), (9, 9, 7.5), (0.06, 0.2)),
    "Lettuce": ((13, 13, 10), (21, 21, 16), (0.3, 1.0)),
    "Pot": ((24, 18, 9), (34, 27, 15), (0.8, 2.6)),
    "Mug": ((9, 6, 7.5), (13.5, 10, 12), (0.15, 0.6)),
    "Potato": ((7.5, 4.5, 4), (13, 8.5, 7.5), (0.1, 0.4)),
    "Pan": ((36, 20, 5), (50, 31, 11), (0.5, 1.8)),
    "Egg": ((4.5, 3.5, 3.2), (7.5, 5.5, 5.5), (0.03, 0.1)),
    "Spatula": ((25, 5, 0.8), (37, 10, 3), (0.04, 0.15)),
    "Cup": ((5.5, 5.5, 8), (9.5, 9.5, 12.5), (0.05, 0.3)),
    "SoapBottle": ((5.5, 4.5, 15), (9, 9, 21), (0.15, 0.6)),
    "Plate": ((20, 20, 1.2), (29, 29, 3.5), (0.25, 0.9)),
    "Bowl": ((12, 12, 4.5), (18, 18, 7.5), (0.15, 0.6)),
    "Bottle": ((5.5, 5.5, 21), (9, 9, 30), (0.4, 1.6)),
    "Box": ((15, 5, 22), (23, 9, 32), (0.2, 0.8)),
}


def scene_xml(placements: list[tuple[O.ObjectInstance, str, tuple[float, float, float]]]) -> str:
    """A floor plus the given (instance, body name, position) placements, assets de-duplicated."""
    unique = {inst.key: inst for inst, _, _ in placements}
    assets = "".join(O.object_assets(inst) for inst in unique.values())
    bodies = "".join(O.object_body(inst, name, pos) for inst, name, pos in placements)
    return f"""<mujoco>
  <option timestep="0.005" integrator="implicitfast"/>
  {DEFAULTS_XML}
  <asset>{assets}</asset>
  <worldbody>
    <geom name="floor" type="plane" size="10 10 0.1" contype="{STRUCTURE_BIT}"
          conaffinity="{OBJECT_BIT | ROBOT_BIT}" friction="0.9 0.005 0.0001" solref="0.005 1"/>
    {bodies}
  </worldbody>
</mujoco>"""


def test_interface_constants():
    assert O.CATEGORIES == ("Apple", "Bread", "Tomato", "Lettuce", "Pot", "Mug",
                            "Potato", "Pan", "Egg", "Spatula", "Cup", "SoapBottle")  # fmt: skip
    assert O.TRAIN_OBJECTS == O.CATEGORIES[:6] and O.NOVEL_OBJECTS == O.CATEGORIES[6:]
    assert O.DISTRACTOR_CATEGORIES == ("Plate", "Bowl", "Bottle", "Box")
    assert O.N_INSTANCES == 6
    assert set(O.SCENE_INSTANCES).isdisjoint(O.QUERY_INSTANCES)
    assert sorted(O.SCENE_INSTANCES + O.QUERY_INSTANCES) == list(range(O.N_INSTANCES))
    insts = O.all_instances()
    assert len(insts) == len(ALL) * O.N_INSTANCES
    assert len({i.key for i in insts}) == len(insts)
    assert O.instance("Apple", 3).key == "Apple_3"


@pytest.mark.parametrize("category", ALL)
def test_instances_rest_stably(category):
    """Dropped 1 mm above the floor, every instance settles upright, in place, without warnings."""
    for index in range(O.N_INSTANCES):
        inst = O.instance(category, index)
        model = mujoco.MjModel.from_xml_string(
            scene_xml([(inst, "obj", (0.0, 0.0, inst.bottom_offset + 0.001))])
        )
        data = mujoco.MjData(model)
        start = data.qpos[:3].copy()
        for _ in range(round(1.5 / model.opt.timestep)):
            mujoco.mj_step(model, data)
        assert mujoco_warnings(data) == [], inst.key
        speed = np.linalg.norm(data.qvel[:3])
        drift = np.linalg.norm(data.qpos[:2] - start[:2])
        tilt = np.degrees(np.arccos(np.clip(data.xmat[1].reshape(3, 3)[2, 2], -1, 1)))
        assert speed < 0.01, f"{inst.key} still moving at {speed:.4f} m/s"
        assert drift < 0.02, f"{inst.key} drifted {drift:.4f} m"
        assert tilt < 20, f"{inst.key} tipped {tilt:.1f} deg"
        # bottom_offset is right: the body ends at its nominal height (a little contact penetration).
        assert abs(data.qpos[2] - inst.bottom_offset) < 0.003, inst.key


@pytest.mark.parametrize("category", ALL)
def test_sizes_realistic_and_instances_differ(category):
    lo, hi, (m_lo, m_hi) = SIZE_CM[category]
    insts = [O.instance(category, i) for i in range(O.N_INSTANCES)]
    for inst in insts:
        dims = 200 * np.array(inst.half_extents)
        assert np.all(dims >= lo) and np.all(dims <= hi), f"{inst.key}: {dims.round(1)} cm not in {lo}..{hi}"
        assert m_lo <= inst.mass <= m_hi, f"{inst.key}: {inst.mass:.3f} kg"
        assert inst.bottom_offset == pytest.approx(inst.half_extents[2])
        assert max(inst.half_extents[:2]) - 1e-6 <= inst.radius <= np.hypot(*inst.half_extents[:2]) + 1e-6
        assert all(0 <= c <= 1 for c in inst.rgba) and inst.rgba[3] == 1.0
    looks = {(inst.scale, inst.rgba) for inst in insts}
    assert len(looks) == len(insts), "two instances are identical"
    assert len({inst.rgba for inst in insts}) >= 3, "too little colour variety"
    assert np.ptp([inst.scale[2] for inst in insts]) > 0.05, "too little size variety"


def test_determinism():
    a = [O.instance(c, i) for c in ALL for i in range(O.N_INSTANCES)]
    assert a == [O.instance(c, i) for c in ALL for i in range(O.N_INSTANCES)]
    before = [(O.object_assets(x), O.object_body(x, "b", (0.1, 0.2, 0.3))) for x in a]
    digest = hashlib.sha256("".join(s for pair in before for s in pair).encode()).hexdigest()
    # built from scratch in other processes, in either order: nothing may depend on call order, the
    # process's state or its hash seed
    for order in ("xs", "xs[::-1]"):
        code = (
            "import hashlib; from objdis.sim import objects as O\n"
            "xs = [(c, i) for c in O.CATEGORIES + O.DISTRACTOR_CATEGORIES for i in range(O.N_INSTANCES)]\n"
            f"built = {{k: O.instance(*k) for k in {order}}}\n"
            "body = lambda x: O.object_assets(x) + O.object_body(x, 'b', (0.1, 0.2, 0.3))\n"
            "text = ''.join(body(built[k]) for k in xs)\n"
            "print(hashlib.sha256(text.encode()).hexdigest())"
        )
        env = dict(os.environ, PYTHONHASHSEED="12345")
        out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                             check=True)
        assert out.stdout.strip() == digest, order


def test_instances_coexist_in_one_model():
    a0, a1, pot, mug = (
        O.instance("Apple", 0),
        O.instance("Apple", 1),
        O.instance("Pot", 2),
        O.instance("Mug", 3),
    )
    placements = [(a0, "apple_a", (0, 0, 0.1)), (a0, "apple_b", (0.3, 0, 0.1)),
                  (a1, "apple_c", (0.6, 0, 0.1)), (pot, "pot", (1.0, 0, 0.2)),
                  (mug, "mug", (1.5, 0, 0.1))]  # fmt: skip
    model = mujoco.MjModel.from_xml_string(scene_xml(placements))
    for _, name, _ in placements:
        body = model.body(name)
        assert model.joint(f"{name}_joint").type == mujoco.mjtJoint.mjJNT_FREE
        assert model.site(f"{name}_center").bodyid == body.id
        n_geoms = int(body.geomnum[0])
        for k in range(n_geoms):
            assert model.geom(f"{name}_g{k}").bodyid == body.id
    assert model.nbody == 1 + len(placements)


def test_mass_geoms_and_mesh_budget():
    """Body masses match, geoms use the shared classes, the bounds enclose the geometry."""
    insts = O.all_instances()
    placements = [(inst, f"b{k}", (0.0, 0.0, 0.0)) for k, inst in enumerate(insts)]
    model = mujoco.MjModel.from_xml_string(scene_xml(placements))
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    for inst, name, _ in placements:
        body = model.body(name)
        assert body.mass[0] == pytest.approx(inst.mass, rel=0.05), inst.key
        geoms = range(int(body.geomadr[0]), int(body.geomadr[0] + body.geomnum[0]))
        tris, pts = 0, []
        for g in geoms:
            visual = model.geom_contype[g] == 0 and model.geom_conaffinity[g] == 0
            assert visual or (model.geom_contype[g] == OBJECT_BIT and model.geom_group[g] == 0)
            rot, pos = data.geom_xmat[g].reshape(3, 3), data.geom_xpos[g]
            if model.geom_type[g] == mujoco.mjtGeom.mjGEOM_MESH:
                mid = model.geom_dataid[g]
                adr, num = model.mesh_vertadr[mid], model.mesh_vertnum[mid]
                pts.append(model.mesh_vert[adr : adr + num] @ rot.T + pos)
                tris += int(model.mesh_facenum[mid])
            elif model.geom_type[g] == mujoco.mjtGeom.mjGEOM_BOX:
                signs = np.array([[i, j, k] for i in (-1, 1) for j in (-1, 1) for k in (-1, 1)])
                pts.append((signs * model.geom_size[g]) @ rot.T + pos)
        assert tris < 600, f"{inst.key}: {tris} triangles"
        pts = np.vstack(pts)
        half = np.array(inst.half_extents)
        assert np.all(np.abs(pts) <= half + 2e-4), inst.key
        assert pts[:, 2].min() == pytest.approx(-inst.bottom_offset, abs=2e-4), inst.key
        assert np.linalg.norm(pts[:, :2], axis=1).max() <= inst.radius + 2e-4, inst.key


def test_unknown_category_or_index():
    with pytest.raises(ValueError, match="Apple.*SoapBottle.*Box"):
        O.instance("Banana", 0)
    with pytest.raises(ValueError, match="0..5"):
        O.instance("Apple", O.N_INSTANCES)
    with pytest.raises(ValueError):
        O.instance("Apple", -1)
