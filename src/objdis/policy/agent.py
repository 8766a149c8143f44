"""A trained policy as an agent of the episode loop: `reset(env, obs, info)`, `act(obs, info)` (the interface
of `objdis.task.policies`), one env at a time, its recurrent state carried across the episode's steps.

Actions are sampled from the policy's distribution by default (seeded: a run is reproducible), or the
most likely action with ``sample=False``.
"""

from __future__ import annotations

import numpy as np
import torch


class TrainedAgent:
    def __init__(self, path: str, seed: int = 0, sample: bool = True):
        from objdis.policy import checkpoint

        torch.set_num_threads(1)
        self.model, self.header = checkpoint.load(path)
        self.sample = sample
        self.generator = torch.Generator().manual_seed(int(seed))
        self.state = None
        self.start = True

    def reset(self, env, obs, info) -> None:
        self.state = self.model.initial_state(1)
        self.start = True

    @torch.no_grad()
    def act(self, obs: dict, info=None) -> int:
        o = {k: torch.from_numpy(np.asarray(v))[None, None] for k, v in obs.items()}
        logits, _, self.state = self.model(o, self.state, torch.tensor([[self.start]]))
        self.start = False
        if not self.sample:
            return int(logits[0, 0].argmax())
        p = torch.softmax(logits[0, 0], dim=-1)
        return int(torch.multinomial(p, 1, generator=self.generator))
