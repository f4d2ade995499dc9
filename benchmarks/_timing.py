"""Timers the training benchmarks share: wall time inside ``env.step`` and inside the gradient updates."""

from __future__ import annotations

import time
from typing import Any

import gymnasium as gym


class StepTimer(gym.Wrapper):
    """Accumulates the wall time spent inside ``env.step`` [s]."""

    def __init__(self, env: gym.Env) -> None:
        super().__init__(env)
        self.seconds = 0.0

    def step(self, action):
        start = time.perf_counter()
        out = self.env.step(action)
        self.seconds += time.perf_counter() - start
        return out


class UpdateTimer:
    """Accumulates the wall time an SB3 model spends in ``model.train`` (its gradient updates) [s]."""

    def __init__(self, model: Any) -> None:
        self.seconds = 0.0
        original = model.train

        def timed_train(*args: Any, **kwargs: Any) -> None:
            start = time.perf_counter()
            original(*args, **kwargs)
            self.seconds += time.perf_counter() - start

        model.train = timed_train
