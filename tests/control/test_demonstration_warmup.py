"""The heuristic warm-up (``sac.demonstration_fraction``): which episodes it drives, what enters the buffer."""

from __future__ import annotations

import numpy as np
import pytest

from guidewire.config import ConfigError
from guidewire.control.training import make_sac, make_training_env, training_class
from guidewire.env.heuristic import HeuristicController
from guidewire.geometry import build_arch
from helpers import small_params

WARMUP_STEPS = 500
SEED = 3


def _params(fraction: float):
    return small_params(sac={"learning_starts": WARMUP_STEPS, "demonstration_fraction": fraction})


def _warmup_episodes(fraction: float, controller: str = "quality"):
    """The warm-up's episodes as (actions, rewards) from the replay buffer, in order, and the model."""
    params = _params(fraction)
    arch = build_arch(params.geometry)
    model = make_sac(make_training_env(params, controller, arch), params, seed=SEED)
    model.learn(WARMUP_STEPS)
    buffer, n = model.replay_buffer, model.replay_buffer.pos
    ends = np.flatnonzero(buffer.dones[:n, 0]) + 1  # terminations and time limits alike
    starts = np.concatenate([[0], ends[:-1]])
    episodes = [(buffer.actions[a:b, 0], buffer.rewards[a:b, 0]) for a, b in zip(starts, ends)]
    return episodes, model, params, arch


def _heuristic_replay(params, arch, controller: str, n_episodes: int) -> list[np.ndarray]:
    """The heuristic's actions on the training env's episodes: first reset seeded as SB3 seeds it."""
    env = make_training_env(params, controller, arch)
    episodes = []
    for k in range(n_episodes):
        env.reset(seed=SEED if k == 0 else None)
        heuristic, actions, done = HeuristicController(env.unwrapped), [], False
        while not done:
            action = heuristic.act()
            actions.append(action)
            _, _, terminated, truncated, _ = env.step(action)
            done = terminated or truncated
        episodes.append(np.array(actions))
    return episodes


def test_every_warmup_episode_at_fraction_one_is_the_heuristic_and_reaches_the_target():
    episodes, model, params, arch = _warmup_episodes(1.0)
    assert type(model).__name__ == "DemonstratedLeanSAC"
    assert len(episodes) >= 4  # heuristic episodes last about 60 of the 200 allowed steps
    for (actions, _), replayed in zip(episodes, _heuristic_replay(params, arch, "quality", len(episodes))):
        np.testing.assert_array_equal(actions, replayed)
    # The success bonus (1.0, less the step and force terms) ends every demonstration.
    assert all(rewards[-1] > 0.9 for _, rewards in episodes)


def test_at_fraction_one_half_every_second_episode_is_demonstrated():
    episodes, *_ = _warmup_episodes(0.5, controller="baseline")
    assert len(episodes) >= 3
    heuristic_actions = {(1.0, 0.0), (0.25, 1.0), (0.25, -1.0), (-1.0, 1.0), (-1.0, -1.0)}
    for k, (actions, rewards) in enumerate(episodes):
        scripted = {tuple(float(x) for x in a) for a in actions} <= heuristic_actions
        if k % 2 == 1:
            assert scripted and rewards[-1] > 0.9, k
        else:  # uniform random actions: continuous values, no two steps alike
            assert not scripted and len({tuple(a) for a in actions}) == len(actions), k


def test_zero_fraction_trains_sac_without_demonstrations():
    params = _params(0.0)
    assert training_class("sac", 0.0).__name__ == "LeanSAC"
    model = make_sac(make_training_env(params, "baseline", build_arch(params.geometry)), params, seed=SEED)
    assert type(model).__name__ == "LeanSAC"


def test_a_fraction_outside_zero_to_one_is_refused_by_name():
    with pytest.raises(ConfigError, match="demonstration_fraction"):
        _params(1.5)
