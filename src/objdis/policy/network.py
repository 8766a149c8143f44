"""The policy network shared by every model (the original's): encoder -> recurrent core -> actor and critic.

- Image: [depth, RGB, mask] (no mask for No-Mask) at the model's image size; RGB /255 then ImageNet
  mean/std, depth (d - 0.5) / 0.25, the mask 0/1 (at model.mask_scale = k > 1 the k x k blocks of the
  k-times-larger mask as k^2 channels: pixel unshuffle, beyond the paper). CNN: conv 32 8x8/4, ReLU;
  conv 64 4x4/2, ReLU; conv 32 3x3/1; flatten -> Linear 512, ReLU.
- Query: the frozen 512-d feature of the current target's query image: a row of the query-feature table
  (`objdis.policy.query_features`), held in the model as a buffer (not trained, saved with the weights).
- Vector (m-VOLE, Loc-MDM, ArmPointNav): MLP n -> 32 -> 128 -> 512 with LeakyReLU (the same MLP serves
  source and destination: the observation already switched on the pickup flag).
- Core: concat -> 1-layer GRU 512 (LSTM by config; "none" skips it, a memoryless policy), its state
  zeroed where an episode starts. Heads: actor Linear 512 -> 11 (orthogonal, gain 0.01), critic 512 -> 1.

Shapes: observations come as [T, N, ...] (T steps of N envs), `starts` [T, N] marks the first step of an
episode (the state is reset before it), the state is [layers, N, hidden] (LSTM: h and c stacked, 2 x).
Over a rollout the core runs in segments between the steps where some episode starts (one cuDNN /
MKL call per segment, not per step).
"""

from __future__ import annotations

import torch
from torch import nn

from objdis.perception.resnet import IMAGENET_MEAN, IMAGENET_STD
from objdis.policy.models import ModelSpec
from objdis.sim.robot import ACTIONS

DEPTH_MEAN, DEPTH_STD = 0.5, 0.25  # the original's depth normalisation (m)


class ImageEncoder(nn.Module):
    def __init__(self, channels: int, size: int, embed: int, mask_scale: int = 1):
        super().__init__()
        self.mask_scale = mask_scale
        self.cnn = nn.Sequential(nn.Conv2d(channels, 32, 8, 4), nn.ReLU(), nn.Conv2d(32, 64, 4, 2), nn.ReLU(),
                                 nn.Conv2d(64, 32, 3, 1), nn.Flatten())
        with torch.no_grad():
            n = self.cnn(torch.zeros(1, channels, size, size)).shape[1]
        self.fc = nn.Sequential(nn.Linear(n, embed), nn.ReLU())
        self.register_buffer("rgb_mean", torch.tensor(IMAGENET_MEAN).view(1, 3, 1, 1), persistent=False)
        self.register_buffer("rgb_std", torch.tensor(IMAGENET_STD).view(1, 3, 1, 1), persistent=False)

    def forward(self, rgb: torch.Tensor, depth: torch.Tensor, mask: torch.Tensor | None) -> torch.Tensor:
        x = [(depth.float() - DEPTH_MEAN) / DEPTH_STD, (rgb.float() / 255.0 - self.rgb_mean) / self.rgb_std]
        if mask is not None:
            x.append(mask.float() if self.mask_scale == 1 else nn.functional.pixel_unshuffle(mask.float(),
                                                                                            self.mask_scale))
        return self.fc(self.cnn(torch.cat(x, dim=1)))


def vector_mlp(n: int, embed: int) -> nn.Module:
    return nn.Sequential(nn.Linear(n, 32), nn.LeakyReLU(), nn.Linear(32, 128), nn.LeakyReLU(), nn.Linear(128, embed))


class RecurrentCore(nn.Module):
    """GRU / LSTM over [T, N, D] with resets at episode starts; "none": a Linear + ReLU, no memory."""

    def __init__(self, kind: str, inputs: int, hidden: int):
        super().__init__()
        self.kind, self.hidden = kind, hidden
        if kind == "gru":
            self.rnn = nn.GRU(inputs, hidden)
        elif kind == "lstm":
            self.rnn = nn.LSTM(inputs, hidden)
        else:
            self.rnn = nn.Sequential(nn.Linear(inputs, hidden), nn.ReLU())

    @property
    def state_layers(self) -> int:
        return 2 if self.kind == "lstm" else 1

    def initial_state(self, n: int, device=None) -> torch.Tensor:
        return torch.zeros(self.state_layers, n, self.hidden, device=device)

    def _run(self, x: torch.Tensor, state: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        if self.kind == "lstm":
            y, (h, c) = self.rnn(x, (state[:1].contiguous(), state[1:].contiguous()))
            return y, torch.cat([h, c])
        y, h = self.rnn(x, state.contiguous())
        return y, h

    def forward(self, x: torch.Tensor, state: torch.Tensor, starts: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        if self.kind == "none":
            return self.rnn(x), state
        keep = (~starts.bool()).float()  # [T, N]
        # segment boundaries: steps where some env starts an episode (step 0 always begins a segment)
        cuts = [0] + [int(t) for t in torch.nonzero(starts[1:].bool().any(dim=1)).flatten() + 1] + [x.shape[0]]
        outs = []
        for a, b in zip(cuts[:-1], cuts[1:], strict=True):
            if b <= a:
                continue
            state = state * keep[a].view(1, -1, 1)
            y, state = self._run(x[a:b], state)
            outs.append(y)
        return torch.cat(outs), state


class ActorCritic(nn.Module):
    """The policy: `forward(obs, state, starts) -> (logits [T, N, 11], values [T, N], state)`."""

    def __init__(self, spec: ModelSpec, query_table: torch.Tensor):
        super().__init__()
        self.spec = spec
        e = spec.embed
        self.image = ImageEncoder(spec.channels, spec.image_size, e, spec.mask_scale)
        self.register_buffer("query_table", query_table.float().clone())  # frozen features, saved with the model
        q = query_table.shape[1]
        self.vector = vector_mlp(spec.vector_length(), e) if spec.uses_vector else None
        inputs = e + q + (e if self.vector is not None else 0)
        self.core = RecurrentCore(spec.core, inputs, spec.hidden)
        self.actor = nn.Linear(spec.hidden, len(ACTIONS))
        self.critic = nn.Linear(spec.hidden, 1)
        nn.init.orthogonal_(self.actor.weight, gain=0.01)
        nn.init.zeros_(self.actor.bias)
        nn.init.orthogonal_(self.critic.weight)
        nn.init.zeros_(self.critic.bias)

    def initial_state(self, n: int) -> torch.Tensor:
        return self.core.initial_state(n, self.query_table.device)

    def features(self, obs: dict[str, torch.Tensor]) -> torch.Tensor:
        """[T, N, D] core inputs of [T, N, ...] observations."""
        t, n = obs["rgb"].shape[:2]

        def flat(k):
            return obs[k].reshape(t * n, *obs[k].shape[2:])

        parts = [self.image(flat("rgb"), flat("depth"), flat("mask") if self.spec.uses_mask else None),
                 self.query_table[flat("query").long().view(-1)]]
        if self.vector is not None:
            parts.append(self.vector(flat(self.spec.uses_vector).float()))
        return torch.cat(parts, dim=1).view(t, n, -1)

    def forward(self, obs: dict[str, torch.Tensor], state: torch.Tensor, starts: torch.Tensor):
        y, state = self.core(self.features(obs), state, starts)
        return self.actor(y), self.critic(y).squeeze(-1), state
