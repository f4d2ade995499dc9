"""Command-line inputs shared by the report stages: ``NAME=PATH`` pairs, one per controller."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from guidewire.config import ConfigError


def named_paths(values: Sequence[str], option: str) -> dict[str, Path]:
    """``["baseline=a.mcap", ...]`` as ``{"baseline": Path("a.mcap"), ...}``, in the given order.

    :param values: the option's values.
    :param option: the option's name, for the error message.
    :raises ConfigError: a value is not ``NAME=PATH`` or a name repeats.
    """
    named: dict[str, Path] = {}
    for value in values:
        name, sep, path = value.partition("=")
        if not sep or not name or not path:
            raise ConfigError(f"{option} {value!r}: expected NAME=PATH, e.g. baseline=data/rollouts/baseline.mcap")
        if name in named:
            raise ConfigError(f"{option}: controller {name!r} given twice")
        named[name] = Path(path)
    return named


__all__ = ["named_paths"]
