"""The pure parts of recurrent PPO (Schulman et al. 2017) as m-VOLE trains its policy: generalised
advantage estimation, the clipped losses, the split of a rollout into minibatches of whole env
sequences, and the linear learning-rate decay. No env, no model: tensors in, tensors out.

Generalised advantage estimation (Schulman et al. 2016), with ``m_t = 1 - done_t``:

    delta_t = r_t + gamma * m_t * V(s_{t+1}) - V(s_t)
    A_t     = delta_t + gamma * lambda * m_t * A_{t+1}        (A_T = 0)
    R_t     = A_t + V(s_t)                                      (the value target)

lambda = 1 gives the discounted return minus the value, lambda = 0 the one-step TD error. A step that
ends an episode (terminated or truncated) bootstraps nothing: like the original, time-outs count as
ends.

The loss, with ratio ``rho = exp(logp_new - logp_old)`` and advantages normalised (over the valid
entries) to zero mean and unit standard deviation:

    policy_loss = -mean(min(rho * A, clip(rho, 1 - eps, 1 + eps) * A))
    value_loss  = 0.5 * mean(max((v - R)^2, (v_old + clip(v - v_old, -eps, eps) - R)^2))
    loss        = policy_loss + value_coef * value_loss - entropy_coef * mean(entropy)

The original hyperparameters (m-VOLE's PPO, AllenAct's defaults), those of :class:`PPOConfig`:

    =====================  ==========  ==========================================
    lr                     3e-4        Adam, linearly decayed to 0 over the run
    rollout                128         steps per env per update
    epochs                 4           passes over each rollout
    minibatches            1           split over envs (recurrent)
    gamma / gae_lambda     0.99/0.95
    clip                   0.1         ratio and value clipping
    value / entropy coef   0.5 / 0.01
    max_grad_norm          0.5
    =====================  ==========  ==========================================

A recurrent policy replays each env's hidden state from the rollout's start, so a minibatch holds
whole env sequences (a subset of the envs, all their steps), never a shuffle of single steps.
"""

from __future__ import annotations

import torch
from torch import Tensor

from objdis.errors import FieldError
from objdis.train.settings import PPOConfig  # noqa: F401 - the settings live torch-free; read here

ADVANTAGE_EPS = 1e-5  # added to the advantages' standard deviation when normalising them


def compute_gae(rewards: Tensor, values: Tensor, dones: Tensor, gamma: float, lam: float) -> tuple[Tensor, Tensor]:
    """Generalised advantage estimates of a rollout. ``rewards`` [T, N]; ``values`` [T + 1, N] (the last
    row: the bootstrap value of the state after the rollout); ``dones`` [T, N] bool or float: the episode
    ended at step t (terminated or truncated), so nothing is bootstrapped across it. Returns
    (advantages [T, N], returns [T, N] = advantages + values[:T]), without gradients."""
    rewards, values = rewards.detach(), values.detach()
    if values.shape[0] != rewards.shape[0] + 1 or values.shape[1:] != rewards.shape[1:]:
        raise ValueError(f"values must be [T + 1, ...] for rewards {tuple(rewards.shape)}, got {tuple(values.shape)}")
    if dones.shape != rewards.shape:
        raise ValueError(f"dones must have the rewards' shape {tuple(rewards.shape)}, got {tuple(dones.shape)}")
    not_done = 1.0 - dones.to(values.dtype)
    advantages = torch.zeros_like(rewards, dtype=values.dtype)
    running = torch.zeros_like(values[0])
    for t in range(rewards.shape[0] - 1, -1, -1):
        delta = rewards[t] + gamma * not_done[t] * values[t + 1] - values[t]
        running = delta + gamma * lam * not_done[t] * running
        advantages[t] = running
    return advantages, advantages + values[:-1]


def _masked_mean(x: Tensor, valid: Tensor | None) -> Tensor:
    return x.mean() if valid is None else x[valid].mean()


def ppo_loss(
    new_logp: Tensor,
    old_logp: Tensor,
    advantages: Tensor,
    new_values: Tensor,
    old_values: Tensor,
    returns: Tensor,
    entropy: Tensor,
    cfg: PPOConfig,
    valid: Tensor | None = None,
) -> dict[str, Tensor]:
    """The PPO loss of a minibatch (see the module docstring). All inputs share one shape (``entropy``
    may also be a scalar); ``valid``, an optional bool mask of that shape, keeps the entries that count
    (a DD-PPO rank preempted mid-rollout leaves invalid tail steps): means, and the advantages'
    normalisation, run over those only. Returns loss, policy_loss, value_loss, entropy (the mean, with
    gradients) and clip_fraction (share of valid ratios outside the clip range), approx_kl (mean of
    ``(rho - 1) - log rho``, an unbiased, non-negative estimate of KL(old || new)), both detached."""
    shape = new_logp.shape
    for name, t in (("old_logp", old_logp), ("advantages", advantages), ("new_values", new_values),
                    ("old_values", old_values), ("returns", returns)):
        if t.shape != shape:
            raise ValueError(f"{name} must have new_logp's shape {tuple(shape)}, got {tuple(t.shape)}")
    if valid is not None:
        if valid.shape != shape:
            raise ValueError(f"valid must have new_logp's shape {tuple(shape)}, got {tuple(valid.shape)}")
        valid = valid.bool()
        if not valid.any():
            raise ValueError("valid masks out every entry")
    old_logp, advantages = old_logp.detach(), advantages.detach()
    old_values, returns = old_values.detach(), returns.detach()
    if valid is not None:  # the rollout's invalid tail may hold anything (NaN): zero it, so no gradient sees it
        old_logp, advantages, old_values, returns = (torch.where(valid, t, torch.zeros_like(t))
                                                     for t in (old_logp, advantages, old_values, returns))

    if cfg.normalize_advantages:
        kept = advantages if valid is None else advantages[valid]
        std = kept.std() if kept.numel() > 1 else torch.zeros((), dtype=kept.dtype)
        advantages = (advantages - kept.mean()) / (std + ADVANTAGE_EPS)

    log_ratio = new_logp - old_logp
    ratio = torch.exp(log_ratio)
    surrogate = torch.min(ratio * advantages, ratio.clamp(1 - cfg.clip, 1 + cfg.clip) * advantages)
    policy_loss = -_masked_mean(surrogate, valid)

    value_error = (new_values - returns).pow(2)
    if cfg.clipped_value_loss:
        clipped = old_values + (new_values - old_values).clamp(-cfg.clip, cfg.clip)
        value_error = torch.max(value_error, (clipped - returns).pow(2))
    value_loss = 0.5 * _masked_mean(value_error, valid)

    if entropy.dim() == 0:
        mean_entropy = entropy
    elif entropy.shape == shape:
        mean_entropy = _masked_mean(entropy, valid)
    else:
        raise ValueError(f"entropy must be a scalar or of new_logp's shape {tuple(shape)}, got {tuple(entropy.shape)}")

    loss = policy_loss + cfg.value_coef * value_loss - cfg.entropy_coef * mean_entropy
    with torch.no_grad():
        clip_fraction = _masked_mean(((ratio - 1).abs() > cfg.clip).to(ratio.dtype), valid)
        approx_kl = _masked_mean((ratio - 1) - log_ratio, valid)
    return {"loss": loss, "policy_loss": policy_loss, "value_loss": value_loss, "entropy": mean_entropy,
            "clip_fraction": clip_fraction, "approx_kl": approx_kl}


def recurrent_minibatches(num_envs: int, minibatches: int, generator: torch.Generator | None = None) -> list[Tensor]:
    """The env indices, randomly permuted (by ``generator`` when given), split into ``minibatches``
    parts whose sizes differ by at most one: each env's whole sequence goes to one minibatch, so its
    recurrent state can be replayed. FieldError (a ValueError) on ``minibatches`` unless
    1 <= minibatches <= num_envs."""
    if num_envs < 1:
        raise ValueError(f"num_envs must be >= 1, got {num_envs}")
    if not 1 <= minibatches <= num_envs:
        raise FieldError("minibatches", f"must be in [1, {num_envs}] (the number of envs), got {minibatches}")
    order = torch.randperm(num_envs, generator=generator)
    return list(torch.tensor_split(order, minibatches))


def linear_lr(step: int, total: int, lr: float) -> float:
    """The learning rate after ``step`` of ``total`` steps (updates or env steps, the same unit),
    decayed linearly from ``lr`` to 0: ``lr * (1 - step / total)``, floored at 0."""
    if total <= 0:
        raise ValueError(f"total must be > 0, got {total}")
    return lr * max(0.0, 1.0 - step / total)
