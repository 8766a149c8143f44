"""A rollout: T steps of N envs, kept as tensors for one update (PPO or imitation).

Row t holds the observation the policy acted on at step t, whether it began an episode (`starts`, the
recurrent state is zeroed before it), the action executed, its log-probability and value under the
acting policy, the expert's label of that state, and the reward and end flag the step returned. The
recurrent state before step 0 is kept, so an update replays each env's sequence from it. A DD-PPO rank
preempted after t < T steps keeps only its first t rows (`steps`).
"""

from __future__ import annotations

import numpy as np
import torch
from gymnasium import spaces


class Rollout:
    def __init__(self, observation_space: spaces.Dict, steps: int, envs: int, state_shape: tuple[int, ...]):
        self.capacity, self.envs = steps, envs
        self.obs = {k: torch.zeros((steps + 1, envs, *s.shape), dtype=torch.from_numpy(np.zeros(0, s.dtype)).dtype)
                    for k, s in observation_space.spaces.items()}
        self.starts = torch.zeros(steps + 1, envs, dtype=torch.bool)
        self.actions = torch.zeros(steps, envs, dtype=torch.long)
        self.logp = torch.zeros(steps, envs)
        self.values = torch.zeros(steps + 1, envs)
        self.rewards = torch.zeros(steps, envs)
        self.dones = torch.zeros(steps, envs, dtype=torch.bool)
        self.labels = torch.full((steps + 1, envs), -1, dtype=torch.long)
        self.state0 = torch.zeros(state_shape)
        self.steps = 0

    def begin(self, obs: dict[str, np.ndarray], starts: np.ndarray, labels: np.ndarray, state: torch.Tensor) -> None:
        """Row 0: the observation the next rollout starts from, and the recurrent state before it."""
        self.steps = 0
        self._put_obs(0, obs)
        self.starts[0] = torch.from_numpy(np.asarray(starts, bool))
        self.labels[0] = torch.from_numpy(np.asarray(labels, np.int64))
        self.state0 = state.detach().clone()

    def _put_obs(self, t: int, obs: dict[str, np.ndarray], envs: slice = slice(None)) -> None:
        for k, v in obs.items():
            self.obs[k][t, envs] = torch.from_numpy(v)

    def obs_at(self, t: int, envs: slice = slice(None)) -> dict[str, torch.Tensor]:
        """[1, N, ...] observations of row t (of the envs given), for acting."""
        return {k: v[t : t + 1, envs] for k, v in self.obs.items()}

    def add(self, action, logp, value, reward, done, next_obs, next_labels) -> None:
        """Step ``steps`` of every env: what was done, and what came back."""
        self.put_action(self.steps, slice(None), action, logp, value)
        self.put_result(self.steps, slice(None), reward, done, next_obs, next_labels)
        self.steps += 1

    def put_action(self, t: int, envs: slice, action, logp, value) -> None:
        """Row t of the envs given: the action executed, its log-probability and value (a block of envs
        acting on its own: the trainer's ``overlap_workers``; ``steps`` is the caller's to advance)."""
        self.actions[t, envs] = torch.as_tensor(action)
        self.logp[t, envs] = torch.as_tensor(logp)
        self.values[t, envs] = torch.as_tensor(value)

    def put_result(self, t: int, envs: slice, reward, done, next_obs, next_labels) -> None:
        """Row t of the envs given: the reward and end flag the step returned; row t + 1: the next
        observation, its start flag and label."""
        self.rewards[t, envs] = torch.as_tensor(np.asarray(reward, np.float32))
        self.dones[t, envs] = torch.as_tensor(np.asarray(done, bool))
        self._put_obs(t + 1, next_obs, envs)
        self.starts[t + 1, envs] = self.dones[t, envs]
        self.labels[t + 1, envs] = torch.from_numpy(np.asarray(next_labels, np.int64))

    def batch(self, envs: torch.Tensor | None = None) -> dict:
        """The first `steps` rows (of the envs given), for an update."""
        t = self.steps
        idx = slice(None) if envs is None else envs

        def cut(x, rows):
            return x[:rows][:, idx]

        return {"obs": {k: cut(v, t) for k, v in self.obs.items()}, "starts": cut(self.starts, t),
                "actions": cut(self.actions, t), "logp": cut(self.logp, t), "labels": cut(self.labels, t),
                "state0": self.state0[:, idx]}

    def carry_over(self) -> tuple[dict[str, np.ndarray], np.ndarray, np.ndarray]:
        """The last row (the next rollout's row 0): observations, starts, labels."""
        t = self.steps
        return ({k: v[t].numpy() for k, v in self.obs.items()}, self.starts[t].numpy(), self.labels[t].numpy())
