"""Shared fixtures: a hand-built test room (known geometry) for the physics and sensor checks."""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")
if os.environ.get("PYTEST_XDIST_WORKER"):  # pytest-xdist: a worker per core, one torch thread each (set before
    os.environ.setdefault("OMP_NUM_THREADS", "1")  # torch is imported; an oversubscribed update runs ~10x slower)

import mujoco  # noqa: E402
import pytest  # noqa: E402

from objdis.sim.compile import compile_xml  # noqa: E402
from objdis.sim.mjcf_common import DEFAULTS_XML  # noqa: E402

# A 6 x 4 m room: wall at x = 3 (inner face 2.95), a 0.9 m counter from x = 0.7 to 1.3 around y = 0,
# an apple-sized sphere and a mug-sized cylinder on it, a box on the floor at y = -1.2.
TEST_ROOM = f"""
<mujoco model="test_room">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.005" integrator="implicitfast"/>
  <include file="robot.xml"/>
  <statistic extent="1" center="0 0 1"/>
  <visual><global offwidth="256" offheight="256"/><quality shadowsize="0" offsamples="0"/>
    <map znear="0.01" zfar="20"/></visual>
  {DEFAULTS_XML}
  <worldbody>
    <light name="sun" pos="0 0 3" dir="0 0 -1" castshadow="false"/>
    <geom name="floor" class="structure" type="plane" size="5 5 0.1" rgba="0.6 0.6 0.6 1"/>
    <geom name="wall_east" class="structure" pos="3 0 1.25" size="0.05 3 1.25" rgba="0.8 0.8 0.7 1"/>
    <geom name="counter" class="structure" pos="1.0 0 0.45" size="0.3 0.6 0.45" rgba="0.5 0.4 0.3 1"/>
    <body name="Apple" pos="0.80 0 0.94"><freejoint name="Apple_joint"/>
      <geom name="Apple_g0" class="object" type="sphere" size="0.04" rgba="1 0 0 1" mass="0.2"/></body>
    <body name="Mug" pos="0.80 0.35 0.95"><freejoint name="Mug_joint"/>
      <geom name="Mug_g0" class="object" type="cylinder" size="0.04 0.05" rgba="0 0 1 1" mass="0.3"/></body>
    <body name="Box" pos="0.6 -1.2 0.1"><freejoint name="Box_joint"/>
      <geom name="Box_g0" class="object" type="box" size="0.1 0.1 0.1" rgba="0 1 0 1" mass="0.5"/></body>
    <camera name="topdown" pos="0 0 6" fovy="60"/>
  </worldbody>
</mujoco>
"""
TEST_OBJECTS = ["Apple", "Mug", "Box"]


@pytest.fixture
def room_model() -> mujoco.MjModel:
    return compile_xml(TEST_ROOM)


@pytest.fixture
def room_world(room_model):
    from objdis.sim import robot as rb
    from objdis.sim.world import World

    w = World(room_model, TEST_OBJECTS)
    w.reset()
    w.set_robot(rb.RobotState(0.0, 0.0, 0.0, rb.ARM_START_HEIGHT, rb.ARM_START_HAND, 30.0))
    w.settle(0.5)
    w.take_snapshot()
    return w


@pytest.fixture(scope="session")
def stand_in_queries(tmp_path_factory):
    """A query bank of one flat-coloured 64 px crop per category (the real ones: gen-dataset dataset=queries)."""
    import json

    import cv2
    import numpy as np

    from objdis.sim import objects as ob

    root = tmp_path_factory.mktemp("queries") / "queries"
    images = []
    for i, c in enumerate(ob.CATEGORIES):
        (root / c).mkdir(parents=True)
        cv2.imwrite(str(root / c / "0.png"), np.full((64, 64, 3), 20 * i, np.uint8))
        images.append({"category": c, "file": f"{c}/0.png"})
    (root / "manifest.json").write_text(json.dumps({"format": "objdis-queries", "version": 1, "images": images}))
    return root


@pytest.fixture(scope="session")
def tiny_tasks(tmp_path_factory):
    """The tiny task dataset (3 kitchens: 1 train, 1 val, 1 test), generated once per test session. Tests
    that change a dataset copy it first."""
    from objdis.cli.gen_dataset import run_gen_dataset

    out = tmp_path_factory.mktemp("tiny") / "tasks-tiny"
    run_gen_dataset(["profile=tiny", f"dataset.out={out}"], progress=False)
    return out


@pytest.fixture(scope="session")
def tiny_agents(tiny_tasks, stand_in_queries, tmp_path_factory):
    """(out_dir, overrides without out_dir): every row of agents=tiny trained (32 frames), shipped and evaluated
    once per test session, for the sweeps and experiments that evaluate them; its shipped files and evaluations
    stay where they are whatever out_dir a test adds. Tests must not change its files."""
    import torch

    from objdis.cli.main import main
    from objdis.perception import seg_model
    from objdis.perception.segmenter import ConditionalSegmenter

    out = tmp_path_factory.mktemp("tiny-agents")
    torch.manual_seed(0)  # an untrained segmenter stands in for the predicted-mask rows'
    seg_model.save(out / "segmenter.pt", ConditionalSegmenter(query_fusion="global"), query_size=64, trained={},
                   half=True)
    args = ["agents=tiny", f"segmenter.checkpoint={out / 'segmenter.pt'}", f"paths.tasks={tiny_tasks}",
            f"paths.queries={stand_in_queries}", "env.query_size=64",
            "policy.query_extractor=random", "env.max_steps=20", f"agents.ship_dir={out / 'ship'}",
            f"agents.out={out / 'agents'}"]
    assert main(["agents", "run", *args, f"out_dir={out}"]) == 0
    return out, args


def pytest_collection_modifyitems(config, items):
    """Under pytest-xdist (`make test` runs two workers, --dist loadgroup): a test file's tests stay on one
    worker (its module fixtures are built once), and every test of the session-wide tiny agents on one worker
    (they are trained and evaluated once, not once a worker)."""
    for item in items:
        group = "tiny_agents" if "tiny_agents" in getattr(item, "fixturenames", ()) else item.nodeid.split("::")[0]
        item.add_marker(pytest.mark.xdist_group(group))
