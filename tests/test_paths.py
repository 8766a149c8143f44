"""The true and believed paths (the trajectory-divergence figure): `objdis eval eval.paths=K` re-runs its first
tasks and writes paths.csv and paths_<k>.png; a sweep over the motion noise puts the pictures side by side."""

from __future__ import annotations

import numpy as np
import pandas as pd

from objdis.cli.main import main
from objdis.experiments.paths import dashed, side_by_side
from objdis.media import read_png, write_png


def test_eval_paths_writes_the_true_and_believed_paths_of_the_evaluated_episode(tiny_tasks, tmp_path):
    args = ["eval", "profile=tiny", "policy=expert", "split=test", "episodes=2", "eval.workers=1", "eval.paths=1",
            "env.motion_noise=1.0", f"paths.tasks={tiny_tasks}", f"out_dir={tmp_path}"]
    assert main(args) == 0
    run = next(tmp_path.glob("eval-expert-test/latest"))
    paths, episodes = pd.read_csv(run / "paths.csv"), pd.read_csv(run / "episodes.csv")
    assert set(paths["episode"]) == {0} and not (run / "paths_001.png").exists()
    first = episodes.iloc[0]
    assert len(paths) == first["ep_length"] + 1  # the reset and every step
    assert paths["error"].iloc[0] == 0 and paths["error"].iloc[-1] > 0  # the odometry drifts from the start
    # the re-run is the evaluated episode: the same final drift
    np.testing.assert_allclose(paths["error"].iloc[-1], first["belief_error_final"], atol=1e-6)
    np.testing.assert_allclose(np.hypot(paths.believed_x - paths.true_x, paths.believed_y - paths.true_y),
                               paths["error"], atol=1e-9)
    picture = read_png(run / "paths_000.png")
    assert picture.shape[0] > 100 and picture.shape[2] == 3
    assert (np.abs(picture.astype(int) - (255, 140, 0)).sum(-1) < 30).sum() > 20  # the believed path is drawn


def test_a_dashed_line_draws_about_half_of_a_solid_one():
    solid, dash = np.zeros((40, 200, 3), np.uint8), np.zeros((40, 200, 3), np.uint8)
    pts = np.array([[10.0, 20.0], [100.0, 20.0], [190.0, 20.0]])
    dashed(solid, pts, (255, 255, 255), 2, dash=1000)  # one dash: the whole line
    dashed(dash, pts, (255, 255, 255), 2, dash=10)
    on, full = (dash[..., 0] > 0).sum(), (solid[..., 0] > 0).sum()
    assert 0.3 * full < on < 0.75 * full


def test_pictures_side_by_side_share_a_height_under_their_captions(tmp_path):
    a, b = np.full((50, 80, 3), 10, np.uint8), np.full((100, 100, 3), 200, np.uint8)
    out = side_by_side([("x=0.1", a), ("x=1.0", b)], height=60)
    assert out.shape[0] > 60 and out.shape[1] == round(80 * 60 / 50) + 60
    write_png(tmp_path / "p.png", out)
    np.testing.assert_array_equal(read_png(tmp_path / "p.png"), out)


def test_the_trajectory_sweep_draws_each_noise_levels_paths(tiny_agents, tmp_path):
    _, args = tiny_agents
    sweep = ["ablate", "sweep=trajectory_divergence", *args, f"out_dir={tmp_path}", "env.motion_noise=0.2,1.0"]
    assert main(sweep) == 0
    out = tmp_path / "trajectory_divergence"
    table = pd.read_csv(out / "results.csv")
    assert sorted(table["env.motion_noise"]) == [0.2, 1.0]
    assert (out / "belief_error_final.png").is_file()
    picture = read_png(out / "paths.png")
    one = read_png(next((out / "runs").glob("*motion_noise=1.0*/eval-*/latest/paths_000.png")))
    assert picture.shape[1] > 1.5 * one.shape[1] * picture.shape[0] / (one.shape[0] + 40)  # two panels
