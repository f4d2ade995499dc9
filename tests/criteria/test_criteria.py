"""The criteria against hand-computed numbers on synthetic logs written with the real MCAP writer, and
on a short real rollout of the env against the same criteria recomputed independently with numpy."""

from __future__ import annotations

import json
import math
from pathlib import Path

import gymnasium as gym
import numpy as np
import polars as pl
import pytest

import guidewire
from helpers import ROOT
from guidewire.config import ConfigError
from guidewire.criteria import (
    CRITERIA,
    DEFAULT_CONTROL_DT_S,
    EPISODE_KEYS,
    FORWARD_MIN_SPEED_MM_S,
    WITHDRAWAL_MIN_SPEED_MM_S,
    compute_criteria,
    criteria_and_episodes,
    criteria_json,
    dumps_criteria,
    episode_criteria,
    read_logs,
    step_criteria,
    wilson_interval,
    withdrawals,
)
from guidewire.env.heuristic import BACKUP_STEPS, heuristic_policy
from guidewire.geometry import Arch
from guidewire.recording import (
    EpisodeRecord,
    McapRolloutWriter,
    Rollout,
    RolloutRecorder,
    read_rollout,
    rollout_episodes,
)
from guidewire.recording.schema import episodes_frame, steps_frame
from synthetic_logs import (
    DT_S,
    Episode,
    blown_up_episode,
    creeping_push_episode,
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
    assert table["seed"].to_list() == [0, 1, 2]  # the env seed of each reset: pairs episodes across logs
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


def test_criteria_and_the_episodes_they_average(rollout: Rollout, criteria: dict) -> None:
    together, table = criteria_and_episodes(rollout)
    assert together == criteria and table.equals(episode_criteria(rollout))
    assert table["success"].mean() == pytest.approx(criteria["success_rate"])
    for key in EPISODE_KEYS:
        assert table[key].mean() == pytest.approx(criteria[key]), key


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


def test_forward_motion_variants_by_hand(criteria: dict) -> None:
    # Every push: the six of the cut plus episode 0's 3 mm/s push at step 8, whose tip did not move (0).
    all_pushes = [1.0, 1.5, 0.0, 1.0, 1.0, 1.0, 1.0]
    assert criteria["forward_motion_all_pushes"] == pytest.approx(6.5 / 7)
    assert criteria["forward_motion_all_pushes_n"] == 7
    assert criteria["forward_motion_all_pushes_std"] == pytest.approx(np.std(all_pushes, ddof=1))
    assert criteria["forward_motion_median"] == 1.0 and criteria["forward_motion_median_n"] == 7
    assert "forward_motion_median_ci95" not in criteria  # a median has no normal-approximation interval
    assert criteria["forward_motion"] == pytest.approx(6.5 / 6)  # the cut value is unchanged
    ok = criteria["successful"]  # episodes 0 and 2: 1.0, 1.5, 0.0, 1.0
    assert ok["forward_motion_all_pushes"] == pytest.approx(3.5 / 4)
    assert ok["forward_motion_median"] == pytest.approx(1.0)


def test_a_creeping_push_dominates_only_the_plain_mean(tmp_path: Path, arch: Arch) -> None:
    c = compute_criteria(write_and_read(tmp_path / "creep.mcap", arch, [creeping_push_episode()]))
    # 5 / (50 * 0.1) = 1, 1 / (0.1 * 0.1) = 100, 2 / (20 * 0.1) = 1; the stop has no value.
    assert c["forward_motion_all_pushes"] == pytest.approx(102 / 3) and c["forward_motion_all_pushes_n"] == 3
    assert c["forward_motion_median"] == pytest.approx(1.0)
    assert c["forward_motion"] == pytest.approx(1.0) and c["forward_motion_n"] == 2


@pytest.mark.parametrize("logged", [None, 0.0], ids=["null-as-recorded", "zero-in-an-old-log"])
def test_a_blown_up_step_has_no_force_and_is_counted(tmp_path: Path, arch: Arch, logged: float | None) -> None:
    episodes = [blown_up_episode(logged), failed_free_episode()]
    c = compute_criteria(write_and_read(tmp_path / "blown.mcap", arch, episodes))
    assert c["sim_error_steps"] == 1 and c["sim_error_episodes"] == 1
    # Episode 0: the mean of 2, 4 and 6 mN over its three steps with a force, not (2 + 4 + 6 + 0) / 4.
    table = episode_criteria(read_rollout(tmp_path / "blown.mcap"))
    assert table["mean_contact_force_mN"].to_list() == pytest.approx([4.0, 0.0])
    assert table["max_contact_force_mN"].to_list() == pytest.approx([6.0, 0.0])
    assert table["peak_contact_force_mN"].to_list() == pytest.approx([9.0, 0.0])
    assert c["mean_contact_force_mN"] == pytest.approx(2.0) and c["mean_contact_force_mN_n"] == 2
    assert c["navigation_time_s"] == pytest.approx((0.4 + 0.3) / 2)  # the blown-up step still took its time
    assert c["successful"]["sim_error_steps"] == 0 and c["successful"]["sim_error_episodes"] == 0
    clean = compute_criteria(write_and_read(tmp_path / "clean.mcap", arch, [failed_free_episode()]))
    assert clean["sim_error_steps"] == 0 and clean["sim_error_episodes"] == 0


def _blown_up_record(env: gym.Env) -> EpisodeRecord:
    """Three full pushes of the real env, then a fourth step blown up on purpose (NaN velocities)."""
    u = env.unwrapped
    recorder = RolloutRecorder()
    _, info = env.reset(seed=0)
    recorder.start_episode(0, env, info)
    for _ in range(3):
        recorder.record_step(np.array([1.0, 0.0]), *env.step(np.array([1.0, 0.0]))[1:], env)
    for body in u.sim.space.bodies:
        if body.body_type == body.DYNAMIC:
            body.velocity = (math.nan, math.nan)
    _, reward, terminated, truncated, info = env.step(np.array([1.0, 0.0]))
    assert truncated and info["sim_error"] and info["contact_force_uN"] == 0.0  # the env's number for the reward
    recorder.record_step(np.array([1.0, 0.0]), reward, terminated, truncated, info, env)
    return recorder.end_episode()


def _assert_blown_up_step_has_no_force(rollout: Rollout) -> None:
    last = rollout.steps.filter(pl.col("step") == 4).row(0, named=True)
    assert last["sim_error"] and last["contact_force_uN"] is None and last["peak_contact_force_uN"] is None
    assert last["contact_uN"] == []
    assert rollout.steps.filter(pl.col("step").is_between(1, 3))["contact_force_uN"].null_count() == 0
    c = compute_criteria(rollout)
    assert c["sim_error_steps"] == 1 and c["sim_error_episodes"] == 1
    assert episode_criteria(rollout)["mean_contact_force_mN"][0] == pytest.approx(
        rollout.steps.filter(pl.col("step").is_between(1, 3))["contact_force_uN"].mean() / 1000.0)


def test_the_recorder_logs_a_blown_up_step_without_force() -> None:
    """The real env blown up on purpose: the recorder's rows hold null forces and one sim_error step."""
    env = gym.make(guidewire.ENV_ID, params=ROOT / "params.yaml", max_episode_steps=200)
    record = _blown_up_record(env)
    _assert_blown_up_step_has_no_force(Rollout(steps=steps_frame(record.steps),
                                               episodes=episodes_frame([record.episode])))


def test_a_blown_up_episode_round_trips_through_mcap(tmp_path: Path) -> None:
    """The same episode through the MCAP writer and reader (its wire points are null after the blow-up)."""
    env = gym.make(guidewire.ENV_ID, params=ROOT / "params.yaml", max_episode_steps=200)
    u = env.unwrapped
    path = tmp_path / "blown.mcap"
    with McapRolloutWriter(path, arch=u.arch, params=u.params, controller="quality") as log:
        log.write_episode(_blown_up_record(env))
    _assert_blown_up_step_has_no_force(read_rollout(path))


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
def _numpy_criteria(rollout: Rollout, dt: float) -> dict[str, float]:
    """The criteria of a rollout recomputed episode by episode with numpy from the logged columns alone."""
    per_episode: dict[str, list[float]] = {k: [] for k in (
        "mean_contact_force_mN", "max_contact_force_mN", "path_length_ratio", "std_translation_mm_s",
        "n_withdrawals", "navigation_time_s")}
    distances: list[float] = []
    forward_all: list[np.ndarray] = []
    forward_cut: list[np.ndarray] = []
    centerline: list[np.ndarray] = []
    for episode in rollout.episodes.sort("episode").iter_rows(named=True):
        rows = rollout.steps.filter(pl.col("episode") == episode["episode"]).sort("step")
        tip = rows.select("tip_x_mm", "tip_y_mm").to_numpy()
        v = rows["translation_mm_s"].to_numpy()[1:]
        force = rows["contact_force_uN"].to_numpy()[1:] / 1000.0
        tip_step = np.hypot(*np.diff(tip, axis=0).T)
        per_episode["mean_contact_force_mN"].append(float(np.mean(force)))
        per_episode["max_contact_force_mN"].append(float(np.max(force)))
        per_episode["path_length_ratio"].append(tip_step.sum() / episode["optimal_pathlength_mm"])
        per_episode["std_translation_mm_s"].append(float(np.std(v)))
        per_episode["navigation_time_s"].append(len(v) * dt)
        pulling = v <= -WITHDRAWAL_MIN_SPEED_MM_S
        runs = 0
        for k in range(len(v)):
            if pulling[k] and (k == 0 or not pulling[k - 1]):
                runs += 1
                distances.append(0.0)
            if pulling[k]:
                distances[-1] += abs(v[k]) * dt
        per_episode["n_withdrawals"].append(runs)
        forward_all.append(tip_step[v > 0] / (v[v > 0] * dt))
        forward_cut.append(tip_step[v >= FORWARD_MIN_SPEED_MM_S] / (v[v >= FORWARD_MIN_SPEED_MM_S] * dt))
        centerline.append(rows["centerline_distance_mm"].to_numpy()[1:])
    out = {k: float(np.mean(values)) for k, values in per_episode.items()}
    out["withdrawal_distance_mm"] = float(np.mean(distances))
    out["forward_motion_all_pushes"] = float(np.mean(np.concatenate(forward_all)))
    out["forward_motion_median"] = float(np.median(np.concatenate(forward_all)))
    out["forward_motion"] = float(np.mean(np.concatenate(forward_cut)))
    out["centerline_distance_mm"] = float(np.mean(np.concatenate(centerline)))
    out["withdrawals"] = distances  # type: ignore[assignment]
    return out


def test_real_heuristic_rollout_matches_a_numpy_recomputation(tmp_path: Path) -> None:
    env = gym.make(guidewire.ENV_ID, params=ROOT / "params.yaml", max_episode_steps=200)
    u = env.unwrapped
    path = tmp_path / "heuristic.mcap"
    with McapRolloutWriter(path, arch=u.arch, params=u.params, controller="heuristic") as log:
        rollout_episodes(env, heuristic_policy(env), [0, 1], writers=[log], progress=False)
    rollout = read_rollout(path)
    c = compute_criteria(rollout)
    assert c["episodes"] == 2 and c["control_dt_s"] == pytest.approx(1 / 7.5)
    assert c["sim_error_steps"] == 0 and rollout.steps["contact_force_uN"].null_count() == 2  # the step-0 rows
    expected = _numpy_criteria(rollout, c["control_dt_s"])
    for key in PAPER_KEYS[1:] + ("forward_motion_all_pushes", "forward_motion_median"):
        assert c[key] == pytest.approx(expected[key], rel=1e-9), key
    assert c["success_rate"] == rollout.episodes["success"].mean()
    assert c["mean_contact_force_mN"] > 0.0  # the arch is not navigated without touching a wall
    # These seeds do get stuck: the heuristic backs up BACKUP_STEPS full-speed steps at a time, so every
    # withdrawal is 5 * 50 mm/s * (1 / 7.5) s = 33.3 mm, and the count check cannot pass vacuously.
    assert c["n_withdrawals"] >= 1.0 and len(expected["withdrawals"]) == c["withdrawal_distance_mm_n"]
    assert expected["withdrawals"] == pytest.approx([BACKUP_STEPS * 50.0 / 7.5] * len(expected["withdrawals"]))
