"""`objdis bench env`: where an env step's time goes, as ratios measured in one run.

For each resolution: raw `mj_step` calls/s; the render passes one env step needs (RGB+depth in one
pass, segmentation in a second) alone; the full `env.step` (action checks, physics when something
is near, rendering, observation, reward). Then the full step in N processes at once, one renderer
each, created after the spawn.
"""

from __future__ import annotations

import multiprocessing as mp
import time

import mujoco
import numpy as np
import pandas as pd
import typer

from objdis.config import load_config
from objdis.runs import atomic_write_text, make_run_dir


def _measure(overrides: list[str], width: int, steps: int, physics_steps: int, seed: int) -> dict:
    from objdis.cli.demo import random_policy
    from objdis.task.make import make_env

    cfg = load_config(overrides + [f"env.width={width}", f"env.height={width}"])
    env = make_env(cfg)
    try:
        env.reset(seed=seed)
        rng = np.random.default_rng(seed)
        w = env.world
        # raw physics (on a copy of the state, so the episode is not disturbed)
        data = mujoco.MjData(w.model)
        mujoco.mj_copyData(data, w.model, w.data)
        t0 = time.perf_counter()
        for _ in range(physics_steps):
            mujoco.mj_step(w.model, data)
        physics = physics_steps / (time.perf_counter() - t0)
        # render passes alone
        s = env.cfg.sensors
        t0 = time.perf_counter()
        for _ in range(steps):
            env.renderer.render_ego(w.data, w.camera_id, rgb="rgb" in s, depth="depth" in s, segmentation=True,
                                    gripper_free="rgb_gripper_free" in s)
        render = steps / (time.perf_counter() - t0)
        # full env steps (resets excluded from the timing)
        elapsed, n, simulated = 0.0, 0, 0
        while n < steps:
            a = random_policy(rng)
            t0 = time.perf_counter()
            _, _, term, trunc, info = env.step(a)
            elapsed += time.perf_counter() - t0
            n += 1
            simulated += int(info["simulated"])
            if term or trunc:
                env.reset()
        step = n / elapsed
        return {"width": width, "physics_steps_per_s": physics, "render_passes_per_s": render,
                "env_steps_per_s": step, "env_step_over_render": render / step,
                "share_of_steps_with_physics": simulated / n}
    finally:
        env.close()


def _worker(args) -> dict:
    return _measure(*args)


def run_bench_env(overrides: list[str]) -> None:
    cfg = load_config(overrides)
    b = cfg.bench
    run = make_run_dir(cfg, "bench-env")
    rows = []
    ctx = mp.get_context("spawn")
    for width in b.resolutions:
        args = (list(overrides), int(width), int(b.steps), int(b.physics_steps), int(cfg.seed))
        single = _measure(*args)
        rows.append({"processes": 1, **single})
        n = int(b.processes)
        if n > 1:
            with ctx.Pool(n) as pool:
                multi = pool.map(_worker, [args[:4] + (int(cfg.seed) + k,) for k in range(n)])
            row = {k: float(np.mean([m[k] for m in multi])) for k in multi[0]}
            row["width"] = int(width)
            rows.append({"processes": n, **row, "aggregate_env_steps_per_s": sum(m["env_steps_per_s"] for m in multi)})
    df = pd.DataFrame(rows)
    atomic_write_text(run / "bench_env.csv", df.to_csv(index=False))
    pd.set_option("display.width", 200)
    typer.echo(f"scene kind: {cfg.env.kitchen_size} kitchens, sensors {list(cfg.env.sensors)}; per-process numbers "
               "(multi-process rows: mean over processes)")
    typer.echo(df.to_string(index=False, float_format=lambda v: f"{v:.2f}"))
    typer.echo("goal: env_step_over_render <= 1.30 and env_steps_per_s >= 100 at 224x224 (one process)")
    typer.echo(f"wrote {run / 'bench_env.csv'}")
