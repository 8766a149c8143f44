"""Decentralized distributed PPO (DD-PPO, Wijmans et al. 2020) on ``torch.distributed``: every rank
(one process, typically one GPU) collects its own rollouts and computes its own gradients; ranks
only average gradients, synchronously, once per optimiser step. No parameter server: all ranks start
from rank 0's weights (:func:`broadcast_module`) and, given the same averaged gradients, stay equal.

Launch with ``torchrun --nproc-per-node K ...``: it sets the environment that
:func:`init_distributed` reads; without it everything runs in one process and every helper here is a
no-op.

    ==============  ===========================================  ====================
    variable        meaning                                      default (one process)
    ==============  ===========================================  ====================
    RANK            this process's rank among all of them        0
    WORLD_SIZE      number of processes                          1
    LOCAL_RANK      rank on this machine (its GPU index)         0
    MASTER_ADDR     host of rank 0's rendezvous store            (unused)
    MASTER_PORT     its port                                     (unused)
    ==============  ===========================================  ====================

The backend is gloo on CPU, NCCL on CUDA (each rank then uses GPU ``LOCAL_RANK``).

Straggler preemption (:class:`Preemption`): a synchronous update waits for the slowest rank, and
rollout times vary a lot (scenes differ in rendering cost). DD-PPO lets a rank stop collecting once
a share ``sync_fraction`` (0.6) of the ranks have finished their rollouts, provided it has collected
at least ``min_fraction`` (0.25) of its own steps; the steps it did not collect are left invalid in
its rollout (:func:`objdis.train.ppo.ppo_loss`'s ``valid``). As in habitat-lab's DD-PPO, a rank stops
when ``finished >= sync_fraction * world_size``: with 2 ranks both must be done (1 < 1.2), so
preemption only matters from 3 ranks (2 >= 1.8).

    =====  ==================================
    ranks  finished ranks that preempt the rest
    =====  ==================================
    2      2 (never: a rank is one of them)
    3      2
    4      3
    8      5
    =====  ==================================
"""

from __future__ import annotations

import datetime
import math
import os
from dataclasses import dataclass

import torch
import torch.distributed as dist
from torch import Tensor, nn

from objdis.errors import FieldError

PREEMPTION_PREFIX = "objdis/ddppo/finished/"  # store key of update u's count of finished rollouts: prefix + u
STORE_TIMEOUT = datetime.timedelta(minutes=30)  # a fallback TCPStore's wait for its peers


@dataclass(frozen=True)
class DistInfo:
    rank: int = 0
    world_size: int = 1
    local_rank: int = 0
    backend: str | None = None  # "gloo" or "nccl" once a process group is initialised, else None

    @property
    def is_main(self) -> bool:
        """Rank 0: the one that logs, evaluates and writes checkpoints."""
        return self.rank == 0

    @property
    def distributed(self) -> bool:
        """More than one process: the collectives actually communicate."""
        return self.world_size > 1


def _env_int(name: str) -> int:
    try:
        return int(os.environ[name])
    except ValueError:
        raise ValueError(f"environment variable {name} must be an integer, got {os.environ[name]!r}") from None


def init_distributed(device: str = "cpu") -> DistInfo:
    """The process group, under torchrun (RANK and WORLD_SIZE set, with MASTER_ADDR and MASTER_PORT):
    gloo for ``device`` "cpu", nccl for "cuda" (after ``torch.cuda.set_device(LOCAL_RANK)``, so "cuda"
    means this rank's GPU). Without those variables: ``DistInfo()``, one process, nothing initialised.
    A process group already initialised is reused."""
    if device not in ("cpu", "cuda"):
        raise FieldError("device", f"must be cpu or cuda, got {device!r}")
    if dist.is_available() and dist.is_initialized():
        return DistInfo(dist.get_rank(), dist.get_world_size(), int(os.environ.get("LOCAL_RANK", 0)),
                        dist.get_backend())
    if "RANK" not in os.environ or "WORLD_SIZE" not in os.environ:
        return DistInfo()
    if not dist.is_available():
        raise RuntimeError("RANK and WORLD_SIZE are set but this torch build has no torch.distributed")
    rank, world_size = _env_int("RANK"), _env_int("WORLD_SIZE")
    local_rank = _env_int("LOCAL_RANK") if "LOCAL_RANK" in os.environ else 0
    missing = [k for k in ("MASTER_ADDR", "MASTER_PORT") if k not in os.environ]
    if missing:
        raise ValueError(f"RANK and WORLD_SIZE are set but not {' and '.join(missing)} (launch with torchrun)")
    backend = "nccl" if device == "cuda" else "gloo"
    if backend == "nccl":
        torch.cuda.set_device(local_rank)
    dist.init_process_group(backend, init_method="env://", rank=rank, world_size=world_size)
    return DistInfo(rank, world_size, local_rank, backend)


def shutdown(info: DistInfo) -> None:
    """Destroy the process group, if one was initialised."""
    if info.backend is not None and dist.is_available() and dist.is_initialized():
        dist.destroy_process_group()


def _comm_device(info: DistInfo) -> torch.device:
    """Where tensors made for a collective live: NCCL only moves CUDA tensors."""
    return torch.device("cuda", torch.cuda.current_device()) if info.backend == "nccl" else torch.device("cpu")


@torch.no_grad()
def broadcast_module(module: nn.Module, info: DistInfo) -> None:
    """Copy rank 0's parameters and buffers into every rank's ``module`` (at the start of training, so
    all ranks start equal). Every rank must hold the same architecture."""
    if not info.distributed:
        return
    for t in [*module.parameters(), *module.buffers()]:
        dist.broadcast(t.data, src=0)


@torch.no_grad()
def all_reduce_gradients(module: nn.Module, info: DistInfo) -> None:
    """Average the ``.grad`` of every parameter across ranks, in place (call between ``backward`` and
    the gradient clipping and optimiser step). A parameter without a gradient on some rank counts as
    zeros there, so every rank issues the same collectives; one without a gradient on every rank stays
    ``None``. The gradients travel as one flat buffer per dtype (one collective for most models), each
    followed by one count per parameter of the ranks that had a gradient for it."""
    if not info.distributed:
        return
    groups: dict[tuple[torch.dtype, torch.device], list[nn.Parameter]] = {}
    for p in module.parameters():
        if p.requires_grad:
            groups.setdefault((p.dtype, p.device), []).append(p)
    for params in groups.values():
        flat = [(p.grad if p.grad is not None else torch.zeros_like(p)).reshape(-1) for p in params]
        had = torch.tensor([float(p.grad is not None) for p in params], dtype=params[0].dtype, device=params[0].device)
        buffer = torch.cat([*flat, had])
        dist.all_reduce(buffer, op=dist.ReduceOp.SUM)
        sizes = [p.numel() for p in params]
        grads, counts = buffer[: sum(sizes)], buffer[sum(sizes):]
        for p, g, count in zip(params, torch.split(grads, sizes), counts.tolist(), strict=True):
            if count == 0:
                continue
            g = g.view_as(p).div_(info.world_size)
            if p.grad is None:
                p.grad = g.clone()
            else:
                p.grad.copy_(g)


def all_reduce_mean(values: dict[str, float], info: DistInfo) -> dict[str, float]:
    """Scalars averaged over the ranks (training statistics for the log). Every rank must pass the same
    keys (in any order)."""
    if not info.distributed:
        return dict(values)
    keys = sorted(values)
    t = torch.tensor([float(values[k]) for k in keys], dtype=torch.float64, device=_comm_device(info))
    dist.all_reduce(t, op=dist.ReduceOp.SUM)
    return {k: v / info.world_size for k, v in zip(keys, t.tolist(), strict=True)}


def all_reduce_sum(t: Tensor, info: DistInfo) -> Tensor:
    """``t`` summed over the ranks, as a new tensor (``t`` itself is left alone; one process: ``t``)."""
    if not info.distributed:
        return t
    out = t.detach().clone()
    dist.all_reduce(out, op=dist.ReduceOp.SUM)
    return out


class Preemption:
    """DD-PPO's straggler preemption (see the module docstring): a rank stops collecting its rollout of
    update ``u`` once at least ``sync_fraction * world_size`` ranks have called ``finished(u)`` and it
    has collected ``min_fraction * rollout`` steps or more. The count of finished ranks is a counter in
    a key-value store shared by the ranks, one key per update number (so no reset is needed between
    updates): ``store`` when given (e.g. a ``dist.FileStore``; a ``dist.HashStore`` for ranks simulated
    in one process), else a TCPStore on MASTER_ADDR:MASTER_PORT+1 hosted by rank 0 (torch has no public
    handle on the process group's own store). One process: never preempts and needs no store."""

    def __init__(self, info: DistInfo, sync_fraction: float = 0.6, min_fraction: float = 0.25,
                 store: dist.Store | None = None):
        if not 0 < sync_fraction <= 1:
            raise FieldError("sync_fraction", f"must be in (0, 1], got {sync_fraction!r}")
        if not 0 <= min_fraction <= 1:
            raise FieldError("min_fraction", f"must be in [0, 1], got {min_fraction!r}")
        self.info = info
        self.sync_fraction = sync_fraction
        self.min_fraction = min_fraction
        # habitat-lab's test, finished >= sync_fraction * world_size, as a whole number of ranks
        # (rounded first so that e.g. 0.6 * 5 = 3 stays 3 whatever the float error)
        self.needed = math.ceil(round(sync_fraction * info.world_size, 9))
        self.store = store
        if self.store is None and info.distributed:
            self.store = self._tcp_store()

    def _tcp_store(self) -> dist.Store:
        host, port = os.environ.get("MASTER_ADDR"), os.environ.get("MASTER_PORT")
        if host is None or port is None:
            raise RuntimeError("Preemption needs a store: pass one, or set MASTER_ADDR and MASTER_PORT")
        return dist.TCPStore(host, int(port) + 1, self.info.world_size, self.info.is_main, timeout=STORE_TIMEOUT)

    def _key(self, update: int) -> str:
        return f"{PREEMPTION_PREFIX}{update}"

    def finished(self, update: int) -> None:
        """This rank finished (or was preempted on) its rollout of update ``update``: call it once per
        update, whether the rollout ran to its end or stopped on :meth:`should_stop`."""
        if self.store is not None and self.info.distributed:
            self.store.add(self._key(update), 1)

    def count(self, update: int) -> int:
        """Ranks that have finished update ``update``'s rollout so far (0 in one process)."""
        if self.store is None or not self.info.distributed:
            return 0
        return int(self.store.add(self._key(update), 0))

    def should_stop(self, update: int, steps: int, rollout: int) -> bool:
        """Whether this rank, having collected ``steps`` of its ``rollout`` steps of update ``update``,
        should stop collecting now (it then calls :meth:`finished`). Asks the store only once the
        rank has its minimum share of steps."""
        if not self.info.distributed or steps < self.min_fraction * rollout:
            return False
        return self.count(update) >= self.needed
