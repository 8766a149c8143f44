"""The grasp hint of a placement: a base pose (on the free-region grid, a heading k * 45 deg) and an arm
configuration that puts the magnet on the object with the hand 2-3 cm above its top, checked free of
structure in MuJoCo together with its approach (6 cm higher) and the retracted arm at that height.

The object must lie 0.28-0.56 m ahead of the arm root and within 30 deg of straight ahead; the arm
height is one the MoveArmHeight actions reach from the start, and the hand keeps 4 cm of reach to
spare (slack for the expert's base placement).
"""

from __future__ import annotations

import math

import numpy as np

from objdis.data import r5
from objdis.sim import robot as rb
from objdis.sim.world import World

HEADINGS_DEG = tuple(45 * k for k in range(8))
GRASP_ABOVE = (0.03, 0.02)  # hand targets tried above the object's top (m); the magnet (6 cm) must touch it
APPROACH_ABOVE = 0.06  # the approach configuration: this much higher than the grasp one
REACH_SPARE = 0.04  # the grasp must leave this much reach (base placement slack for the expert)
REACH_BAND = (0.28, 0.56)  # horizontal arm root -> object distance of a grasp pose (m)
BEARING_MAX_DEG = 30.0  # the object this close to straight ahead of the arm root
HEIGHT_LATTICE = np.round(np.arange(0, 21) * rb.HEIGHT_STEP, 6)  # arm heights the actions reach from 0.4
MAX_BASES = 12  # base poses tried in MuJoCo, best scored first
SAME_BASE_M = 0.08  # a base this close to a tried one with the same heading is not tried again


def grasp_hint(world: World, free_xy: np.ndarray, i: int, p: np.ndarray, top: float, horizon: float,
               max_distance: float) -> list[float] | None:
    """[x, y, yaw deg, arm height, hand x, y, z (arm-root frame)] that puts the magnet on object i (at p,
    its top at height ``top``), from a base of ``free_xy`` within ``max_distance``; None if none."""
    near = free_xy[np.hypot(free_xy[:, 0] - p[0], free_xy[:, 1] - p[1]) <= max_distance]
    if len(near) == 0 or top + GRASP_ABOVE[0] > rb.LIFT_MAX_M + 0.1:
        return None
    yaws = np.radians(np.array(HEADINGS_DEG, float))
    bx = np.repeat(near[:, 0], 8)
    by = np.repeat(near[:, 1], 8)
    yw = np.tile(yaws, len(near))
    dx, dy = p[0] - bx, p[1] - by
    c, sn = np.cos(yw), np.sin(yw)
    fwd = dx * c + dy * sn
    right = dx * sn - dy * c
    hz = fwd - rb.ARM_ROOT_FORWARD_M
    lifts = rb.LIFT_MIN_M + HEIGHT_LATTICE * (rb.LIFT_MAX_M - rb.LIFT_MIN_M)
    k_hi = int(np.searchsorted(lifts, top + GRASP_ABOVE[0] - 1e-9))  # lowest lift at or above the target
    options = [k for k in (k_hi, k_hi - 1) if 0 <= k < len(lifts)]
    if not options:
        return None
    dist = np.sqrt(right**2 + hz**2 + (top + GRASP_ABOVE[0] - lifts[options[0]]) ** 2)
    horiz = np.hypot(right, hz)
    bearing = np.abs(np.arctan2(right, hz))
    ok = ((horiz >= REACH_BAND[0]) & (horiz <= REACH_BAND[1]) & (bearing <= math.radians(BEARING_MAX_DEG))
          & (dist <= rb.REACH_MAX_M - REACH_SPARE))
    idx = np.flatnonzero(ok)
    if len(idx) == 0:
        return None
    score = np.abs(horiz[idx] - sum(REACH_BAND) / 2) + 0.2 * bearing[idx]
    idx = idx[np.argsort(score, kind="stable")]
    tried: list[tuple[float, float, float]] = []
    for k in idx:
        if len(tried) >= MAX_BASES:
            break
        if any(t[2] == yw[k] and math.hypot(t[0] - bx[k], t[1] - by[k]) < SAME_BASE_M for t in tried):
            continue
        tried.append((bx[k], by[k], yw[k]))
        x, y, yaw = r5(bx[k]), r5(by[k]), float(round(math.degrees(yw[k])))
        for kh in options:
            h = float(HEIGHT_LATTICE[kh])
            for above in GRASP_ABOVE:
                hand = (r5(right[k]), r5(top + above - lifts[kh]), r5(hz[k]))
                if _arm_ok(world, i, x, y, yaw, h, hand, horizon):
                    return [x, y, yaw, h, *hand]
    return None


def _arm_ok(world: World, i: int, x: float, y: float, yaw: float, h: float, hand: tuple,
            horizon: float) -> bool:
    """Do the grasp configuration, its approach and the retracted arm at that height all pass the robot's
    checks, and does the magnet touch object i in the first?"""
    high = (hand[0], hand[1] + APPROACH_ABOVE, hand[2])
    if math.sqrt(sum(v * v for v in hand)) > rb.REACH_MAX_M - REACH_SPARE:
        return False
    if rb.arm_ik(hand) is None or rb.arm_ik(high) is None:
        return False
    yaw_rad = math.radians(yaw)
    states = [rb.RobotState(x, y, yaw_rad, h, hd, horizon) for hd in (hand, high, rb.ARM_START_HAND)]
    if any(rb.self_collision(st) for st in states):  # the arm in the base or the head
        return False
    if any(world.check_state(st)[0] for st in states):
        return False
    return world.magnet_touches(i, states[0])
