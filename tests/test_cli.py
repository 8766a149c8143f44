"""Layer 4: CLI smoke runs on the tiny profile and the bad-input contract: a user's mistake exits 2
with one line naming the key and no traceback, before any work; a bug keeps its traceback and a
non-2 exit code; Ctrl-C prints one line and exits 130."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import cv2
import pytest

from objdis.cli.main import main

ROOT = Path(__file__).resolve().parents[1]


def objdis(*args, cwd=None, code=None, **popen):
    env = {**os.environ, "MUJOCO_GL": "egl"}
    head = [sys.executable, "-c", code] if code else [sys.executable, "-m", "objdis"]
    return subprocess.run([*head, *args], capture_output=True, text=True, cwd=cwd or ROOT, env=env, timeout=600,
                          **popen)


def run_folders(out_dir: Path) -> list[Path]:
    return [p for p in out_dir.glob("*/*") if p.is_dir() and not p.is_symlink()]


def test_help_reads_well():
    r = objdis("--help")
    assert r.returncode == 0 and "demo" in r.stdout and "bench" in r.stdout
    r = objdis("demo", "--help")
    assert r.returncode == 0 and "overrides" in r.stdout.lower()


@pytest.mark.parametrize("args", [[], ["bench"]])
def test_bare_command_prints_usage_without_an_error_line(args):
    r = objdis(*args)
    assert r.returncode == 2 and "Usage" in r.stdout
    assert r.stderr.strip() == "", r.stderr


# (arguments, what the one line must mention); {tiny}: a tiny task dataset, {corrupt}: a copy with a
# hand-edited manifest, {file}: a plain file, {missing}: a path that does not exist
BAD_INPUTS = [
    (["demo", "scene=12", "env.width=abc"], "env.width: expected an integer, got 'abc'"),
    (["demo", "env.width=0"], "env.width: must be"),
    (["demo", "env.width=-5"], "env.width: must be"),
    (["demo", "env.width=64.5"], "env.width: expected an integer, got 64.5"),
    (["demo", "env.width=100000"], "env.width: must be 1..640"),
    (["demo", "env.max_steps=0"], "env.max_steps"),
    (["demo", "profile=tiny", "env.kitchen_size=huge"],
     "env.kitchen_size: unknown kitchen size 'huge'; use full or tiny"),
    (["demo", "seed=abc"], "seed: expected an integer"),
    (["demo", "seed=-1"], "seed: must be >= 0"),
    (["demo", "scene=12.5"], "scene: expected an integer, got 12.5"),
    (["demo", "scene=999"], "scene"),
    (["demo", "source=Banana"], "category"),
    (["demo", "source=Apple", "destination=Apple"], "destination"),
    (["demo", "no_such_key=3"], "no_such_key"),
    (["demo", "+no_such_key=3"], "no_such_key: unknown key"),
    (["demo", "profile=nope"], "profile=nope: no such option; use profile=cpu|default|paper|tiny"),
    (["demo", "mask=maybe"], "mask=maybe: no such option; use mask=gt|pred (conf/mask/)"),
    (["train-policy", "trainer=sarsa"], "trainer=sarsa: no such option"),
    (["demo", "demo.steps=0"], "demo.steps: must be >= 1"),
    (["demo", "demo.policy=nope"], "demo.policy"),
    (["demo", "env.motion.arm_speed=abc"], "env.motion.arm_speed: expected a number, got 'abc'"),
    (["demo", "env.motion.check_points=0"], "env.motion.check_points"),
    (["demo", "reward.grid_size=0"], "reward.grid_size: must be > 0"),
    (["demo", "reward.pickup=nan"], "reward.pickup: expected a finite number"),
    (["demo", "env.sensors=[rgb,lidar]"], "lidar"),
    (["demo", "env.dataset_dir={missing}"], "env.dataset_dir: no task dataset"),
    (["demo", "env.dataset_dir={file}"], "env.dataset_dir"),
    (["demo", "env.queries_dir={missing}"], "env.queries_dir"),
    (["demo", "env.kitchen_size=full", "env.dataset_dir={tiny}"], "env.dataset_dir: the dataset at"),
    (["eval", "episodes=abc"], "eval.episodes: expected an integer"),
    (["eval", "episodes=0"], "eval.episodes: must be >= 1"),
    (["eval", "workers=0"], "eval.workers: must be >= 1"),
    (["eval", "split=train"], "eval.split"),
    (["eval", "policy=nope"], "eval.policy"),
    (["eval", "paths.tasks={tiny}", "eval.expert_noise=0.2"], "eval.expert_noise applies to policy=expert only"),
    (["eval", "policy=expert", "eval.expert_noise=1.5"], "eval.expert_noise: must be 0.0..1.0"),
    (["eval", "env.width=0"], "env.width"),
    (["eval", "paths.tasks={missing}"], "eval.dataset_dir: no task dataset"),
    (["eval", "paths.tasks={tiny}", "env.kitchen_size=full"], "made for tiny kitchens"),  # profile=tiny forgotten
    (["eval", "paths.tasks={corrupt}"], "manifest.json: field 'kitchens'"),
    (["eval", "dataset.out={tiny}"], "paths.tasks"),  # would be ignored by eval
    (["eval", "paths.tasks={tiny}", "out_dir={file}"], "out_dir"),
    (["gen-dataset", "dataset.workers=abc"], "dataset.workers: expected an integer"),
    (["gen-dataset", "dataset.placements_per_category=0"], "dataset.placements_per_category"),
    (["gen-dataset", "dataset.out={file}"], "dataset.out"),
    (["gen-dataset", "dataset.out={dangling}"], "does not exist"),
    (["gen-dataset", "dataset.kitchens=[1005]"], "dataset.kitchens"),
    (["gen-dataset", "dataset.kitchens=abc"], "dataset.kitchens"),
    (["gen-dataset", "dataset.name=bogus"], "unknown dataset"),
    (["gen-dataset", "dataset=queries", "dataset.kitchens=[5]"], "dataset.kitchens"),
    (["gen-dataset", "dataset=seg", "dataset.frames_per_kitchen=[1,2]"], "dataset.frames_per_kitchen"),
    (["gen-dataset", "dataset=seg", "dataset.size=100"], "dataset.size: must be a multiple of 32"),
    (["gen-dataset", "dataset=seg", "dataset.kitchens=[5]"], "dataset.kitchens"),
    (["train-seg", "train_seg.crop=100"], "train_seg.crop: must be a multiple of 32"),
    (["train-seg", "train_seg.device=tpu"], "train_seg.device"),
    (["train-seg", "paths.seg={missing}"], "gen-dataset dataset=seg"),
    (["train-seg", "epochs=0"], "train_seg.epochs: must be >= 1"),
    (["eval-seg", "paths.tasks={tiny}", "segmenter.checkpoint={missing}"],
     "segmenter.checkpoint: no segmentation model"),
    (["eval-seg", "paths.tasks={tiny}", "segmenter.checkpoint={file}"], "not a readable model file"),
    (["eval-seg", "paths.tasks={missing}"], "gen-dataset dataset=tasks profile=tiny"),
    (["eval-seg", "eval_seg.split=train"], "eval_seg.split"),
    (["demo", "perception.masks=nope"], "perception.masks"),
    (["demo", "perception.masks=predicted", "segmenter.checkpoint={missing}"], "train-seg"),
    (["demo", "perception.locator.weighting=newest"], "perception.locator"),
    (["demo", "mask_corruption=missing", "perception.corruption.p=abc"], "perception.corruption.p"),
    (["demo", "mask_corruption=sometimes"], "mask_corruption"),
    (["demo", "env.motion_noise=-1"], "env.motion_noise"),
    (["bench", "env", "bench.steps=0"], "bench.steps: must be >= 1"),
    (["bench", "env", "bench.resolutions=[0]"], "bench.resolutions[0]"),
    (["bench", "env", "bench.processes=abc"], "bench.processes"),
    (["config", "scene"], "override"),
]


@pytest.mark.parametrize("args,needle", BAD_INPUTS, ids=[" ".join(a) for a, _ in BAD_INPUTS])
def test_bad_input_exits_2_with_one_line_before_any_work(args, needle, tmp_path, tiny_tasks, capsys):
    corrupt = tmp_path / "corrupt"
    shutil.copytree(tiny_tasks, corrupt)
    m = json.loads((corrupt / "manifest.json").read_text())
    (corrupt / "manifest.json").write_text(json.dumps({**m, "kitchens": "1, 21, 26"}))
    (tmp_path / "file").write_text("not a folder")
    (tmp_path / "dangling").symlink_to(tmp_path / "nowhere")
    places = {"tiny": tiny_tasks, "corrupt": corrupt, "file": tmp_path / "file", "missing": tmp_path / "missing",
              "dangling": tmp_path / "dangling"}
    args = [a.format(**places) for a in args]
    out_dir = tmp_path / "out"
    extra = [] if any(a.startswith("out_dir=") for a in args) else [f"out_dir={out_dir}"]
    k = next(i for i, a in enumerate(args + ["="]) if "=" in a or a == "scene")  # the command's words end here
    capsys.readouterr()
    rc = main([*args[:k], "profile=tiny", *args[k:], *extra])
    err = capsys.readouterr().err
    lines = [ln for ln in err.strip().splitlines() if ln.strip()]
    assert rc == 2, err
    assert len(lines) == 1 and lines[0].startswith("objdis: error: ") and "Traceback" not in err, err
    assert needle in lines[0], lines[0]
    assert not out_dir.exists() or run_folders(out_dir) == []  # nothing was started


def test_bad_input_in_a_subprocess_is_one_line(tmp_path):
    r = objdis("demo", "scene=12", "env.width=abc", "profile=tiny", f"out_dir={tmp_path}")
    assert r.returncode == 2 and r.stderr.strip() == "objdis: error: env.width: expected an integer, got 'abc'"


INJECT = """
import sys, importlib
module, name = sys.argv.pop(1).rsplit(".", 1)
def boom(*args, **kwargs):
    raise ValueError("injected internal error")
setattr(importlib.import_module(module), name, boom)
from objdis.cli.main import main
sys.exit(main(sys.argv[1:]))
"""


@pytest.mark.parametrize("target,args", [
    ("objdis.data.tasks.generate_task_dataset", ["gen-dataset", "paths.tasks={tmp}/data"]),
    ("objdis.data.queries.generate_queries", ["gen-dataset", "dataset=queries", "paths.queries={tmp}/data"]),
    ("objdis.train.evaluate.run_episode", ["eval", "paths.tasks={tiny}"]),
    ("objdis.task.policies.make_policy", ["demo", "scene=12"]),
])
def test_an_internal_error_is_not_bad_input(target, args, tmp_path, tiny_tasks):
    args = [a.format(tiny=tiny_tasks, tmp=tmp_path) for a in args]
    r = objdis(target, *args, "profile=tiny", f"out_dir={tmp_path / 'out'}", code=INJECT)
    assert r.returncode not in (0, 2), r.stderr
    assert "Traceback" in r.stderr and "ValueError: injected internal error" in r.stderr
    assert not (tmp_path / "out").exists() or run_folders(tmp_path / "out") == []  # no folder with only config.yaml


def test_ctrl_c_prints_one_line_and_exits_130(tmp_path, tiny_tasks):
    """SIGINT to the whole process group (what a terminal's Ctrl-C does) while 2 workers run episodes."""
    err = tmp_path / "stderr"
    with open(err, "w") as f:
        p = subprocess.Popen([sys.executable, "-m", "objdis", "eval", "profile=tiny", "policy=random", "episodes=60",
                              "workers=2", f"paths.tasks={tiny_tasks}", f"out_dir={tmp_path / 'out'}"],
                             stdout=subprocess.DEVNULL, stderr=f, cwd=ROOT, env={**os.environ, "MUJOCO_GL": "egl"},
                             start_new_session=True,
                             preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    try:
        deadline = time.time() + 120
        while "eval random" not in err.read_text() and time.time() < deadline and p.poll() is None:
            time.sleep(0.2)
        time.sleep(4.0)  # the workers are in their first episodes
        assert p.poll() is None, err.read_text()
        os.killpg(p.pid, signal.SIGINT)
        rc = p.wait(timeout=60)
    finally:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGKILL)
    text = err.read_text()
    assert rc == 130, text
    assert text.replace("\r", "\n").strip().splitlines()[-1] == "objdis: aborted"
    assert "Traceback" not in text and "KeyboardInterrupt" not in text, text
    assert run_folders(tmp_path / "out") == []  # the interrupted run left no folder


def test_demo_writes_video_and_strip(tmp_path):
    r = objdis("demo", "profile=tiny", "scene=12", "demo.steps=6", f"out_dir={tmp_path}")
    assert r.returncode == 0, r.stderr
    runs = run_folders(tmp_path)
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
    r = objdis("eval", "profile=tiny", f"paths.tasks={tmp_path / 'none'}", f"out_dir={tmp_path}")
    assert r.returncode == 2 and "gen-dataset" in r.stderr and "Traceback" not in r.stderr


def test_gen_dataset_then_eval_writes_csvs_plot_and_latest(tmp_path):
    data = tmp_path / "tasks"
    r = objdis("gen-dataset", "profile=tiny", f"paths.tasks={data}")
    assert r.returncode == 0, r.stderr
    r = objdis("eval", "profile=tiny", "policy=expert", "split=test", "episodes=2", f"paths.tasks={data}",
               f"out_dir={tmp_path / 'out'}")
    assert r.returncode == 0, r.stderr
    runs = run_folders(tmp_path / "out")
    assert len(runs) == 1
    run = runs[0]
    import pandas as pd

    eps = pd.read_csv(run / "episodes.csv")
    summary = pd.read_csv(run / "summary.csv")
    assert len(eps) == 2 and set(eps.columns) >= {"PU", "SR", "SRwD", "ep_length", "percent_room_visited"}
    assert summary.loc[0, "n"] == 2 and 0 <= summary.loc[0, "SR_mean"] <= 100
    assert (run / "config.yaml").is_file()
    plot = cv2.imread(str(run / "summary.png"))
    assert plot is not None and plot.shape[0] >= 300 and plot.std() > 10
    latest = tmp_path / "out" / "eval-expert-test" / "latest"
    assert latest.is_symlink() and latest.resolve() == run.resolve()
    assert f"SR {summary.loc[0, 'SR_mean']:.1f}%" in r.stdout


def test_run_folders_get_latest_and_failed_ones_are_removed(tmp_path):
    from omegaconf import OmegaConf

    from objdis import runs

    cfg = OmegaConf.create({"out_dir": str(tmp_path)})
    with runs.run_folder(cfg, "cmd") as first:
        runs.atomic_write_text(first / "result.txt", "1")
    assert (tmp_path / "cmd" / "latest").resolve() == first.resolve()
    with pytest.raises(RuntimeError), runs.run_folder(cfg, "cmd") as failed:
        raise RuntimeError("a bug before the first output")
    assert not failed.exists() and (tmp_path / "cmd" / "latest").resolve() == first.resolve()
    # a command that makes its folder with make_run_dir is finished by the entry point
    second = runs.make_run_dir(cfg, "cmd")
    runs.atomic_write_text(second / "result.txt", "2")
    empty = runs.make_run_dir(cfg, "other")
    runs.finish_open_runs(succeeded=True)
    assert (tmp_path / "cmd" / "latest").resolve() == second.resolve()
    assert not empty.exists() and not (tmp_path / "other").exists()
    assert second != first and sorted(p.name for p in (tmp_path / "cmd").iterdir()) == sorted(
        [first.name, second.name, "latest"])


def test_bench_perception_runs_on_the_tiny_profile(tmp_path):
    r = objdis("bench", "perception", "profile=tiny", "bench.steps=20", f"out_dir={tmp_path}")
    assert r.returncode == 0, r.stderr
    assert "estimator_ms" in r.stdout and (tmp_path / "bench-perception" / "latest" / "bench_perception.csv").is_file()
