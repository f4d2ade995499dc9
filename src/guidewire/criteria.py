"""The paper's navigation-quality criteria (Sections 2.1 and 2.4), computed from a rollout log.

Input is a :class:`~guidewire.recording.Rollout` read from an MCAP log (schema ``guidewire.rollout/1``):
the log is the source of truth, so any trajectory in that schema can be scored. Each episode has a
step-0 row (the reset state, null action and force) and rows for the control steps 1..T; Δt is the
log's ``params.sim.control_dt_s`` (default 1/7.5 s).

| criterion (key) | per | definition |
|---|---|---|
| `success_rate` | episode | fraction of episodes whose ``success`` is true; 95% Wilson interval |
| `mean_contact_force_mN` | episode | mean over the steps 1..T with a force of ``contact_force_uN`` / 1000 (the step's total wall force, mean over its substeps) |
| `max_contact_force_mN` | episode | max over the steps 1..T with a force of ``contact_force_uN`` / 1000 |
| `peak_contact_force_mN` | episode | max over the steps 1..T with a force of ``peak_contact_force_uN`` / 1000 (the substep peak; not in the paper) |
| `tip_path_length_mm` | episode | sum over steps k = 1..T of abs(tip_k - tip_(k-1)), the step-0 tip included as k - 1 |
| `path_length_ratio` | episode | ``tip_path_length_mm`` / ``optimal_pathlength_mm`` (undefined if the optimal path is 0) |
| `std_translation_mm_s` | episode | population std (ddof = 0) of ``translation_mm_s`` over steps 1..T |
| `n_withdrawals` | episode | number of withdrawals (0 if none) |
| `withdrawal_distance_mm` | withdrawal | sum over the withdrawal's steps of abs(``translation_mm_s``) · Δt: wire retracted at the base |
| `navigation_time_s` | episode | T · Δt |
| `forward_motion_all_pushes` | step | abs(tip_k - tip_(k-1)) / (``translation_mm_s``_k · Δt) for every step with ``translation_mm_s`` > 0 (the paper's definition) |
| `forward_motion` | step | the same ratio, only for steps with ``translation_mm_s`` >= ``FORWARD_MIN_SPEED_MM_S`` (our robust variant) |
| `forward_motion_median` | step | the median (not the mean) of the ``forward_motion_all_pushes`` values |
| `centerline_distance_mm` | step | ``centerline_distance_mm`` of steps 1..T |
| `sim_error_steps`, `sim_error_episodes` | count | steps with ``sim_error`` and episodes with a ``sim_error`` step (not averaged: totals) |

**Withdrawal.** One withdrawal is a maximal run of consecutive steps of an episode with
``translation_mm_s <= -WITHDRAWAL_MIN_SPEED_MM_S``; a step at a slower pull (or a push) ends it.

**Forward motion: which value compares with the paper.** The paper defines forward motion as
abs(Δtip) / (v_trans · Δt) and, like the withdrawal and centerline distances, averages it over all its
values; it names no speed threshold. The plain mean over every push (``forward_motion_all_pushes``) is
therefore the paper's definition, and it is the one Table 1 sets beside the paper's 1.20 / 1.01.
Only pushes (v_trans > 0) enter any variant: at v_trans = 0 the ratio is undefined, and for a pull it is
negative and measures a withdrawal, not forward motion. The ratio's denominator goes to zero with the
push speed, so a few slow pushes (a policy's jitter around zero while the tip still moves, by relaxation
or rotation) can dominate the plain mean: 1 mm of tip motion at 0.1 mm/s counts as 75 at Δt = 1/7.5 s.
``forward_motion`` leaves out pushes below :data:`FORWARD_MIN_SPEED_MM_S` (10% of the speed limit) and
``forward_motion_median`` takes the median of the plain values; both are robust variants of ours, not
the paper's numbers. Where the plain mean is far from them, slow pushes make the difference.

**Simulation errors.** A numerically blown-up step (``sim_error``) measured no force: the log records its
``contact_force_uN`` and ``peak_contact_force_uN`` as null (logs from before that change hold 0 there, so
the force of a ``sim_error`` step is treated as missing whatever the log holds). The force criteria are
computed over the steps with a force, and such steps are counted apart in ``sim_error_steps`` (and their
episodes in ``sim_error_episodes``) instead of counting as gentle steps. Every other criterion keeps the
step (its tip is the last valid one, as the env reports it).

**Aggregation** (as the paper): criteria marked *withdrawal* or *step* are averaged over all their values,
pooled over the episodes; the *episode* ones are averaged over the episodes. Every criterion is reported
over all episodes (failed ones included) and, under ``successful``, over the successful episodes only;
with its spread ``<key>_std`` (sample std, ddof = 1, over the episodes or the pooled values), a 95%
confidence interval of the mean ``<key>_ci95`` (normal approximation, mean ± 1.96 · std / sqrt(n)) and
the number of values ``<key>_n``; a median has only ``<key>_n``. A value that does not exist (no
withdrawals at all, fewer than two values for a spread) is ``None``. Missing (null) step values, as a
simulation blow-up records them, are skipped.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import polars as pl

from guidewire.config import ConfigError
from guidewire.recording import Rollout, read_rollout

WITHDRAWAL_MIN_SPEED_MM_S = 0.5
"""A step withdraws when it pulls at least this fast [mm/s]: 1% of the 50 mm/s limit, so that a policy's
near-zero jitter does not count as withdrawals."""
FORWARD_MIN_SPEED_MM_S = 5.0
"""Forward motion only for steps pushing at least this fast [mm/s]: 10% of the limit; for near-zero or
negative pushes the ratio is meaningless."""
DEFAULT_CONTROL_DT_S = 1.0 / 7.5
"""Δt when a log's metadata has no ``params.sim.control_dt_s`` [s]."""
Z_95 = 1.959963984540054
"""Two-sided 95% quantile of the standard normal distribution."""


@dataclass(frozen=True)
class Criterion:
    """One reported criterion: its key in the criteria dict, its Tab. 1 label and how it is aggregated."""

    key: str
    label: str
    pooled: bool = False
    """Averaged over all values pooled over episodes (else per episode, then over episodes)."""
    in_paper: bool = True
    """A row of the paper's Tab. 1 (else one of our extras)."""
    median: bool = False
    """Reported as the median of its values (no spread, no interval), not the mean."""


CRITERIA: tuple[Criterion, ...] = (
    Criterion("success_rate", "Success rate"),
    Criterion("mean_contact_force_mN", "Mean contact force [mN]"),
    Criterion("max_contact_force_mN", "Max. contact force [mN]"),
    Criterion("path_length_ratio", "Path length ratio"),
    Criterion("std_translation_mm_s", "Std translation [mm/s]"),
    Criterion("n_withdrawals", "Number withdrawals"),
    Criterion("withdrawal_distance_mm", "Withdrawal distance [mm]", pooled=True),
    Criterion("navigation_time_s", "Total navigation time [s]"),
    Criterion("forward_motion_all_pushes", "Forward motion (all pushes; the paper's definition)", pooled=True),
    Criterion("forward_motion", "Forward motion (pushes ≥ 5 mm/s)", pooled=True, in_paper=False),
    Criterion("forward_motion_median", "Forward motion, median (all pushes)", pooled=True, in_paper=False,
              median=True),
    Criterion("centerline_distance_mm", "Distance centerlines [mm]", pooled=True),
    Criterion("peak_contact_force_mN", "Peak contact force (substep) [mN]", in_paper=False),
    Criterion("tip_path_length_mm", "Tip path length [mm]", in_paper=False),
)
"""Every criterion, in table order: the paper's Tab. 1 rows first, then our extras."""

EPISODE_KEYS = tuple(c.key for c in CRITERIA if not c.pooled and c.key != "success_rate")
"""Criteria with one value per episode (columns of :func:`episode_criteria`)."""
COUNT_KEYS = ("sim_error_steps", "sim_error_episodes")
"""Totals beside the criteria: steps and episodes with a simulation error (their force is missing)."""


# ---------------------------------------------------------------------------------------------- inputs
def control_dt_s(metadata: Mapping[str, str]) -> float:
    """Δt of a log [s]: ``params.sim.control_dt_s`` of its metadata, default 1/7.5 s."""
    raw = metadata.get("params") or "{}"
    try:
        params = json.loads(raw)
    except json.JSONDecodeError as exc:
        raise ConfigError(f"rollout metadata 'params' is not JSON ({exc})") from None
    dt = (params.get("sim") or {}).get("control_dt_s", DEFAULT_CONTROL_DT_S)
    if not isinstance(dt, int | float) or not dt > 0:
        raise ConfigError(f"rollout metadata params.sim.control_dt_s must be a positive number, got {dt!r}")
    return float(dt)


def step_criteria(rollout: Rollout, dt_s: float | None = None) -> pl.DataFrame:
    """The control steps 1..T of every episode with the per-step quantities of the criteria.

    Columns: ``episode``, ``step``, ``translation_mm_s``, ``sim_error`` (bool), ``contact_force_mN`` and
    ``peak_contact_force_mN`` (null for a ``sim_error`` step), ``centerline_distance_mm``, ``tip_step_mm``
    (abs(tip_k - tip_(k-1)) [mm]), ``withdrawing`` (bool), ``withdrawal`` (index of the step's withdrawal
    within its episode, 1.., null when not withdrawing), ``forward_motion_all_pushes`` (null unless the
    step pushes) and ``forward_motion`` (null for steps below :data:`FORWARD_MIN_SPEED_MM_S`).

    :param rollout: the rollout (steps table in the rollout schema).
    :param dt_s: Δt [s]; default from the rollout's metadata.
    """
    dt = control_dt_s(rollout.metadata) if dt_s is None else dt_s
    v = pl.col("translation_mm_s")
    measured = ~pl.col("sim_error")
    withdrawing = pl.col("withdrawing")
    previous = withdrawing.shift(1, fill_value=False).over("episode")
    return (
        rollout.steps.sort("episode", "step")
        .with_columns(
            tip_step_mm=((pl.col("tip_x_mm") - pl.col("tip_x_mm").shift(1).over("episode")) ** 2
                         + (pl.col("tip_y_mm") - pl.col("tip_y_mm").shift(1).over("episode")) ** 2).sqrt(),
        )
        .filter(pl.col("step") >= 1)
        .with_columns(
            sim_error=pl.col("sim_error").fill_null(False),
        )
        .with_columns(
            contact_force_mN=pl.when(measured).then(pl.col("contact_force_uN") / 1000.0),
            peak_contact_force_mN=pl.when(measured).then(pl.col("peak_contact_force_uN") / 1000.0),
            withdrawing=(v <= -WITHDRAWAL_MIN_SPEED_MM_S).fill_null(False),
            forward_motion_all_pushes=pl.when(v > 0).then(pl.col("tip_step_mm") / (v * dt)),
            forward_motion=pl.when(v >= FORWARD_MIN_SPEED_MM_S).then(pl.col("tip_step_mm") / (v * dt)),
        )
        .with_columns(
            withdrawal=pl.when(withdrawing).then((withdrawing & ~previous).cum_sum().over("episode")),
        )
        .select("episode", "step", "translation_mm_s", "sim_error", "contact_force_mN", "peak_contact_force_mN",
                "centerline_distance_mm", "tip_step_mm", "withdrawing", "withdrawal", "forward_motion_all_pushes",
                "forward_motion")
    )


def withdrawals(steps: pl.DataFrame, dt_s: float) -> pl.DataFrame:
    """One row per withdrawal: ``episode``, ``withdrawal`` (1..), ``steps`` and ``distance_mm``.

    :param steps: :func:`step_criteria`'s table.
    :param dt_s: Δt [s].
    """
    return (
        steps.filter(pl.col("withdrawing"))
        .group_by("episode", "withdrawal", maintain_order=True)
        .agg(steps=pl.len(), distance_mm=(pl.col("translation_mm_s").abs() * dt_s).sum())
    )


def episode_criteria(rollout: Rollout, steps: pl.DataFrame | None = None, dt_s: float | None = None) -> pl.DataFrame:
    """One row per episode of the rollout: ``episode``, ``seed`` (the env seed of its reset, which pairs
    episodes across logs), ``success``, ``steps`` and the per-episode criteria (:data:`EPISODE_KEYS`).

    :param rollout: the rollout.
    :param steps: :func:`step_criteria` of the rollout (computed if not given).
    :param dt_s: Δt [s]; default from the rollout's metadata.
    """
    dt = control_dt_s(rollout.metadata) if dt_s is None else dt_s
    steps = step_criteria(rollout, dt) if steps is None else steps
    per_episode = steps.group_by("episode").agg(
        mean_contact_force_mN=pl.col("contact_force_mN").mean(),
        max_contact_force_mN=pl.col("contact_force_mN").max(),
        peak_contact_force_mN=pl.col("peak_contact_force_mN").max(),
        tip_path_length_mm=pl.col("tip_step_mm").sum(),
        std_translation_mm_s=pl.col("translation_mm_s").std(ddof=0),
        n_withdrawals=(pl.col("withdrawal").max().fill_null(0)).cast(pl.Float64),
    )
    optimal = pl.col("optimal_pathlength_mm")
    return (
        rollout.episodes.select("episode", "seed", "success", "steps", "optimal_pathlength_mm")
        .join(per_episode, on="episode", how="left")
        .sort("episode")
        .with_columns(
            # An episode without control steps (T = 0) moved nowhere and withdrew never.
            tip_path_length_mm=pl.col("tip_path_length_mm").fill_null(0.0),
            n_withdrawals=pl.col("n_withdrawals").fill_null(0.0),
            navigation_time_s=pl.col("steps").cast(pl.Float64) * dt,
        )
        .with_columns(path_length_ratio=pl.when(optimal > 0).then(pl.col("tip_path_length_mm") / optimal))
        .select("episode", "seed", "success", "steps", *EPISODE_KEYS)
    )


# ---------------------------------------------------------------------------------------------- statistics
def wilson_interval(successes: int, n: int, z: float = Z_95) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion ``successes / n`` (default 95%)."""
    if n <= 0:
        raise ValueError("a proportion needs at least one trial")
    p = successes / n
    denominator = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / denominator
    half = z / denominator * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    # At p = 0 or 1 a bound is exactly 0 or 1; rounding would leave it a hair off.
    lo = 0.0 if successes == 0 else max(0.0, centre - half)
    hi = 1.0 if successes == n else min(1.0, centre + half)
    return lo, hi


def _float(x: Any) -> float | None:
    return None if x is None or not math.isfinite(float(x)) else float(x)


def summarise(values: pl.Series, key: str) -> dict[str, Any]:
    """Mean, spread, 95% CI of the mean (normal approximation) and count of ``values`` (nulls skipped).

    :returns: ``{key: mean, key_std: std (ddof=1), key_ci95: [lo, hi], key_n: n}``; None where undefined.
    """
    values = values.cast(pl.Float64).fill_nan(None).drop_nulls()
    n = values.len()
    mean = _float(values.mean()) if n else None
    std = _float(values.std(ddof=1)) if n >= 2 else None
    ci = None
    if mean is not None and std is not None:
        half = Z_95 * std / math.sqrt(n)
        ci = [mean - half, mean + half]
    return {key: mean, f"{key}_std": std, f"{key}_ci95": ci, f"{key}_n": n}


def summarise_median(values: pl.Series, key: str) -> dict[str, Any]:
    """Median and count of ``values`` (nulls skipped): ``{key: median, key_n: n}``; None if there are none."""
    values = values.cast(pl.Float64).fill_nan(None).drop_nulls()
    n = values.len()
    return {key: _float(values.median()) if n else None, f"{key}_n": n}


def _summary(episodes: pl.DataFrame, steps: pl.DataFrame, dt_s: float) -> dict[str, Any]:
    """The criteria of the given episodes (and their steps), every key of :data:`CRITERIA`."""
    n = episodes.height
    successes = int(episodes["success"].sum())
    out: dict[str, Any] = {"episodes": n}
    out["success_rate"] = successes / n if n else None
    out["success_rate_ci95"] = list(wilson_interval(successes, n)) if n else None
    pooled = {
        "withdrawal_distance_mm": withdrawals(steps, dt_s)["distance_mm"],
        "forward_motion_all_pushes": steps["forward_motion_all_pushes"],
        "forward_motion": steps["forward_motion"],
        "forward_motion_median": steps["forward_motion_all_pushes"],
        "centerline_distance_mm": steps["centerline_distance_mm"],
    }
    for criterion in CRITERIA[1:]:
        values = pooled[criterion.key] if criterion.pooled else episodes[criterion.key]
        out.update((summarise_median if criterion.median else summarise)(values, criterion.key))
    out["sim_error_steps"] = int(steps["sim_error"].sum())
    out["sim_error_episodes"] = int(steps.filter(pl.col("sim_error"))["episode"].n_unique())
    return out


def criteria_and_episodes(rollout: Rollout) -> tuple[dict[str, Any], pl.DataFrame]:
    """:func:`compute_criteria`'s dict and the per-episode table it averaged (:func:`episode_criteria`).

    :raises ConfigError: the rollout has no episodes.
    """
    if rollout.episodes.height == 0:
        raise ConfigError("rollout log has no episodes")
    dt = control_dt_s(rollout.metadata)
    steps = step_criteria(rollout, dt)
    episodes = episode_criteria(rollout, steps, dt)
    succeeded = episodes.filter(pl.col("success"))
    result = _summary(episodes, steps, dt)
    result["control_dt_s"] = dt
    succeeded_steps = steps.filter(pl.col("episode").is_in(succeeded["episode"].to_list()))
    result["successful"] = _summary(succeeded, succeeded_steps, dt)
    return result, episodes


def compute_criteria(rollout: Rollout) -> dict[str, Any]:
    """Every criterion of one rollout log, over all episodes and (under ``successful``) the successful ones.

    Top-level values are plain floats (or None where undefined), so ``dvc metrics diff`` shows them; see
    the module docstring for the definitions and the ``_std``, ``_ci95`` and ``_n`` keys.

    :raises ConfigError: the rollout has no episodes.
    """
    return criteria_and_episodes(rollout)[0]


def criteria_json(named_rollouts: Mapping[str, Rollout]) -> dict[str, dict[str, Any]]:
    """``{name: compute_criteria(rollout)}`` in the given order (the ``reports/criteria.json`` content)."""
    return {name: compute_criteria(rollout) for name, rollout in named_rollouts.items()}


def read_logs(logs: Mapping[str, str | Path]) -> dict[str, Rollout]:
    """Read every named log; an unreadable or empty log raises a ConfigError naming its file."""
    rollouts = {}
    for name, path in logs.items():
        rollout = read_rollout(path)
        if rollout.episodes.height == 0:
            raise ConfigError(f"{path}: rollout log has no episodes")
        rollouts[name] = rollout
    return rollouts


def _rounded(value: Any, digits: int) -> Any:
    if isinstance(value, float):
        return round(value, digits)
    if isinstance(value, list):
        return [_rounded(v, digits) for v in value]
    if isinstance(value, dict):
        return {k: _rounded(v, digits) for k, v in value.items()}
    return value


def dumps_criteria(criteria: Mapping[str, Any], digits: int = 6) -> str:
    """The criteria as deterministic JSON text, floats rounded to ``digits`` decimals (readable diffs)."""
    return json.dumps(_rounded(dict(criteria), digits), indent=2) + "\n"


__all__ = [
    "COUNT_KEYS",
    "CRITERIA",
    "Criterion",
    "DEFAULT_CONTROL_DT_S",
    "EPISODE_KEYS",
    "FORWARD_MIN_SPEED_MM_S",
    "WITHDRAWAL_MIN_SPEED_MM_S",
    "compute_criteria",
    "control_dt_s",
    "criteria_and_episodes",
    "criteria_json",
    "dumps_criteria",
    "episode_criteria",
    "read_logs",
    "step_criteria",
    "summarise",
    "summarise_median",
    "wilson_interval",
    "withdrawals",
]
