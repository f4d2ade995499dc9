"""guidewire/AorticArch-v0 against its documented contract (the class docstring)."""

from __future__ import annotations

import math
import pickle

import gymnasium as gym
import numpy as np
import pytest
import shapely
from gymnasium.utils.env_checker import check_env as gym_check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env

import guidewire
from guidewire.env import AorticArchEnv
from guidewire.rewards import REWARD_TERMS


@pytest.fixture()
def env(params, arch) -> AorticArchEnv:
    return AorticArchEnv(params=params, controller="quality", arch=arch)


def _rollout(env: AorticArchEnv, seed: int, actions: np.ndarray) -> list[np.ndarray]:
    obs, _ = env.reset(seed=seed)
    out = [obs]
    for a in actions:
        obs, *_ = env.step(a)
        out.append(obs)
    return out


def test_registered_with_the_paper_time_limit(params):
    spec = gym.spec(guidewire.ENV_ID)
    assert spec.max_episode_steps == 200
    env = gym.make(guidewire.ENV_ID, params=params)
    assert env.spec.max_episode_steps == 200
    env.reset(seed=0)
    steps, truncated, terminated = 0, False, False
    while not (terminated or truncated):
        _, _, terminated, truncated, _ = env.step(np.array([-1.0, 0.0]))  # pulling back never succeeds
        steps += 1
    assert steps == 200 and truncated and not terminated


def test_passes_gymnasium_and_sb3_checkers(env):
    gym_check_env(env, skip_render_check=True)
    sb3_check_env(env, warn=True)


def test_spaces_match_the_docstring(env):
    assert env.action_space.shape == (2,) and env.observation_space.shape == (8,)
    assert np.all(env.action_space.low == -1) and np.all(env.action_space.high == 1)
    obs, info = env.reset(seed=3)
    assert obs.dtype == np.float32 and env.observation_space.contains(obs)
    np.testing.assert_array_equal(obs[0:2], obs[2:4])  # last tip = current tip after reset
    np.testing.assert_array_equal(obs[4:6], [0.0, 0.0])
    np.testing.assert_allclose(obs[6:8], env.normalise(info["target_mm"]), atol=1e-6)
    action = np.array([0.6, -0.4], dtype=np.float32)
    obs2, *_ , info2 = env.step(action)
    np.testing.assert_allclose(obs2[2:4], obs[0:2])
    np.testing.assert_allclose(obs2[4:6], action)
    np.testing.assert_allclose(obs2[0:2], env.normalise(info2["tip_mm"]), atol=1e-6)
    assert info2["translation_mm_s"] == pytest.approx(0.6 * 50.0)
    assert info2["rotation_rad_s"] == pytest.approx(-0.4 * 1.5)


def test_same_seed_and_actions_give_bitwise_identical_observations(env, params, arch):
    actions = np.random.default_rng(0).uniform(-1, 1, size=(40, 2)).astype(np.float32)
    actions[:, 0] = np.abs(actions[:, 0])  # mostly pushing, so that the wire meets walls
    first = _rollout(env, 11, actions)
    other = AorticArchEnv(params=params, controller="quality", arch=arch)
    second = _rollout(other, 11, actions)
    for a, b in zip(first, second):
        assert a.tobytes() == b.tobytes()


def test_target_drawn_from_the_branch_target_region(env):
    vessels = set()
    for seed in range(30):
        _, info = env.reset(seed=seed)
        closest = env.arch.centerlines.closest(info["target_mm"])
        edge = int(closest.edge[0])
        region = next(r for r in env.arch.target_regions if r.edge == edge)
        assert region.s_min_mm - 1e-6 <= closest.s_mm[0] <= region.s_max_mm + 1e-6
        assert closest.distance_mm[0] < 1e-6
        vessels.add(region.vessel)
    assert len(vessels) >= 4  # uniform along ~240 mm of branches reaches most of them in 30 draws
    a, _ = env.reset(seed=5)
    b, _ = env.reset(seed=5)
    np.testing.assert_array_equal(a, b)


def test_reward_terms_by_name_and_weights(params, arch):
    quality = AorticArchEnv(params=params, controller="quality", arch=arch)
    baseline = AorticArchEnv(params=params, controller="baseline", arch=arch)
    seen_force = False
    for env in (quality, baseline):
        env.reset(seed=2)
        for _ in range(60):
            _, reward, terminated, truncated, info = env.step(np.array([1.0, 0.3]))
            assert reward == pytest.approx(sum(info[k] for k in REWARD_TERMS), abs=1e-12)
            assert info["reward_step"] == -0.005
            if env is quality:
                assert info["reward_force"] == pytest.approx(-4.93e-7 * info["contact_force_uN"])
                assert info["reward_valve"] == (-0.1 if info["valve_contact"] else 0.0)
                seen_force |= info["contact_force_uN"] > 0
            else:
                assert info["reward_force"] == 0.0 and info["reward_valve"] == 0.0
            if terminated or truncated:
                break
    assert seen_force, "pushing 60 steps into the arch should touch a wall"


def test_valve_contact_costs_only_the_quality_controller(params, arch):
    """A straight full push from the insertion point runs round the arch and down the ascending aorta into
    the valve region (its lowest 25 mm) after about 35 steps: the contact must be seen and charged."""
    flags, valve_rewards = {}, {}
    for controller in ("quality", "baseline"):
        env = AorticArchEnv(params=params, controller=controller, arch=arch)
        env.reset(seed=0)
        flags[controller], valve_rewards[controller] = [], []
        for _ in range(45):
            _, _, terminated, truncated, info = env.step(np.array([1.0, 0.0]))
            flags[controller].append(info["valve_contact"])
            valve_rewards[controller].append(info["reward_valve"])
            assert not (terminated or truncated)
        tip = info["tip_mm"]
        assert shapely.contains_xy(shapely.Polygon(arch.valve_polygon).buffer(5.0), tip[0], tip[1])
    assert flags["quality"] == flags["baseline"]  # the physics does not depend on the reward
    touching = flags["quality"]
    assert sum(touching) >= 5 and not any(touching[:20])  # it takes the arch first: no contact near the start
    assert valve_rewards["quality"] == [-0.1 if f else 0.0 for f in touching]
    assert valve_rewards["baseline"] == [0.0] * len(touching)


def test_pathlength_reward_is_the_change_of_path_length(env):
    _, info = env.reset(seed=4)
    before = info["pathlength_mm"]
    _, _, _, _, info = env.step(np.array([1.0, 0.0]))
    delta = info["pathlength_mm"] - before
    assert delta < -3.0  # pushed up the descending aorta toward a branch target: closer
    assert info["reward_pathlength"] == pytest.approx(-0.001 * delta)
    expected = env.arch.centerlines.path_length(info["tip_mm"], info["target_mm"])
    assert info["pathlength_mm"] == pytest.approx(expected)


def test_success_terminates_with_the_target_reward(env):
    _, info = env.reset(seed=0)
    near_tip = info["tip_mm"] + np.array([0.0, 3.0])
    _, info = env.reset(seed=0, options={"target_mm": near_tip})
    _, reward, terminated, truncated, info = env.step(np.array([0.0, 0.0]))
    assert terminated and not truncated and info["is_success"]
    assert info["reward_target"] == 1.0
    assert np.linalg.norm(info["tip_mm"] - near_tip) < 5.0


def test_info_carries_the_documented_keys(env):
    _, info = env.reset(seed=1)
    keys = {"is_success", "tip_mm", "target_mm", "contact_force_uN", "valve_contact", "pathlength_mm",
            "centerline_distance_mm", "inserted_length_mm", "sim_error"}
    assert keys <= set(info)
    _, _, _, _, info = env.step(env.action_space.sample())
    assert keys | set(REWARD_TERMS) <= set(info)
    assert info["centerline_distance_mm"] == pytest.approx(float(env.arch.centerlines.distance(info["tip_mm"])[0]))


def test_numerical_blow_up_truncates_with_sim_error(env):
    env.reset(seed=0)
    for body in env.sim.space.bodies:
        if body.body_type == body.DYNAMIC:
            body.velocity = (math.nan, math.nan)
    obs, reward, terminated, truncated, info = env.step(np.array([1.0, 0.0]))
    assert truncated and not terminated and info["sim_error"]
    assert np.all(np.isfinite(obs)) and math.isfinite(reward)


def test_pickles_and_resets_like_the_original(env):
    env.reset(seed=9)
    clone = pickle.loads(pickle.dumps(env))
    a, _ = env.reset(seed=21)
    b, _ = clone.reset(seed=21)
    assert a.tobytes() == b.tobytes()
    step_a = env.step(np.array([0.5, 0.5]))[0]
    step_b = clone.step(np.array([0.5, 0.5]))[0]
    assert step_a.tobytes() == step_b.tobytes()
