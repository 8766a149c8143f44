"""Collecting one rollout for the trainer (objdis.train.policy_trainer): the policy acts in the vector env,
the expert's action taken where teacher forcing (probability beta) or an expert env (``imitation.expert_envs``)
says so, and each ended episode goes into the recent statistics (the expert envs' only into the count).

With ``train_policy.overlap_workers`` each worker's block of envs acts on its own (VecEnv.step_block_async):
its next actions are computed and sent while the other workers still step theirs.

At beta = 1 every action is the expert's label, so with ``train_policy.overlap_update`` a rollout is driven by
the labels alone (:meth:`Collector.drive`: no policy inference, so it can run in a thread beside the update,
objdis.train.overlap) and its recurrent states are computed after it in one pass of the policy
(:meth:`Collector.states_after`): the states the per-step inference would have carried, to float rounding.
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
        state = state.clone()
        ended = self._steps(envs, rollout, lambda t, e: self._act(rollout, t, e, state, beta),
                            lambda t: self.preemption.should_stop(self.counters["update"], t + 1, s.ppo.rollout))
        self.preemption.finished(self.counters["update"])
        self.count(ended)
        if self.s.trainer == "ppo":  # the bootstrap value of the state after the rollout
            o = {k: v.to(self.device) for k, v in rollout.obs_at(rollout.steps).items()}
            _, last_value, _ = self.model(o, state, rollout.starts[rollout.steps : rollout.steps + 1].to(self.device))
            rollout.values[rollout.steps] = last_value[0].cpu()
        obs, starts, labels = rollout.carry_over()
        return obs, starts, labels, state, rollout.steps * s.num_envs

    def drive(self, envs, rollout: Rollout, stop=None) -> tuple:
        """One rollout with the expert's label as every action (beta = 1; one process), no policy: the rows of
        :meth:`collect` at beta 1 (log-probabilities and values 0, unused by imitation). ``stop`` (a
        threading.Event) ends it after the step under way. The ended episodes are returned, not yet counted
        (:meth:`count`), so a rollout collected beside an update counts them after that update's row. The
        caller draws the teacher-forcing numbers the per-step collection would have (``forcing_draws``)."""
        s = self.s
        zeros = torch.zeros(s.num_envs)

        def label(t: int, envs_b: slice) -> np.ndarray:
            action = rollout.labels[t, envs_b]
            if bool((action < 0).any()):
                raise RuntimeError(f"step {t}: an env has no expert label (NO_LABEL), so the expert cannot drive "
                                   "its rollout: train_policy.overlap_update needs labelled envs")
            rollout.put_action(t, envs_b, action, zeros[envs_b], zeros[envs_b])
            return action.numpy()

        ended = self._steps(envs, rollout, label, lambda t: stop is not None and stop.is_set())
        obs, starts, labels = rollout.carry_over()
        return obs, starts, labels, rollout.steps * s.num_envs, ended

    def forcing_draws(self) -> None:
        """The random numbers a rollout's per-step teacher forcing draws (one per env and step), drawn and dropped:
        a driven rollout leaves the trainer's generator where :meth:`collect` would have."""
        self.np_rng.random(self.s.ppo.rollout * self.s.num_envs)

    @torch.no_grad()
    def states_after(self, rollout: Rollout, chunk: int = 32) -> torch.Tensor:
        """The recurrent state after the rollout's last step: the policy run over its rows from ``state0`` (the
        image features ``chunk`` steps at a time), as :meth:`collect` carries it step by step."""
        self.model.eval()
        T = rollout.steps
        obs = {k: v[:T].to(self.device) for k, v in rollout.obs.items()}
        feats = torch.cat([self.model.features({k: v[a : a + chunk] for k, v in obs.items()})
                           for a in range(0, T, chunk)])
        _, state = self.model.core(feats, rollout.state0.to(self.device), rollout.starts[:T].to(self.device))
        return state

    def count(self, ended: list[tuple[int, dict]]) -> None:
        """Ended episodes into the episode count and the recent statistics (the expert envs' only the count)."""
        for j, f in ended:
            self.counters["episodes"] += 1
            if j < self.expert_envs < self.s.num_envs:  # the student's episodes only
                continue
            self.recent.append({"success": float(bool(f.get("success"))),
                                "picked_up": float(bool(f.get("picked_up"))),
                                "srwd": float(bool(f.get("success")) and not f.get("moved_objects")),
                                "return": float(f["episode"]["return"]),
                                "length": float(f["episode"]["length"])})

    def _steps(self, envs, rollout: Rollout, act, stop) -> list[tuple[int, dict]]:
        """The rollout's steps, block by block (each worker's envs on their own with ``overlap_workers``):
        ``act(t, envs)`` the actions of the envs given at step t, ``stop(t)`` after step t ends the rollout early.
        Sets ``rollout.steps``; the ended episodes (env index, final info)."""
        blocks = list(envs.blocks) if self.s.overlap_workers and len(envs.blocks) > 1 else [range(self.s.num_envs)]
        ended: list[tuple[int, dict]] = []
        t = 0
        for t in range(self.s.ppo.rollout):
            for w, b in enumerate(blocks):
                if t > 0:
                    self._receive(envs, w, blocks, rollout, t - 1, ended)
                action = act(t, slice(b.start, b.stop))
                if len(blocks) == 1:
                    envs.step_async(action)
                else:
                    envs.step_block_async(w, action)
            if stop(t):
                break
        for w in range(len(blocks)):  # the last step's results
            self._receive(envs, w, blocks, rollout, t, ended)
        rollout.steps = t + 1
        return ended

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

    def _receive(self, envs, w: int, blocks: list[range], rollout: Rollout, t: int, ended: list) -> None:
        """Block w's results of step t into the rollout, its ended episodes (env index, final info) onto ``ended``."""
        obs, rewards, term, trunc, infos = envs.step_wait() if len(blocks) == 1 else envs.step_block_wait(w)
        b = blocks[w]
        ended.extend((b.start + j, i["final"]) for j, i in enumerate(infos) if "final" in i)
        rollout.put_result(t, slice(b.start, b.stop), rewards, term | trunc, obs, expert_labels(infos))
