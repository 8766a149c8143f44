"""The worker side of the trainer's vector env (objdis.train.vec_env): a block of envs stepped one after
the other in one spawned process, writing its observations into the shared arrays, auto-resetting ended
episodes in the same step, sending back only the small things (rewards, flags, the info keys asked for).
With predicted masks the block's frames go through the segmenter together, one forward pass a step
(objdis.perception.stage.step_together)."""

from __future__ import annotations

import os
import pickle
import sys
import traceback
from collections.abc import Callable, Mapping, Sequence
from multiprocessing import shared_memory

import gymnasium as gym
import numpy as np

from objdis import stage_clock
from objdis.parallel import ignore_interrupts
from objdis.perception.stage import step_together

SEED_BOUND = 2**31  # reset seeds drawn from the per-env generators lie in [0, SEED_BOUND)


def pick(info: Mapping, keys: Sequence[str]) -> dict:
    """The `keys` of `info` that it has; arrays copied (the env may reuse them)."""
    return {k: (info[k].copy() if isinstance(info[k], np.ndarray) else info[k]) for k in keys if k in info}


class EnvBlock:
    """A block of envs stepped one after the other (in a worker, or in the parent for in_process):
    seeds, episode bookkeeping, auto-reset and writing observations into the rows it is given."""

    def __init__(self, indices: range, seed: int, info_keys: Sequence[str]):
        self.indices = indices
        self.info_keys = tuple(info_keys)
        self.envs: list[gym.Env] = []
        self.rows: dict[str, np.ndarray] | None = None  # key -> [len(indices), *shape], set by attach()
        self.seed = seed
        self.rngs = [np.random.default_rng([seed, i]) for i in indices]
        self.first_reset = [True] * len(indices)
        self.returns = [0.0] * len(indices)
        self.lengths = [0] * len(indices)
        self.current = indices.start  # the env being worked on (named in error reports)

    def make(self, make_env: Callable[[int], gym.Env]) -> None:
        """Make the block's envs; on a failure the ones made are closed again."""
        try:
            for i in self.indices:
                self.current = i
                self.envs.append(make_env(i))
        except BaseException:
            self.close()
            raise

    def attach(self, rows: dict[str, np.ndarray]) -> None:
        self.rows = rows

    def _working_on(self, j: int) -> None:
        self.current = self.indices[j]

    def _seed_for(self, j: int) -> int:
        if self.first_reset[j]:
            self.first_reset[j] = False
            return self.seed + self.indices[j]
        return int(self.rngs[j].integers(SEED_BOUND))

    def _reset_one(self, j: int) -> dict:
        obs, info = self.envs[j].reset(seed=self._seed_for(j))
        self.returns[j], self.lengths[j] = 0.0, 0
        self._write(j, obs)
        return info

    def _write(self, j: int, obs: Mapping) -> None:
        with stage_clock.timed("transport"):
            self._write_rows(j, obs)

    def _write_rows(self, j: int, obs: Mapping) -> None:
        for key, rows in self.rows.items():
            if key not in obs:
                raise KeyError(f"env {self.indices[j]}'s observation has no {key!r} (keys: {sorted(obs)})")
            try:
                rows[j] = obs[key]
            except ValueError as e:
                raise ValueError(f"env {self.indices[j]}'s observation {key!r} of shape {np.shape(obs[key])} "
                                 f"does not fit the space's {rows.shape[1:]}: {e}") from e

    def reset(self) -> list[dict]:
        infos = []
        for j, i in enumerate(self.indices):
            self.current = i
            infos.append(pick(self._reset_one(j), self.info_keys))
        return infos

    def step(self, actions: Sequence) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[dict]]:
        n = len(self.indices)
        rewards = np.zeros(n, dtype=np.float32)
        terminated = np.zeros(n, dtype=bool)
        truncated = np.zeros(n, dtype=bool)
        infos = []
        stepped = step_together(self.envs, actions, on_env=self._working_on)
        for j, i in enumerate(self.indices):
            self.current = i
            obs, reward, term, trunc, info = stepped[j]
            rewards[j], terminated[j], truncated[j] = reward, term, trunc
            self.returns[j] += float(reward)
            self.lengths[j] += 1
            if term or trunc:
                extra = info.get("episode")
                episode = {**(extra if isinstance(extra, Mapping) else {}),
                           "return": self.returns[j], "length": self.lengths[j]}
                final = {**pick(info, self.info_keys), "episode": episode}
                slim = pick(self._reset_one(j), self.info_keys)
                slim["final"], slim["episode"] = final, episode
            else:
                self._write(j, obs)
                slim = pick(info, self.info_keys)
            infos.append(slim)
        return rewards, terminated, truncated, infos

    def call(self, name: str, args: tuple) -> list:
        out = []
        for env, i in zip(self.envs, self.indices, strict=True):
            self.current = i
            attr = getattr(env, name)
            out.append(attr(*args) if callable(attr) else attr)
        return out

    def close(self) -> str | None:
        """Close every env (each tried even if one fails); the first failure's traceback, if any."""
        failure = None
        for env, i in zip(self.envs, self.indices):  # noqa: B905 - envs: the ones made so far
            try:
                env.close()
            except Exception:  # every env gets its close; the first failure is reported
                failure = failure or f"env {i}: {traceback.format_exc()}"
        self.envs = []
        return failure


def torch_one_thread() -> None:
    """Torch on one thread in a worker: set now if a module imported it, else by OMP_NUM_THREADS before anything
    does, so a worker whose envs need no torch (GT masks) never pays its import (~1.5 s a spawn)."""
    os.environ["OMP_NUM_THREADS"] = "1"
    if "torch" in sys.modules:
        sys.modules["torch"].set_num_threads(1)


def attach_rows(specs: dict, indices: range, segments: list) -> dict[str, np.ndarray]:
    """The rows `indices` of each shared array the parent made (`specs`: key -> (name, shape, dtype))."""
    rows = {}
    for key, (name, shape, dtype) in specs.items():
        shm = shared_memory.SharedMemory(name=name)
        segments.append(shm)
        rows[key] = np.ndarray(shape, dtype=dtype, buffer=shm.buf)[indices.start:indices.stop]
    return rows


def worker_main(conn, make_env_bytes: bytes, indices: range, seed: int, info_keys: tuple[str, ...],
            send_spaces: bool) -> None:
    """A worker's loop: make the envs, report the spaces, attach the shared arrays, serve commands."""
    ignore_interrupts()
    os.environ.setdefault("MUJOCO_GL", "egl")  # before make_env (unpickled here) can import mujoco
    torch_one_thread()
    block = EnvBlock(indices, seed, info_keys)
    segments: list[shared_memory.SharedMemory] = []
    try:
        try:
            block.make(pickle.loads(make_env_bytes))
            env = block.envs[0]
            conn.send(("ok", (env.observation_space, env.action_space) if send_spaces else None))
        except Exception:  # reported to the parent
            conn.send(("error", (block.current, traceback.format_exc())))
            return
        while True:
            cmd, payload = conn.recv()
            try:
                if cmd == "attach":
                    block.attach(attach_rows(payload, indices, segments))
                    result = None
                elif cmd == "reset":
                    result = block.reset()
                elif cmd == "step":
                    result = block.step(payload)
                elif cmd == "call":
                    result = block.call(*payload)
                elif cmd == "clock":
                    result = stage_clock.take()
                elif cmd == "close":
                    conn.send(("closed", block.close()))
                    return
                else:
                    raise ValueError(f"unknown VecEnv command {cmd!r}")
            except Exception:  # reported to the parent, the worker stays up
                conn.send(("error", (block.current, traceback.format_exc())))
                continue
            try:  # send() pickles the whole message before writing: a failure leaves the pipe clean
                conn.send(("ok", result))
            except (pickle.PicklingError, TypeError, AttributeError):
                tb = traceback.format_exc()
                conn.send(("error", (block.current, f"its result cannot travel back (pickle):\n{tb}")))
    except (EOFError, BrokenPipeError, ConnectionResetError):
        pass  # the parent went away: nothing left to serve
    finally:
        block.close()
        block.rows = None  # the views first: a segment with views into it cannot close
        for shm in segments:
            try:
                shm.close()
            except BufferError:
                pass
        conn.close()
