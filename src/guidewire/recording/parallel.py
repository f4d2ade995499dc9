"""Evaluation rollouts on several processes, written in episode order as if run one after another.

Every episode is seeded by its own seed and the policy is deterministic, so which process runs an
episode does not change it: the logs are byte-identical to a single-process run. A worker that dies (killed,
out of memory, a crash in its set-up) ends the evaluation with ``BrokenProcessPool`` instead of a wait for
episodes that never come.
"""

from __future__ import annotations

import contextlib
import multiprocessing
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace
from typing import Any

import gymnasium as gym
import polars as pl
from tqdm import tqdm

from guidewire.recording.rollout import EpisodeRecord, Policy, RolloutRecorder, RolloutWriter, run_episode
from guidewire.recording.schema import episodes_frame

EnvAndPolicy = Callable[[], tuple[gym.Env, Policy]]
"""A picklable factory that builds the env and its policy inside a worker process."""
CHUNK_EPISODES = 8
"""Episodes per task handed to a worker: small enough to keep both busy, large enough to amortise IPC."""

_worker: dict[str, Any] = {}


def _init_worker(factory: EnvAndPolicy) -> None:
    import torch

    torch.set_num_threads(1)  # the processes share the cores
    _worker["env"], _worker["policy"] = factory()


def _renumbered(record: EpisodeRecord, index: int) -> EpisodeRecord:
    steps = [{**row, "episode": index} for row in record.steps]
    return replace(record, episode={**record.episode, "episode": index}, steps=steps)


@contextlib.contextmanager
def spawn_pool(workers: int, initializer: Callable[..., None] | None = None,
               initargs: tuple = ()) -> Iterator[ProcessPoolExecutor]:
    """A pool of ``workers`` spawned processes. A worker that dies raises ``BrokenProcessPool`` in the caller;
    on any error the tasks not yet started are dropped (no work for a result that will not be written)."""
    context = multiprocessing.get_context("spawn")  # no fork of a process that holds torch threads
    pool = ProcessPoolExecutor(workers, mp_context=context, initializer=initializer, initargs=initargs)
    try:
        yield pool
    finally:
        pool.shutdown(cancel_futures=True)


def _run_chunk(task: tuple[int, Sequence[int]]) -> list[EpisodeRecord]:
    first, seeds = task
    recorder = RolloutRecorder()
    return [_renumbered(run_episode(_worker["env"], _worker["policy"], seed, recorder), first + i)
            for i, seed in enumerate(seeds)]


def rollout_episodes_parallel(
    factory: EnvAndPolicy,
    seeds: Sequence[int],
    writers: Sequence[RolloutWriter] = (),
    workers: int = 2,
    progress: bool = True,
) -> pl.DataFrame:
    """Run one episode per seed on ``workers`` processes; every writer gets the episodes in seed order.

    :param factory: builds ``(env, policy)`` in each worker (e.g. a ``functools.partial`` of a module-level function).
    :returns: the episodes table.
    """
    seeds = [int(s) for s in seeds]
    tasks = [(k, seeds[k : k + CHUNK_EPISODES]) for k in range(0, len(seeds), CHUNK_EPISODES)]
    rows: list[dict[str, Any]] = []
    with spawn_pool(workers, _init_worker, (factory,)) as pool, \
            tqdm(total=len(seeds), desc="episodes", unit="ep", disable=not progress) as bar:
        for records in pool.map(_run_chunk, tasks):
            for record in records:
                for writer in writers:
                    writer.write_episode(record)
                rows.append(record.episode)
            bar.update(len(records))
    return episodes_frame(rows)


__all__ = ["EnvAndPolicy", "rollout_episodes_parallel", "spawn_pool"]
