"""LoCoBot motion noise on the odometry (m-VOLE's motion-noise ablation, paper Fig. 5).

The noise model is PyRobot's LoCoBot "Movebase" controller as habitat-sim ships it
(`habitat_sim.agent.controls.pyrobot_noisy_controls`): per motion type a 2-d truncated Gaussian on the
translation (forward, lateral) and a 1-d one on the rotation, diagonal covariance, std = sqrt(cov),
each component truncated to mean +- 3 std. :class:`LoCoBotOdometry` plugs into the env's `odometry`
hook (`objdis.task.odometry.Odometry`): the robot moves exactly, only the belief pose is corrupted.

Facts taken from habitat-sim (read, not copied) and followed here:

* the sample is drawn *with* the model's mean (``truncnorm(a, b, loc=mean, scale=std)``), so the
  noise is biased: a LoCoBot overshoots its moves by 7.4 cm and drifts right 3.6 cm on average;
* ``noise = multiplier * sample``: the multiplier scales mean and spread alike;
* every motion gets both parts of its motion type's model: a move adds ``linear_motion.linear`` to
  (forward, lateral) and ``linear_motion.rotation`` to the yaw; a turn adds ``rotational_motion.linear``
  to (forward, lateral) and ``rotational_motion.rotation`` to the yaw;
* the translation sample is in metres along the agent's own axes (component 0 along the direction
  of motion, component 1 along the agent's right), the rotation sample in *radians*;
* the noise follows the motion's sign (a backward move / right turn overshoots backward / right);
  the yaw noise of a move and the translation noise of a turn take the + sign (left / forward);
* the main component's lower bound is raised to ``-0.95 * |commanded amount|`` so that the motion
  never reverses, the bound taken on the sample before the multiplier (as habitat-sim does).

The units question. m-VOLE's released code adds ``linear sample * 0.01`` ("cm -> m", flagged TODO
there) to the position on each move and the rotation sample, read as *degrees*, on each turn (and
neither cross term). With those units the noise at multiplier 1 is ~2.4 mm and ~0.2 deg per action,
two orders of magnitude below what the paper reports: "x=1 corresponds to a noise as large as the
agent step size (20cm)" (Fig. 5), and "even a small noise multiplier x=0.2 can result in a big
divergence" (supplement). habitat-sim's units (metres, radians) give, at x=1, an RMS translation
error of ~0.23 m per 20 cm MoveAhead (forward std 0.138 m, lateral std 0.182 m, mean (0.074, 0.036))
plus ~11 deg of yaw drift: as large as the step. So the default is :data:`HABITAT` (scale 1 m and
1 rad per unit of the sample); :data:`MVOLE_CODE` reproduces the released code's scale (0.01 m, 1 deg,
no cross terms) and is reachable with ``env.motion_noise_units=mvole_code``. The code's two other
quirks (the translation noise added on world axes, turn noise only on turns of one direction) are
not reproduced: the noise is in the agent frame and on turns of both directions.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from objdis.task.odometry import ExactOdometry, Odometry

TRUNCATION_STD = 3.0  # every component is cut at mean +- 3 std (PyRobot / habitat-sim)
NO_REVERSE_FRACTION = 0.95  # the main component never undoes more than 95 % of the commanded motion


@dataclass(frozen=True)
class TruncatedGaussian:
    """A diagonal Gaussian (mean, cov per component) truncated at mean +- 3 std per component."""

    mean: tuple[float, ...]
    cov: tuple[float, ...]

    @property
    def std(self) -> np.ndarray:
        return np.sqrt(np.asarray(self.cov, dtype=float))

    def bounds(self, lower: tuple[float | None, ...] | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Per component (low, high): mean -+ 3 std, the low raised to ``lower[i]`` where given."""
        mean, std = np.asarray(self.mean, dtype=float), self.std
        lo, hi = mean - TRUNCATION_STD * std, mean + TRUNCATION_STD * std
        for i, v in enumerate(lower or ()):
            if v is not None:
                lo[i] = min(max(lo[i], v), hi[i])
        return lo, hi

    def sample(self, rng: np.random.Generator, size: int | None = None,
               lower: tuple[float | None, ...] | None = None) -> np.ndarray:
        """Draws (d,) or (size, d) from ``rng`` by rejection (exact; >= 97 % accepted for these models)."""
        lo, hi = self.bounds(lower)
        mean, std = np.asarray(self.mean, dtype=float), self.std
        n = 1 if size is None else int(size)
        point = lo >= hi  # a zero-std component (or a bound above the mean + 3 std) is a point: no draw loop
        out = mean + std * rng.standard_normal((n, len(mean)))
        out[:, point] = lo[point]
        bad = ((out < lo) | (out > hi)) & ~point
        while bad.any():
            rows, cols = np.nonzero(bad)
            out[rows, cols] = mean[cols] + std[cols] * rng.standard_normal(len(rows))
            bad = ((out < lo) | (out > hi)) & ~point
        return out[0] if size is None else out


@dataclass(frozen=True)
class MotionNoise:
    linear: TruncatedGaussian  # (along the motion, along the agent's right), sample units
    rotation: TruncatedGaussian  # (yaw,), sample units, + = left


# PyRobot LoCoBot, "Movebase" controller (habitat-sim's table; the one m-VOLE uses)
LOCOBOT_MOVEBASE_LINEAR = MotionNoise(TruncatedGaussian((0.074, 0.036), (0.019, 0.033)),
                                      TruncatedGaussian((0.189,), (0.038,)))
LOCOBOT_MOVEBASE_ROTATIONAL = MotionNoise(TruncatedGaussian((0.002, 0.003), (0.0, 0.002)),
                                          TruncatedGaussian((0.219,), (0.019,)))


@dataclass(frozen=True)
class NoiseUnits:
    """What one unit of a sample means, and which parts of the model a motion gets."""

    translation_m: float  # metres per unit of the linear sample
    rotation_rad: float  # radians per unit of the rotation sample
    cross_terms: bool  # a move also gets yaw noise, a turn also translation noise


HABITAT = NoiseUnits(translation_m=1.0, rotation_rad=1.0, cross_terms=True)  # the default (see above)
MVOLE_CODE = NoiseUnits(translation_m=0.01, rotation_rad=math.pi / 180.0, cross_terms=False)
UNITS = {"habitat": HABITAT, "mvole_code": MVOLE_CODE}


class LoCoBotOdometry:
    """Odometry that believes each motion plus LoCoBot Movebase noise times ``multiplier``.

    Called with the true motion (forward m, yaw rad: a turn when |yaw| > |forward|, else a move) and the
    env's rng, it returns the believed (forward m, left m, yaw rad). Each call draws from ``rng`` only,
    so an episode's noise is reproducible from the env's seed. Multiplier 0 returns the exact motion
    and draws nothing. See the module's docstring for the units decision."""

    def __init__(self, multiplier: float, units: str | NoiseUnits = "habitat",
                 linear: MotionNoise = LOCOBOT_MOVEBASE_LINEAR, rotational: MotionNoise = LOCOBOT_MOVEBASE_ROTATIONAL):
        m = float(multiplier)
        if not math.isfinite(m) or m < 0:
            raise ValueError(f"the motion-noise multiplier must be a finite number >= 0, got {multiplier!r}")
        if isinstance(units, str):
            if units not in UNITS:
                raise ValueError(f"unknown motion-noise units {units!r}; use {' or '.join(UNITS)}")
            units = UNITS[units]
        self.multiplier, self.units, self.linear, self.rotational = m, units, linear, rotational

    def __repr__(self) -> str:
        return f"LoCoBotOdometry(multiplier={self.multiplier:g}, units={self.units})"

    def __call__(self, forward_m: float, yaw_rad: float, rng: np.random.Generator) -> tuple[float, float, float]:
        if self.multiplier == 0.0:
            return forward_m, 0.0, yaw_rad
        # a turn rotates more than it translates (1 rad against 1 m; the env's motions are one or the other)
        u, turn = self.units, abs(yaw_rad) > abs(forward_m)
        model = self.rotational if turn else self.linear
        fwd_noise = lat_noise = yaw_noise = 0.0
        if not turn or u.cross_terms:
            lower = None if turn else (-NO_REVERSE_FRACTION * abs(forward_m) / u.translation_m, None)
            f, r = model.linear.sample(rng, lower=lower) * self.multiplier * u.translation_m
            sign = 1.0 if turn else math.copysign(1.0, forward_m + 1e-8)
            fwd_noise, lat_noise = sign * f, sign * r
        if turn or u.cross_terms:
            lower = (-NO_REVERSE_FRACTION * abs(yaw_rad) / u.rotation_rad,) if turn else None
            (y,) = model.rotation.sample(rng, lower=lower) * self.multiplier * u.rotation_rad
            yaw_noise = math.copysign(1.0, yaw_rad + 1e-8) * y if turn else y
        # lateral noise is along the agent's right; the belief moves (forward, left, yaw)
        return forward_m + fwd_noise, -lat_noise, yaw_rad + yaw_noise


def make_odometry(multiplier: float, units: str = "habitat") -> Odometry:
    """The env's odometry for ``env.motion_noise`` / ``env.motion_noise_units``: exact at 0."""
    return ExactOdometry() if multiplier == 0 else LoCoBotOdometry(multiplier, units)
