"""An interrupted evaluation goes on where it stopped (objdis.experiments.partial_eval): the chunks it
finished are not run again, and the result is the uninterrupted run's."""

from __future__ import annotations

from dataclasses import replace

import pandas as pd
import pytest

from objdis.experiments import partial_eval
from objdis.experiments.evaluation import evaluate_policy
from objdis.task.env import EnvConfig
from objdis.train import evaluate

CFG = EnvConfig(kitchen_size="tiny", width=32, height=32, max_steps=8)


@pytest.fixture(scope="module")
def tasks():
    from objdis.task.env import ObjDisEnv

    env = ObjDisEnv(CFG)
    try:
        out = []
        for seed in range(4):
            env.reset(seed=2000 + seed)
            out.append(env.task)
        return out
    finally:
        env.close()


def counting(monkeypatch, stop_at: int | None = None) -> list:
    """run_chunk counted (and a Ctrl-C at call ``stop_at``, before that chunk runs)."""
    calls, real = [], evaluate.run_chunk

    def chunk(job):
        calls.append(job[4])
        if stop_at is not None and len(calls) == stop_at:
            raise KeyboardInterrupt
        return real(job)

    monkeypatch.setattr(evaluate, "run_chunk", chunk)
    return calls


def test_an_interrupted_evaluation_reruns_only_the_chunks_it_had_not_finished(tasks, tmp_path, monkeypatch):
    assert len(evaluate.chunks(tasks, 1)) == 4  # one task a chunk: the interruption falls between chunks
    whole = evaluate_policy(CFG, "random", "test", tasks, tmp_path / "reference" / "run", progress=False)
    assert not (tmp_path / "reference" / partial_eval.PARTIAL).exists()  # a finished run leaves no chunks

    runs = tmp_path / "eval-random-test"
    counting(monkeypatch, stop_at=3)
    with pytest.raises(KeyboardInterrupt):
        evaluate_policy(CFG, "random", "test", tasks, runs / "first", progress=False)
    kept = list((runs / partial_eval.PARTIAL).glob("*/chunk-*.pkl"))
    assert len(kept) == 2

    calls = counting(monkeypatch)
    again = evaluate_policy(CFG, "random", "test", tasks, runs / "second", progress=False)
    assert calls == [2, 3] and again.resumed == 2 and "2 episodes from the interrupted run" in again.line()
    pd.testing.assert_frame_equal(again.episodes, whole.episodes)
    assert not (runs / partial_eval.PARTIAL).exists()


def test_chunks_of_another_evaluation_are_not_taken(tasks, tmp_path, monkeypatch):
    runs = tmp_path / "eval-random-test"
    counting(monkeypatch, stop_at=2)
    with pytest.raises(KeyboardInterrupt):
        evaluate_policy(CFG, "random", "test", tasks, runs / "first", progress=False)
    calls = counting(monkeypatch)
    other = evaluate_policy(CFG, "random", "test", tasks, runs / "second", seed=1, progress=False)
    assert calls == [0, 1, 2, 3] and other.resumed == 0  # another seed: every chunk runs
    longer = replace(CFG, max_steps=9)
    key = partial_eval.evaluation_key
    assert key(CFG, "random", tasks, 0, 1, 0) != key(longer, "random", tasks, 0, 1, 0)
    assert key(CFG, "random", tasks, 0, 1, 0) != key(CFG, "random", tasks, 0, 2, 0)  # the chunking differs
    assert key(CFG, "random", tasks, 0, 1, 0) != key(CFG, "random", tasks[:3], 0, 1, 0)
    assert key(CFG, object(), tasks, 0, 1, 0) is None  # no stable text: nothing is kept


def test_a_trained_policys_file_is_part_of_the_key(tmp_path):
    a, b = tmp_path / "a.pt", tmp_path / "b.pt"
    a.write_bytes(b"one")
    b.write_bytes(b"one")
    ref = evaluate.TrainedPolicyRef
    assert partial_eval.evaluation_key(CFG, ref(str(a)), [], 0, 1, 0) != partial_eval.evaluation_key(
        CFG, ref(str(b)), [], 0, 1, 0)  # (the path is in the key too)
    before = partial_eval.evaluation_key(CFG, ref(str(a)), [], 0, 1, 0)
    a.write_bytes(b"two, retrained")
    assert partial_eval.evaluation_key(CFG, ref(str(a)), [], 0, 1, 0) != before


def test_an_unreadable_chunk_runs_again(tmp_path):
    store = partial_eval.ChunkStore(tmp_path / "k")
    store.put(0, [(0, {"SR": 1.0})])
    (tmp_path / "k" / "chunk-0001.pkl").write_bytes(b"truncated")
    assert store.load() == {0: [(0, {"SR": 1.0})]}
    store.clear()
    assert not (tmp_path / "k").exists()
