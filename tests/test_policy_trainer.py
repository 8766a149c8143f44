"""Layer 4: the policy trainer -- a few tiny updates of every trainer through the CLI, identical runs from
one seed, resume after SIGKILL, a checkpoint on SIGTERM, DD-PPO on 2 gloo ranks with torchrun, the bad-input
contract, and a memory task that a recurrent policy solves and a memoryless one cannot."""

from __future__ import annotations

import csv
import hashlib
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import torch
from gymnasium import spaces

from objdis.cli.main import main
from objdis.cli.train_policy import run_train_policy
from objdis.errors import UserError
from objdis.policy import checkpoint

ROOT = Path(__file__).resolve().parents[1]
torch.set_num_threads(1)


def tiny(tasks, queries, out, *extra):
    return ["profile=tiny", f"paths.tasks={tasks}", f"paths.queries={queries}", "policy.query_extractor=random",
            f"train_policy.out={out}", "env.query_size=64", *extra]


def rows(out: Path) -> list[dict]:
    with open(out / "metrics.csv", newline="") as f:
        return list(csv.DictReader(f))


def weights(path: Path) -> dict:
    return checkpoint.read(path)["state_dict"]


@pytest.mark.parametrize("trainer,model", [("ppo", "mvole"), ("dagger", "locmdm"), ("bc", "nomask")])
def test_a_few_tiny_updates_through_the_cli(trainer, model, tiny_tasks, stand_in_queries, tmp_path):
    out = tmp_path / "run"
    result = run_train_policy(tiny(tiny_tasks, stand_in_queries, out, f"trainer={trainer}", f"model={model}"),
                              progress=False, in_process=True)
    assert result["frames"] == 128 and result["update"] == 4  # 2 envs x 16 steps per update
    r = rows(out)
    assert [int(x["update"]) for x in r] == [1, 2, 3, 4] and all(np.isfinite(float(x["loss"])) for x in r)
    if trainer == "dagger":  # beta falls from 1 over 2,000 frames
        assert 1.0 > float(r[0]["beta"]) > float(r[-1]["beta"]) > 0.9
    assert float(r[0]["beta"]) == {"ppo": 0.0, "bc": 1.0, "dagger": float(r[0]["beta"])}[trainer]
    model_, header = checkpoint.load(out / "policy.pt")
    assert header["spec"]["name"] == model and header["trainer"] == trainer and header["frames"] == 128
    assert (out / "policy.pt").stat().st_size < (out / "checkpoint.pt").stat().st_size  # fp16, no optimiser
    assert list((out / "tb").glob("events.out.tfevents.*"))


def test_predicted_masks_train_and_a_run_resumes_past_init_from(tiny_tasks, stand_in_queries, tmp_path, capsys):
    """mask=pred: the segmenter runs in the workers (its query sensors not listed twice); a run started from
    init_from goes on from its own checkpoint under resume=true (as `objdis agents run` calls it)."""
    from objdis.perception import seg_model
    from objdis.perception.segmenter import ConditionalSegmenter

    torch.manual_seed(0)
    seg = tmp_path / "segmenter.pt"
    seg_model.save(seg, ConditionalSegmenter(query_fusion="global"), query_size=64, trained={}, half=True)
    gt = tmp_path / "gt"
    run_train_policy(tiny(tiny_tasks, stand_in_queries, gt, "trainer=bc", "train_policy.frames=32"),
                     progress=False, in_process=True)
    old = torch.load(gt / "policy.pt", weights_only=False)  # as the files shipped before model.mask_scale:
    del old["spec"]["mask_scale"]  # their spec lacks it, and they still start a run
    torch.save(old, gt / "policy.pt")
    out = tmp_path / "pred"
    args = tiny(tiny_tasks, stand_in_queries, out, "mask=pred", f"segmenter.checkpoint={seg}", "trainer=dagger",
                f"init_from={gt / 'policy.pt'}", "resume=true")
    run_train_policy([*args, "train_policy.frames=32"], progress=False, in_process=True)
    assert checkpoint.load(out / "policy.pt")[1]["frames"] == 32
    result = run_train_policy([*args, "train_policy.frames=64"], progress=False, in_process=True)
    assert result["frames"] == 64 and [int(x["update"]) for x in rows(out)] == [1, 2]
    with pytest.raises(UserError, match="other segmenter thresholds settings"):  # masks at other thresholds
        run_train_policy([*args, "train_policy.frames=96", "segmenter.source_thresholds=[0.9,0.95]"],
                         progress=False, in_process=True)
    # the policy file names its masks' segmenter; an eval without that file says which one to give
    header = checkpoint.load(out / "policy.pt")[1]
    assert header["masks_segmenter"] == {"file": str(seg), "sha256": hashlib.sha256(seg.read_bytes()).hexdigest()}
    assert checkpoint.load(gt / "policy.pt")[1]["masks_segmenter"] is None
    capsys.readouterr()
    evaluate = ["eval", "profile=tiny", f"checkpoint={out / 'policy.pt'}", "split=test", "episodes=1",
                "eval.workers=1", f"paths.tasks={tiny_tasks}", f"paths.queries={stand_in_queries}",
                "env.max_steps=3", f"out_dir={tmp_path / 'eval'}"]
    assert main([*evaluate, f"segmenter.checkpoint={tmp_path / 'gone.pt'}"]) == 2
    err = capsys.readouterr().err
    assert f"segmenter.checkpoint={seg}" in err and err.count("\n") == 1
    other = tmp_path / "other.pt"
    seg_model.save(other, ConditionalSegmenter(query_fusion="global"), query_size=64, trained={}, half=True)
    assert main([*evaluate, f"segmenter.checkpoint={other}"]) == 0
    assert f"not from the segmenter {out / 'policy.pt'} was trained with ({seg})" in capsys.readouterr().err



def test_false_masks_reach_the_training_envs_only(tiny_tasks, stand_in_queries, tmp_path):
    """train_policy.false_masks (learn to doubt): the training's envs see another object's mask, never the
    target's, at p = 1; the run's header keeps the clean perception (its evaluation runs without them)."""
    from objdis.cli.settings import train_policy_settings
    from objdis.cli.shorthands import policy_shorthands
    from objdis.config import load_config
    from objdis.perception.stage import LocationEstimates
    from objdis.train.env_stack import with_false_masks

    out = tmp_path / "run"
    args = tiny(tiny_tasks, stand_in_queries, out, "trainer=bc", "train_policy.frames=32",
                "train_policy.false_masks=1.0")
    run_train_policy(args, progress=False, in_process=True)
    header = checkpoint.load(out / "policy.pt")[1]
    assert header["settings"]["false_masks"] == 1.0 and header["perception"]["corruption"]["kind"] == "none"
    _, s, _, stack = train_policy_settings(load_config(policy_shorthands(args)))
    assert with_false_masks(stack, 0.0) is stack and stack.perception.corruption.kind == "none"
    env = with_false_masks(stack, s.false_masks).build(0)
    try:
        stage = env
        while not isinstance(stage, LocationEstimates):
            stage = stage.env
        assert stage.corruption.kind == "confusion" and stage.corruption.p == 1.0
        obs, info = env.reset(seed=0)
        ids = env.unwrapped.world.object_index
        marked = 0
        for _ in range(24):  # the expert's way: the source comes into view
            obs, _, term, trunc, info = env.step(max(int(info["expert_action"]), 0))
            seg = env.last_raw["segmentation"]
            source = stage.last_masks[0]
            assert not (source & (seg == ids[info["source"]] + 1)).any()  # never the target's own pixels
            marked += int(source.any())
            if term or trunc:
                break
        assert marked > 0  # other objects' masks were given as the source's
    finally:
        env.close()

def test_ppo_from_init_from_moves_only_the_critic_during_its_warmup(tiny_tasks, stand_in_queries, tmp_path):
    """PIRLNav's critic warm-up (train_policy.critic_warmup_frames): PPO from an imitation policy first trains
    only the critic (as the cpu reward-ablation rows do), then everything."""
    start = tmp_path / "bc"
    run_train_policy(tiny(tiny_tasks, stand_in_queries, start, "trainer=bc", "train_policy.frames=32"),
                     progress=False, in_process=True)
    before = weights(start / "policy.pt")
    runs = {}
    for warm in (64, 0):
        runs[warm] = tmp_path / f"ppo-{warm}"
        run_train_policy(tiny(tiny_tasks, stand_in_queries, runs[warm], "trainer=ppo", "train_policy.frames=64",
                              f"init_from={start / 'policy.pt'}", f"train_policy.critic_warmup_frames={warm}"),
                         progress=False, in_process=True)
        assert [float(r["critic_warmup"]) for r in rows(runs[warm])] == ([1.0, 1.0] if warm else [0.0, 0.0])
    after = {warm: weights(run / "policy.pt") for warm, run in runs.items()}
    critic = [k for k in before if k.startswith("critic.")]
    assert critic and len(critic) < len(before)
    assert all(torch.equal(after[64][k], before[k]) for k in before if k not in critic)
    assert any(not torch.equal(after[64][k], before[k]) for k in critic)
    assert any(not torch.equal(after[0][k], before[k]) for k in before if k not in critic)


def test_the_same_seed_trains_the_same_weights(tiny_tasks, stand_in_queries, tmp_path):
    runs = []
    for k, seed in enumerate((0, 0, 1)):
        out = tmp_path / f"run{k}"
        run_train_policy(tiny(tiny_tasks, stand_in_queries, out, "trainer=dagger", f"seed={seed}",
                              "train_policy.frames=64"), progress=False, in_process=True)
        runs.append(weights(out / "checkpoint.pt"))
    assert all(torch.equal(runs[0][k], runs[1][k]) for k in runs[0])
    assert not all(torch.equal(runs[0][k], runs[2][k]) for k in runs[0])


def objdis_process(*args, **kw):
    env = {**os.environ, "MUJOCO_GL": "egl", "OMP_NUM_THREADS": "1"}
    return subprocess.Popen([sys.executable, "-m", "objdis", *args], cwd=ROOT, env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, **kw)


def wait_for_updates(p, out: Path, n: int, checkpoint_too: bool, timeout: float = 240) -> None:
    """Until the running training ``p`` has written ``n`` metrics rows (and a checkpoint, if asked); it must
    still be running then."""
    deadline = time.time() + timeout
    while time.time() < deadline and p.poll() is None:
        if (out / "metrics.csv").exists() and len(rows(out)) >= n and \
                (not checkpoint_too or (out / "checkpoint.pt").exists()):
            break
        time.sleep(0.2)
    assert p.poll() is None, p.communicate()[1][-2000:]


def test_resume_after_sigkill_continues_from_the_last_checkpoint(tiny_tasks, stand_in_queries, tmp_path):
    out = tmp_path / "run"
    args = tiny(tiny_tasks, stand_in_queries, out, "trainer=dagger", "train_policy.frames=100000",
                "train_policy.checkpoint_minutes=0.0001", "train_policy.progress=false")
    p = objdis_process("train-policy", *args)
    try:
        wait_for_updates(p, out, 3, checkpoint_too=True)
        os.kill(p.pid, signal.SIGKILL)  # the learner dies at once; its env worker notices and exits
        p.wait(30)
    finally:
        if p.poll() is None:
            p.kill()
    saved = checkpoint.read(out / "checkpoint.pt")
    done = saved["trainer_state"]["update"]
    assert done >= 2
    result = run_train_policy([*args[:-1], "resume=true", "train_policy.frames=" + str((done + 2) * 32)],
                              progress=False)
    r = rows(out)
    assert [int(x["update"]) for x in r] == list(range(1, done + 3))  # nothing lost, nothing counted twice
    assert result["frames"] == (done + 2) * 32 and result["update"] == done + 2
    frames = [int(x["frames"]) for x in r]
    assert frames == sorted(frames)


def test_sigterm_between_checkpoints_saves_the_updates_done_and_exits_130(tiny_tasks, stand_in_queries, tmp_path):
    """No checkpoint is due for an hour, so all that survives SIGTERM is what the handler saves: every update
    whose metrics row was written, and the resumed run numbers on from there."""
    out = tmp_path / "run"
    args = tiny(tiny_tasks, stand_in_queries, out, "trainer=bc", "train_policy.frames=100000",
                "train_policy.checkpoint_minutes=60", "train_policy.progress=false")
    p = objdis_process("train-policy", *args)
    try:
        wait_for_updates(p, out, 2, checkpoint_too=False)
        assert not (out / "checkpoint.pt").exists()
        p.send_signal(signal.SIGTERM)
        _, err = p.communicate(timeout=120)
    finally:
        if p.poll() is None:
            p.kill()
    assert p.returncode == 130 and "objdis: aborted" in err and "Traceback" not in err, err[-2000:]
    done = checkpoint.read(out / "checkpoint.pt")["trainer_state"]["update"]
    assert done >= 2 and [int(x["update"]) for x in rows(out)] == list(range(1, done + 1))
    run_train_policy([*args[:-1], "resume=true", f"train_policy.frames={(done + 1) * 32}"], progress=False)
    assert [int(x["update"]) for x in rows(out)] == list(range(1, done + 2))


def test_sigterm_mid_update_waits_for_that_update_and_saves_it(tiny_tasks, stand_in_queries, tmp_path, monkeypatch):
    """A SIGTERM that lands inside an update (objdis.train.interrupts) comes after its metrics row: the handler
    saves that update too (skipping the save would lose every update since the last checkpoint)."""
    from objdis.train import policy_trainer as pt

    real, calls = pt.Trainer.update, []

    def update(self, rollout, total_updates):
        calls.append(1)
        if len(calls) == 2:
            os.kill(os.getpid(), signal.SIGTERM)  # mid-update: the weights are not yet stepped
        return real(self, rollout, total_updates)

    def terminated(signum, frame):
        raise KeyboardInterrupt  # objdis.cli.main's SIGTERM handler

    monkeypatch.setattr(pt.Trainer, "update", update)
    out = tmp_path / "run"
    previous = signal.signal(signal.SIGTERM, terminated)
    try:
        with pytest.raises(KeyboardInterrupt):
            run_train_policy(tiny(tiny_tasks, stand_in_queries, out, "trainer=bc", "train_policy.frames=100000",
                                  "train_policy.checkpoint_minutes=60"), progress=False, in_process=True)
    finally:
        signal.signal(signal.SIGTERM, previous)
    assert checkpoint.read(out / "checkpoint.pt")["trainer_state"]["update"] == 2
    assert [int(x["update"]) for x in rows(out)] == [1, 2]


def test_dd_ppo_on_two_gloo_ranks_keeps_the_weights_identical(tiny_tasks, stand_in_queries, tmp_path):
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    out = tmp_path / "ddppo"
    env = {**os.environ, "MUJOCO_GL": "egl", "OMP_NUM_THREADS": "1"}
    cmd = [sys.executable, "-m", "torch.distributed.run", "--nproc-per-node=2", f"--master-port={port}",
           "-m", "objdis", "train-policy", *tiny(tiny_tasks, stand_in_queries, out, "trainer=ppo",
                                                  "train_policy.num_envs=1", "train_policy.progress=false")]
    r = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-3000:]
    saved = checkpoint.read(out / "checkpoint.pt")
    sums = saved["trainer_state"]["rank_checksums"]
    assert len(sums) == 2 and sums[0] == sums[1]
    # 128 frames over 2 ranks of 1 env each: 16 steps x 2 ranks per update
    assert saved["trainer_state"]["frames"] == 128 and saved["trainer_state"]["update"] == 4


def test_bad_input_is_one_line_and_exit_2(tiny_tasks, stand_in_queries, tmp_path, capsys):
    run = tmp_path / "run"
    run_train_policy(tiny(tiny_tasks, stand_in_queries, run, "trainer=bc", "train_policy.frames=32"),
                     progress=False, in_process=True)
    (tmp_path / "corrupt.pt").write_bytes((run / "policy.pt").read_bytes()[:1000])
    torch.save({"format": "something-else"}, tmp_path / "foreign.pt")
    from objdis.perception import seg_model
    from objdis.perception.segmenter import ConditionalSegmenter

    seg = tmp_path / "segmenter.pt"
    torch.manual_seed(0)
    seg_model.save(seg, ConditionalSegmenter(query_fusion="global"), query_size=64, trained={}, half=True)
    broken = tmp_path / "broken"
    broken.mkdir()
    (broken / "checkpoint.pt").write_bytes(b"not a checkpoint")
    cases = [
        (["model=transformer"], "model"),
        (["mask=maybe"], "mask=maybe"),
        (["trainer=sarsa"], "trainer=sarsa: no such option; use trainer=bc|dagger|ppo"),
        (["train_policy.trainer=sarsa"], "train_policy.trainer"),
        (["train_policy.workers=-1"], "train_policy.workers: must be >= 0"),
        ([f"train_policy.out={broken}", "resume=true"], "not a readable policy"),
        ([f"train_policy.out={run}"], "resume=true continues it"),
        ([f"train_policy.out={run}", "resume=true", "model=mdm"], "other model settings"),
        ([f"train_policy.out={run}", "resume=true", "model=mvole", "train_policy.false_masks=0.2"],
         "other false_masks settings"),
        (["train_policy.false_masks=1.5"], "train_policy.false_masks"),
        (["train_policy.false_masks=0.2", "mask_corruption=missing"], "injects its own mask corruption"),
        ([f"train_policy.out={tmp_path / 'b'}", f"init_from={tmp_path / 'corrupt.pt'}"], "not a readable policy"),
        ([f"train_policy.out={tmp_path / 'c'}", f"init_from={run / 'policy.pt'}"], "is model mvole"),
        ([f"train_policy.out={tmp_path / 'f'}", f"init_from={run / 'policy.pt'}", "policy.query_extractor=segmenter",
          f"segmenter.checkpoint={seg}"], "was trained with query features random-seed0"),
        ([f"train_policy.out={tmp_path / 'd'}", "policy.query_extractor=segmenter",
          f"segmenter.checkpoint={tmp_path / 'none.pt'}"], "train-seg"),
        ([f"train_policy.out={tmp_path / 'e'}", "mask=pred", f"segmenter.checkpoint={tmp_path / 'none.pt'}"],
         "train-seg"),
    ]
    for extra, needle in cases:
        args = tiny(tiny_tasks, stand_in_queries, tmp_path / "x", "trainer=bc", "model=nomask")
        capsys.readouterr()
        rc = main(["train-policy", *args, *extra])
        err = capsys.readouterr().err.strip().splitlines()
        assert rc == 2 and len(err) == 1 and err[0].startswith("objdis: error:"), (extra, err)
        assert needle in err[0], (extra, err[0])
    for path, needle in ((tmp_path / "foreign.pt", "not an objdis policy"), (tmp_path / "corrupt.pt", "readable"),
                         (tmp_path / "none.pt", "does not exist")):
        capsys.readouterr()
        rc = main(["eval", "profile=tiny", f"paths.tasks={tiny_tasks}", f"paths.queries={stand_in_queries}",
                   f"checkpoint={path}", f"out_dir={tmp_path / 'evals'}"])
        err = capsys.readouterr().err.strip().splitlines()
        assert rc == 2 and len(err) == 1 and needle in err[0], err


def test_eval_of_a_trained_checkpoint_writes_its_csvs(tiny_tasks, stand_in_queries, tmp_path):
    run = tmp_path / "run"
    run_train_policy(tiny(tiny_tasks, stand_in_queries, run, "trainer=bc", "model=mvole", "train_policy.frames=32"),
                     progress=False, in_process=True)
    rc = main(["eval", "profile=tiny", f"paths.tasks={tiny_tasks}", f"paths.queries={stand_in_queries}",
               "env.query_size=64", f"checkpoint={run / 'policy.pt'}", "split=test", "episodes=2",
               f"out_dir={tmp_path / 'evals'}", "env.max_steps=20", "eval.videos=1"])
    assert rc == 0
    latest = tmp_path / "evals" / "eval-mvole-gt-test" / "latest"
    summary = (latest / "summary.csv").read_text()
    assert "mvole-gt" in summary and (latest / "summary.png").is_file() and (latest / "episode_000.mp4").is_file()
    import pandas as pd

    eps = pd.read_csv(latest / "episodes.csv")
    assert len(eps) == 2 and "frac_source_missed" in eps.columns  # the perception stage reports its misses


# ---------------------------------------------------------------------------------- the memory task
CUE_STEPS = 1
DELAY = 3


class CueEnv(gym.Env):
    """A cue (query row 1 or 2) is shown at the first step only; after DELAY blank steps the action must
    name it (0 for cue 1, 1 for cue 2): reward 1 if right. Memoryless: 50% at best."""

    def __init__(self, index: int = 0):
        s = 36
        self.observation_space = spaces.Dict({
            "rgb": spaces.Box(0, 255, (3, s, s), np.uint8), "depth": spaces.Box(0.0, np.inf, (1, s, s), np.float32),
            "mask": spaces.Box(0, 1, (1, s, s), np.uint8), "query": spaces.Box(0, 2, (1,), np.int64),
            "location": spaces.Box(0.0, 50.0, (3,), np.float32), "pose": spaces.Box(-360, 360, (6,), np.float32),
            "gps": spaces.Box(0.0, 50.0, (3,), np.float32), "pickup": spaces.Box(0.0, 1.0, (1,), np.float32)})
        self.action_space = spaces.Discrete(11)

    def _obs(self):
        o = {k: np.zeros(s.shape, s.dtype) for k, s in self.observation_space.spaces.items()}
        o["query"][0] = self.cue + 1 if self.t == 0 else 0
        return o

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.cue, self.t = int(self.np_random.integers(2)), 0
        return self._obs(), {"expert_action": 0}

    def step(self, action):
        self.t += 1
        if self.t <= DELAY:
            return self._obs(), 0.0, False, False, {"expert_action": 0, "success": False}
        ok = int(action) == self.cue
        return self._obs(), float(ok), True, False, {"expert_action": 0, "success": ok}


def train_memory(core: str, tmp_path: Path) -> float:
    from objdis.policy.models import ModelSpec
    from objdis.task.env import EnvConfig
    from objdis.train.env_stack import EnvStack
    from objdis.train.policy_trainer import Trainer, TrainPolicySettings
    from objdis.train.ppo import PPOConfig

    torch.manual_seed(0)
    table = torch.randn(3, 16)
    s = TrainPolicySettings(out=str(tmp_path / core), trainer="ppo", frames=16 * 8 * 70, num_envs=8, seed=0,
                            progress=False, ppo=PPOConfig(lr=2e-3, rollout=16, linear_lr_decay=False,
                                                          entropy_coef=0.003))
    spec = ModelSpec("mdm", image_size=36, hidden=32, embed=16, core=core)
    stack = EnvStack(EnvConfig(), "unused")
    extractor = {"features": table, "tag": "toy", "extractor": "toy", "bank": "toy"}
    result = Trainer(s, spec, stack, extractor, in_process=True, env_factory=CueEnv).run()
    return float(np.mean([e["success"] for e in result["recent"]]))


def test_a_recurrent_policy_solves_a_memory_task_a_memoryless_one_cannot(tmp_path):
    gru = train_memory("gru", tmp_path)
    none = train_memory("none", tmp_path)
    assert gru >= 0.9, gru
    assert none <= 0.7, none


def test_snapshots_give_learning_curves(tiny_tasks, stand_in_queries, tmp_path):
    run = tmp_path / "run"
    run_train_policy(tiny(tiny_tasks, stand_in_queries, run, "trainer=bc", "model=mdm", "train_policy.frames=64",
                          "train_policy.snapshot_frames=32"), progress=False, in_process=True)
    assert sorted(p.name for p in (run / "snapshots").iterdir()) == ["policy_000000032.pt", "policy_000000064.pt"]
    rc = main(["curves", "profile=tiny", f"paths.tasks={tiny_tasks}", f"paths.queries={stand_in_queries}",
               "env.query_size=64", f"curves.runs=[{run}]", "curves.labels=[bc]", "curves.episodes=1",
               "env.max_steps=10", "eval.workers=1", f"out_dir={tmp_path / 'out'}"])
    assert rc == 0
    import pandas as pd

    latest = tmp_path / "out" / "curves" / "latest"
    table = pd.read_csv(latest / "curves.csv")
    assert list(table["frames"]) == [32, 64] and set(table["run"]) == {"bc"} and (latest / "curves.png").is_file()


def test_expert_envs_execute_the_experts_action_after_beta_is_0(tmp_path):
    """imitation.expert_envs=K: the first K envs keep the expert's action when beta is 0 (demonstrations stay
    in every rollout); the others act by the student's own samples."""
    from objdis.policy.models import ModelSpec
    from objdis.task.env import EnvConfig
    from objdis.train.env_stack import EnvStack
    from objdis.train.imitation import ImitationConfig
    from objdis.train.policy_trainer import Trainer, TrainPolicySettings
    from objdis.train.ppo import PPOConfig

    torch.manual_seed(0)
    s = TrainPolicySettings(out=str(tmp_path / "run"), trainer="dagger", frames=16 * 8 * 2, num_envs=8, seed=0,
                            progress=False, ppo=PPOConfig(rollout=16),
                            imitation=ImitationConfig(forcing_frames=0, anneal_frames=0, expert_envs=3))
    spec = ModelSpec("mdm", image_size=36, hidden=32, embed=16, core="gru")
    extractor = {"features": torch.randn(3, 16), "tag": "toy", "extractor": "toy", "bank": "toy"}
    trainer = Trainer(s, spec, EnvStack(EnvConfig(), "unused"), extractor, in_process=True, env_factory=CueEnv)
    trainer.run()
    last = trainer.replay[-1]
    assert trainer.beta() == 0.0
    assert torch.equal(last["actions"][:, :3], last["labels"][:, :3])  # the expert's action 0, every step
    assert (last["actions"][:, 3:] != last["labels"][:, 3:]).any()  # the student samples its own


@pytest.mark.parametrize("greedy", [True, False])
def test_greedy_dagger_executes_the_students_most_likely_action(greedy, tmp_path):
    """imitation.greedy: the executed action is the argmax, whose probability is at least 1/A; sampled
    actions (the default) include less likely ones."""
    from objdis.policy.models import ModelSpec
    from objdis.task.env import EnvConfig
    from objdis.train.env_stack import EnvStack
    from objdis.train.imitation import ImitationConfig
    from objdis.train.policy_trainer import Trainer, TrainPolicySettings
    from objdis.train.ppo import PPOConfig

    torch.manual_seed(0)
    s = TrainPolicySettings(out=str(tmp_path / "run"), trainer="dagger", frames=16 * 8, num_envs=8, seed=0,
                            progress=False, ppo=PPOConfig(rollout=16),
                            imitation=ImitationConfig(forcing_frames=0, anneal_frames=0, greedy=greedy))
    spec = ModelSpec("mdm", image_size=36, hidden=32, embed=16, core="gru")
    extractor = {"features": torch.randn(3, 16), "tag": "toy", "extractor": "toy", "bank": "toy"}
    trainer = Trainer(s, spec, EnvStack(EnvConfig(), "unused"), extractor, in_process=True, env_factory=CueEnv)
    trainer.run()
    logp = trainer.replay[-1]["logp"]
    floor = -math.log(11) - 1e-5  # CueEnv has the 11 actions
    assert bool((logp >= floor).all()) == greedy


def assert_same_training(ours, theirs, n: int, close: str) -> None:
    """Two trainers' replays of ``n`` rollouts hold the same actions, labels, episode starts and observations, and
    the same ``close`` (to float rounding), and their weights are the same (to float rounding)."""
    assert len(ours.replay) == len(theirs.replay) == n
    for a, b in zip(ours.replay, theirs.replay, strict=True):
        for k in ("actions", "labels", "starts"):
            assert torch.equal(a[k], b[k]), k
        for k in a["obs"]:
            assert torch.equal(a["obs"][k], b["obs"][k]), k
        torch.testing.assert_close(a[close], b[close])
    for p, q in zip(ours.model.parameters(), theirs.model.parameters(), strict=True):
        torch.testing.assert_close(p, q)


def test_overlapped_workers_collect_the_same_rollouts(tmp_path):
    """train_policy.overlap_workers: each worker's envs act while the other worker steps; with the same seed
    and deterministic actions (greedy DAgger, the first 3 envs the expert's) the rollouts are the ones the
    synchronous collection gives, and so are the weights trained on them."""
    from objdis.policy.models import ModelSpec
    from objdis.task.env import EnvConfig
    from objdis.train.env_stack import EnvStack
    from objdis.train.imitation import ImitationConfig
    from objdis.train.policy_trainer import Trainer, TrainPolicySettings
    from objdis.train.ppo import PPOConfig

    def train(overlap: bool):
        torch.manual_seed(0)
        s = TrainPolicySettings(out=str(tmp_path / f"run-{overlap}"), trainer="dagger", frames=16 * 8 * 2,
                                num_envs=8, workers=2, seed=0, progress=False, ppo=PPOConfig(rollout=16),
                                overlap_workers=overlap,
                                imitation=ImitationConfig(forcing_frames=0, anneal_frames=0, greedy=True,
                                                          expert_envs=3, replay=2))
        spec = ModelSpec("mdm", image_size=36, hidden=32, embed=16, core="gru")
        extractor = {"features": torch.randn(3, 16, generator=torch.Generator().manual_seed(1)), "tag": "toy",
                     "extractor": "toy", "bank": "toy"}
        trainer = Trainer(s, spec, EnvStack(EnvConfig(), "unused"), extractor, env_factory=CueEnv)
        trainer.run()
        return trainer

    sync, overlapped = train(False), train(True)
    assert_same_training(sync, overlapped, 2, close="logp")
    assert torch.equal(sync.replay[-1]["actions"][:, :3], sync.replay[-1]["labels"][:, :3])
    assert sync.state["episodes"] == overlapped.state["episodes"] > 0
    assert [e["success"] for e in sync.recent] == [e["success"] for e in overlapped.recent]


def test_an_update_overlapped_with_the_next_rollout_trains_on_the_synchronous_loops_rollouts(tmp_path):
    """train_policy.overlap_update: at beta 1 the expert's labels drive the envs, the next rollout is collected in a
    thread while the update trains: the replay holds the synchronous loop's rows (its recurrent states to float
    rounding: computed after each rollout, not step by step), the trainer's generator ends where the synchronous
    loop's does (the same replay draws), and so the weights trained are the same; under DD-PPO it is refused."""
    from objdis.errors import UserError
    from objdis.policy.models import ModelSpec
    from objdis.task.env import EnvConfig
    from objdis.train.distributed import DistInfo
    from objdis.train.env_stack import EnvStack
    from objdis.train.imitation import ImitationConfig
    from objdis.train.policy_trainer import Trainer, TrainPolicySettings
    from objdis.train.ppo import PPOConfig

    spec = ModelSpec("mdm", image_size=36, hidden=32, embed=16, core="gru")
    extractor = {"features": torch.randn(3, 16, generator=torch.Generator().manual_seed(1)), "tag": "toy",
                 "extractor": "toy", "bank": "toy"}

    def settings(overlap: bool) -> TrainPolicySettings:
        return TrainPolicySettings(out=str(tmp_path / f"run-{overlap}"), trainer="bc", frames=16 * 8 * 4, num_envs=8,
                                   seed=0, progress=False, ppo=PPOConfig(rollout=16), overlap_update=overlap,
                                   imitation=ImitationConfig(replay=3, replay_sample=2))

    def train(overlap: bool):
        torch.manual_seed(0)
        trainer = Trainer(settings(overlap), spec, EnvStack(EnvConfig(), "unused"), extractor, env_factory=CueEnv,
                          in_process=True)
        trainer.run()
        return trainer

    sync, overlapped = train(False), train(True)
    assert_same_training(sync, overlapped, 3, close="state0")
    assert bool(overlapped.replay[-1]["state0"].abs().sum() > 0)  # (states carried, not zeros)
    assert sync.np_rng.bit_generator.state == overlapped.np_rng.bit_generator.state
    assert sync.state["episodes"] == overlapped.state["episodes"] > 0
    assert [int(r["update"]) for r in rows(tmp_path / "run-True")] == [1, 2, 3, 4]
    with pytest.raises(UserError, match="overlap_update runs in one process"):
        Trainer(settings(True), spec, EnvStack(EnvConfig(), "unused"), extractor, env_factory=CueEnv,
                dist_info=DistInfo(rank=0, world_size=2, local_rank=0))


def test_bench_train_measures_the_raw_env_env_only_and_training_with_and_without_overlap(tiny_tasks, stand_in_queries,
                                                                                      tmp_path, capsys):
    """objdis bench train, one round: the raw env, env only, gymnasium's AsyncVectorEnv, then each collection
    (synchronous, overlapped workers) against them, the ratios and the stages (the numbers: the benchmark's, not a
    test's). The rounds' alternation and medians: the tests below."""
    import pandas as pd

    rc = main(["bench", "train", *tiny(tiny_tasks, stand_in_queries, tmp_path / "run", "trainer=bc", "model=mdm",
                                       "train_policy.workers=2", "train_policy.ppo.rollout=4", "bench.train_updates=1",
                                       "bench.train_rounds=1", "bench.train_overlap=true",
                                       "bench.train_gym_vector=true", f"out_dir={tmp_path}")])
    assert rc == 0
    said = capsys.readouterr().out
    folder = next((tmp_path / "bench-train").glob("*/"))
    rounds = pd.read_csv(folder / "bench_train_rounds.csv")
    assert list(rounds["round"]) == [0, 0] and list(rounds["overlap_workers"]) == [False, True]
    assert (rounds["env_only_fps"] > 0).all() and (rounds["training_fps"] > 0).all()
    assert rounds["env_only_fps"].nunique() == 1  # one env-only measurement a round
    assert (rounds["training_over_env_only"] - rounds["training_fps"] / rounds["env_only_fps"]).abs().max() < 1e-9
    table = pd.read_csv(folder / "bench_train.csv")
    assert list(table["overlap_workers"]) == [False, True] and (table["rounds"] == 1).all()
    assert said.count("goals (overlap_workers=") == 2 and "median of 1 round)" in said
    assert "goals (overlap_workers=true overlap_update=false" in said
    assert (rounds["raw_env_fps"] > 0).all() and rounds["raw_env_fps"].nunique() == 1
    assert (rounds["env_only_over_raw"] - rounds["env_only_fps"] / rounds["raw_env_fps"]).abs().max() < 1e-9
    assert (rounds["raw_ms_render"] > 0).all() and "raw_ms_expert" not in rounds  # the raw env: no labels
    # where a frame's time goes (objdis.stage_clock): the workers' stages while env-only, the trainer's own
    for stage in ("physics", "render", "sensors", "expert", "estimator", "policy_input", "transport", "wait",
                  "inference", "update"):
        assert (rounds[f"ms_{stage}"] > 0).all(), stage
        assert (table[f"ms_{stage}"] > 0).all(), stage
    assert (rounds["ms_render"] < 1e3 / rounds["env_only_fps"] * 2).all()  # a share of the frames' wall time
    assert said.count("ms per frame by stage, raw env (overlap_workers=") == 2
    assert (rounds["gym_vector_fps"] > 0).all() and "over gymnasium's AsyncVectorEnv" in said
    assert (rounds["vec_env_over_gym_vector"] - rounds["env_only_fps"] / rounds["gym_vector_fps"]).abs().max() < 1e-9


def test_bench_train_rounds_alternate_the_measurements_and_take_the_median_of_each_rounds_ratio(monkeypatch):
    """paired_rounds: each round measures the raw env, env only, AsyncVectorEnv, then training in each layout, in
    that order, and its ratios are of that round's measurements; the summary takes the median over rounds."""
    from objdis.train import bench
    from objdis.train.policy_trainer import TrainPolicySettings
    from objdis.train.ppo import PPOConfig

    calls, speed = [], iter([100.0, 80.0, 70.0, 60.0, 50.0, 50.0, 40.0, 35.0, 30.0, 25.0] * 2)

    def measure(name):
        def f(*args, **kwargs):
            calls.append(name)
            fps = next(speed)
            return {"frames": 100, "seconds": 100 / fps, "fps": fps, "stages_ms": {"render": 1.0},
                    "collect_s_per_update": 1.0, "learn_s_per_update": 0.5}
        return f

    for name in ("raw_env_fps", "env_only_fps", "gym_vector_fps"):
        monkeypatch.setattr(bench, name, measure(name))
    monkeypatch.setattr(bench, "training_fps", measure("training_fps"))

    s = TrainPolicySettings(out="unused", num_envs=4, workers=2, ppo=PPOConfig(rollout=8))
    layouts = ({"overlap_workers": False}, {"overlap_workers": True, "overlap_update": True})
    rounds = bench.paired_rounds(s, None, None, None, 1, 2, layouts, seed=0, gym_vector=True)
    assert calls == ["raw_env_fps", "env_only_fps", "gym_vector_fps", "training_fps", "training_fps"] * 2
    assert [(r["overlap_workers"], r["overlap_update"]) for r in rounds] == [(False, False), (True, True)] * 2
    assert [r["env_only_over_raw"] for r in rounds] == [0.8, 0.8, 40 / 50, 40 / 50]
    assert [r["training_over_raw"] for r in rounds] == [0.6, 0.5, 30 / 50, 25 / 50]
    table = {r["overlap_workers"]: r for r in bench.summarise_rounds(rounds)}
    assert table[True]["overlap_update"] and not table[False]["overlap_update"]
    assert table[True]["training_over_raw_median"] == 0.5 and table[False]["env_only_over_raw_median"] == 0.8
    assert table[False]["vec_env_over_gym_vector_median"] == (80 / 70 + 40 / 35) / 2
    # the layouts `objdis bench train` times: the run's own, both overlap_workers, overlap_update too
    from objdis.cli.bench import train_layouts
    from objdis.cli.bench_settings import BenchSettings

    assert train_layouts(s, 2, BenchSettings()) == ({"overlap_workers": False, "overlap_update": False},)
    assert train_layouts(s, 2, BenchSettings(train_overlap=True, train_overlap_update=True)) == (
        {"overlap_workers": False, "overlap_update": False}, {"overlap_workers": True, "overlap_update": False},
        {"overlap_workers": False, "overlap_update": True})
    assert len(train_layouts(s, 1, BenchSettings(train_overlap=True))) == 1  # (one worker: nothing to overlap)


def test_bench_train_summary_takes_the_median_of_the_rounds_ratios_and_pools_the_frames():
    from objdis.train.bench import summarise_rounds

    def row(r, env_fps, frames, seconds):
        return {"round": r, "overlap_workers": False, "env_only_fps": env_fps, "training_fps": frames / seconds,
                "training_over_env_only": frames / seconds / env_fps, "frames": frames, "seconds": seconds,
                "env_only_frames": 100, "env_only_seconds": 100 / env_fps, "collect_s_per_update": 1.0,
                "learn_s_per_update": 0.5}

    # training 10, 40, 30 frames/s against env only 20, 50, 33.3: ratios 0.5, 0.8, 0.9, the median 0.8; pooled,
    # training 300 frames in 10 + 2.5 + 3.33 s, env only 300 frames in 5 + 2 + 3 s
    (out,) = summarise_rounds([row(0, 20.0, 100, 10.0), row(1, 50.0, 100, 2.5), row(2, 100 / 3.0, 100, 10 / 3.0)])
    assert out["rounds"] == 3 and abs(out["ratio_median"] - 0.8) < 1e-9
    assert abs(out["ratio_min"] - 0.5) < 1e-9 and abs(out["ratio_max"] - 0.9) < 1e-9
    assert abs(out["training_fps"] - 300 / (10 + 2.5 + 10 / 3.0)) < 1e-9
    assert abs(out["env_only_fps"] - 300 / (5 + 2 + 3)) < 1e-9
