"""`objdis train-policy`: one loop for every trainer -- collect a rollout, update, log, checkpoint.

| trainer | the update on each rollout                                                            |
|---------|---------------------------------------------------------------------------------------|
| ppo     | recurrent PPO with GAE (objdis.train.ppo), the original's hyperparameters by default  |
| bc      | imitation, the expert's actions executed (teacher forcing)   (objdis.train.imitation) |
| dagger  | imitation, the expert's actions executed with probability beta annealed to 0          |

DD-PPO: under ``torchrun --nproc-per-node K`` every rank runs this loop with its own envs (seeds offset
by rank), gradients are averaged across ranks before each optimiser step, and a straggler stops
collecting once 60% of the ranks are done and it has a quarter of its rollout (objdis.train.distributed).
Rank 0 writes the run folder. Without torchrun: one process.

The run folder (``train_policy.out``): ``checkpoint.pt`` (everything ``resume=true`` needs, written every
``checkpoint_minutes`` and at the end), ``policy.pt`` (the weights for eval), ``metrics.csv`` (one row per
update) and TensorBoard event files under ``tb/``. A resumed run continues from the checkpoint's update:
the metrics rows written after it are dropped, the envs start new episodes (their seeds moved on by
the update count), and the optimiser, the learning-rate schedule and every RNG continue.
"""

from __future__ import annotations

import functools
import math
import time
from collections import deque
from dataclasses import asdict
from pathlib import Path

import numpy as np
import torch
from torch.distributions import Categorical

from objdis.errors import UserError
from objdis.policy import checkpoint as ckpt
from objdis.policy.models import ModelSpec
from objdis.policy.network import ActorCritic
from objdis.train.collect import Collector
from objdis.train.distributed import (
    DistInfo,
    Preemption,
    all_reduce_gradients,
    all_reduce_mean,
    broadcast_module,
)
from objdis.train.env_stack import INFO_KEYS, EnvStack, build_env, expert_labels, with_false_masks
from objdis.train.imitation import imitation_terms, teacher_forcing_beta
from objdis.train.interrupts import deferred_interrupts
from objdis.train.metrics_log import MetricsLog
from objdis.train.overlap import RolloutAhead
from objdis.train.ppo import compute_gae, linear_lr, ppo_loss, recurrent_minibatches
from objdis.train.rollout import Rollout
from objdis.train.run_header import differs_from, rng_state, run_header
from objdis.train.settings import TRAINERS, TrainPolicySettings  # noqa: F401 - re-exported

RECENT_EPISODES = 100  # episodes the "recent" success rate and return average over
SEED_STRIDE = 10_007  # rank r's envs are seeded seed + r * stride (+ update * stride * 64 after a resume)


def _select(batch: dict, envs: torch.Tensor) -> dict:
    """The envs ``envs`` of a stored rollout batch ([T, N, ...] tensors; the state [L, N, H])."""
    out = {k: v[:, envs] for k, v in batch.items() if k not in ("obs", "state0")}
    out["obs"] = {k: v[:, envs] for k, v in batch["obs"].items()}
    out["state0"] = batch["state0"][:, envs]
    return out


class Trainer:
    def __init__(self, s: TrainPolicySettings, spec: ModelSpec, stack: EnvStack, extractor: dict,
                 dist_info: DistInfo | None = None, in_process: bool = False, env_factory=None):
        """``env_factory(index) -> env`` (picklable) replaces the stack's envs (tests: toy tasks with the
        policy observation's keys); the stack still describes the run in its checkpoint."""
        self.s, self.spec, self.stack, self.extractor = s, spec, stack, extractor
        try:  # (the envs' stack: with the training's false masks; self.stack stays the run's record)
            self.env_factory = env_factory or functools.partial(build_env, with_false_masks(stack, s.false_masks))
        except ValueError as e:
            raise UserError(str(e)) from None
        self.dist = dist_info or DistInfo()
        if s.overlap_update and self.dist.distributed:
            raise UserError("train_policy.overlap_update runs in one process (its rollout collected beside the update "
                            "would race DD-PPO's straggler preemption): set it false under torchrun")
        self.in_process = in_process
        self.out = Path(s.out)
        self.device = torch.device(s.device)
        self.update_threads = s.threads or torch.get_num_threads()
        torch.manual_seed(s.seed + self.dist.rank)
        self.np_rng = np.random.default_rng([s.seed, self.dist.rank])
        self.model = ActorCritic(spec, extractor["features"]).to(self.device)
        self.optimizer = torch.optim.Adam(self.model.parameters(), lr=s.ppo.lr, eps=1e-5)
        self.state = {"update": 0, "frames": 0, "seconds": 0.0, "episodes": 0}
        self.recent: deque = deque(maxlen=RECENT_EPISODES)
        self.replay: deque = deque(maxlen=s.imitation.replay)  # imitation: the rollouts trained on
        self.preemption = Preemption(self.dist)
        self.collector = Collector(s, self.model, self.device, self.np_rng, self.preemption, self.recent, self.state)

    # ------------------------------------------------------------------ checkpoints
    def header(self) -> dict:
        return run_header(self.spec, self.stack, self.s, self.extractor, self.state)

    def rank_checksums(self) -> list[float]:
        """Every rank's sum of its weights (DD-PPO keeps the ranks' weights identical: the checkpoint
        records this check). All ranks must call it together."""
        mine = float(sum(p.detach().double().sum() for p in self.model.parameters()))
        if not self.dist.distributed:
            return [mine]
        import torch.distributed as tdist

        out: list = [None] * self.dist.world_size
        tdist.all_gather_object(out, mine)
        return [float(v) for v in out]

    def save(self) -> None:
        checksums = self.rank_checksums()
        if not self.dist.is_main:
            return
        self.state["rank_checksums"] = checksums
        extra = {"optimizer": self.optimizer.state_dict(), "rng": rng_state(self.np_rng),
                 "trainer_state": {**self.state, "recent": list(self.recent)}}
        ckpt.save(self.out / "checkpoint.pt", self.header(), self.model, extra)
        ckpt.save(self.out / "policy.pt", self.header(), self.model, half=True)

    def restore(self) -> int | None:
        """Load the run's checkpoint (resume) or the init_from weights; the update resumed from."""
        s = self.s
        if s.resume and (self.out / "checkpoint.pt").exists():  # (no checkpoint yet: a new run, as train-seg)
            path = self.out / "checkpoint.pt"
            try:
                d = ckpt.read(path)
            except ValueError as e:
                raise UserError(f"resume=true: {e}") from None
            differs = differs_from(d, self.spec, s, self.stack)
            if differs:
                raise UserError(f"resume=true: {path} was trained with other {differs} settings; resume with "
                                f"the run's own settings or start a new run (another train_policy.out)")
            if d["query_extractor"]["tag"] != self.extractor["tag"]:
                raise UserError(f"resume=true: {path} used query features {d['query_extractor']['tag']}, "
                                f"this run {self.extractor['tag']}: set policy.query_extractor as it was")
            self.model.load_state_dict(ckpt.build_model(d, path).state_dict())
            self.optimizer.load_state_dict(d["optimizer"])
            torch.set_rng_state(d["rng"]["torch"])
            self.np_rng.bit_generator.state = d["rng"]["numpy"]
            ts = dict(d["trainer_state"])
            self.recent.extend(ts.pop("recent"))
            self.state.update(ts)
            if self.dist.is_main and s.progress:
                print(f"resuming {path}: from update {self.state['update']}, frame {self.state['frames']:,}")
            return int(self.state["update"])
        if s.init_from:
            try:
                d = ckpt.read(s.init_from)
                src = ckpt.build_model(d, s.init_from)
            except ValueError as e:
                raise UserError(f"train_policy.init_from: {e}") from None
            if d["query_extractor"]["tag"] != self.extractor["tag"]:
                raise UserError(f"train_policy.init_from: {s.init_from} was trained with query features "
                                f"{d['query_extractor']['tag']}, this run's are {self.extractor['tag']}: set "
                                "policy.query_segmenter (or policy.query_extractor) to what it was trained with")
            if ModelSpec.saved(d["spec"]) != asdict(self.spec):
                raise UserError(f"train_policy.init_from: {s.init_from} is model {d['spec']['name']} "
                                f"({d['spec']}), this run trains {asdict(self.spec)}")
            self.model.load_state_dict(src.state_dict())
        return None

    # ------------------------------------------------------------------ the loop
    def run(self, max_updates: int | None = None) -> dict:
        from objdis.train.vec_env import VecEnv

        s = self.s
        resumed = self.restore()
        broadcast_module(self.model, self.dist)
        self.out.mkdir(parents=True, exist_ok=True)
        log = MetricsLog(self.out, resumed) if self.dist.is_main else None
        frames_per_update = s.ppo.rollout * s.num_envs * self.dist.world_size
        total_updates = max(1, math.ceil(s.frames / frames_per_update))
        seed = s.seed + self.dist.rank * SEED_STRIDE + self.state["update"] * SEED_STRIDE * 64
        envs = VecEnv(self.env_factory, s.num_envs, s.workers, info_keys=INFO_KEYS,
                      seed=seed, in_process=self.in_process)
        bar = None
        ahead = None  # overlap_update: the next rollout, collected beside the update
        try:
            obs = envs.reset()
            labels = expert_labels(envs.reset_infos)
            starts = np.ones(s.num_envs, bool)
            state = self.model.initial_state(s.num_envs)
            rollout = Rollout(envs.observation_space, s.ppo.rollout, s.num_envs, tuple(state.shape))
            spare = Rollout(envs.observation_space, s.ppo.rollout, s.num_envs, tuple(state.shape)) \
                if s.overlap_update else None
            if s.progress and self.dist.is_main:
                from tqdm import tqdm

                bar = tqdm(total=total_updates * frames_per_update, initial=self.state["frames"], unit="frame",
                           desc=f"train {self.spec.name} ({s.trainer})", dynamic_ncols=True)
            last_ckpt = time.monotonic()
            started = time.monotonic()
            done_updates = 0
            saved = self.state["update"]
            try:
                while self.state["update"] < total_updates and (max_updates is None or done_updates < max_updates):
                    t0 = time.monotonic()
                    if ahead is not None:  # collected beside the last update
                        rollout = ahead.rollout
                        obs, starts, labels, collected, ended = ahead.wait()
                        ahead = None
                        driven = True
                    else:
                        rollout.begin(obs, starts, labels, state)
                        driven = self.driven(self.state["frames"])
                        if driven:
                            obs, starts, labels, collected, ended = self.collector.drive(envs, rollout)
                        else:
                            torch.set_num_threads(s.collect_threads or self.update_threads)
                            obs, starts, labels, state, collected = self.collector.collect(envs, rollout, state,
                                                                                           self.beta())
                    torch.set_num_threads(self.update_threads)
                    if driven:  # as the synchronous loop: its episodes counted and its teacher-forcing numbers
                        self.collector.count(ended)  # drawn now (after the last update's draws), its states
                        self.collector.forcing_draws()  # under the weights it was collected beside
                        state = self.collector.states_after(rollout)
                    t1 = time.monotonic()
                    last = self.state["update"] + 1 >= total_updates or \
                        (max_updates is not None and done_updates + 1 >= max_updates)
                    if spare is not None and not last and self.driven(self.state["frames"] + collected):
                        spare.begin(obs, starts, labels, state)
                        ahead = RolloutAhead(self.collector, envs, spare)
                        spare = rollout
                    with deferred_interrupts():  # weights and counters in step: an interrupt waits for the row
                        stats = self.update(rollout, total_updates)
                        t2 = time.monotonic()
                        frames = int(all_reduce_mean({"n": float(collected)}, self.dist)["n"] * self.dist.world_size)
                        self.state["frames"] += frames
                        self.state["update"] += 1
                        self.state["seconds"] += t2 - t0
                        done_updates += 1
                        row = self.metrics_row(stats, frames, t1 - t0, t2 - t1)
                        if s.snapshot_frames and self.dist.is_main and \
                                self.state["frames"] // s.snapshot_frames > \
                                (self.state["frames"] - frames) // s.snapshot_frames:
                            ckpt.save(self.out / "snapshots" / f"policy_{self.state['frames']:09d}.pt", self.header(),
                                      self.model, half=True)
                        if log is not None:
                            log.write(row)
                    if bar is not None:
                        bar.update(frames)
                        bar.set_postfix(fps=f"{row['fps']:.0f}", success=f"{row['success_recent']:.2f}",
                                        loss=f"{row['loss']:.3f}")
                    out_of_time = s.max_minutes is not None and time.monotonic() - started > 60 * s.max_minutes
                    due = time.monotonic() - last_ckpt > 60 * s.checkpoint_minutes
                    # decided together: a checkpoint gathers every rank's weights, and all ranks stop together
                    decide = all_reduce_mean({"save": float(due or out_of_time), "stop": float(out_of_time)}, self.dist)
                    if decide["save"] > 0:
                        self.save()
                        saved = self.state["update"]
                        last_ckpt = time.monotonic()
                    if decide["stop"] > 0:
                        break
            except KeyboardInterrupt:  # Ctrl-C, or SIGTERM (objdis.cli.main): keep the updates done since the
                # last checkpoint (never mid-update: deferred_interrupts; one process: a checkpoint is a collective)
                if self.dist.world_size == 1 and self.state["update"] > saved:
                    self.save()
                raise
            self.save()
        finally:
            if ahead is not None:  # (stopped early: the rollout collected beside the last update is not trained on)
                ahead.cancel()
            if bar is not None:
                bar.close()
            envs.close()
            if log is not None:
                log.close()
        return {**self.state, "recent": list(self.recent), "total_updates": total_updates}

    def beta(self) -> float:
        return teacher_forcing_beta(self.s.trainer, self.state["frames"], self.s.imitation)

    def driven(self, frames: int) -> bool:
        """The rollout starting at ``frames`` is the expert's labels alone (beta 1) and overlap_update is on: it is
        collected without the policy (Collector.drive), beside the update before it."""
        return self.s.overlap_update and self.s.trainer in ("bc", "dagger") and \
            teacher_forcing_beta(self.s.trainer, frames, self.s.imitation) == 1.0

    def update(self, rollout: Rollout, total_updates: int) -> dict:
        s = self.s
        self.model.train()
        imitation = s.trainer in ("bc", "dagger")
        if imitation:
            lr = s.imitation.lr
        else:
            lr = linear_lr(self.state["update"], total_updates, s.ppo.lr) if s.ppo.linear_lr_decay else s.ppo.lr
        for g in self.optimizer.param_groups:
            g["lr"] = lr
        cfg_epochs = s.imitation.epochs if imitation else s.ppo.epochs
        cfg_mb = s.imitation.minibatches if imitation else s.ppo.minibatches
        T = rollout.steps
        if not imitation:
            adv, returns = compute_gae(rollout.rewards[:T], rollout.values[: T + 1], rollout.dones[:T].float(),
                                       s.ppo.gamma, s.ppo.gae_lambda)
        warmup = bool(s.init_from) and self.state["frames"] < s.critic_warmup_frames and not imitation
        sums: dict[str, float] = {}
        counts: dict[str, int] = {}
        count = 0
        gen = torch.Generator().manual_seed(int(self.np_rng.integers(2**31)))
        if imitation:
            self.replay.append({k: ({kk: vv.clone() for kk, vv in v.items()} if isinstance(v, dict) else v.clone())
                                for k, v in rollout.batch().items()})
        for _ in range(cfg_epochs):
            k = len(self.replay) if s.imitation.replay_sample is None else \
                min(s.imitation.replay_sample, len(self.replay))
            sources = [self.replay[int(i)] for i in torch.randperm(len(self.replay), generator=gen)[:k]] if imitation \
                else [None]
            for src, envs in ((src, envs) for src in sources
                              for envs in recurrent_minibatches(rollout.envs, cfg_mb, gen)):
                b = rollout.batch(envs) if src is None else _select(src, envs)
                o = {k: v.to(self.device) for k, v in b["obs"].items()}
                logits, values, _ = self.model(o, b["state0"].to(self.device), b["starts"].to(self.device))
                if imitation:
                    terms = imitation_terms(logits, b["labels"].to(self.device), o)
                else:
                    dist = Categorical(logits=logits)
                    actions = b["actions"].to(self.device)
                    terms = ppo_loss(dist.log_prob(actions), b["logp"].to(self.device), adv[:, envs].to(self.device),
                                     values, rollout.values[:T, envs].to(self.device),
                                     returns[:, envs].to(self.device), dist.entropy(), s.ppo)
                    if warmup:  # PIRLNav's critic warm-up: only the value loss, only the critic moves
                        terms["loss"] = s.ppo.value_coef * terms["value_loss"]
                self.optimizer.zero_grad(set_to_none=False)
                terms["loss"].backward()
                if warmup:  # (the actor's head has no gradient from the value loss: None until it had one)
                    for name, p in self.model.named_parameters():
                        if not name.startswith("critic.") and p.grad is not None:
                            p.grad.zero_()
                all_reduce_gradients(self.model, self.dist)
                torch.nn.utils.clip_grad_norm_(self.model.parameters(), s.ppo.max_grad_norm)
                self.optimizer.step()
                for k, v in terms.items():
                    v = float(v.detach())
                    if not math.isnan(v):  # (a phase accuracy without states of its phase)
                        sums[k] = sums.get(k, 0.0) + v
                        counts[k] = counts.get(k, 0) + 1
                count += 1
        stats = {k: v / counts[k] for k, v in sums.items()}
        if "share_search" in stats:
            stats.update({k: math.nan for k in ("accuracy_search", "accuracy_located") if k not in stats})
        stats["lr"] = lr
        stats["critic_warmup"] = float(warmup)
        return all_reduce_mean(stats, self.dist)

    def metrics_row(self, stats: dict, frames: int, collect_s: float, update_s: float) -> dict:
        def mean(key):
            return float(np.mean([e[key] for e in self.recent])) if self.recent else math.nan

        return {"update": self.state["update"], "frames": self.state["frames"],
                "fps": frames / max(collect_s + update_s, 1e-9), "collect_s": collect_s, "update_s": update_s,
                "beta": self.beta(), "episodes": self.state["episodes"], "success_recent": mean("success"),
                "pickup_recent": mean("picked_up"), "srwd_recent": mean("srwd"), "return_recent": mean("return"),
                "length_recent": mean("length"), "loss": stats.get("loss", math.nan),
                **{k: v for k, v in stats.items() if k != "loss"}}
