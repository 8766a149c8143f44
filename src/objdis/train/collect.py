"""Collecting one rollout for the trainer (objdis.train.policy_trainer): the policy acts in the vector env,
the expert's action taken where teacher forcing (probability beta) or an expert env (``imitation.expert_envs``)
says so, and each ended episode goes into the recent statistics (the expert envs' only into the count).

With ``train_policy.overlap_workers`` each worker's block of envs acts on its own (VecEnv.step_block_async):
its next actions are computed and sent while the other workers still step theirs.
"""

from __future__ import annotations

from collections import deque

import numpy as np
import torch
from torch.distributions import Categorical

from objdis import stage_clock
from objdis.train.env_stack import expert_labels
from objdis.train.rollout import Rollout


class Collector:
    """The trainer's collection: its settings, model, RNG, straggler preemption, recent episodes and counters
    (``counters``: the trainer's state dict, whose "update" it reads and "episodes" it counts)."""

    def __init__(self, s, model: torch.nn.Module, device: torch.device, np_rng: np.random.Generator, preemption,
                 recent: deque, counters: dict):
        self.s, self.model, self.device, self.np_rng = s, model, device, np_rng
        self.preemption, self.recent, self.counters = preemption, recent, counters
        self.expert_envs = min(s.imitation.expert_envs, s.num_envs) if s.trainer == "dagger" else 0
        self.expert_envs_mask = torch.arange(s.num_envs, device=device) < self.expert_envs

    @torch.no_grad()
    def collect(self, envs, rollout: Rollout, state: torch.Tensor, beta: float):
        """One rollout. With ``overlap_workers`` each worker's block of envs acts on its own: its next actions
        are computed (and sent) while the other workers still step theirs, so inference does not leave the
        workers waiting; for the same actions the rollout holds the same rows either way (sampled actions
        draw their random numbers block by block, so they differ from the synchronous run's)."""
        s = self.s
        self.model.eval()
        blocks = list(envs.blocks) if s.overlap_workers and len(envs.blocks) > 1 else [range(s.num_envs)]
        state = state.clone()
        t = 0
        for t in range(s.ppo.rollout):
            for w, b in enumerate(blocks):
                if t > 0:
                    self._receive(envs, w, blocks, rollout, t - 1)
                action = self._act(rollout, t, slice(b.start, b.stop), state, beta)
                if len(blocks) == 1:
                    envs.step_async(action)
                else:
                    envs.step_block_async(w, action)
            if self.preemption.should_stop(self.counters["update"], t + 1, s.ppo.rollout):
                break
        for w in range(len(blocks)):  # the last step's results
            self._receive(envs, w, blocks, rollout, t)
        rollout.steps = t + 1
        self.preemption.finished(self.counters["update"])
        if self.s.trainer == "ppo":  # the bootstrap value of the state after the rollout
            o = {k: v.to(self.device) for k, v in rollout.obs_at(rollout.steps).items()}
            _, last_value, _ = self.model(o, state, rollout.starts[rollout.steps : rollout.steps + 1].to(self.device))
            rollout.values[rollout.steps] = last_value[0].cpu()
        obs, starts, labels = rollout.carry_over()
        return obs, starts, labels, state, rollout.steps * s.num_envs

    def _act(self, rollout: Rollout, t: int, envs: slice, state: torch.Tensor, beta: float) -> np.ndarray:
        """The actions of the envs given at step t (their recurrent state in ``state`` moved on in place)."""
        with stage_clock.timed("inference"):
            return self._actions(rollout, t, envs, state, beta)

    def _actions(self, rollout: Rollout, t: int, envs: slice, state: torch.Tensor, beta: float) -> np.ndarray:
        s = self.s
        o = {k: v.to(self.device) for k, v in rollout.obs_at(t, envs).items()}
        logits, value, state[:, envs] = self.model(o, state[:, envs], rollout.starts[t : t + 1, envs].to(self.device))
        dist = Categorical(logits=logits[0])
        action = logits[0].argmax(-1) if s.trainer == "dagger" and s.imitation.greedy else dist.sample()
        lab = rollout.labels[t, envs].to(self.device)
        if beta > 0:
            forced = torch.from_numpy(self.np_rng.random(len(lab)) < beta).to(self.device) & (lab >= 0)
            action = torch.where(forced, lab, action)
        if self.expert_envs:
            action = torch.where(self.expert_envs_mask[envs] & (lab >= 0), lab, action)
        logp = dist.log_prob(action)
        rollout.put_action(t, envs, action.cpu(), logp.cpu(), value[0].cpu())
        return action.cpu().numpy()

    def _receive(self, envs, w: int, blocks: list[range], rollout: Rollout, t: int) -> None:
        """Block w's results of step t into the rollout, its ended episodes into the recent statistics."""
        obs, rewards, term, trunc, infos = envs.step_wait() if len(blocks) == 1 else envs.step_block_wait(w)
        b = blocks[w]
        for j, i in enumerate(infos):
            if "final" in i:
                if b.start + j < self.expert_envs < self.s.num_envs:  # the student's episodes only
                    self.counters["episodes"] += 1
                    continue
                f = i["final"]
                self.recent.append({"success": float(bool(f.get("success"))),
                                    "picked_up": float(bool(f.get("picked_up"))),
                                    "srwd": float(bool(f.get("success")) and not f.get("moved_objects")),
                                    "return": float(f["episode"]["return"]),
                                    "length": float(f["episode"]["length"])})
                self.counters["episodes"] += 1
        rollout.put_result(t, slice(b.start, b.stop), rewards, term | trunc, obs, expert_labels(infos))
