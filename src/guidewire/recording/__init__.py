"""One rollout schema (``guidewire.rollout/1``, see :mod:`guidewire.recording.schema`), its MCAP writer and
reader, and rerun recordings.

Typical evaluation::

    with McapRolloutWriter(mcap_path, arch=env.unwrapped.arch, params=params, controller=name,
                           model_sha256=file_sha256(model_path)) as log, \\
         RerunRolloutWriter(rrd_path, arch=env.unwrapped.arch, params=params, controller=name) as rec:
        rollout_episodes(env, policy, seeds, writers=[log, rec])
    rollout = read_rollout(mcap_path)   # .steps, .episodes (polars), .metadata

The rerun part (:mod:`guidewire.recording.rerun_io`) is imported on first use: importing rerun is slow.
"""

from __future__ import annotations

from typing import Any

from guidewire.recording.mcap_io import McapRolloutWriter, file_sha256, read_rollout
from guidewire.recording.rollout import EpisodeRecord, RolloutRecorder, rollout_episodes, run_episode
from guidewire.recording.schema import EPISODE_SCHEMA, SCHEMA_VERSION, STEP_SCHEMA, Rollout

_RERUN = ("RerunRolloutWriter", "read_rrd_summary", "write_comparison_rrd")


def __getattr__(name: str) -> Any:
    if name in _RERUN:
        from guidewire.recording import rerun_io

        return getattr(rerun_io, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = [
    "EPISODE_SCHEMA",
    "EpisodeRecord",
    "McapRolloutWriter",
    "Rollout",
    "RolloutRecorder",
    "SCHEMA_VERSION",
    "STEP_SCHEMA",
    "file_sha256",
    "read_rollout",
    "rollout_episodes",
    "run_episode",
    *_RERUN,
]
