"""DD-PPO's helpers: one process (no torchrun variables: everything a no-op), two real gloo ranks
(started as torchrun would, through the environment: broadcast, gradient averaging keeps differently
seeded ranks on identical weights, scalar reductions, preemption through the process group's store),
and the preemption count for three ranks simulated on one in-process store.

Run as a script (``python tests/test_distributed.py OUT``) this file is one rank of the two-rank test."""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest
import torch
import torch.distributed as dist
from torch import nn

from objdis.errors import FieldError
from objdis.train.distributed import (
    DistInfo,
    Preemption,
    all_reduce_gradients,
    all_reduce_mean,
    all_reduce_sum,
    broadcast_module,
    init_distributed,
    shutdown,
)

torch.set_num_threads(1)

TORCHRUN_VARS = ("RANK", "WORLD_SIZE", "LOCAL_RANK", "MASTER_ADDR", "MASTER_PORT")
STEPS = 5


class Net(nn.Module):
    """A small model with a buffer, a parameter only rank 0 uses and one nobody uses."""

    def __init__(self):
        super().__init__()
        self.body = nn.Sequential(nn.Linear(4, 8), nn.Tanh(), nn.Linear(8, 1))
        self.rank0_only = nn.Parameter(torch.randn(3))
        self.unused = nn.Parameter(torch.randn(2))
        self.register_buffer("scale", torch.randn(1))

    def loss(self, x: torch.Tensor, y: torch.Tensor, rank: int) -> torch.Tensor:
        loss = ((self.body(x) * self.scale - y) ** 2).mean()
        return loss + self.rank0_only.pow(2).sum() if rank == 0 else loss


def train(info: DistInfo, reduce: bool) -> tuple[dict, dict, bool]:
    """(weights after the broadcast, weights after STEPS Adam steps on this rank's own data, whether the
    never-used parameter's gradient stayed None)."""
    torch.manual_seed(100 + info.rank)  # a different initialisation on each rank
    model = Net()
    broadcast_module(model, info)
    start = {k: v.clone() for k, v in model.state_dict().items()}
    opt = torch.optim.Adam(model.parameters(), lr=1e-2)
    g = torch.Generator().manual_seed(1000 + info.rank)  # different data on each rank
    for _ in range(STEPS):
        x, y = torch.randn(16, 4, generator=g), torch.randn(16, 1, generator=g)
        opt.zero_grad(set_to_none=True)
        model.loss(x, y, info.rank).backward()
        if reduce:
            all_reduce_gradients(model, info)
        opt.step()
    return start, model.state_dict(), model.unused.grad is None


def rank_main(out: Path) -> None:
    """One rank of the two-rank test (its variables set by the test, as torchrun sets them)."""
    torch.set_num_threads(1)
    info = init_distributed("cpu")
    result = {"rank": info.rank, "world_size": info.world_size, "backend": info.backend}
    for reduce in (True, False):
        start, end, unused_none = train(info, reduce)
        torch.save({"start": start, "end": end}, out / f"{'reduced' if reduce else 'local'}_{info.rank}.pt")
        result[f"unused_grad_none_{reduce}"] = unused_none
    result["mean"] = all_reduce_mean({"b": 1.0, "a": float(info.rank)}, info)
    t = torch.tensor([info.rank + 1.0, 2.0])
    result["sum"] = all_reduce_sum(t, info).tolist()
    result["sum_input_kept"] = t.tolist()

    pre = Preemption(info)  # the process group's own store
    if info.rank == 0:
        pre.finished(0)
    dist.barrier()
    if info.rank == 1:  # with 2 ranks, 1 finished is not enough (1 < 0.6 * 2)
        result["count_after_one"] = pre.count(0)
        result["stop_after_one"] = pre.should_stop(0, steps=128, rollout=128)
        pre.finished(0)
    dist.barrier()
    if info.rank == 0:
        result["stop_after_both"] = pre.should_stop(0, steps=128, rollout=128)
        result["stop_too_few_steps"] = pre.should_stop(0, steps=31, rollout=128)  # < 0.25 * 128
        result["stop_next_update"] = pre.should_stop(1, steps=128, rollout=128)
    dist.barrier()
    shutdown(info)
    (out / f"result_{info.rank}.json").write_text(json.dumps(result))


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def two_ranks(tmp_path_factory):
    out = tmp_path_factory.mktemp("ddppo")
    port = free_port()
    procs = []
    t0 = time.monotonic()
    for rank in range(2):
        env = {**os.environ, "RANK": str(rank), "WORLD_SIZE": "2", "LOCAL_RANK": str(rank),
               "MASTER_ADDR": "127.0.0.1", "MASTER_PORT": str(port), "OMP_NUM_THREADS": "1"}
        procs.append(subprocess.Popen([sys.executable, __file__, str(out)], env=env, stdout=subprocess.PIPE,
                                      stderr=subprocess.STDOUT, text=True))
    try:
        logs = [p.communicate(timeout=120)[0] for p in procs]
    finally:
        for p in procs:
            if p.poll() is None:
                p.kill()
                p.wait()
    for p, log in zip(procs, logs, strict=True):
        assert p.returncode == 0, log
    print(f"two ranks took {time.monotonic() - t0:.1f} s")
    return out


def same(a: dict, b: dict) -> bool:
    return a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)


def test_two_ranks_identical_weights_with_all_reduce(two_ranks):
    r0, r1 = (torch.load(two_ranks / f"reduced_{r}.pt") for r in range(2))
    assert same(r0["start"], r1["start"])  # the broadcast: rank 0's parameters and buffer everywhere
    assert same(r0["end"], r1["end"])
    assert not same(r0["start"], r0["end"])  # it did train
    assert not torch.equal(r0["start"]["rank0_only"], r0["end"]["rank0_only"])  # rank 1 had no gradient for it
    assert torch.equal(r0["start"]["unused"], r0["end"]["unused"])


def test_two_ranks_differ_without_all_reduce(two_ranks):
    l0, l1 = (torch.load(two_ranks / f"local_{r}.pt") for r in range(2))
    assert same(l0["start"], l1["start"])
    assert not same(l0["end"], l1["end"])
    r0 = torch.load(two_ranks / "reduced_0.pt")
    assert not same(l0["end"], r0["end"])


def test_two_ranks_reductions_and_preemption(two_ranks):
    r0, r1 = (json.loads((two_ranks / f"result_{r}.json").read_text()) for r in range(2))
    assert (r0["rank"], r1["rank"], r0["world_size"], r0["backend"]) == (0, 1, 2, "gloo")
    for r in (r0, r1):
        assert r["unused_grad_none_True"] and r["unused_grad_none_False"]
        assert r["mean"] == {"a": 0.5, "b": 1.0}
        assert r["sum"] == [3.0, 4.0]
    assert r0["sum_input_kept"] == [1.0, 2.0]
    assert r1["count_after_one"] == 1 and r1["stop_after_one"] is False
    assert r0["stop_after_both"] is True
    assert r0["stop_too_few_steps"] is False and r0["stop_next_update"] is False


def test_single_process_no_torchrun(monkeypatch):
    for k in TORCHRUN_VARS:
        monkeypatch.delenv(k, raising=False)
    info = init_distributed("cpu")
    assert info == DistInfo() and info.is_main and not info.distributed and info.backend is None
    assert not dist.is_initialized()
    torch.manual_seed(0)
    model = Net()
    before = {k: v.clone() for k, v in model.state_dict().items()}
    broadcast_module(model, info)
    assert same(before, model.state_dict())
    model.loss(torch.randn(4, 4), torch.randn(4, 1), 1).backward()
    grads = {n: None if p.grad is None else p.grad.clone() for n, p in model.named_parameters()}
    all_reduce_gradients(model, info)
    for n, p in model.named_parameters():
        assert (p.grad is None) == (grads[n] is None)
        assert p.grad is None or torch.equal(p.grad, grads[n])
    assert all_reduce_mean({"x": 2.0}, info) == {"x": 2.0}
    t = torch.tensor([1.0, 2.0])
    assert torch.equal(all_reduce_sum(t, info), t)
    pre = Preemption(info)
    assert pre.store is None
    pre.finished(0)
    assert not pre.should_stop(0, steps=128, rollout=128)
    shutdown(info)  # nothing to destroy


def test_preemption_three_ranks_counting():
    store = dist.HashStore()  # one store, three simulated ranks
    ranks = [Preemption(DistInfo(rank=r, world_size=3), store=store) for r in range(3)]
    assert ranks[0].needed == 2  # ceil(0.6 * 3)
    assert not ranks[2].should_stop(7, steps=128, rollout=128)
    ranks[0].finished(7)
    assert not ranks[2].should_stop(7, steps=128, rollout=128)  # 1 < 1.8
    ranks[1].finished(7)
    assert ranks[2].count(7) == 2
    assert ranks[2].should_stop(7, steps=32, rollout=128)  # 2 >= 1.8 and 32 >= 0.25 * 128
    assert not ranks[2].should_stop(7, steps=31, rollout=128)  # too few own steps yet
    assert not ranks[2].should_stop(8, steps=128, rollout=128)  # the next update counts afresh
    ranks[2].finished(7)
    assert ranks[0].count(7) == 3


@pytest.mark.parametrize("world_size, needed", [(2, 2), (3, 2), (4, 3), (5, 3), (8, 5), (10, 6)])
def test_preemption_threshold_as_habitat(world_size, needed):
    pre = Preemption(DistInfo(rank=0, world_size=world_size), store=dist.HashStore())
    assert pre.needed == needed
    assert pre.needed == min(n for n in range(world_size + 1) if n >= 0.6 * world_size - 1e-9)


def test_preemption_rejects_bad_fractions():
    with pytest.raises(FieldError) as e:
        Preemption(DistInfo(), sync_fraction=0.0)
    assert e.value.field == "sync_fraction"
    with pytest.raises(FieldError) as e:
        Preemption(DistInfo(), min_fraction=1.5)
    assert e.value.field == "min_fraction"


def test_torchrun_variables_incomplete(monkeypatch):
    for k in TORCHRUN_VARS:
        monkeypatch.delenv(k, raising=False)
    monkeypatch.setenv("RANK", "0")
    monkeypatch.setenv("WORLD_SIZE", "2")
    with pytest.raises(ValueError, match="MASTER_ADDR"):
        init_distributed("cpu")
    with pytest.raises(FieldError):
        init_distributed("tpu")


if __name__ == "__main__":
    rank_main(Path(sys.argv[1]))
