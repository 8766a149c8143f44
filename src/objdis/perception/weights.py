"""Local pretrained weights into a network, strictly (nothing is downloaded): a state dict read from a file and
loaded only when its names and shapes are the network's; otherwise a ValueError saying what is wrong."""

from __future__ import annotations

from pathlib import Path

import torch
from torch import nn


def read_state_dict(path: str | Path, fix: str) -> dict:
    """The state dict in ``path``; ValueError ending in ``fix`` (what to do) when it is missing, unreadable
    (e.g. truncated) or not a dict."""
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"no weights file at {path}: {fix}")
    try:
        state = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as e:  # noqa: BLE001 - truncated or foreign: the user's file to replace
        raise ValueError(f"{path} is not a readable weights file ({type(e).__name__}; truncated?): {fix}") from None
    if not isinstance(state, dict):
        raise ValueError(f"{path} holds a {type(state).__name__}, not a state dict: {fix}")
    return state


def load_strict(model: nn.Module, state: dict, path: str | Path, what: str) -> None:
    """``state`` into ``model`` when every name and shape matches; ValueError naming the first differences."""
    own = model.state_dict()
    missing = sorted(set(own) - set(state))
    unexpected = sorted(set(state) - set(own))
    wrong = sorted(k for k in set(own) & set(state) if tuple(own[k].shape) != tuple(state[k].shape))
    if missing or unexpected or wrong:
        raise ValueError(f"{path} is not {what}: missing {missing[:5]}, unexpected {unexpected[:5]}, "
                         f"wrong shapes {wrong[:5]}")
    model.load_state_dict(state)
