"""Logging cost per control step (MCAP, rerun) beside the simulation's cost per step.

Runs a few full-length episodes of ``guidewire/AorticArch-v0`` with a seeded random pushing policy,
then writes the recorded episodes with each writer, and prints one JSON object (times in µs per step):

    python benchmarks/logging_cost.py [--episodes 3] [--steps 200]

``env_step_us`` is ``env.step`` alone; ``recorder_us`` is collecting the rows
(:class:`~guidewire.recording.rollout.RolloutRecorder`); ``mcap_us`` and ``rerun_us`` are the writers,
file finishing included. ``ratio`` = (recorder + mcap + rerun) / env step; the goal is <= 0.2.
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

import gymnasium as gym
import numpy as np

import guidewire
from guidewire.recording.mcap_io import McapRolloutWriter
from guidewire.recording.rerun_io import RerunRolloutWriter
from guidewire.recording.rollout import EpisodeRecord, RolloutRecorder

ROOT = Path(__file__).resolve().parents[1]
GOAL_RATIO = 0.2
"""Logging may add at most 20% to an evaluation step."""


def record(episodes: int, steps: int, seed: int) -> tuple[list[EpisodeRecord], float, float, int]:
    """Run the episodes; return the records, the env.step and recorder times [s] and the step count."""
    env = gym.make(guidewire.ENV_ID, params=ROOT / "params.yaml", max_episode_steps=steps)
    rng = np.random.default_rng(seed)
    recorder = RolloutRecorder()
    records, t_env, t_rec, n = [], 0.0, 0.0, 0
    for episode in range(episodes):
        _obs, info = env.reset(seed=seed + episode)
        t0 = time.perf_counter()
        recorder.start_episode(seed + episode, env, info)
        t_rec += time.perf_counter() - t0
        done = False
        while not done:
            action = np.array([rng.uniform(0.2, 1.0), rng.uniform(-1.0, 1.0)], dtype=np.float32)
            t0 = time.perf_counter()
            _obs, reward, terminated, truncated, info = env.step(action)
            t1 = time.perf_counter()
            recorder.record_step(action, float(reward), terminated, truncated, info, env)
            t_rec += time.perf_counter() - t1
            t_env += t1 - t0
            n += 1
            done = terminated or truncated
        t0 = time.perf_counter()
        records.append(recorder.end_episode())
        t_rec += time.perf_counter() - t0
    return records, t_env, t_rec, n


def write_cost(make_writer, records: list[EpisodeRecord]) -> float:
    """Seconds to write every record with a fresh writer, closing (finishing the file) included."""
    t0 = time.perf_counter()
    with make_writer() as writer:
        for r in records:
            writer.write_episode(r)
    return time.perf_counter() - t0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=3)
    parser.add_argument("--steps", type=int, default=200, help="control steps per episode (the time limit)")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    records, t_env, t_rec, n = record(args.episodes, args.steps, args.seed)
    env = gym.make(guidewire.ENV_ID, params=ROOT / "params.yaml").unwrapped
    with tempfile.TemporaryDirectory() as tmp:
        t_mcap = write_cost(lambda: McapRolloutWriter(Path(tmp) / "bench.mcap", arch=env.arch, params=env.params,
                                                      controller="bench"), records)
        t_rerun = write_cost(lambda: RerunRolloutWriter(Path(tmp) / "bench.rrd", arch=env.arch, params=env.params,
                                                        controller="bench", max_episodes=len(records)), records)
    us = 1e6 / n
    logging_us = (t_rec + t_mcap + t_rerun) * us
    print(json.dumps({
        "steps": n,
        "episodes": len(records),
        "env_step_us": round(t_env * us, 1),
        "recorder_us": round(t_rec * us, 1),
        "mcap_us": round(t_mcap * us, 1),
        "rerun_us": round(t_rerun * us, 1),
        "logging_us": round(logging_us, 1),
        "ratio": round(logging_us / (t_env * us), 3),
        "goal_ratio": GOAL_RATIO,
    }))


if __name__ == "__main__":
    main()
