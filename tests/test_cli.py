"""Layer 4: CLI smoke runs on the tiny profile and the bad-input contract (exit 2, one line, no traceback)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import cv2
import pytest

ROOT = Path(__file__).resolve().parents[1]


def objdis(*args, cwd=None):
    env = {**os.environ, "MUJOCO_GL": "egl"}
    return subprocess.run([sys.executable, "-m", "objdis", *args], capture_output=True, text=True, cwd=cwd or ROOT,
                          env=env, timeout=600)


def test_help_reads_well():
    r = objdis("--help")
    assert r.returncode == 0 and "demo" in r.stdout and "bench" in r.stdout
    r = objdis("demo", "--help")
    assert r.returncode == 0 and "overrides" in r.stdout.lower()


@pytest.mark.parametrize("args,needle", [
    (["demo", "scene=999", "profile=tiny"], "scene"),
    (["demo", "source=Banana", "profile=tiny"], "category"),
    (["demo", "no_such_key=3", "profile=tiny"], "no_such_key"),
    (["demo", "profile=nope"], "profile"),
])
def test_bad_input_exits_2_with_one_line(args, needle, tmp_path):
    r = objdis(*args, f"out_dir={tmp_path}")
    assert r.returncode == 2, r.stderr
    lines = [ln for ln in r.stderr.strip().splitlines() if ln.strip()]
    assert len(lines) == 1 and needle in lines[0] and "Traceback" not in r.stderr


def test_demo_writes_video_and_strip(tmp_path):
    r = objdis("demo", "profile=tiny", "scene=12", "demo.steps=6", f"out_dir={tmp_path}")
    assert r.returncode == 0, r.stderr
    runs = list((tmp_path / "demo").iterdir())
    assert len(runs) == 1
    video, strip = runs[0] / "episode.mp4", runs[0] / "strip.png"
    assert (runs[0] / "config.yaml").is_file()
    cap = cv2.VideoCapture(str(video))
    n = int(cap.get(cv2.CAP_PROP_FRAME_COUNT))
    cap.release()
    assert n == 7
    img = cv2.imread(str(strip))
    assert img is not None and img.shape[0] > 100 and img.std() > 10


def test_eval_without_a_dataset_says_how_to_make_one(tmp_path):
    r = objdis("eval", "profile=tiny", f"dataset.out={tmp_path / 'none'}", f"out_dir={tmp_path}")
    assert r.returncode == 2 and "gen-dataset" in r.stderr and "Traceback" not in r.stderr


def test_gen_dataset_then_eval_writes_csvs(tmp_path):
    data = tmp_path / "tasks"
    r = objdis("gen-dataset", "profile=tiny", f"dataset.out={data}")
    assert r.returncode == 0, r.stderr
    r = objdis("eval", "profile=tiny", "policy=expert", "split=test", "episodes=2", f"dataset.out={data}",
               f"out_dir={tmp_path}")
    assert r.returncode == 0, r.stderr
    run = next((tmp_path / "eval-expert-test").iterdir())
    import pandas as pd

    eps = pd.read_csv(run / "episodes.csv")
    summary = pd.read_csv(run / "summary.csv")
    assert len(eps) == 2 and set(eps.columns) >= {"PU", "SR", "SRwD", "ep_length", "percent_room_visited"}
    assert summary.loc[0, "n"] == 2 and 0 <= summary.loc[0, "SR_mean"] <= 100
    assert (run / "config.yaml").is_file()
