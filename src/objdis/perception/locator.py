"""m-VOLE's object location estimator: where the target is, kept while it is out of view.

Each step the masked depth is back-projected to 3D points; their mean and count are that frame's
observation. Observations are kept in the episode's start frame as the agent believes it (its
odometry), aggregated as the original: the point-count-weighted mean of every point seen so far
(`weighting="count"`), or with weights (i + 1) * n_i so later frames count more when the odometry
drifts (`"recency"`, the original's choice under motion noise). The output is the original's
per-axis |R^-1 (hand - estimate)| in the current (believed) agent frame, [4, 4, 4] before the object
was first seen; `signed=True` gives (estimate - hand) per axis and a 0/1 validity flag instead.

`weighting="mode"` (not the original's; off by default) is for masks with false alarms (a predicted
mask marking another object some frames): every frame's mean is kept with its point count, and the estimate
is the count-weighted mean of the frames within `mode_radius_m` of the frame whose neighbourhood holds the
most points: the place seen most, not the average of every place marked.

`frame_point="median"` (not the original's; off by default) takes a frame's observation as the per-axis median of
its points instead of their mean: a predicted mask that spills past its object's outline onto the counter or
wall behind it pulls the mean back by the spill's share of the pixels; the median stays on the object while
the spill is under half of them.

`restart_m` (not the original's; off by default): when a frame's mean lies farther than this from the
aggregate, the object has moved (the arm pushed it, it fell): the aggregate restarts from that frame
instead of averaging the old place in. By default only the source's estimate restarts
(`restart_roles`): the arm pushes the source while reaching for it, while the destination is rarely
moved and a close, partial view of a big one (a pot at the frame's edge) shifts its frame mean by more
than 10 cm (measured on 200 expert test episodes: restart 0.1 m on both took the destination's p90 from
6.0 to 8.1 cm and the source's from 9.9 to 7.5 cm).

`forget_after` (not the original's; 0, never, by default) is negative evidence, for predicted masks' false
alarms: a step on which the estimate's place is in clear view (`in_view`, judged by the stage from the camera:
inside the frame, within `forget_range_m`, the frame's depth there not nearer than the estimate) while no
masked point lies within `forget_radius_m` of it is a look that found nothing; after `forget_after` such steps
in a row the estimate is forgotten (the policy's input as before the first sighting) and the next marked frame
starts it anew. The count-weighted mean otherwise keeps a false alarm until enough true pixels outweigh it.

`confirm_frames` (not the original's; 1, the first observation, by default) is for false alarms that come and
go: an estimate is born only once that many observations (frames with a mask, any steps apart) lie within
`confirm_radius_m` of one another, and from those; until then the policy's input is as before the first
sighting. After a restart or a forgetting the next estimate needs the same confirmation. A false alarm marked
on one frame then never leads the policy; one marked on the same wrong place frame after frame still does.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from objdis.perception.geometry import agent_to_start
from objdis.task.odometry import start_to_agent

UNSEEN = 4.0  # the original's output before the object is first seen (m, per axis)
WEIGHTINGS = ("count", "recency", "mode")
FRAME_POINTS = ("mean", "median")
RESTART_ROLES = ("source", "both")


@dataclass(frozen=True)
class LocatorConfig:
    weighting: str = "count"  # count (no noise, the original's default) | recency ((i + 1) * n_i, under noise)
    # | mode: the place marked most (beyond the paper: for predicted masks' false alarms)
    signed: bool = False  # False: |hand - estimate| per axis (the original); True: signed + validity flag
    min_points: int = 1  # a frame with fewer masked points is not an observation
    restart_m: float | None = None  # a frame this far from the aggregate restarts it (None: never, the original)
    restart_roles: str = "source"  # whose estimate restarts: source (what the arm pushes) | both (read by the stage)
    mode_radius_m: float = 0.3  # weighting="mode": the frames whose means lie this close count as one place
    frame_point: str = "mean"  # a frame's observation: the mean of its points (the original) | median: per axis
    # (beyond the paper: a predicted mask spilling onto what lies behind its object moves the mean, not the median)
    forget_after: int = 0  # steps in a row with the estimate's place in clear view and unmarked before it is
    # forgotten (0: never, the original; beyond the paper: a false alarm looked at and not found again)
    forget_range_m: float = 1.0  # in clear view: within this horizontal distance of the agent (a closer look)
    forget_radius_m: float = 0.2  # unmarked: no masked point of the step this close to the estimate
    confirm_frames: int = 1  # observations that must agree (within confirm_radius_m) before an estimate is born
    # (1: the first one, the original; beyond the paper: a false alarm marked once does not start an estimate)
    confirm_radius_m: float = 0.3  # agree: their points' means this close

    def __post_init__(self):
        if self.restart_roles not in RESTART_ROLES:
            raise ValueError(f"restart_roles must be one of {RESTART_ROLES}, got {self.restart_roles!r}")
        if self.restart_m is not None and not self.restart_m > 0:
            raise ValueError(f"restart_m must be > 0 (or None), got {self.restart_m}")
        if self.weighting not in WEIGHTINGS:
            raise ValueError(f"weighting must be one of {WEIGHTINGS}, got {self.weighting!r}")
        if not self.mode_radius_m > 0:
            raise ValueError(f"mode_radius_m must be > 0, got {self.mode_radius_m}")
        if self.frame_point not in FRAME_POINTS:
            raise ValueError(f"frame_point must be one of {FRAME_POINTS}, got {self.frame_point!r}")
        if self.min_points < 1:
            raise ValueError(f"min_points must be >= 1, got {self.min_points}")
        if self.forget_after < 0:
            raise ValueError(f"forget_after must be >= 0 (0: never), got {self.forget_after}")
        if self.confirm_frames < 1:
            raise ValueError(f"confirm_frames must be >= 1 (1: the first observation), got {self.confirm_frames}")
        if not self.confirm_radius_m > 0:
            raise ValueError(f"confirm_radius_m must be > 0, got {self.confirm_radius_m}")
        if not (self.forget_range_m > 0 and self.forget_radius_m > 0):
            raise ValueError(f"forget_range_m and forget_radius_m must be > 0, got {self.forget_range_m}, "
                             f"{self.forget_radius_m}")

    @property
    def size(self) -> int:
        return 4 if self.signed else 3


class ObjectLocator:
    """One target's estimate over an episode: `reset()`, then `observe(...)` every step, `output(...)`."""

    def __init__(self, cfg: LocatorConfig | None = None):
        self.cfg = cfg or LocatorConfig()
        self.reset()

    def reset(self) -> None:
        self.weighted_sum = np.zeros(3)  # sum of weight * frame mean, start frame
        self.weight = 0.0
        self.frames = 0  # frames of the episode so far (the i of the recency weight)
        self.means: list[np.ndarray] = []  # weighting="mode": every observation's mean, its count, and the points
        self.counts: list[float] = []  # within mode_radius_m of it (itself included)
        self.support: list[float] = []
        self.misses = 0  # forget_after: steps in a row its place was in clear view and unmarked
        self.forgotten = 0  # estimates forgotten this episode
        self.pending: list[tuple[np.ndarray, float, int]] = []  # confirm_frames: observations before the birth

    def _clear(self) -> None:
        """No estimate: as before the first sighting (a restart, or one forgotten)."""
        self.weighted_sum, self.weight = np.zeros(3), 0.0
        self.means, self.counts, self.support = [], [], []
        self.misses = 0
        self.pending = []

    @property
    def seen(self) -> bool:
        return self.weight > 0.0

    def observe(self, points_agent: np.ndarray, belief: tuple[float, float, float], in_view: bool = False) -> None:
        """This step's masked points (N, 3) in the agent frame (right, up, forward), and the believed
        pose (x, z, yaw) in the start frame. An empty observation keeps the estimate (occlusion). ``in_view``:
        whether the estimate's place (before this step) is in clear view of the camera (cfg.forget_after)."""
        i = self.frames
        self.frames += 1
        n = len(points_agent)
        points = agent_to_start(belief, points_agent) if n else np.zeros((0, 3))
        if self.cfg.forget_after and self.seen:
            self._look(points, in_view)
        if n < self.cfg.min_points:
            return
        # the frame's observation: its points' mean (the original) or per-axis median (cfg.frame_point)
        point = points.mean(axis=0) if self.cfg.frame_point == "mean" else np.median(points, axis=0)
        if (self.cfg.restart_m is not None and self.seen
                and np.linalg.norm(point - self.estimate_start()) > self.cfg.restart_m):
            self._clear()  # the object moved: forget where it was
        if self.seen or self.cfg.confirm_frames == 1:
            self._add(point, float(n), i)
            return
        # before the birth (cfg.confirm_frames): born once that many observations agree, from those that do
        self.pending.append((point, float(n), i))
        agree = [o for o in self.pending if np.linalg.norm(o[0] - point) <= self.cfg.confirm_radius_m]
        if len(agree) >= self.cfg.confirm_frames:
            self.pending = []
            for o in agree:
                self._add(*o)

    def _add(self, point: np.ndarray, n: float, i: int) -> None:
        """One observation (its point, point count and frame index) into the aggregate."""
        if self.cfg.weighting == "mode":
            self._add_mode(point, n)
        w = n if self.cfg.weighting == "count" else (i + 1) * n  # (mode: only `seen` reads it)
        self.weighted_sum += w * point
        self.weight += w

    def _look(self, points_start: np.ndarray, in_view: bool) -> None:
        """Negative evidence (cfg.forget_after): a step with the estimate's place in clear view and none of the
        step's points near it is a miss; ``forget_after`` misses in a row forget the estimate."""
        e = self.estimate_start()
        marked = len(points_start) and np.min(np.linalg.norm(points_start - e, axis=1)) <= self.cfg.forget_radius_m
        self.misses = self.misses + 1 if in_view and not marked else 0
        if self.misses >= self.cfg.forget_after:
            self._clear()
            self.forgotten += 1

    def _add_mode(self, mean: np.ndarray, n: float) -> None:
        near = [j for j, m in enumerate(self.means) if np.linalg.norm(m - mean) <= self.cfg.mode_radius_m]
        for j in near:
            self.support[j] += n
        self.means.append(mean)
        self.counts.append(n)
        self.support.append(n + sum(self.counts[j] for j in near))

    def estimate_start(self) -> np.ndarray | None:
        """The aggregated estimate in the start frame (x, up, z), None before the first observation."""
        if not self.seen:
            return None
        if self.cfg.weighting == "mode":
            best = self.means[int(np.argmax(self.support))]  # (ties: the earliest place)
            near = [j for j, m in enumerate(self.means) if np.linalg.norm(m - best) <= self.cfg.mode_radius_m]
            return sum(self.counts[j] * self.means[j] for j in near) / sum(self.counts[j] for j in near)
        return self.weighted_sum / self.weight

    def estimate_agent(self, belief: tuple[float, float, float]) -> np.ndarray | None:
        """The estimate in the believed agent frame (right, up, forward)."""
        e = self.estimate_start()
        return None if e is None else start_to_agent(belief, e)

    def output(self, hand_agent: np.ndarray, belief: tuple[float, float, float]) -> np.ndarray:
        """The policy's input: per-axis |hand - estimate| (or signed + validity) in the believed agent frame."""
        return self.output_of(self.estimate_agent(belief), hand_agent)

    def output_of(self, estimate_agent: np.ndarray | None, hand_agent: np.ndarray) -> np.ndarray:
        """:meth:`output` from the estimate in the believed agent frame (:meth:`estimate_agent`, None: unseen)."""
        if estimate_agent is None:
            out = np.zeros(4) if self.cfg.signed else np.full(3, UNSEEN)
            return out.astype(np.float32)
        d = estimate_agent - np.asarray(hand_agent, dtype=np.float64)
        return (np.append(d, 1.0) if self.cfg.signed else np.abs(d)).astype(np.float32)
