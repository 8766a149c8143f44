"""The command line's shorthands: short keys for the nodes a command reads (`resume=true` for
train_seg.resume=true, `policy=expert` for eval.policy=expert, ...). Applying them twice is harmless.

A choice among a key's values is a config group instead, the same for every command: `mask=gt|pred`
(conf/mask/: perception.masks), `trainer=ppo|bc|dagger` (conf/trainer/: train_policy.trainer). What stays here
names a key of the command's own node, whatever its value (a number, a path), or a key several nodes have
(`split`, `device`, `episodes`): a group for it would need an option per value, or would set every node's."""

from __future__ import annotations


def shorthands(overrides: list[str], node: str, keys: tuple[str, ...]) -> list[str]:
    """`resume=true` as short for <node>.resume=true (for the keys given)."""
    return [f"{node}.{o}" if o.split("=", 1)[0] in keys else o for o in overrides]


def eval_shorthands(overrides: list[str]) -> list[str]:
    """`policy=expert split=test` as short for eval.policy=expert eval.split=test."""
    return shorthands(overrides, "eval", ("policy", "split", "episodes", "workers", "checkpoint", "agent"))


def policy_shorthands(overrides: list[str]) -> list[str]:
    """resume/frames/device/... for train_policy.<key> (`mask=` and `trainer=` are config groups)."""
    return shorthands(overrides, "train_policy", ("resume", "frames", "device", "init_from", "max_minutes"))
