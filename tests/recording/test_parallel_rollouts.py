"""Parallel evaluation rollouts: the same episodes as one process, and a dead worker is an error, not a hang."""

from __future__ import annotations

import os
from concurrent.futures.process import BrokenProcessPool

import gymnasium as gym
import numpy as np
import pytest
import torch
from polars.testing import assert_frame_equal

import guidewire
from helpers import ROOT
from guidewire.recording.parallel import rollout_episodes_parallel
from guidewire.recording.rollout import rollout_episodes

MAX_STEPS = 12
SEEDS = list(range(10))  # a chunk of CHUNK_EPISODES (8) and one of 2: both workers get work


def _env() -> gym.Env:
    return gym.make(guidewire.ENV_ID, params=ROOT / "params.yaml", max_episode_steps=MAX_STEPS)


def _push(obs: np.ndarray) -> np.ndarray:
    return np.array([0.8, 0.5 * np.sign(obs[6] - obs[0])], dtype=np.float32)


def _dies_on_first_step(obs: np.ndarray) -> np.ndarray:
    os._exit(3)  # as a worker killed by the kernel: no exception, no result


def pushing() -> tuple[gym.Env, object]:
    return _env(), _push


def dying() -> tuple[gym.Env, object]:
    return _env(), _dies_on_first_step


def failing_setup() -> tuple[gym.Env, object]:
    raise OSError("model file unreadable")


BUILT_IN: list[int] = []  # pids of the processes that ran ``recorded`` (a worker's list is its own)


def recorded() -> tuple[gym.Env, object]:
    BUILT_IN.append(os.getpid())
    return pushing()


def test_two_workers_give_the_episodes_of_one_process() -> None:
    parallel = rollout_episodes_parallel(pushing, SEEDS, workers=2, progress=False)
    env, policy = pushing()
    sequential = rollout_episodes(env, policy, SEEDS, progress=False).episodes
    assert parallel["seed"].to_list() == SEEDS
    assert parallel["episode"].to_list() == list(range(len(SEEDS)))
    assert_frame_equal(parallel, sequential)


@pytest.mark.parametrize("factory", [dying, failing_setup], ids=["worker dies", "worker set-up fails"])
def test_a_lost_worker_ends_the_evaluation_with_an_error(factory) -> None:
    with pytest.raises(BrokenProcessPool):
        rollout_episodes_parallel(factory, SEEDS, workers=2, progress=False)


@pytest.mark.parametrize("workers, seeds", [(1, SEEDS), (2, SEEDS[:8])], ids=["one worker", "one chunk"])
def test_one_worker_or_one_chunk_runs_here_with_the_same_episodes(workers, seeds) -> None:
    threads = torch.get_num_threads()
    BUILT_IN.clear()
    here = rollout_episodes_parallel(recorded, seeds, workers=workers, progress=False)
    assert BUILT_IN == [os.getpid()]  # no process was started
    assert torch.get_num_threads() == threads  # the worker set-up (one thread) is undone
    env, policy = pushing()
    assert_frame_equal(here, rollout_episodes(env, policy, seeds, progress=False).episodes)
