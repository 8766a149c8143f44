"""The command line's shorthands: short keys for the nodes a command reads (`resume=true` for
train_seg.resume=true, `mask=pred` for perception.masks=predicted, ...). Applying them twice is harmless."""

from __future__ import annotations

from objdis.errors import UserError


def shorthands(overrides: list[str], node: str, keys: tuple[str, ...]) -> list[str]:
    """`resume=true` as short for <node>.resume=true (for the keys given)."""
    return [f"{node}.{o}" if o.split("=", 1)[0] in keys else o for o in overrides]


def eval_shorthands(overrides: list[str]) -> list[str]:
    """`policy=expert split=test` as short for eval.policy=expert eval.split=test."""
    return shorthands(mask_shorthand(overrides), "eval", ("policy", "split", "episodes", "workers", "checkpoint",
                                                          "agent"))


def policy_shorthands(overrides: list[str]) -> list[str]:
    """`mask=gt|pred` for perception.masks, and resume/frames/trainer/... for train_policy.<key>."""
    return shorthands(mask_shorthand(overrides), "train_policy",
                      ("resume", "frames", "trainer", "device", "init_from", "max_minutes"))


MASK_SHORTHANDS = {"gt": "gt", "pred": "predicted", "predicted": "predicted"}


def mask_shorthand(overrides: list[str]) -> list[str]:
    """`mask=gt|pred` as short for perception.masks=gt|predicted."""
    out = []
    for o in overrides:
        key, _, value = o.partition("=")
        if key == "mask":
            if value not in MASK_SHORTHANDS:
                raise UserError(f"mask={value}: use mask=gt or mask=pred")
            o = f"perception.masks={MASK_SHORTHANDS[value]}"
        out.append(o)
    return out
