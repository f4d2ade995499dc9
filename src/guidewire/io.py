"""Output helpers shared by the pipeline stages: run names, and outputs that appear whole or not at all."""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path


@contextlib.contextmanager
def staged_outputs(*paths: str | Path) -> Iterator[list[Path]]:
    """Yield temporary paths for ``paths``; move them into place only if the block succeeds.

    A stage writes each output to its temporary path; on any exception every temporary file is removed
    and no output (old or new) is half written.
    """
    finals = [Path(p) for p in paths]
    temps = []
    for final in finals:
        final.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{final.name}.", suffix=final.suffix, dir=final.parent)
        os.close(fd)
        temps.append(Path(tmp))
    try:
        yield temps
    except BaseException:
        for tmp in temps:
            tmp.unlink(missing_ok=True)
        raise
    for tmp, final in zip(temps, finals):
        os.replace(tmp, final)


def run_name(controller: str, train_seed: int) -> str:
    """The name of one training run (``baseline-seed0``): its work directory under ``data/train_runs``,
    the stem of its model folder, curve, metrics, logs and criteria files."""
    return f"{controller}-seed{train_seed}"
