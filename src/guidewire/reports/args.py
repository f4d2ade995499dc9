"""Command-line inputs shared by the report stages: ``NAME=PATH`` pairs, one per controller, and the
per-run files of a folder (a run being one controller and training seed)."""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from pathlib import Path

from guidewire.config import ConfigError
from guidewire.io import run_name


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


def run_files(folder: str | Path, pattern: str, controllers: Iterable[str],
              train_seeds: Iterable[int]) -> dict[str, dict[int, Path]]:
    """``{controller: {seed: folder / pattern.format(run=run_name(controller, seed))}}`` for every controller
    and training seed; other files in ``folder`` are not looked at.

    :param pattern: the file name with a ``{run}`` field, e.g. ``"{run}.csv"`` or ``"train_{run}.json"``.
    :raises ConfigError: one message naming every file that does not exist.
    """
    seeds = list(train_seeds)
    files = {c: {s: Path(folder) / pattern.format(run=run_name(c, s)) for s in seeds} for c in controllers}
    missing = [str(path) for runs in files.values() for path in runs.values() if not path.is_file()]
    if missing:
        raise ConfigError(f"{', '.join(missing)}: file not found (one per controller and train.seeds entry)")
    return files


__all__ = ["named_paths", "run_files", "run_name"]
