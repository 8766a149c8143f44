"""Layer 3: envs across processes and copies: spawn vector envs, the fork guard, deepcopy and pickle."""

from __future__ import annotations

import copy
import gc
import os
import pickle
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from objdis.task.env import EnvConfig, ObjDisEnv
from objdis.task.factory import vector_env

TINY = dict(kitchen_size="tiny", width=48, height=48)
SRC = str(Path(__file__).resolve().parents[1] / "src")


def run_python(code: str, timeout: float = 240) -> subprocess.CompletedProcess:
    """`code` in a fresh interpreter; a hang fails the test after `timeout` instead of hanging the suite."""
    env = {**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl"),
           "PYTHONPATH": SRC + os.pathsep + os.environ.get("PYTHONPATH", "")}
    return subprocess.run([sys.executable, "-c", textwrap.dedent(code)], capture_output=True, text=True,
                          timeout=timeout, env=env)


def test_the_project_vector_env_runs_in_spawned_processes():
    venv = vector_env(EnvConfig(**TINY), num_envs=2)
    try:
        obs, info = venv.reset(seed=[1, 2])
        assert obs["rgb"].shape == (2, 48, 48, 3)
        for _ in range(3):
            obs, r, term, trunc, info = venv.step(np.array([8, 9]))
        assert r.shape == (2,) and np.isfinite(r).all()
    finally:
        venv.close(terminate=True)


def test_envs_sharing_the_process_gl_context_render_what_they_would_alone():
    """Renderers share one GL context (one MjrContext each): interleaved renders must not mix buffers."""
    def episode(env, seed):
        obs, _ = env.reset(seed=seed)
        out = [obs]
        for a in (8, 9, 0, 2):
            out.append(env.step(a)[0])
        return out

    alone = []
    for seed in (1, 2):
        e = ObjDisEnv(EnvConfig(**TINY))
        alone.append(episode(e, seed))
        e.close()
    a, b = ObjDisEnv(EnvConfig(**TINY)), ObjDisEnv(EnvConfig(**TINY))
    try:
        oa, ob = [a.reset(seed=1)[0]], [b.reset(seed=2)[0]]
        assert a.task.scene != b.task.scene
        for act in (8, 9, 0, 2):
            oa.append(a.step(act)[0])
            ob.append(b.step(act)[0])
    finally:
        a.close()
        b.close()
    for got, ref in ((oa, alone[0]), (ob, alone[1])):
        for x, y in zip(got, ref, strict=True):
            for k in ("rgb", "depth", "segmentation"):
                np.testing.assert_array_equal(x[k], y[k], err_msg=k)


def test_vector_env_refuses_fork():
    with pytest.raises(ValueError, match="spawn"):
        vector_env(EnvConfig(**TINY), num_envs=1, context="fork")


def test_a_forked_vector_env_after_rendering_fails_clearly_instead_of_deadlocking():
    r = run_python("""
        import gymnasium as gym
        from objdis.task.env import EnvConfig, ObjDisEnv

        def make():
            return ObjDisEnv(EnvConfig(kitchen_size="tiny", width=32, height=32))

        parent = make()
        parent.reset(seed=0)  # this process now has a GL context
        venv = gym.vector.AsyncVectorEnv([make], context="fork")
        try:
            venv.reset(seed=1)
            print("NO ERROR")
        except RuntimeError as e:
            print("REFUSED" if "forked from process" in str(e) and "spawn" in str(e) else f"OTHER {e}")
        finally:
            venv.close(terminate=True)
            parent.close()
    """)
    assert r.returncode == 0, r.stderr[-3000:]
    assert "REFUSED" in r.stdout, (r.stdout, r.stderr[-3000:])


def test_a_forked_child_cannot_render_or_make_a_renderer():
    r = run_python("""
        import os
        from objdis.task.env import EnvConfig, ObjDisEnv
        from objdis.sim.renderer import Renderer

        env = ObjDisEnv(EnvConfig(kitchen_size="tiny", width=32, height=32))
        env.reset(seed=0)
        pid = os.fork()
        if pid == 0:
            out = []
            try:
                env.step(0)  # the inherited renderer
            except RuntimeError as e:
                out.append("forked from process" in str(e))
            try:
                Renderer(env.world.model, 32, 32, env.scene.geom_instance)
            except RuntimeError as e:
                out.append("forked from process" in str(e))
            os._exit(0 if out == [True, True] else 3)
        _, status = os.waitpid(pid, 0)
        print("CHILD", os.waitstatus_to_exitcode(status))
        env.step(0)  # the parent is unaffected
        env.close()
    """)
    assert r.returncode == 0, r.stderr[-3000:]
    assert "CHILD 0" in r.stdout, (r.stdout, r.stderr[-3000:])


def rollout(env, actions):
    out = []
    for a in actions:
        obs, rew, *_ = env.step(a)
        out.append((obs, rew))
    return out


def test_deepcopy_and_pickle_after_reset_are_clean_copies(capfd):
    env = ObjDisEnv(EnvConfig(**TINY))
    try:
        env.reset(seed=5)
        env.step(2)
        copies = [copy.deepcopy(env), pickle.loads(pickle.dumps(env))]
        actions = [0, 2, 8, 9, 0, 4]
        reference = rollout(env, actions)
        for c in copies:
            assert c.world is not env.world
            got = rollout(c, actions)
            for (oa, ra), (ob, rb_) in zip(reference, got, strict=True):
                assert ra == rb_
                for k in oa:
                    np.testing.assert_array_equal(oa[k], ob[k], err_msg=k)
            c.close()
        del copies
        gc.collect()
        env.step(1)  # the original still renders
    finally:
        env.close()
    gc.collect()
    err = capfd.readouterr().err
    assert "Traceback" not in err and "Exception ignored" not in err, err


def test_an_env_that_never_reset_pickles():
    env = ObjDisEnv(EnvConfig(**TINY))
    c = pickle.loads(pickle.dumps(env))
    obs, _ = c.reset(seed=1)
    assert obs["rgb"].shape == (48, 48, 3)
    c.close()
    env.close()
