"""The scripted heuristic controller reaches targets in the branches (it proves they are reachable)."""

from __future__ import annotations

import gymnasium as gym

import guidewire
from guidewire.env.heuristic import heuristic_policy
from guidewire.recording import rollout_episodes


def test_heuristic_reaches_its_targets(params, arch):
    env = gym.make(guidewire.ENV_ID, params=params, arch=arch)
    episodes = rollout_episodes(env, heuristic_policy(env), seeds=range(12), progress=False).episodes
    vessels = {arch.centerlines.edges[int(arch.centerlines.closest((x, y)).edge[0])].vessel
               for x, y in episodes.select("target_x_mm", "target_y_mm").rows()}
    assert len(vessels) >= 4  # the targets spread over most branches
    assert episodes["success"].sum() >= 11
    assert not episodes["sim_error"].any()
    # Successful episodes end well before the time limit.
    assert episodes.filter(episodes["success"])["steps"].max() < 200
