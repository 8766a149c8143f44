"""Compiling MJCF that includes the robot file (served from the package, no files written)."""

from __future__ import annotations

import functools
from importlib import resources

import mujoco

ROBOT_FILE = "robot.xml"


@functools.cache
def robot_xml() -> bytes:
    return resources.files("objdis.sim").joinpath("assets", ROBOT_FILE).read_bytes()


def compile_xml(xml: str) -> mujoco.MjModel:
    """Compile a scene whose MJCF has `<include file="robot.xml"/>`."""
    return mujoco.MjModel.from_xml_string(xml, {ROBOT_FILE: robot_xml()})
