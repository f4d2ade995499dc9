"""A ``TrainingRun`` in this process on tiny settings: its checkpoints, and no folder outside its work directory."""

from __future__ import annotations

import json
import tempfile
from pathlib import Path

from guidewire.control.training import TrainingRun
from guidewire.geometry import build_arch
from helpers import small_params


def test_a_run_leaves_no_logger_folder_in_the_temporary_directory(tmp_path: Path, monkeypatch):
    """stable-baselines3's default logger makes an empty ``SB3-<date>`` folder in the temporary directory at
    every ``learn()``, one per run and resume; a run brings its own silent logger. (torch's own per-user
    cache folder, ``torchinductor_<user>``, is made once and reused: not ours.)"""
    temp = tmp_path / "temp"
    temp.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(temp))
    params = small_params(train={"total_steps": 300, "eval_freq": 150, "eval_episodes": 1})
    workdir = tmp_path / "run"
    metrics = TrainingRun(params, "baseline", build_arch(params.geometry), workdir, key="test").train()
    assert [row["step"] for row in _checkpointed_rows(workdir)] == [150, 300]
    assert metrics["best_step"] in (150, 300)
    assert sorted(path.name for path in temp.glob("SB3-*")) == []


def _checkpointed_rows(workdir: Path) -> list[dict]:
    return json.loads((workdir / "checkpoint" / "state.json").read_text())["rows"]
