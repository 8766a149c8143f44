"""The trainer's vector env: N envs stepped in spawned worker processes, observations in shared memory.

Why not `gymnasium.vector.AsyncVectorEnv` (objdis.task.factory.vector_env): the trainer wants a few
things it does not give in one place -- several envs per process (fewer processes than envs on a small
machine), images that never go through a pipe, infos cut down to the few keys the learner reads, seeds that
make a run reproducible whatever the split over processes, and, with predicted masks, one segmenter forward
pass a step for all of a worker's frames (objdis.perception.stage.step_together: AsyncVectorEnv's one env a
process would run it at batch 1). And it is faster here: the trainer's 8 envs (profile=cpu, GT masks, expert
labels) over 2 workers stepped 1.08-1.19x (median 1.11x, 3 rounds; 1.09x in a later 3) the frames/s of the same
envs in AsyncVectorEnv's 8 spawned processes with shared memory on the 2-core machine (`objdis bench train
bench.train_gym_vector=true`, docs/benchmarks.md). Against the raw env in the same layout, `objdis bench train`
measures what the stack costs by stage.

How it works:

* ``workers`` processes are started with the "spawn" context (a process forked from one holding a GL
  context deadlocks in MuJoCo's context creation) and ignore Ctrl-C (objdis.parallel.ignore_interrupts:
  the parent reacts). Worker w owns a contiguous block of envs (the split is as even as possible) and
  steps them one after the other. Each worker makes its own envs -- and so its own renderers -- after
  the start, with ``MUJOCO_GL`` defaulting to egl and one torch thread. ``stage_times()`` gathers each
  process's clock (objdis.stage_clock).
* Observations: the env's ``Dict`` of ``Box`` spaces (read from env 0 in worker 0) gets one shared
  array ``[num_envs, *shape]`` per key (``multiprocessing.shared_memory``, made by the parent once the
  space is known). Workers write their rows; the parent copies them out after each reply. Only the
  small things travel through the pipes: actions, rewards, flags and the ``info_keys`` of each info.
* Auto-reset in the worker, same step: when an episode ends, the row holds the FIRST observation of the
  next episode and the env's info dict gets ``final`` (the final step's ``info_keys`` and ``episode``)
  and ``episode`` (``return``, ``length``, plus the entries of an ``info["episode"]`` dict the env put
  into its final info, e.g. gymnasium's RecordEpisodeStatistics).
* Seeds: env i is reset with ``seed + i`` the first time; every later reset takes its seed from a
  generator of its own, seeded by ``(seed, i)``. So env i sees the same episodes in any process layout
  and with ``in_process=True``, which runs the same code with no processes at all (tests, debugging).
* Blocks in flight on their own (``step_block_async(w, actions)`` / ``step_block_wait(w)``): block w's
  step sent and received alone while the others step, so the parent can compute one block's next actions
  while the other workers work (the trainer's ``train_policy.overlap_workers``). ``blocks`` lists the
  blocks (one, the whole, in_process).
* Failures: an exception in a worker comes back as a RuntimeError carrying the env index and the
  worker's traceback; a worker that dies (killed, crashed) is noticed through its process sentinel and
  raises a RuntimeError naming it instead of hanging. After a worker died the VecEnv is broken: every
  call but ``close()`` raises.
"""

from __future__ import annotations

import multiprocessing as mp
import multiprocessing.connection
import operator
import os
import pickle
import time
import traceback
from collections.abc import Callable
from multiprocessing import shared_memory
from typing import Any

import gymnasium as gym
import numpy as np

from objdis import stage_clock
from objdis.train.interrupts import deferred_interrupts
from objdis.train.vec_worker import SEED_BOUND, EnvBlock, worker_main

__all__ = ["SEED_BOUND", "VecEnv", "check_observation_space", "split_envs"]

CONTEXT = "spawn"  # never fork: rendering deadlocks in a child forked from a process with a GL context
CLOSE_TIMEOUT_S = 10.0  # close(): how long workers get to close their envs before they are terminated


def split_envs(num_envs: int, workers: int) -> list[range]:
    """Contiguous blocks of env indices, one per worker, sizes differing by at most one (larger first)."""
    base, extra = divmod(num_envs, workers)
    blocks, start = [], 0
    for w in range(workers):
        size = base + (1 if w < extra else 0)
        blocks.append(range(start, start + size))
        start += size
    return blocks


def check_observation_space(space: gym.Space) -> gym.spaces.Dict:
    """`space` if it is a Dict of Box spaces (what the shared arrays can hold), else a ValueError."""
    if not isinstance(space, gym.spaces.Dict):
        raise ValueError(f"VecEnv needs a Dict observation space of Box spaces, got {type(space).__name__}")
    for key, sub in space.spaces.items():
        if not isinstance(sub, gym.spaces.Box):
            raise ValueError(f"VecEnv needs a Dict observation space of Box spaces: {key!r} is {sub!r}")
    return space


class VecEnv:
    """`num_envs` envs from `make_env(index)` over `workers` spawned processes (see the module's docstring).

    make_env: picklable (e.g. a functools.partial of a module-level function), called in the worker.
    workers: processes (default and at most num_envs); each owns a contiguous block of envs (0: in_process).
    info_keys: the info entries sent back per env and step (small values only).
    seed: env i's first reset uses seed + i, later ones a seed from a generator seeded by (seed, i).
    in_process: no processes, same API and results (tests, debugging).
    observation_space: the Dict of Box spaces to share (default: env 0's); only its keys are copied.
    """

    def __init__(self, make_env: Callable[[int], gym.Env], num_envs: int, workers: int | None = None,
                 info_keys: tuple[str, ...] = (), seed: int = 0, in_process: bool = False,
                 observation_space: gym.spaces.Dict | None = None):
        if num_envs < 1:
            raise ValueError(f"num_envs must be >= 1, got {num_envs}")
        workers = num_envs if workers is None else workers
        if workers < 0:
            raise ValueError(f"workers must be >= 0, got {workers}")
        in_process = in_process or workers == 0
        seed = operator.index(seed)
        if seed < 0:
            raise ValueError(f"seed must be a non-negative int, got {seed}")
        self.num_envs = num_envs
        self.info_keys = tuple(info_keys)
        self.in_process = in_process
        self.closed = False
        self.reset_infos: list[dict] = []  # the info_keys of each env's info at the last reset()
        self.processes: list[mp.process.BaseProcess] = []
        self._conns: list[mp.connection.Connection] = []
        self._segments: list[shared_memory.SharedMemory] = []
        self._block: EnvBlock | None = None
        self._broken: str | None = None
        self._in_flight: set[int] = set()  # the blocks whose step is sent and not yet received
        self._actions: dict[int, np.ndarray] = {}  # in_process: the actions of the blocks in flight
        self._needs_reset = True
        self.blocks = split_envs(num_envs, 1 if in_process else min(workers, num_envs))
        try:
            if in_process:
                self._block = EnvBlock(range(num_envs), seed, self.info_keys)
                self._block.make(make_env)
                env = self._block.envs[0]
                spaces = (env.observation_space, env.action_space)
            else:
                spaces = self._start(make_env, seed)
            space = spaces[0] if observation_space is None else observation_space
            self.observation_space = check_observation_space(space)
            self.action_space: gym.spaces.Space = spaces[1]
            self._buffers = self._allocate()
        except BaseException:
            self.close()
            raise

    # ------------------------------------------------------------------ start-up
    def _start(self, make_env, seed: int) -> tuple[gym.Space, gym.Space]:
        make_env_bytes = pickle.dumps(make_env)  # a clear error here, not in a worker, if it cannot travel
        os.environ.setdefault("MUJOCO_GL", "egl")  # inherited by the spawned workers
        ctx = mp.get_context(CONTEXT)
        for w, indices in enumerate(self.blocks):
            parent, child = ctx.Pipe()
            p = ctx.Process(target=worker_main, name=f"VecEnv-worker-{w}", daemon=True,
                            args=(child, make_env_bytes, indices, seed, self.info_keys, w == 0))
            p.start()
            child.close()
            self.processes.append(p)
            self._conns.append(parent)
        replies = self._gather()
        return replies[0]

    def _allocate(self) -> dict[str, np.ndarray]:
        """One array [num_envs, *shape] per observation key: shared memory that the workers attach to."""
        buffers, specs = {}, {}
        for key, space in self.observation_space.spaces.items():
            shape = (self.num_envs, *space.shape)
            if self.in_process:
                buffers[key] = np.zeros(shape, dtype=space.dtype)
                continue
            nbytes = max(1, int(np.prod(shape)) * space.dtype.itemsize)
            shm = shared_memory.SharedMemory(create=True, size=nbytes)
            self._segments.append(shm)
            buffers[key] = np.ndarray(shape, dtype=space.dtype, buffer=shm.buf)
            specs[key] = (shm.name, shape, space.dtype.str)
        if self.in_process:
            self._block.attach(buffers)
        else:
            self._send_all([("attach", specs)] * len(self._conns))
            self._gather()
        return buffers

    # ------------------------------------------------------------------ messaging
    def _check_usable(self) -> None:
        if self.closed:
            raise RuntimeError("this VecEnv is closed")
        if self._broken is not None:
            raise RuntimeError(f"this VecEnv is broken ({self._broken}); close it and make a new one")

    def _send_all(self, messages: list) -> None:
        for w, (conn, msg) in enumerate(zip(self._conns, messages, strict=True)):
            try:
                conn.send(msg)
            except (BrokenPipeError, ConnectionResetError, OSError):
                self._died(w)

    def _died(self, w: int) -> None:
        p = self.processes[w]
        p.join(1.0)
        block = self.blocks[w]
        self._broken = (f"VecEnv worker {w} (pid {p.pid}, envs {block.start}..{block.stop - 1}) died "
                        f"with exit code {p.exitcode}")
        raise RuntimeError(self._broken)

    def _receive(self, w: int):
        """Worker w's next reply; a RuntimeError if it died instead of answering."""
        conn, p = self._conns[w], self.processes[w]
        mp.connection.wait([conn, p.sentinel])
        if not conn.poll():  # woken by the sentinel with nothing to read: the worker is gone
            self._died(w)
        try:
            return conn.recv()
        except (EOFError, ConnectionResetError, OSError):
            self._died(w)

    def _gather(self) -> list:
        """Every worker's reply (all read, so the pipes stay in step), then the first error raised."""
        replies, error = [], None
        for w in range(len(self._conns)):
            payload, worker_error = self._reply(w)
            error = error or worker_error
            replies.append(payload)
        if error is not None:
            raise error
        return replies

    def _reply(self, w: int) -> tuple[object, RuntimeError | None]:
        """Worker w's reply: (payload, None), or (its payload, the error naming its env) when it raised."""
        try:
            status, payload = self._receive(w)
        except BaseException as e:  # e.g. Ctrl-C: replies left unread, the pipes are out of step
            self._broken = self._broken or f"interrupted while waiting for worker {w}: {e!r}"
            raise
        if status != "error":
            return payload, None
        index, tb = payload
        return payload, RuntimeError(f"env {index} (VecEnv worker {w}, pid {self.processes[w].pid}) raised:\n{tb}")

    def _stack(self) -> dict[str, np.ndarray]:
        return {k: v.copy() for k, v in self._buffers.items()}

    # ------------------------------------------------------------------ gym-like API
    def reset(self) -> dict[str, np.ndarray]:
        """Every env reset (seeds: see the class); the stacked observations [N, ...], a copy to keep.
        The info_keys of the reset infos are in `reset_infos`."""
        self._check_usable()
        self._check_idle()
        self._needs_reset = True
        if self.in_process:
            self.reset_infos = self._run_here(self._block.reset)
        else:
            self._send_all([("reset", None)] * len(self._conns))
            self.reset_infos = [info for infos in self._gather() for info in infos]
        self._needs_reset = False
        return self._stack()

    def step_async(self, actions) -> None:
        """Send `actions` (one per env) off; the results come from step_wait()."""
        self._check_usable()
        self._check_idle()
        if self._needs_reset:
            raise RuntimeError("call reset() first")
        actions = np.asarray(actions)
        if actions.shape[:1] != (self.num_envs,):
            raise ValueError(f"expected {self.num_envs} actions (one per env), got shape {actions.shape}")
        self._actions = {0: actions}
        if not self.in_process:
            self._send_all([("step", actions[b.start:b.stop]) for b in self.blocks])
        self._in_flight = set(range(len(self.blocks)))

    def step_wait(self) -> tuple[dict[str, np.ndarray], np.ndarray, np.ndarray, np.ndarray, list[dict]]:
        """obs [N, ...] (an env whose episode ended: its next episode's first observation), rewards
        float32 [N], terminated [N], truncated [N], infos (per env the info_keys of this step; an
        ended episode's also 'final' and 'episode', see the module's docstring)."""
        self._check_usable()
        if self._in_flight != set(range(len(self.blocks))):
            raise RuntimeError("step_async() first: no step of every env is in flight")
        self._in_flight = set()
        if self.in_process:
            parts = [self._run_here(self._block.step, self._actions.pop(0))]
        else:
            with stage_clock.timed("wait"):
                parts = self._gather()
        rewards = np.concatenate([p[0] for p in parts])
        terminated = np.concatenate([p[1] for p in parts])
        truncated = np.concatenate([p[2] for p in parts])
        infos = [info for p in parts for info in p[3]]
        return self._stack(), rewards, terminated, truncated, infos

    def step_block_async(self, w: int, actions) -> None:
        """Send block w's actions (one per env of ``blocks[w]``) off alone; its results come from
        step_block_wait(w). Other blocks may be in flight meanwhile."""
        self._check_usable()
        if self._needs_reset:
            raise RuntimeError("call reset() first")
        if w in self._in_flight:
            raise RuntimeError(f"step_block_wait({w}) first: block {w}'s step is already in flight")
        actions = np.asarray(actions)
        size = len(self.blocks[w])
        if actions.shape[:1] != (size,):
            raise ValueError(f"expected {size} actions (one per env of block {w}), got shape {actions.shape}")
        if self.in_process:
            self._actions[w] = actions
        else:
            try:
                self._conns[w].send(("step", actions))
            except (BrokenPipeError, ConnectionResetError, OSError):
                self._died(w)
        self._in_flight.add(w)

    def step_block_wait(self, w: int) -> tuple[dict[str, np.ndarray], np.ndarray, np.ndarray, np.ndarray, list[dict]]:
        """Block w's step_wait(): its envs' rows only (obs [len(blocks[w]), ...], a copy), rewards,
        terminated, truncated, infos."""
        self._check_usable()
        if w not in self._in_flight:
            raise RuntimeError(f"step_block_async({w}, ...) first: block {w} has no step in flight")
        self._in_flight.discard(w)
        if self.in_process:
            rewards, terminated, truncated, infos = self._run_here(self._block.step, self._actions.pop(w))
        else:
            payload, error = self._reply(w)
            if error is not None:
                raise error
            rewards, terminated, truncated, infos = payload
        b = self.blocks[w]
        return ({k: v[b.start:b.stop].copy() for k, v in self._buffers.items()}, rewards, terminated, truncated,
                infos)

    def step(self, actions) -> tuple[dict[str, np.ndarray], np.ndarray, np.ndarray, np.ndarray, list[dict]]:
        self.step_async(actions)
        return self.step_wait()

    def call(self, name: str, *args) -> list:
        """`name` of every env's top wrapper: called with `args` if it is callable, else its value;
        the results in env order (they must be picklable)."""
        self._check_usable()
        self._check_idle()
        if self.in_process:
            return self._run_here(self._block.call, name, args)
        self._send_all([("call", (name, args))] * len(self._conns))
        return [r for results in self._gather() for r in results]

    def stage_times(self) -> list[dict[str, float]]:
        """Each process's seconds by stage (objdis.stage_clock) since the last call, the workers' first and this
        process's last (in process: one clock, this process's); every clock starts again from zero."""
        self._check_usable()
        self._check_idle()
        if self.in_process:
            return [stage_clock.take()]
        self._send_all([("clock", None)] * len(self._conns))
        return [*self._gather(), stage_clock.take()]

    def _check_idle(self) -> None:
        if self._in_flight:
            raise RuntimeError(f"step_wait() first: a step is in flight (blocks {sorted(self._in_flight)})")

    def _run_here(self, fn, *args):
        """in_process: `fn`, its exception reported like a worker's (a RuntimeError naming the env). A Ctrl-C or
        SIGTERM waits for it to finish (deferred_interrupts): raised inside the renderer's ctypes calls it would
        come out as a ctypes.ArgumentError, not the KeyboardInterrupt the trainer saves its updates on."""
        try:
            with deferred_interrupts():
                return fn(*args)
        except Exception as e:
            tb = traceback.format_exc()
            raise RuntimeError(f"env {self._block.current} (in process) raised:\n{tb}") from e

    # ------------------------------------------------------------------ shutdown
    def close(self, timeout: float = CLOSE_TIMEOUT_S) -> None:
        """Close every env and stop the workers (terminated if they take longer than `timeout`).
        Idempotent; safe on a broken VecEnv."""
        if self.closed:
            return
        self.closed = True
        self._in_flight = set()
        if self._block is not None:
            self._block.close()
            self._block = None
        deadline = time.monotonic() + timeout
        for conn, p in zip(self._conns, self.processes, strict=True):
            if p.is_alive():
                try:
                    conn.send(("close", None))
                except (BrokenPipeError, ConnectionResetError, OSError):
                    pass
        for conn, p in zip(self._conns, self.processes, strict=True):
            try:  # read up to the worker's "closed" (a step in flight may have answered first)
                while p.is_alive() and conn.poll(max(0.0, deadline - time.monotonic())):
                    if conn.recv()[0] == "closed":
                        break
            except (EOFError, ConnectionResetError, OSError):
                pass
            p.join(max(0.0, deadline - time.monotonic()))
        for p in self.processes:
            if p.is_alive():
                p.terminate()
                p.join(2.0)
            if p.is_alive():
                p.kill()
                p.join(2.0)
        for conn in self._conns:
            conn.close()
        self._buffers = {}
        for shm in self._segments:
            try:
                shm.close()
            except BufferError:  # a view still alive somewhere: the mapping goes with the process
                pass
            try:
                shm.unlink()
            except FileNotFoundError:
                pass
        self._segments = []

    def __enter__(self) -> VecEnv:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()

    def __del__(self):
        if getattr(self, "closed", True):
            return
        try:
            self.close(timeout=1.0)
        except Exception:  # never raise (or hang) from a finalizer
            pass
