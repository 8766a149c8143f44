"""Imitation of the privileged expert, staged like AllenAct's pipelines (beyond the paper: an option).

| trainer | stage 1                                                        | then                                      |
|---------|----------------------------------------------------------------|-------------------------------------------|
| bc      | teacher forcing throughout: the expert's action is executed    | -                                         |
| dagger  | teacher forcing with probability beta, annealed linearly from  | beta = 0: the agent's own actions, the    |
|         | ``beta_start`` to 0 over ``teacher_forcing_frames``            | expert's labels (DAgger)                  |

The loss in every stage is the cross entropy of the policy's logits against the expert's label of each
state the rollout visited (the label comes from `ExpertLabels`: the expert re-plans from the state the
agent left), with states where the expert has no answer (label < 0) masked out. PPO can follow from a
checkpoint (``train_policy.init_from``; a critic-only warm-up first, as PIRLNav does).
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
import torch.nn.functional as F
from torch import Tensor

from objdis.errors import FieldError, at_least

NO_LABEL = -1


@dataclass(frozen=True)
class ImitationConfig:
    teacher_forcing_frames: int = 100_000  # dagger: frames over which beta falls to 0
    beta_start: float = 1.0  # the probability of executing the expert's action at the start
    epochs: int = 1  # passes over each rollout
    minibatches: int = 1  # split over envs (whole sequences)

    def __post_init__(self):
        at_least(self, 0, "teacher_forcing_frames")
        at_least(self, 1, "epochs", "minibatches")
        if not 0 <= self.beta_start <= 1:
            raise FieldError("beta_start", f"must be in [0, 1], got {self.beta_start!r}")


def teacher_forcing_beta(trainer: str, frames: int, cfg: ImitationConfig) -> float:
    """The probability that the expert's action is executed at ``frames`` into the run."""
    if trainer == "bc":
        return 1.0
    if trainer != "dagger" or cfg.teacher_forcing_frames == 0:
        return 0.0
    return cfg.beta_start * max(0.0, 1.0 - frames / cfg.teacher_forcing_frames)


def imitation_loss(logits: Tensor, labels: Tensor) -> dict[str, Tensor]:
    """Cross entropy of ``logits`` [..., A] against ``labels`` [...] (NO_LABEL entries masked out), and the
    share of labelled states where the policy's most likely action is the expert's (detached)."""
    valid = labels >= 0
    flat_logits, flat_labels = logits.reshape(-1, logits.shape[-1]), labels.reshape(-1)
    v = valid.reshape(-1)
    if not v.any():
        zero = logits.sum() * 0.0
        return {"loss": zero, "accuracy": zero.detach(), "labelled": torch.zeros(())}
    loss = F.cross_entropy(flat_logits[v], flat_labels[v].long())
    with torch.no_grad():
        accuracy = (flat_logits[v].argmax(-1) == flat_labels[v]).float().mean()
    return {"loss": loss, "accuracy": accuracy, "labelled": v.float().mean()}
