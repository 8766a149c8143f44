"""`objdis bench env`: where an env step's time goes, as ratios measured in one run.

For each resolution: raw `mj_step` calls/s; the render passes one env step needs (RGB+depth in one
pass, segmentation in a second) alone; the full `env.step` (action checks, physics when something
is near, rendering, observation, reward) under two action mixes: "expert-like" (driving-heavy, as
the expert's episodes) and "uniform" (random over the 11 actions: 73% arm moves, the paper's random
floor). Then the full step in N processes at once, one renderer each, created after the spawn. Then
resets, in a fresh spawned process: a kitchen's first load vs a revisit (medians).
"""

from __future__ import annotations

import statistics
import time

import mujoco
import numpy as np
import pandas as pd
import typer

from objdis import formats
from objdis.config import load_config
from objdis.errors import UserError
from objdis.parallel import spawn_pool
from objdis.runs import atomic_write_text, make_run_dir

MIXES = ("expert-like", "uniform")
GOAL_RATIO = 1.30  # env step / render passes: the env adds at most 30% to what rendering costs
GOAL_STEPS_PER_S = 100.0  # one process, at GOAL_WIDTH
GOAL_WIDTH = 224  # the paper's resolution: the steps/s goal is set there
GOAL_RESET_S = 0.05  # a reset in a kitchen the process has loaded before (median)
RESET_KITCHENS = 3  # kitchens cycled through by the reset measurement
RESET_ROUNDS = 3  # the first round loads them, the others revisit

EXPLAIN = """\
columns:
  env_step_over_render = render_passes_per_s / env_steps_per_s: what an env step costs beyond its render
    passes (each step is timed right after its passes alone, so both see the same load; resets excluded)
  share_of_steps_with_physics = the share of env steps that ran physics substeps (something loose near
    the motion, or still moving); the others apply the motion kinematically in one go, so this share is
    what makes a mix's steps dearer
  share_of_arm_moves = the share of MoveArm* actions taken (uniform: 8 of 11 = 73%)
resets (medians, in a fresh process):
  first load = generate + compile the kitchen, a world, a renderer
  revisited = a kitchen the env keeps loaded (env.kitchens_kept)
  reloaded = a kitchen it dropped: the compiled model is cached per process, a new world + renderer"""


def _policy(mix: str, seed: int):
    from objdis.task.policies import DRIVING_MIX, RandomPolicy

    return RandomPolicy(seed, DRIVING_MIX if mix == "expert-like" else None)


def _measure(overrides: list[str], width: int, steps: int, physics_steps: int, seed: int, mix: str) -> dict:
    from objdis.sim.robot import ACTIONS
    from objdis.task.make import make_env

    cfg = load_config(overrides + [f"env.width={width}", f"env.height={width}"])
    env = make_env(cfg).unwrapped
    try:
        env.reset(seed=seed)
        policy = _policy(mix, seed)
        w = env.world
        # raw physics (on a copy of the state, so the episode is not disturbed)
        data = mujoco.MjData(w.model)
        mujoco.mj_copyData(data, w.model, w.data)
        t0 = time.perf_counter()
        for _ in range(physics_steps):
            mujoco.mj_step(w.model, data)
        physics = physics_steps / (time.perf_counter() - t0)
        # full env steps, each right after the same render passes alone on the step's state, so that both
        # see the same machine load (resets excluded from the timing)
        s = set(env.last_frames)  # the passes a step renders
        render_t, step_t, n, simulated, arm = 0.0, 0.0, 0, 0, 0
        while n < steps:
            a = policy.act()
            t0 = time.perf_counter()
            env.renderer.render_ego(w.data, w.camera_id, rgb="rgb" in s, depth="depth" in s, segmentation=True,
                                    gripper_free="rgb_gripper_free" in s, gripper_free_depth="depth_gripper_free" in s)
            t1 = time.perf_counter()
            _, _, term, trunc, info = env.step(a)
            step_t += time.perf_counter() - t1
            render_t += t1 - t0
            n += 1
            simulated += int(info["simulated"])
            arm += int(ACTIONS[a].startswith("MoveArm"))
            if term or trunc:
                env.reset()
                w = env.world
        return {"width": width, "actions": mix, "physics_steps_per_s": physics, "render_passes_per_s": n / render_t,
                "env_steps_per_s": n / step_t, "env_step_over_render": step_t / render_t,
                "share_of_steps_with_physics": simulated / n, "share_of_arm_moves": arm / n}
    finally:
        env.close()


def _worker(args) -> dict:
    return _measure(*args)


def _reset_times(overrides: list[str], width: int, seed: int, kitchens: list[int] | None) -> tuple[list, list, list]:
    """(first-round, later-round reset times, the kitchens): RESET_ROUNDS rounds over the kitchens."""
    from objdis.sim import scenes
    from objdis.task.make import make_env
    from objdis.task.spec import Task

    cfg = load_config(overrides + [f"env.width={width}", f"env.height={width}"])
    env = make_env(cfg).unwrapped
    try:
        env.reset(seed=seed)  # warm the process (GL context, imports) in a kitchen not measured
        if kitchens is None:
            kitchens = [k for k in scenes.scenes_in("task", env.cfg.split) if k != env.task.scene][:RESET_KITCHENS]
        rng = np.random.default_rng(seed)
        first, again = [], []
        for r in range(RESET_ROUNDS):
            for k in kitchens:
                a, b = rng.choice(len(env.cfg.categories), size=2, replace=False)
                task = Task(k, env.cfg.categories[a], env.cfg.categories[b])
                t0 = time.perf_counter()
                env.reset(seed=seed + r, options={"task": task})
                (first if r == 0 else again).append(time.perf_counter() - t0)
        return first, again, kitchens
    finally:
        env.close()


def _measure_resets(args) -> dict:
    """Reset times in this (fresh) process: first loads and revisits of RESET_KITCHENS kitchens, then the
    same kitchens with only one kept loaded (each reset loads its kitchen again from the process's cache)."""
    overrides, width, seed = args
    first, again, kitchens = _reset_times(overrides, width, seed, None)
    _, reloaded, _ = _reset_times(overrides + ["env.kitchens_kept=1"], width, seed, kitchens)
    return {"width": width, "kitchens": len(kitchens), "reset_first_load_s": statistics.median(first),
            "reset_revisited_s": statistics.median(again), "reset_reloaded_s": statistics.median(reloaded),
            "revisits": len(again)}


def _check(b) -> tuple[list[int], int, int, int]:
    def positive(key, value):
        try:
            v = int(value)
        except (TypeError, ValueError):
            raise UserError(f"bench.{key} must be a positive integer, got {value!r}") from None
        if v < 1 or v != value:
            raise UserError(f"bench.{key} must be a positive integer, got {value!r}")
        return v

    widths = [positive("resolutions", r) for r in b.resolutions]
    return (widths, positive("steps", b.steps), positive("physics_steps", b.physics_steps),
            positive("processes", b.processes))


def _verdict(ok: bool) -> str:
    return "PASS" if ok else "FAIL"


def table_number(v: float) -> str:
    """The benchmarks' tables: 3 decimals (formats.fixed)."""
    return formats.fixed(v, 3)


def run_bench_env(overrides: list[str]) -> None:
    cfg = load_config(overrides)
    widths, steps, physics_steps, n = _check(cfg.bench)
    seed = int(cfg.seed)
    run = make_run_dir(cfg, "bench-env")
    rows, resets = [], []
    for width in widths:
        for mix in MIXES:
            rows.append({"processes": 1, **_measure(list(overrides), width, steps, physics_steps, seed, mix)})
        if n > 1:
            args = [(list(overrides), width, steps, physics_steps, seed + k, MIXES[0]) for k in range(n)]
            with spawn_pool(n) as pool:
                multi = pool.map(_worker, args)
            row = {k: float(np.mean([m[k] for m in multi])) for k in multi[0] if k != "actions"}
            row.update(width=width, actions=MIXES[0])
            rows.append({"processes": n, **row, "aggregate_env_steps_per_s": sum(m["env_steps_per_s"] for m in multi)})
        with spawn_pool(1) as pool:
            resets.append(pool.apply(_measure_resets, ((list(overrides), width, seed),)))
    df, rf = pd.DataFrame(rows), pd.DataFrame(resets)
    atomic_write_text(run / "bench_env.csv", df.to_csv(index=False))
    atomic_write_text(run / "bench_resets.csv", rf.to_csv(index=False))
    pd.set_option("display.width", 220)
    fmt = table_number
    typer.echo(f"{cfg.env.kitchen_size} kitchens, sensors {list(cfg.env.sensors)}; multi-process rows: means over "
               "processes")
    typer.echo(df.to_string(index=False, float_format=fmt))
    typer.echo(rf.to_string(index=False, float_format=fmt))
    typer.echo(EXPLAIN)
    typer.echo("goals:")
    for r in df[df.processes == 1].itertuples():
        ratio = f"  {r.width}x{r.width} {r.actions:<11}: env_step_over_render {r.env_step_over_render:.2f} <= " \
                f"{GOAL_RATIO:.2f} {_verdict(r.env_step_over_render <= GOAL_RATIO)}"
        if r.width == GOAL_WIDTH:
            ratio += f"; env_steps_per_s {r.env_steps_per_s:.0f} >= {GOAL_STEPS_PER_S:.0f} " \
                     f"{_verdict(r.env_steps_per_s >= GOAL_STEPS_PER_S)}"
        else:
            ratio += f"; no steps/s goal at {r.width}x{r.width} (set at {GOAL_WIDTH}x{GOAL_WIDTH})"
        typer.echo(ratio)
    for r in rf.itertuples():
        typer.echo(f"  {r.width}x{r.width} reset, revisited kitchen: "
                   f"{r.reset_revisited_s:.3f} s <= {GOAL_RESET_S:.2f} s "
                   f"{_verdict(r.reset_revisited_s <= GOAL_RESET_S)}")
    typer.echo(f"wrote {run / 'bench_env.csv'}, {run / 'bench_resets.csv'}")


def run_bench_perception(overrides: list[str]) -> None:
    from pathlib import Path

    import torch

    from objdis.perception.bench import bench_perception
    from objdis.perception.seg_model import Segmenter
    from objdis.task.make import env_config

    cfg = load_config(overrides)
    widths, steps, _, _ = _check(cfg.bench)
    checkpoint = Path(str(cfg.segmenter.checkpoint))
    trained = checkpoint.is_file()
    try:
        segmenter = Segmenter(checkpoint if trained else None, query_size=int(cfg.train_seg.query_size),
                              query_fusion=str(cfg.train_seg.query_fusion), backbone=str(cfg.train_seg.backbone),
                              presence=float(cfg.train_seg.presence_weight) > 0)
    except ValueError as e:
        raise UserError(f"segmenter.checkpoint: {e}") from None
    run = make_run_dir(cfg, "bench-perception")
    df = pd.DataFrame(bench_perception(env_config(cfg), widths, steps, int(cfg.seed), segmenter))
    atomic_write_text(run / "bench_perception.csv", df.to_csv(index=False))
    pd.set_option("display.width", 250)
    typer.echo(df.T.to_string(header=False, float_format=table_number))
    typer.echo("estimator_ms: both targets' masked depth back-projected and aggregated (GT masks through the gate);"
               " env_step_ms: the env step it follows, same steps (medians). segmenter_*: the conditional segmenter "
               f"on the same steps' gripper-free frames, torch threads {torch.get_num_threads()}, "
               + (f"trained model {checkpoint}" if trained else f"no trained model at {checkpoint}: a freshly "
                  "initialised one (same speed)") + f", query images at {segmenter.query_size} px.")
    typer.echo(f"wrote {run / 'bench_perception.csv'}")


TRAIN_GOAL_RATIO = 0.7  # training frames/s over env-only frames/s, same worker layout
ENV_GOAL_OVER_RAW = 0.8  # the stack's env-only frames/s over the raw env's, same layout
TRAIN_GOAL_OVER_RAW = 0.7  # training frames/s over the raw env's, same layout
TRAIN_GOAL_FPS = 100.0  # end to end on the 2-core machine (profile=cpu)


def train_layouts(s, workers: int, bench) -> tuple[dict, ...]:
    """The train_policy settings each round times training with: the run's own; with ``bench.train_overlap`` (and
    more than one worker) overlap_workers false and true; with ``bench.train_overlap_update`` also
    overlap_update=true."""
    both = bench.train_overlap and min(workers, s.num_envs) > 1
    layouts = [{"overlap_workers": w, "overlap_update": s.overlap_update}
               for w in ((False, True) if both else (s.overlap_workers,))]
    if bench.train_overlap_update and not s.overlap_update:
        layouts.append({"overlap_workers": s.overlap_workers, "overlap_update": True})
    return tuple(layouts)


def layout_name(row: dict) -> str:
    """ "overlap_workers=true overlap_update=false": the train_policy settings a bench row was timed with."""
    return " ".join(f"{k}={str(bool(row[k])).lower()}" for k in ("overlap_workers", "overlap_update"))


def plural(n: int, what: str, of: str) -> str:
    """ "medians of 3 rounds", "median of 1 round"."""
    return f"{what} of 1 {of}" if n == 1 else f"{what}s of {n} {of}s"


def run_bench_train(overrides: list[str]) -> None:
    """Training vs env-only frames/s for the composed train-policy settings (objdis.train.bench), in
    ``bench.train_rounds`` alternating rounds; with ``bench.train_overlap`` and more than one worker, training
    is timed both without and with ``overlap_workers`` in every round."""
    from objdis.cli.settings import bench_settings, query_features, train_policy_settings
    from objdis.cli.shorthands import policy_shorthands
    from objdis.train.bench import STAGE_PREFIX, paired_rounds, summarise_rounds

    overrides = policy_shorthands(list(overrides))
    cfg = load_config(overrides)
    _, s, spec, stack = train_policy_settings(cfg)
    bench = bench_settings(cfg)[1]
    extractor = query_features(cfg)
    run = make_run_dir(cfg, "bench-train")
    workers = s.num_envs if s.workers is None else s.workers  # 0: in this process
    layouts = train_layouts(s, workers, bench)
    rounds = paired_rounds(s, spec, stack, extractor, bench.train_updates, bench.train_rounds, layouts,
                           int(cfg.seed), gym_vector=bench.train_gym_vector)
    setup = {"model": spec.name, "trainer": s.trainer, "render": f"{stack.env.width}x{stack.env.height}",
             "image_size": spec.image_size, "num_envs": s.num_envs, "workers": workers, "rollout": s.ppo.rollout,
             "updates_per_round": bench.train_updates}
    per_round = pd.DataFrame([{**setup, **r} for r in rounds])
    atomic_write_text(run / "bench_train_rounds.csv", per_round.to_csv(index=False))
    summary = [{**setup, **r} for r in summarise_rounds(rounds)]
    df = pd.DataFrame(summary)
    atomic_write_text(run / "bench_train.csv", df.to_csv(index=False))
    pd.set_option("display.width", 250)
    typer.echo(per_round[["round", "overlap_workers", "overlap_update", "raw_env_fps", "env_only_fps", "training_fps",
                          "env_only_over_raw", "training_over_raw", "training_over_env_only"]].to_string(
        index=False, float_format=table_number))
    typer.echo(df.T.to_string(header=False, float_format=table_number))
    for row in summary:
        for name, prefix, fps in (("raw env", f"raw_{STAGE_PREFIX}", row["raw_env_fps"]),
                                  ("env only + training", STAGE_PREFIX, row["env_only_fps"])):
            stages = ", ".join(f"{k.removeprefix(prefix)} {v:.1f}" for k, v in row.items() if k.startswith(prefix))
            typer.echo(f"ms per frame by stage, {name} ({layout_name(row)}; every "
                       f"process's time added up, mean of the rounds; a frame's wall time: {1e3 / fps:.1f} ms over "
                       f"{workers} worker(s)): {stages}")
    for row in summary:
        verdict = {True: "met", False: "NOT met"}
        typer.echo(f"goals ({layout_name(row)}, {plural(row['rounds'], 'median', 'round')}): "
                   f"env-only >= {ENV_GOAL_OVER_RAW}x the raw env: "
                   f"{verdict[row['env_only_over_raw_median'] >= ENV_GOAL_OVER_RAW]} "
                   f"({row['env_only_over_raw_median']:.2f}); training >= {TRAIN_GOAL_OVER_RAW}x the raw env: "
                   f"{verdict[row['training_over_raw_median'] >= TRAIN_GOAL_OVER_RAW]} "
                   f"({row['training_over_raw_median']:.2f}); training >= {TRAIN_GOAL_RATIO}x env-only: "
                   f"{verdict[row['ratio_median'] >= TRAIN_GOAL_RATIO]} ({row['ratio_median']:.2f}); "
                   f">= {TRAIN_GOAL_FPS:.0f} frames/s end to end: {verdict[row['training_fps'] >= TRAIN_GOAL_FPS]} "
                   f"({row['training_fps']:.1f})")
    if "vec_env_over_gym_vector_median" in summary[0]:  # (one env-only measurement a round: every layout's)
        typer.echo(f"the trainer's VecEnv ({workers} worker(s)) over gymnasium's AsyncVectorEnv ({s.num_envs} "
                   f"processes), env only: {summary[0]['vec_env_over_gym_vector_median']:.2f}x (median of the rounds)")
    typer.echo(f"(each round: the raw env, random actions, then env only, expert actions, each for "
               f"{s.ppo.rollout * bench.train_updates} steps after a warm-up; then training, {bench.train_updates} "
               "update(s) after the first)")
    typer.echo(f"wrote {run / 'bench_train.csv'} and {run / 'bench_train_rounds.csv'}")
