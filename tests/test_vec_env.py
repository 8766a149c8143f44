"""The trainer's VecEnv (objdis.train.vec_env): shared-memory observations, same-step auto-reset, seeds,
the split of envs over workers, errors and dead workers, and a clean close -- on a small fake env, plus
one run of the real tiny ObjDis env."""

from __future__ import annotations

import functools
import multiprocessing as mp
import os
import signal
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from gymnasium import spaces

from objdis.train.vec_env import SEED_BOUND, VecEnv, split_envs

LENGTH = 4  # the fake env's episodes: LENGTH steps, then terminated
KEYS = ("expert_action", "success")


class FakeEnv(gym.Env):
    """Dict obs (an (8, 8, 3) uint8 image and a (3,) float32 vector), episodes of `length` steps that end
    terminated, reward = action; the obs encode the episode's random start value and the step."""

    def __init__(self, index: int = 0, length: int = LENGTH, fail_at: int | None = None):
        self.index, self.length, self.fail_at = index, length, fail_at
        self.observation_space = spaces.Dict({
            "image": spaces.Box(0, 255, (8, 8, 3), np.uint8),
            "vector": spaces.Box(-np.inf, np.inf, (3,), np.float32),
        })
        self.action_space = spaces.Discrete(5)
        self.seeds: list[int | None] = []
        self.beta = None
        self.t = self.start = 0

    def _obs(self, action: int) -> dict:
        return {"image": np.full((8, 8, 3), (self.start + self.t) % 256, np.uint8),
                "vector": np.array([self.start, self.t, action], np.float32)}

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.seeds.append(seed)
        self.t, self.start = 0, int(self.np_random.integers(1000))
        return self._obs(0), {"expert_action": self.start % 5, "success": False, "bulky": np.zeros(1000)}

    def step(self, action):
        if self.fail_at is not None and self.t == self.fail_at:
            raise ValueError(f"boom in env {self.index} at step {self.t}")
        self.t += 1
        terminated = self.t >= self.length
        info = {"expert_action": (self.start + self.t) % 5, "success": terminated, "bulky": np.zeros(1000)}
        if terminated:
            info["episode"] = {"custom": 7}
        return self._obs(int(action)), float(action), terminated, False, info

    def imported(self, module: str) -> bool:
        return module in sys.modules

    def environ(self, name: str) -> str | None:
        return os.environ.get(name)

    def set_beta(self, beta: float):
        self.beta = beta
        return self.index, beta

    def process_id(self) -> int:
        return os.getpid()

    def closure(self):
        return lambda: self.index  # cannot be pickled


def make_fake(index: int, fail_env: int | None = None, fail_at: int | None = None,
              broken_env: int | None = None) -> FakeEnv:
    if index == broken_env:
        raise OSError(f"cannot make env {index}")
    return FakeEnv(index, fail_at=fail_at if index == fail_env else None)


def make_tiny(index: int) -> gym.Env:
    from objdis.task.env import EnvConfig, ObjDisEnv

    return ObjDisEnv(EnvConfig(kitchen_size="tiny", width=64, height=64))


@pytest.fixture(autouse=True)
def deadline():
    """A hang fails the test after 90 s instead of hanging the suite."""
    def expire(signum, frame):
        raise TimeoutError("the test ran past its 90 s deadline")

    previous = signal.signal(signal.SIGALRM, expire)
    signal.alarm(90)
    yield
    signal.alarm(0)
    signal.signal(signal.SIGALRM, previous)


def no_children_of(vec: VecEnv) -> bool:
    pids = {p.pid for p in vec.processes}
    return not any(p.is_alive() for p in vec.processes) and not pids & {c.pid for c in mp.active_children()}


def rollout(vec: VecEnv, actions: np.ndarray) -> list:
    out = [vec.reset()]
    for a in actions:
        out.append(vec.step(a))
    return out


def test_split_is_as_even_as_possible():
    assert split_envs(5, 2) == [range(0, 3), range(3, 5)]
    assert split_envs(4, 4) == [range(i, i + 1) for i in range(4)]
    assert [len(b) for b in split_envs(7, 3)] == [3, 2, 2]


def test_shapes_dtypes_and_slim_infos(capfd):
    with VecEnv(make_fake, num_envs=2, workers=2, info_keys=KEYS) as vec:
        assert vec.num_envs == 2 and isinstance(vec.action_space, spaces.Discrete)
        assert vec.observation_space["image"].shape == (8, 8, 3)  # one env's space
        obs = vec.reset()
        assert obs["image"].shape == (2, 8, 8, 3) and obs["image"].dtype == np.uint8
        assert obs["vector"].shape == (2, 3) and obs["vector"].dtype == np.float32
        assert [set(i) for i in vec.reset_infos] == [set(KEYS)] * 2
        kept = obs["vector"].copy()
        o, r, term, trunc, infos = vec.step(np.array([1, 3]))
        np.testing.assert_array_equal(obs["vector"], kept)  # the reset's obs is the caller's copy
        assert r.dtype == np.float32 and r.tolist() == [1.0, 3.0]
        assert term.dtype == bool and trunc.dtype == bool and term.shape == trunc.shape == (2,)
        assert o["vector"][:, 1].tolist() == [1, 1] and o["vector"][:, 2].tolist() == [1, 3]
        assert [set(i) for i in infos] == [set(KEYS)] * 2  # 'bulky' stays in the worker
    vec.close()  # again, after the with block's
    assert no_children_of(vec)
    assert "Traceback" not in capfd.readouterr().err  # the workers' stderr too (spawned: same fd)


def test_in_process_and_workers_agree_for_the_same_seed_and_actions():
    actions = np.random.default_rng(0).integers(5, size=(2 * LENGTH + 2, 3))
    with VecEnv(make_fake, 3, info_keys=KEYS, seed=11, in_process=True) as here:
        ref = rollout(here, actions)
    with VecEnv(make_fake, 3, workers=0, info_keys=KEYS, seed=11) as none:  # workers 0: in this process too
        assert none.in_process and not none.processes
    with pytest.raises(ValueError, match="workers must be >= 0"):
        VecEnv(make_fake, 3, workers=-1)
    with VecEnv(make_fake, 3, workers=2, info_keys=KEYS, seed=11) as there:
        got = rollout(there, actions)
    for k in ("image", "vector"):
        np.testing.assert_array_equal(ref[0][k], got[0][k])
    for (oa, ra, ta, ua, ia), (ob, rb, tb, ub, ib) in zip(ref[1:], got[1:], strict=True):
        for k in ("image", "vector"):
            np.testing.assert_array_equal(oa[k], ob[k], err_msg=k)
        np.testing.assert_array_equal(ra, rb)
        np.testing.assert_array_equal(ta, tb)
        np.testing.assert_array_equal(ua, ub)
        assert ia == ib


def test_an_ended_episode_resets_in_the_same_step():
    vec = VecEnv(make_fake, 2, info_keys=KEYS, seed=5, in_process=True)
    first = vec.reset()
    actions = [np.array([1, 2]), np.array([0, 4]), np.array([3, 3]), np.array([2, 1])]
    for a in actions[:-1]:
        _, _, term, _, infos = vec.step(a)
        assert not term.any() and all("final" not in i for i in infos)
    obs, rew, term, trunc, infos = vec.step(actions[-1])
    assert term.all() and not trunc.any()
    assert obs["vector"][:, 1].tolist() == [0, 0]  # step 0: the next episode's first observation
    assert (obs["vector"][:, 0] != first["vector"][:, 0]).all()  # a new episode's start
    for i, info in enumerate(infos):
        returns = float(sum(a[i] for a in actions))
        assert info["episode"] == {"custom": 7, "return": returns, "length": LENGTH}
        assert info["final"]["success"] is True and info["final"]["episode"] is info["episode"]
        start = int(first["vector"][i, 0])
        assert info["final"]["expert_action"] == (start + LENGTH) % 5  # the final step's label
        assert info["expert_action"] == int(obs["vector"][i, 0]) % 5  # the label of the obs returned
        assert info["success"] is False
    # seeds: seed + i first, then from the env's own generator seeded by (seed, i)
    drawn = [int(np.random.default_rng([5, i]).integers(SEED_BOUND)) for i in range(2)]
    assert vec.call("seeds") == [[5, drawn[0]], [6, drawn[1]]]
    _, _, term, _, infos = vec.step(np.array([1, 1]))
    assert not term.any() and all("final" not in i for i in infos)  # the counters restarted
    vec.close()


def test_step_async_and_step_wait_are_the_two_halves_of_step():
    vec = VecEnv(make_fake, 2, in_process=True)
    with pytest.raises(RuntimeError, match="reset"):
        vec.step(np.array([0, 0]))
    vec.reset()
    with pytest.raises(RuntimeError, match="step_async"):
        vec.step_wait()
    vec.step_async(np.array([2, 3]))
    with pytest.raises(RuntimeError, match="in flight"):
        vec.step_async(np.array([2, 3]))
    _, r, *_ = vec.step_wait()
    assert r.tolist() == [2.0, 3.0]
    with pytest.raises(ValueError, match="2 actions"):
        vec.step(np.array([1, 2, 3]))
    vec.close()


@pytest.mark.parametrize("in_process", [True, False], ids=["in_process", "workers"])
def test_blocks_stepped_on_their_own_give_what_step_gives(in_process):
    """step_block_async / step_block_wait (the trainer's overlap_workers): each worker's block sent and
    received alone, in any order, gives the rows step() gives for the same actions."""
    actions = np.random.default_rng(1).integers(5, size=(2 * LENGTH + 1, 5))
    with VecEnv(make_fake, 5, info_keys=KEYS, seed=3, in_process=True) as here:
        ref = rollout(here, actions)
    with VecEnv(make_fake, 5, workers=2, info_keys=KEYS, seed=3, in_process=in_process) as vec:
        assert vec.blocks == ([range(0, 5)] if in_process else [range(0, 3), range(3, 5)])
        vec.reset()
        for step, a in enumerate(actions):
            for w, b in enumerate(vec.blocks):
                vec.step_block_async(w, a[b.start:b.stop])
            parts = {w: vec.step_block_wait(w) for w in reversed(range(len(vec.blocks)))}  # the last block first
            obs, r, term, trunc, infos = ref[step + 1]
            for w, b in enumerate(vec.blocks):
                o, rb, tb, ub, ib = parts[w]
                for k in ("image", "vector"):
                    np.testing.assert_array_equal(o[k], obs[k][b.start:b.stop], err_msg=k)
                np.testing.assert_array_equal(rb, r[b.start:b.stop])
                np.testing.assert_array_equal(tb, term[b.start:b.stop])
                np.testing.assert_array_equal(ub, trunc[b.start:b.stop])
                assert ib == infos[b.start:b.stop]
        _, r, *_ = vec.step(actions[0])  # the whole-env step still works after
        assert r.tolist() == actions[0].tolist()


def test_a_block_in_flight_is_checked():
    with VecEnv(make_fake, 3, workers=2) as vec:
        with pytest.raises(RuntimeError, match="reset"):
            vec.step_block_async(0, np.zeros(2, int))
        vec.reset()
        with pytest.raises(RuntimeError, match="block 1 has no step in flight"):
            vec.step_block_wait(1)
        with pytest.raises(ValueError, match="expected 1 actions"):
            vec.step_block_async(1, np.zeros(2, int))
        vec.step_block_async(1, np.array([4]))
        with pytest.raises(RuntimeError, match="already in flight"):
            vec.step_block_async(1, np.array([4]))
        for call in (lambda: vec.step_async(np.zeros(3, int)), vec.reset, lambda: vec.call("index")):
            with pytest.raises(RuntimeError, match="in flight"):
                call()
        with pytest.raises(RuntimeError, match="step_async"):
            vec.step_wait()  # only block 1 is in flight
        _, r, *_ = vec.step_block_wait(1)
        assert r.tolist() == [4.0] and vec.call("index") == [0, 1, 2]


def test_a_worker_exception_in_a_block_step_names_its_env_and_the_pipes_stay_in_step():
    make = functools.partial(make_fake, fail_env=2, fail_at=0)
    with VecEnv(make, 3, workers=2) as vec:
        vec.reset()
        vec.step_block_async(0, np.zeros(2, int))
        vec.step_block_async(1, np.zeros(1, int))
        with pytest.raises(RuntimeError, match=r"env 2 \(VecEnv worker 1") as e:
            vec.step_block_wait(1)
        assert "boom in env 2 at step 0" in str(e.value)
        _, r, *_ = vec.step_block_wait(0)
        assert r.tolist() == [0.0, 0.0] and vec.call("index") == [0, 1, 2]


def test_envs_split_over_fewer_workers_and_call_reaches_every_env():
    with VecEnv(make_fake, 5, workers=2) as vec:
        assert len(vec.processes) == 2
        pids = [p.pid for p in vec.processes]
        assert vec.call("process_id") == [pids[0]] * 3 + [pids[1]] * 2  # envs 0-2, 3-4: in env order
        assert vec.call("set_beta", 0.5) == [(i, 0.5) for i in range(5)]
        assert vec.call("beta") == [0.5] * 5  # an attribute: its value
        with pytest.raises(RuntimeError, match="cannot travel back"):
            vec.call("closure")
        obs = vec.reset()
        assert obs["image"].shape == (5, 8, 8, 3)
        o, r, *_ = vec.step(np.arange(5))
        assert r.tolist() == [0, 1, 2, 3, 4] and o["vector"][:, 2].tolist() == [0, 1, 2, 3, 4]


def test_a_worker_whose_envs_need_no_torch_starts_without_it():
    """A worker imports torch only if its envs do (predicted masks), so a GT-mask worker starts in under a second
    instead of ~2.5 (torch's import) and holds less memory; torch, when a worker's envs import it, starts on one
    thread (OMP_NUM_THREADS)."""
    import torch  # noqa: F401 - here in the parent, so the worker's not importing it is its own

    with VecEnv(make_fake, 2, workers=1) as vec:
        assert vec.call("imported", "torch") == [False, False]
        assert vec.call("environ", "OMP_NUM_THREADS") == ["1", "1"]


@pytest.mark.parametrize("in_process", [True, False], ids=["in_process", "workers"])
def test_a_worker_exception_is_a_runtime_error_with_its_traceback(in_process):
    make = functools.partial(make_fake, fail_env=1, fail_at=2)
    with VecEnv(make, 3, workers=2, in_process=in_process) as vec:
        vec.reset()
        vec.step(np.zeros(3, int))
        vec.step(np.zeros(3, int))
        with pytest.raises(RuntimeError, match=r"env 1 \(") as e:
            vec.step(np.zeros(3, int))
        assert "boom in env 1 at step 2" in str(e.value) and "Traceback" in str(e.value)
        assert vec.call("index") == [0, 1, 2]  # the pipes stayed in step


def test_a_failing_make_env_is_reported_and_leaves_no_workers():
    with pytest.raises(RuntimeError, match="env 1 ") as e:
        VecEnv(functools.partial(make_fake, broken_env=1), 2, workers=1)
    assert "cannot make env 1" in str(e.value)
    assert not mp.active_children()


def test_a_killed_worker_raises_instead_of_hanging():
    vec = VecEnv(make_fake, 2, workers=2)
    vec.reset()
    victim = vec.processes[1]
    os.kill(victim.pid, signal.SIGKILL)
    victim.join(10)
    with pytest.raises(RuntimeError, match=rf"worker 1 \(pid {victim.pid}, envs 1\.\.1\) died"):
        vec.step(np.array([1, 1]))
    with pytest.raises(RuntimeError, match="broken"):
        vec.reset()
    vec.close()
    assert no_children_of(vec)


def test_close_is_idempotent_and_leaves_no_children_or_shared_memory(capfd):
    vec = VecEnv(make_fake, 2, workers=2)
    vec.reset()
    names = [s.name for s in vec._segments]
    assert len(names) == 2
    vec.step_async(np.array([1, 1]))  # closing with a step in flight
    vec.close()
    vec.close()
    assert no_children_of(vec)
    if sys.platform.startswith("linux"):
        assert not any(Path("/dev/shm", n).exists() for n in names)
    with pytest.raises(RuntimeError, match="closed"):
        vec.reset()
    assert "Traceback" not in capfd.readouterr().err


def test_the_real_tiny_env_through_workers_matches_in_process():
    actions = np.array([[8, 9], [0, 2], [4, 0]])
    keys = ("success", "picked_up")
    with VecEnv(make_tiny, 2, workers=1, info_keys=keys, seed=3) as vec:
        got = rollout(vec, actions)
        space = vec.observation_space
    with VecEnv(make_tiny, 2, info_keys=keys, seed=3, in_process=True) as here:
        ref = rollout(here, actions)
    for k, sub in space.spaces.items():
        assert got[0][k].shape == (2, *sub.shape) and got[0][k].dtype == sub.dtype, k
    assert got[0]["rgb"].shape == (2, 64, 64, 3)
    for (oa, ra, *_, ia), (ob, rb, *_, ib) in zip(ref[1:], got[1:], strict=True):
        for k in oa:
            np.testing.assert_array_equal(oa[k], ob[k], err_msg=k)
        np.testing.assert_array_equal(ra, rb)
        assert np.isfinite(rb).all() and ia == ib and set(ib[0]) == set(keys)
