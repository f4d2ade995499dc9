"""Evaluation episodes in lock-step lanes (``guidewire.control.evaluation.run_episodes``) do not depend on
the number of lanes: the same seeds and a deterministic policy give the same summaries for 1, 3 or 16."""

from __future__ import annotations

import numpy as np
import pytest

from guidewire.config import Params
from guidewire.control.evaluation import curve_row, run_episodes
from guidewire.env import AorticArchEnv
from guidewire.geometry import Arch

SEEDS = list(range(10))
MAX_STEPS = 60
LANES = (1, 3, 16)


@pytest.fixture(scope="module")
def wide_target(params: Params) -> Params:
    """A 40 mm success radius: a plain push reaches some targets, after different numbers of steps, so
    lanes finish out of order and are refilled with the next seed while the others run on."""
    return params.model_copy(update={"env": params.env.model_copy(update={"target_threshold_mm": 40.0})})


def fixed_policy(observations: np.ndarray) -> np.ndarray:
    """A fixed function of each observation alone, row by row: mostly pushing, rotating with the state."""
    weights = np.random.default_rng(0).normal(size=(8, 2))
    actions = np.empty((len(observations), 2), dtype=np.float32)
    for row, obs in enumerate(observations):
        actions[row] = [0.6 + 0.4 * np.tanh(obs @ weights[:, 0]), np.tanh(obs @ weights[:, 1])]
    return actions


def _by_lanes(params: Params, arch: Arch, policy) -> dict[int, list]:
    def make_env() -> AorticArchEnv:
        return AorticArchEnv(params=params, controller="quality", arch=arch)

    return {lanes: run_episodes(make_env, policy, SEEDS, MAX_STEPS, lanes=lanes) for lanes in LANES}


def test_summaries_do_not_depend_on_the_number_of_lanes(wide_target: Params, arch: Arch) -> None:
    runs = _by_lanes(wide_target, arch, fixed_policy)
    one = runs[1]
    assert [e.seed for e in one] == SEEDS
    steps = [e.steps for e in one]
    assert any(e.success for e in one) and not all(e.success for e in one)
    assert len(set(steps)) >= 3 and min(steps) < MAX_STEPS  # episodes end at different steps: real refills
    for lanes in LANES[1:]:
        assert runs[lanes] == one, f"lanes={lanes}"  # exact: seed, success, reward, steps, mean force
        assert curve_row(0, runs[lanes]) == curve_row(0, one)



def test_an_sac_policy_gives_the_same_summaries_for_any_number_of_lanes(params: Params, arch: Arch) -> None:
    """The case a batched forward pass gets wrong: an (untrained) SAC policy, whose actions for a batch of
    several observations differ in the last digits from its actions one by one."""
    import torch

    from guidewire.control.training import make_sac, make_training_env

    torch.set_num_threads(1)
    small = params.model_copy(update={"sac": params.sac.model_copy(update={"net_arch": [64, 64],
                                                                          "buffer_size": 1000})})
    model = make_sac(make_training_env(small, "quality", arch), small, seed=0)
    batch = np.random.default_rng(1).uniform(-1, 1, (3, 8)).astype(np.float32)
    one_by_one = np.concatenate([model.predict(batch[i:i + 1], deterministic=True)[0] for i in range(3)])
    together = model.predict(batch, deterministic=True)[0]
    assert np.abs(one_by_one - together).max() < 1e-5  # same up to rounding ...

    def policy(obs: np.ndarray) -> np.ndarray:
        return model.predict(obs, deterministic=True)[0]

    def make_env() -> AorticArchEnv:
        return AorticArchEnv(params=small, controller="quality", arch=arch)

    seeds = SEEDS[:4]
    runs = {lanes: run_episodes(make_env, policy, seeds, 30, lanes=lanes) for lanes in (1, 3)}
    assert runs[3] == runs[1]  # ... and the episodes exactly the same, rewards to the last digit
