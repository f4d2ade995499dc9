"""Learning curves (``reports/curves/<run>.csv``, a run being one controller and training seed): one row per
periodic evaluation during training."""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path

import polars as pl

from guidewire.config import ConfigError

CURVE_COLUMNS = ("step", "success_rate", "mean_reward", "mean_episode_steps", "mean_contact_force_mN")
"""Columns written by the training stage; ``step`` and ``success_rate`` are required to plot Fig. 2."""
REQUIRED_COLUMNS = ("step", "success_rate")


def read_curve(source: str | Path | pl.DataFrame) -> pl.DataFrame:
    """A learning curve sorted by ``step``, from a CSV path or an existing frame.

    :raises ConfigError: the file is missing, not a CSV, or lacks ``step`` / ``success_rate``.
    """
    if isinstance(source, pl.DataFrame):
        frame, name = source, "learning curve"
    else:
        path = Path(source)
        name = str(path)
        if not path.is_file():
            raise ConfigError(f"{path}: file not found")
        try:
            frame = pl.read_csv(path)
        except (pl.exceptions.PolarsError, UnicodeDecodeError) as exc:
            raise ConfigError(f"{path}: not a learning-curve CSV ({str(exc).splitlines()[0]})") from None
    missing = [c for c in REQUIRED_COLUMNS if c not in frame.columns]
    if missing:
        raise ConfigError(f"{name}: learning curve without the column(s) {', '.join(missing)}")
    return frame.sort("step")


def across_seeds(curves: Mapping[str, pl.DataFrame], column: str = "success_rate") -> pl.DataFrame:
    """Per step the mean, min and max of ``column`` over several runs' curves (one per training seed).

    :param curves: ``{label: curve}`` (:func:`read_curve` frames); the labels name the runs in errors.
    :returns: columns ``step``, ``mean``, ``min``, ``max``, sorted by step.
    :raises ConfigError: no curves, or their step grids differ (runs of one params share ``train.eval_freq``,
        so they evaluate at the same steps; otherwise the mean at a step would leave out runs not evaluated there).
    """
    if not curves:
        raise ConfigError("no learning curves to aggregate")
    (first, reference), *others = ((label, frame["step"].sort().to_list()) for label, frame in curves.items())
    for label, steps in others:
        if steps != reference:
            raise ConfigError(f"the learning curves of {first} and {label} have different steps "
                              f"({_first_difference(reference, steps)}); runs of the same params "
                              "should evaluate at the same steps (train.eval_freq)")
    values = pl.concat([frame.select(pl.col("step").cast(pl.Int64), pl.col(column).cast(pl.Float64))
                        for frame in curves.values()])
    return (values.group_by("step", maintain_order=True)
            .agg(mean=pl.col(column).mean(), min=pl.col(column).min(), max=pl.col(column).max())
            .sort("step"))


def _first_difference(a: list[int], b: list[int]) -> str:
    for i, (x, y) in enumerate(zip(a, b)):
        if x != y:
            return f"evaluation {i + 1} at step {x:,} vs {y:,}"
    return f"{len(a)} vs {len(b)} evaluations"


def first_held(success: list[float], steps: list[int], threshold: float = 0.95, hold: int = 2) -> int | None:
    """The first step from which the success rate stays >= ``threshold`` for ``hold`` evaluations in a row
    (None if it never does): when a learning curve first reached a level and kept it."""
    for i in range(len(success) - hold + 1):
        if all(x >= threshold for x in success[i:i + hold]):
            return steps[i]
    return None


def read_best_step(path: str | Path) -> int:
    """``best_step`` of a training metrics file (``reports/metrics/train_<run>.json``): the step of
    the checkpoint the run kept.

    :raises ConfigError: the file is missing, not JSON, or has no integer ``best_step``.
    """
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"{path}: file not found")
    try:
        step = json.loads(path.read_text()).get("best_step")
    except (json.JSONDecodeError, AttributeError):
        raise ConfigError(f"{path}: not a training metrics JSON object") from None
    if not isinstance(step, int):
        raise ConfigError(f"{path}: best_step missing or not an integer")
    return step


__all__ = ["CURVE_COLUMNS", "REQUIRED_COLUMNS", "across_seeds", "first_held", "read_best_step", "read_curve"]
