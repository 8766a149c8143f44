"""Errors meant for the user: the CLI prints their message on one line and exits with code 2.

Anything else that escapes a command is a bug: it keeps its traceback and a non-2 exit code.
"""

from __future__ import annotations


class UserError(Exception):
    """Bad input (unknown scene, category, config key, file): what is wrong and what to do."""


class DataError(UserError, ValueError):
    """A dataset on disk is missing, foreign, outdated or corrupt: the message names the file (and the
    field) and the command that regenerates it. A ValueError too, for callers of the readers."""


class FieldError(ValueError):
    """A settings dataclass got a value out of its range. ``field`` names the field, so the config
    builder (:func:`objdis.config.build`) can report the key's full path."""

    def __init__(self, field: str, reason: str):
        super().__init__(f"{field}: {reason}")
        self.field = field
        self.reason = reason


def at_least(obj, minimum: float, *names: str) -> None:
    """FieldError unless each field ``names`` of ``obj`` is >= ``minimum`` (or None)."""
    for name in names:
        v = getattr(obj, name)
        if v is not None and not v >= minimum:
            raise FieldError(name, f"must be >= {minimum}, got {v!r}")


def positive(obj, *names: str) -> None:
    """FieldError unless each field ``names`` of ``obj`` is > 0 (or None)."""
    for name in names:
        v = getattr(obj, name)
        if v is not None and not v > 0:
            raise FieldError(name, f"must be > 0, got {v!r}")


def between(obj, low: float, high: float, *names: str, unit: str = "") -> None:
    """FieldError unless each field ``names`` of ``obj`` is in [low, high] (or None)."""
    for name in names:
        v = getattr(obj, name)
        if v is not None and not low <= v <= high:
            raise FieldError(name, f"must be {low}..{high}{unit}, got {v!r}")


def one_of(obj, name: str, choices: tuple) -> None:
    """FieldError unless field ``name`` of ``obj`` is one of ``choices``."""
    v = getattr(obj, name)
    if v not in choices:
        raise FieldError(name, f"must be one of {', '.join(map(str, choices))}, got {v!r}")
