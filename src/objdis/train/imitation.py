"""Imitation of the privileged expert, staged like AllenAct's pipelines (beyond the paper: an option).

| trainer | stage 1                                                        | then                                      |
|---------|----------------------------------------------------------------|-------------------------------------------|
| bc      | teacher forcing throughout: the expert's action is executed    | -                                         |
| dagger  | teacher forcing for ``forcing_frames``, then with probability | beta = 0: the agent's own actions, the    |
|         | beta annealed linearly from ``beta_start`` to 0 over           | expert's labels (DAgger)                  |
|         | ``anneal_frames``                                              |                                           |

A DAgger learner aggregates what it has collected: ``replay`` = N keeps the last N rollouts (each with the
recurrent state it started from) and every update trains on ``replay_sample`` of them drawn at random (all
N when null), so a frame costs one env step but serves many updates (labels stay valid whatever policy
visited the state), and the expert-driven rollouts of the first stages stay in the mix after beta is 0.
The loss in every stage is the cross entropy of the policy's logits against the expert's label of each
state the rollout visited (the label comes from `ExpertLabels`: the expert re-plans from the state the
agent left), with states where the expert has no answer (label < 0) masked out. PPO can follow from a
checkpoint (``train_policy.init_from``; a critic-only warm-up first, as PIRLNav does).
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import Tensor

from objdis.train.settings import NO_LABEL, ImitationConfig  # noqa: F401 - the settings live torch-free; read here


def teacher_forcing_beta(trainer: str, frames: int, cfg: ImitationConfig) -> float:
    """The probability that the expert's action is executed at ``frames`` into the run."""
    if trainer == "bc":
        return 1.0
    if trainer != "dagger":
        return 0.0
    if frames < cfg.forcing_frames:
        return cfg.beta_start
    if cfg.anneal_frames == 0:
        return 0.0
    return cfg.beta_start * max(0.0, 1.0 - (frames - cfg.forcing_frames) / cfg.anneal_frames)


def target_known(location: Tensor) -> Tensor:
    """[...] bool: the estimator has located the current target (the policy observation's ``location``: the
    signed form's validity flag, or the original's output differing from its unseen value [4, 4, 4])."""
    from objdis.perception.locator import UNSEEN

    if location.shape[-1] == 4:
        return location[..., 3] > 0.5
    return (location != UNSEEN).any(-1)


def phase_accuracy(logits: Tensor, labels: Tensor, known: Tensor) -> dict[str, Tensor]:
    """The accuracy on labelled states before the target is located (the search, where the privileged expert
    knows what the agent cannot: the imitation gap) and after; NaN for a phase with no state."""
    with torch.no_grad():
        right = (logits.argmax(-1) == labels) & (labels >= 0)
        out = {}
        for name, phase in (("accuracy_search", ~known), ("accuracy_located", known)):
            n = ((labels >= 0) & phase).sum()
            out[name] = (right & phase).sum().float() / n if n > 0 else torch.tensor(float("nan"))
            out[f"share_{name.split('_')[1]}"] = ((labels >= 0) & phase).float().mean()
        return out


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


def imitation_terms(logits: Tensor, labels: Tensor, obs: dict) -> dict[str, Tensor]:
    """The update's terms: the imitation loss and accuracy, and the accuracy by phase when the observation
    has the policy's ``location`` input (toy envs have none)."""
    terms = imitation_loss(logits, labels)
    if "location" in obs:
        terms.update(phase_accuracy(logits, labels, target_known(obs["location"])))
    return terms
