"""The pure parts of PPO against hand-computed references: GAE's limits (lambda 1 and 0), the cut at an
episode's end, the clipped losses and their gradients, the valid mask, the env-wise minibatches, the
learning-rate decay and the config's checks."""

from __future__ import annotations

import pytest
import torch

from objdis.errors import FieldError
from objdis.train.ppo import PPOConfig, compute_gae, linear_lr, ppo_loss, recurrent_minibatches

torch.set_num_threads(1)

GAMMA = 0.9


def discounted_returns(rewards: torch.Tensor, bootstrap: torch.Tensor, gamma: float) -> torch.Tensor:
    out = torch.zeros_like(rewards)
    running = bootstrap.clone()
    for t in range(rewards.shape[0] - 1, -1, -1):
        running = rewards[t] + gamma * running
        out[t] = running
    return out


def rollout(T: int = 5, N: int = 3, seed: int = 0):
    g = torch.Generator().manual_seed(seed)
    rewards = torch.randn(T, N, generator=g, dtype=torch.float64)
    values = torch.randn(T + 1, N, generator=g, dtype=torch.float64)
    return rewards, values, torch.zeros(T, N, dtype=torch.bool)


def test_gae_lambda_one_is_discounted_return_minus_value():
    rewards, values, dones = rollout()
    adv, ret = compute_gae(rewards, values, dones, GAMMA, 1.0)
    expected = discounted_returns(rewards, values[-1], GAMMA)
    torch.testing.assert_close(ret, expected)
    torch.testing.assert_close(adv, expected - values[:-1])


def test_gae_lambda_zero_is_one_step_td_error():
    rewards, values, dones = rollout()
    adv, ret = compute_gae(rewards, values, dones, GAMMA, 0.0)
    torch.testing.assert_close(adv, rewards + GAMMA * values[1:] - values[:-1])
    torch.testing.assert_close(ret, rewards + GAMMA * values[1:])


def test_gae_done_cuts_bootstrapping():
    rewards, values, dones = rollout(T=6, N=2)
    dones[2, 0] = True  # env 0's episode ends at step 2; env 1 runs on
    adv, ret = compute_gae(rewards, values, dones.float(), GAMMA, 1.0)
    # env 0: steps 0..2 are the return of the ended episode (no bootstrap), 3..5 a fresh one bootstrapped
    first = discounted_returns(rewards[:3, :1], torch.zeros(1, dtype=torch.float64), GAMMA)
    second = discounted_returns(rewards[3:, :1], values[-1, :1], GAMMA)
    torch.testing.assert_close(ret[:, :1], torch.cat([first, second]))
    torch.testing.assert_close(ret[:, 1:], discounted_returns(rewards[:, 1:], values[-1, 1:], GAMMA))
    torch.testing.assert_close(adv, ret - values[:-1])


def test_gae_two_steps_by_hand():
    # gamma 0.5, lambda 0.5; r = (1, 2), V = (0.5, 1, 4)
    # delta_1 = 2 + 0.5 * 4 - 1 = 3,  A_1 = 3
    # delta_0 = 1 + 0.5 * 1 - 0.5 = 1, A_0 = 1 + 0.25 * 3 = 1.75
    rewards = torch.tensor([[1.0], [2.0]])
    values = torch.tensor([[0.5], [1.0], [4.0]])
    adv, ret = compute_gae(rewards, values, torch.zeros(2, 1), 0.5, 0.5)
    torch.testing.assert_close(adv, torch.tensor([[1.75], [3.0]]))
    torch.testing.assert_close(ret, torch.tensor([[2.25], [4.0]]))
    # the same with the episode ending at step 0: A_0 = delta_0 = 1 - 0.5 = 0.5
    adv, _ = compute_gae(rewards, values, torch.tensor([[1.0], [0.0]]), 0.5, 0.5)
    torch.testing.assert_close(adv, torch.tensor([[0.5], [3.0]]))


def test_gae_rejects_bad_shapes():
    rewards, values, dones = rollout()
    with pytest.raises(ValueError, match="values"):
        compute_gae(rewards, values[:-1], dones, GAMMA, 0.95)
    with pytest.raises(ValueError, match="dones"):
        compute_gae(rewards, values, dones[:-1], GAMMA, 0.95)


def batch(n: int = 8, seed: int = 1):
    g = torch.Generator().manual_seed(seed)
    logp = torch.randn(n, generator=g, dtype=torch.float64)
    return {
        "old_logp": logp,
        "advantages": torch.randn(n, generator=g, dtype=torch.float64),
        "old_values": torch.randn(n, generator=g, dtype=torch.float64),
        "returns": torch.randn(n, generator=g, dtype=torch.float64),
    }


def test_ratio_one_policy_loss_is_minus_mean_normalised_advantage():
    b = batch()
    new_logp = b["old_logp"].clone().requires_grad_()
    for normalize in (True, False):
        cfg = PPOConfig(normalize_advantages=normalize)
        out = ppo_loss(new_logp, b["old_logp"], b["advantages"], b["old_values"], b["old_values"], b["returns"],
                       torch.tensor(0.0), cfg)
        adv = b["advantages"]
        if normalize:
            adv = (adv - adv.mean()) / (adv.std() + 1e-5)
        torch.testing.assert_close(out["policy_loss"], -adv.mean())
        assert out["clip_fraction"] == 0 and abs(out["approx_kl"]) < 1e-12
    # normalised advantages have mean zero: the loss is ~0 but the gradient is adv / n
    out = ppo_loss(new_logp, b["old_logp"], b["advantages"], b["old_values"], b["old_values"], b["returns"],
                   torch.tensor(0.0), PPOConfig(normalize_advantages=False))
    (grad,) = torch.autograd.grad(out["policy_loss"], new_logp)
    torch.testing.assert_close(grad, -b["advantages"] / len(grad))


def test_ratio_beyond_clip_with_positive_advantage_has_no_gradient():
    cfg = PPOConfig(normalize_advantages=False, clip=0.1)
    old = torch.zeros(2, dtype=torch.float64)
    new = torch.log(torch.tensor([1.5, 1.05], dtype=torch.float64)).requires_grad_()  # beyond / inside 1 + clip
    adv = torch.tensor([2.0, 2.0], dtype=torch.float64)
    v = torch.zeros(2, dtype=torch.float64)
    out = ppo_loss(new, old, adv, v, v, v, torch.tensor(0.0), cfg)
    assert out["policy_loss"].item() == pytest.approx(-(1.1 * 2.0 + 1.05 * 2.0) / 2)
    (grad,) = torch.autograd.grad(out["policy_loss"], new)
    assert grad[0] == 0  # clipped: the surrogate is constant in new_logp
    torch.testing.assert_close(grad[1], torch.tensor(-1.05 * 2.0 / 2, dtype=torch.float64))
    assert out["clip_fraction"] == 0.5
    # a negative advantage with a ratio beyond 1 + clip is not clipped (the min keeps the unclipped term)
    out = ppo_loss(new, old, -adv, v, v, v, torch.tensor(0.0), cfg)
    (grad,) = torch.autograd.grad(out["policy_loss"], new)
    assert grad[0] != 0


def test_value_clipping_takes_the_max():
    cfg = PPOConfig(clip=0.1)
    old_v = torch.tensor([0.0, 0.0])
    ret = torch.tensor([1.0, -1.0])
    new_v = torch.tensor([0.5, -0.5])
    # entry 0: unclipped (0.5 - 1)^2 = 0.25, clipped (0.1 - 1)^2 = 0.81 -> 0.81
    # entry 1: unclipped (-0.5 + 1)^2 = 0.25, clipped (-0.1 + 1)^2 = 0.81 -> 0.81
    zeros = torch.zeros(2)
    out = ppo_loss(zeros, zeros, zeros, new_v, old_v, ret, torch.tensor(0.0), cfg)
    torch.testing.assert_close(out["value_loss"], torch.tensor(0.5 * 0.81))
    # one value inside the clip range (both terms equal), one overshooting the return (the unclipped term wins)
    new_v = torch.tensor([0.05, 2.0])
    # entry 0: (0.05 - 1)^2 = 0.9025 both; entry 1: unclipped (2 + 1)^2 = 9, clipped (0.1 + 1)^2 = 1.21 -> 9
    out = ppo_loss(zeros, zeros, zeros, new_v, old_v, ret, torch.tensor(0.0), cfg)
    torch.testing.assert_close(out["value_loss"], torch.tensor(0.5 * (0.9025 + 9.0) / 2))
    out = ppo_loss(zeros, zeros, zeros, new_v, old_v, ret, torch.tensor(0.0), PPOConfig(clipped_value_loss=False))
    torch.testing.assert_close(out["value_loss"], torch.tensor(0.5 * (0.9025 + 9.0) / 2))
    out = ppo_loss(zeros, zeros, zeros, torch.tensor([0.5, -0.5]), old_v, ret, torch.tensor(0.0),
                   PPOConfig(clipped_value_loss=False))
    torch.testing.assert_close(out["value_loss"], torch.tensor(0.5 * 0.25))


def test_entropy_is_a_bonus():
    cfg = PPOConfig(value_coef=0.5, entropy_coef=0.01)
    zeros = torch.zeros(3)
    entropy = torch.tensor([1.0, 2.0, 3.0], requires_grad=True)
    out = ppo_loss(zeros, zeros, zeros, zeros, zeros, zeros, entropy, cfg)
    torch.testing.assert_close(out["entropy"], torch.tensor(2.0))
    torch.testing.assert_close(out["loss"], torch.tensor(-0.01 * 2.0))  # more entropy, lower loss
    (grad,) = torch.autograd.grad(out["loss"], entropy)
    assert (grad < 0).all()
    out = ppo_loss(zeros, zeros, zeros, zeros, zeros, torch.ones(3), torch.tensor(2.0), cfg)
    torch.testing.assert_close(out["loss"], torch.tensor(0.5 * 0.5 * 1.0 - 0.01 * 2.0))


def test_valid_mask_excludes_entries():
    b = batch(n=6)
    valid = torch.tensor([True, True, False, True, False, True])
    new_logp = b["old_logp"] + 0.05 * torch.arange(6, dtype=torch.float64)
    new_values = b["old_values"] + 0.3
    entropy = torch.arange(6, dtype=torch.float64)
    cfg = PPOConfig()
    masked = ppo_loss(new_logp, b["old_logp"], b["advantages"], new_values, b["old_values"], b["returns"], entropy,
                      cfg, valid=valid)
    kept = ppo_loss(new_logp[valid], b["old_logp"][valid], b["advantages"][valid], new_values[valid],
                    b["old_values"][valid], b["returns"][valid], entropy[valid], cfg)
    for key in ("loss", "policy_loss", "value_loss", "entropy", "clip_fraction", "approx_kl"):
        torch.testing.assert_close(masked[key], kept[key])
    # garbage (even NaN) in the invalid entries changes nothing, gradients included
    poisoned = {k: v.clone() for k, v in b.items()}
    for v in poisoned.values():
        v[~valid] = float("nan")
    logp = new_logp.clone().requires_grad_()
    again = ppo_loss(logp, poisoned["old_logp"], poisoned["advantages"], new_values, poisoned["old_values"],
                     poisoned["returns"], entropy, cfg, valid=valid)
    torch.testing.assert_close(again["loss"], masked["loss"])
    (grad,) = torch.autograd.grad(again["loss"], logp)
    assert torch.isfinite(grad).all() and (grad[~valid] == 0).all()
    with pytest.raises(ValueError, match="valid"):
        ppo_loss(new_logp, b["old_logp"], b["advantages"], new_values, b["old_values"], b["returns"], entropy, cfg,
                 valid=torch.zeros(6, dtype=torch.bool))


def test_diagnostics_are_detached():
    b = batch()
    new_logp = (b["old_logp"] + 0.3).requires_grad_()
    out = ppo_loss(new_logp, b["old_logp"], b["advantages"], b["old_values"], b["old_values"], b["returns"],
                   torch.tensor(0.0), PPOConfig())
    assert out["loss"].requires_grad and not out["clip_fraction"].requires_grad and not out["approx_kl"].requires_grad
    assert out["clip_fraction"] == 1.0  # every ratio is e^0.3 > 1.1
    torch.testing.assert_close(out["approx_kl"], torch.tensor(torch.e ** 0.3 - 1 - 0.3, dtype=torch.float64))


def test_recurrent_minibatches_cover_every_env_once():
    for num_envs, minibatches in ((8, 1), (8, 3), (5, 5), (7, 2)):
        parts = recurrent_minibatches(num_envs, minibatches, torch.Generator().manual_seed(0))
        assert len(parts) == minibatches
        assert sorted(torch.cat(parts).tolist()) == list(range(num_envs))
        sizes = [len(p) for p in parts]
        assert max(sizes) - min(sizes) <= 1


def test_recurrent_minibatches_deterministic_with_seed():
    a = recurrent_minibatches(16, 4, torch.Generator().manual_seed(3))
    b = recurrent_minibatches(16, 4, torch.Generator().manual_seed(3))
    c = recurrent_minibatches(16, 4, torch.Generator().manual_seed(4))
    assert all(torch.equal(x, y) for x, y in zip(a, b, strict=True))
    assert not all(torch.equal(x, y) for x, y in zip(a, c, strict=True))


def test_recurrent_minibatches_too_many():
    with pytest.raises(ValueError, match="minibatches"):
        recurrent_minibatches(3, 4)
    with pytest.raises(ValueError, match="minibatches"):
        recurrent_minibatches(3, 0)


def test_linear_lr():
    assert linear_lr(0, 100, 3e-4) == 3e-4
    assert linear_lr(25, 100, 4e-4) == pytest.approx(3e-4)
    assert linear_lr(100, 100, 3e-4) == 0.0
    assert linear_lr(150, 100, 3e-4) == 0.0  # floored


def test_config_defaults_are_the_original():
    cfg = PPOConfig()
    assert (cfg.lr, cfg.rollout, cfg.epochs, cfg.minibatches, cfg.gamma, cfg.gae_lambda, cfg.clip) == (
        3e-4, 128, 4, 1, 0.99, 0.95, 0.1)
    assert (cfg.value_coef, cfg.entropy_coef, cfg.max_grad_norm) == (0.5, 0.01, 0.5)


@pytest.mark.parametrize("field, value", [
    ("lr", 0.0), ("lr", -1e-3), ("rollout", 0), ("epochs", 0), ("minibatches", 0), ("gamma", 0.0), ("gamma", 1.5),
    ("gae_lambda", -0.1), ("gae_lambda", 1.1), ("clip", 0.0), ("value_coef", -1.0), ("entropy_coef", -0.1),
    ("max_grad_norm", 0.0), ("normalize_advantages", "yes"),
])
def test_config_rejects_bad_values(field, value):
    with pytest.raises(FieldError) as e:
        PPOConfig(**{field: value})
    assert e.value.field == field
    PPOConfig(gamma=1.0, gae_lambda=0.0)  # the closed ends are fine
