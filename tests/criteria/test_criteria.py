"""The criteria against hand-computed numbers on synthetic logs written with the real MCAP writer, and
plausibility on a short real rollout of the env."""

from __future__ import annotations

import json
import math
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import guidewire
from helpers import ROOT
from guidewire.config import ConfigError
from guidewire.criteria import (
    CRITERIA,
    DEFAULT_CONTROL_DT_S,
    compute_criteria,
    criteria_json,
    dumps_criteria,
    episode_criteria,
    read_logs,
    step_criteria,
    wilson_interval,
    withdrawals,
)
from guidewire.env.heuristic import HeuristicController
from guidewire.geometry import Arch
from guidewire.recording import McapRolloutWriter, Rollout, read_rollout, rollout_episodes
from synthetic_logs import (
    DT_S,
    Episode,
    failed_free_episode,
    one_step_episode,
    three_episodes,
    withdrawing_episode,
    write_and_read,
    write_log,
)

PAPER_KEYS = ("success_rate", "mean_contact_force_mN", "max_contact_force_mN", "path_length_ratio",
              "std_translation_mm_s", "n_withdrawals", "withdrawal_distance_mm", "navigation_time_s",
              "forward_motion", "centerline_distance_mm")


@pytest.fixture(scope="module")
def rollout(tmp_path_factory: pytest.TempPathFactory, arch: Arch) -> Rollout:
    return write_and_read(tmp_path_factory.mktemp("logs") / "three.mcap", arch, three_episodes())


@pytest.fixture(scope="module")
def criteria(rollout: Rollout) -> dict:
    return compute_criteria(rollout)


# ---------------------------------------------------------------------------------------------- per step / episode
def test_withdrawals_are_maximal_runs_of_pulls(rollout: Rollout) -> None:
    runs = withdrawals(step_criteria(rollout), DT_S)
    # Episode 0: steps 3-4 (10 + 20 mm/s) and step 7 (5 mm/s); the -0.4 mm/s jitter and the stop are none.
    # Episode 1 never pulls; episode 2 is one full-speed pull.
    assert runs.select("episode", "withdrawal", "steps").rows() == [(0, 1, 2), (0, 2, 1), (2, 1, 1)]
    assert runs["distance_mm"].to_list() == pytest.approx([3.0, 0.5, 5.0])


def test_forward_motion_only_for_pushes_of_at_least_5_mm_s(rollout: Rollout) -> None:
    steps = step_criteria(rollout)
    values = steps.filter(steps["forward_motion"].is_not_null())
    # 10 mm/s moving 1 mm, 20 mm/s moving 3 mm, exactly 5 mm/s moving 0.5 mm; three free 50 mm/s pushes.
    assert values.select("episode", "step").rows() == [(0, 1), (0, 2), (0, 9), (1, 1), (1, 2), (1, 3)]
    assert values["forward_motion"].to_list() == pytest.approx([1.0, 1.5, 1.0, 1.0, 1.0, 1.0])


def test_episode_values_by_hand(rollout: Rollout) -> None:
    table = episode_criteria(rollout)
    assert table["episode"].to_list() == [0, 1, 2]
    assert table["success"].to_list() == [True, False, True]
    assert table["steps"].to_list() == [9, 3, 1]
    assert table["mean_contact_force_mN"].to_list() == pytest.approx([12.0 / 9, 0.0, 0.5])
    assert table["max_contact_force_mN"].to_list() == pytest.approx([4.0, 0.0, 0.5])
    assert table["peak_contact_force_mN"].to_list() == pytest.approx([6.0, 0.0, 0.75])
    # Tip path 1 + 3 + 1 + 2 + 0 + 0 + 5 + 0 + 0.5, from the step-0 tip on; 15 mm; 4 mm.
    assert table["tip_path_length_mm"].to_list() == pytest.approx([12.5, 15.0, 4.0])
    assert table["path_length_ratio"].to_list() == pytest.approx([1.25, 0.5, 0.5])
    v0 = withdrawing_episode().translation_mm_s
    assert table["std_translation_mm_s"].to_list() == pytest.approx([np.std(v0), 0.0, 0.0])
    assert table["n_withdrawals"].to_list() == [2.0, 0.0, 1.0]
    assert table["navigation_time_s"].to_list() == pytest.approx([0.9, 0.3, 0.1])


# ---------------------------------------------------------------------------------------------- aggregates
def test_aggregates_over_all_episodes(criteria: dict) -> None:
    assert criteria["episodes"] == 3
    assert criteria["control_dt_s"] == DT_S
    assert criteria["success_rate"] == pytest.approx(2 / 3)
    assert criteria["mean_contact_force_mN"] == pytest.approx((12.0 / 9 + 0.0 + 0.5) / 3)
    assert criteria["max_contact_force_mN"] == pytest.approx((4.0 + 0.0 + 0.5) / 3)
    assert criteria["path_length_ratio"] == pytest.approx(0.75)
    assert criteria["n_withdrawals"] == pytest.approx(1.0)
    assert criteria["navigation_time_s"] == pytest.approx(1.3 / 3)
    # Pooled: the mean over all values, not of the episode means.
    assert criteria["withdrawal_distance_mm"] == pytest.approx(8.5 / 3)
    assert criteria["withdrawal_distance_mm_n"] == 3
    assert criteria["forward_motion"] == pytest.approx(6.5 / 6)
    assert criteria["forward_motion_n"] == 6
    centerline = [1, 1, 2, 2, 3, 3, 0, 0, 1] + [2, 2, 2] + [4]  # steps 1..T only
    assert criteria["centerline_distance_mm"] == pytest.approx(np.mean(centerline))
    assert criteria["centerline_distance_mm_n"] == 13


def test_successful_episodes_only(criteria: dict) -> None:
    ok = criteria["successful"]
    assert ok["episodes"] == 2 and ok["success_rate"] == 1.0
    assert ok["n_withdrawals"] == pytest.approx(1.5)
    assert ok["withdrawal_distance_mm"] == pytest.approx(8.5 / 3)
    assert ok["forward_motion"] == pytest.approx(3.5 / 3)
    assert ok["centerline_distance_mm"] == pytest.approx(17 / 10)
    assert ok["path_length_ratio"] == pytest.approx((1.25 + 0.5) / 2)


def test_spreads_and_intervals(criteria: dict) -> None:
    lo, hi = criteria["success_rate_ci95"]
    assert (lo, hi) == pytest.approx((0.2077, 0.9385), abs=1e-4)  # Wilson interval of 2/3
    ratios = [1.25, 0.5, 0.5]
    assert criteria["path_length_ratio_std"] == pytest.approx(np.std(ratios, ddof=1))
    half = 1.959963984540054 * np.std(ratios, ddof=1) / math.sqrt(3)
    assert criteria["path_length_ratio_ci95"] == pytest.approx([0.75 - half, 0.75 + half])
    assert criteria["forward_motion_std"] == pytest.approx(np.std([1, 1.5, 1, 1, 1, 1], ddof=1))


def test_wilson_interval_edges() -> None:
    assert wilson_interval(0, 10)[0] == 0.0 and wilson_interval(10, 10)[1] == 1.0
    lo, hi = wilson_interval(963, 1000)
    assert lo < 0.963 < hi and hi - lo == pytest.approx(0.0235, abs=1e-3)
    with pytest.raises(ValueError):
        wilson_interval(0, 0)


def test_keys_are_flat_numbers_for_dvc(criteria: dict) -> None:
    for key in PAPER_KEYS:
        assert isinstance(criteria[key], float), key
        assert f"{key}_ci95" in criteria
    assert {c.key for c in CRITERIA} >= set(PAPER_KEYS)
    assert isinstance(criteria["successful"], dict)
    assert json.loads(dumps_criteria(criteria))["episodes"] == 3


# ---------------------------------------------------------------------------------------------- edge cases
def test_one_step_episode_alone(tmp_path: Path, arch: Arch) -> None:
    c = compute_criteria(write_and_read(tmp_path / "one.mcap", arch, [one_step_episode()]))
    assert c["episodes"] == 1 and c["success_rate"] == 1.0
    assert c["std_translation_mm_s"] == 0.0
    assert c["n_withdrawals"] == 1.0 and c["withdrawal_distance_mm"] == pytest.approx(5.0)
    assert c["forward_motion"] is None and c["forward_motion_n"] == 0  # no push at all
    assert c["mean_contact_force_mN_std"] is None and c["mean_contact_force_mN_ci95"] is None  # one value


def test_failed_episode_without_withdrawal(tmp_path: Path, arch: Arch) -> None:
    c = compute_criteria(write_and_read(tmp_path / "failed.mcap", arch, [failed_free_episode()]))
    assert c["success_rate"] == 0.0 and c["success_rate_ci95"][0] == 0.0
    assert c["n_withdrawals"] == 0.0
    assert c["withdrawal_distance_mm"] is None and c["withdrawal_distance_mm_n"] == 0
    assert c["forward_motion"] == pytest.approx(1.0)
    assert c["successful"]["episodes"] == 0 and c["successful"]["mean_contact_force_mN"] is None
    assert json.loads(dumps_criteria(c))["withdrawal_distance_mm"] is None  # JSON null, not NaN


def test_null_translation_of_a_blown_up_step_is_skipped(tmp_path: Path, arch: Arch) -> None:
    ep = Episode(tips=[(0, 0), (0, 5), (0, 5)], translation_mm_s=[50.0, None], force_uN=[0.0, 0.0],
                 success=False, optimal_pathlength_mm=10.0)
    c = compute_criteria(write_and_read(tmp_path / "blown.mcap", arch, [ep]))
    assert c["forward_motion_n"] == 1 and c["std_translation_mm_s"] == 0.0 and c["n_withdrawals"] == 0.0


def test_default_control_step_without_params(tmp_path: Path, arch: Arch) -> None:
    c = compute_criteria(write_and_read(tmp_path / "nodt.mcap", arch, [failed_free_episode()], dt_s=None))
    assert c["control_dt_s"] == DEFAULT_CONTROL_DT_S
    assert c["navigation_time_s"] == pytest.approx(3 / 7.5)
    assert c["forward_motion"] == pytest.approx(5.0 / (50.0 / 7.5))


def test_empty_log_is_a_clear_error(tmp_path: Path, arch: Arch) -> None:
    path = write_log(tmp_path / "empty.mcap", arch, [])
    with pytest.raises(ConfigError, match="no episodes"):
        compute_criteria(read_rollout(path))
    with pytest.raises(ConfigError, match=f"{path}: rollout log has no episodes"):
        read_logs({"empty": path})


def test_criteria_json_keeps_the_order(rollout: Rollout) -> None:
    out = criteria_json({"quality": rollout, "baseline": rollout})
    assert list(out) == ["quality", "baseline"]
    assert out["quality"] == out["baseline"]


# ---------------------------------------------------------------------------------------------- real env
class ReplanOnReset(gym.Wrapper):
    """Gives the scripted controller a fresh route to every episode's target."""

    def reset(self, **kwargs):
        result = self.env.reset(**kwargs)
        self.controller = HeuristicController(self.env.unwrapped)
        return result


def test_real_heuristic_rollout_is_plausible(tmp_path: Path) -> None:
    env = ReplanOnReset(gym.make(guidewire.ENV_ID, params=ROOT / "params.yaml", max_episode_steps=200))
    u = env.unwrapped
    path = tmp_path / "heuristic.mcap"
    with McapRolloutWriter(path, arch=u.arch, params=u.params, controller="heuristic") as log:
        rollout_episodes(env, lambda obs: env.controller.act(), [0, 1], writers=[log], progress=False)
    c = compute_criteria(read_rollout(path))
    assert c["episodes"] == 2 and c["control_dt_s"] == pytest.approx(1 / 7.5)
    for key in PAPER_KEYS:
        assert c[key] is not None and math.isfinite(c[key]), key
    assert 0.5 < c["forward_motion"] < 1.6  # the tip mostly follows the base
    assert c["path_length_ratio"] > 0.8  # the tip cannot beat the centerline path by much
    assert 0.0 < c["mean_contact_force_mN"] <= c["max_contact_force_mN"] <= c["peak_contact_force_mN"]
    assert 0.0 <= c["centerline_distance_mm"] < 9.0  # inside the aorta's 18 mm lumen
    assert 0.0 < c["navigation_time_s"] <= 200 / 7.5
    # The heuristic backs up for 5 full-speed steps at a time: each withdrawal is 5 * 50 / 7.5 mm.
    if c["n_withdrawals"] > 0:
        assert c["withdrawal_distance_mm"] == pytest.approx(5 * 50 / 7.5, rel=0.05)
