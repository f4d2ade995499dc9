"""The train stages through real DVC on tiny params: outputs, determinism, parallel workers, resume."""

from __future__ import annotations

import csv
import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from helpers import TINY, dvc, make_project, pipeline_env

CURVE_HEADER = ["step", "success_rate", "mean_reward", "mean_episode_steps", "mean_contact_force_mN"]


def _curve(project: Path, controller: str) -> list[dict[str, str]]:
    with open(project / f"reports/curves/{controller}.csv") as f:
        return list(csv.DictReader(f))


def _bar_segments(log: str, total: int) -> list[tuple[int, int]]:
    """(first, last) step of the worker's progress bar in each process run that wrote to ``worker.log``.

    The log is appended to by every worker process; each refresh of the tqdm bar prints ``n/total [time]``
    and a bar's first print, at creation, shows no rate yet (``[00:00<?, ?step/s]``). The bar starts at
    the model's step count when training starts: 0 fresh, the checkpoint's step on a resume.
    """
    segments: list[list[int]] = []
    for match in re.finditer(rf"(\d+)/{total} \[([^\]]*)\]", log):
        step, timing = int(match.group(1)), match.group(2)
        if timing.startswith("00:00<?") or not segments:
            segments.append([step, step])
        segments[-1][1] = step
    return [(first, last) for first, last in segments]


def _train_both(project: Path) -> None:
    dvc(project, "repro", "train@baseline", "train@quality")


def test_best_checkpoint_is_the_most_successful_then_the_most_rewarded():
    from guidewire.control.training import is_better

    def row(success: float, reward: float) -> dict[str, float]:
        return {"success_rate": success, "mean_reward": reward}

    assert is_better(row(0.9, -5.0), 0.8, 1.0)  # success first, whatever the reward
    assert not is_better(row(0.8, 1.0), 0.9, -5.0)
    assert is_better(row(1.0, 0.97), 1.0, 0.87)  # a plateau at 100%: the gentler, higher-reward policy
    assert not is_better(row(1.0, 0.87), 1.0, 0.97)
    assert not is_better(row(1.0, 0.97), 1.0, 0.97)  # exact ties keep the earlier checkpoint
    assert is_better(row(0.0, -1.0), -1.0, float("-inf"))  # the first evaluation always becomes the best


def test_train_stages_write_every_output(tiny_pipeline: Path):
    trained = tiny_pipeline
    for controller in ("baseline", "quality"):
        model_dir = trained / "data/models" / controller
        assert (model_dir / "best.zip").stat().st_size > 1000
        from guidewire.control.training import load_policy

        policy = load_policy(model_dir / "best.zip", "sac")  # the policy alone, no optimiser state
        assert not any("optimizer" in name for name in policy.state_dict())
        assert policy.predict(np.zeros(8, dtype=np.float32), deterministic=True)[0].shape == (2,)
        assert "params" in (model_dir / "config.yml").read_text()
        rows = _curve(trained, controller)
        assert list(rows[0]) == CURVE_HEADER
        assert [int(r["step"]) for r in rows] == [200, 400, 600]
        for r in rows:
            assert 0.0 <= float(r["success_rate"]) <= 1.0
            assert 1 <= float(r["mean_episode_steps"]) <= 200
        metrics = json.loads((trained / f"reports/metrics/train_{controller}.json").read_text())
        assert set(metrics) == {"best_success_rate", "best_step", "final_success_rate"}  # results only
        timing = json.loads((trained / f"reports/timing/train_{controller}.json").read_text())
        assert set(timing) == {"wall_time_s", "env_steps_per_s"} and timing["env_steps_per_s"] > 0
        assert metrics["best_step"] in (200, 400, 600)
        assert metrics["best_success_rate"] == max(float(r["success_rate"]) for r in rows)
        best = max(rows, key=lambda r: (float(r["success_rate"]), float(r["mean_reward"])))  # first of equals
        assert metrics["best_step"] == int(best["step"])
    shown = dvc(trained, "metrics", "show").stdout
    assert "train_baseline.json" in shown and "best_success_rate" in shown


def test_both_controllers_trained_in_parallel(tiny_pipeline: Path):
    """The first stage started the second controller's worker: their runs overlap in time."""
    trained = tiny_pipeline
    logs = {c: (trained / "data/train_runs" / c / "worker.log").stat() for c in ("baseline", "quality")}
    done = {c: (trained / "data/train_runs" / c / "done.json").stat().st_mtime for c in ("baseline", "quality")}
    started = {c: (trained / "data/train_runs" / c / "key.txt").stat().st_mtime for c in ("baseline", "quality")}
    assert started["quality"] < done["baseline"], "quality started only after baseline finished"
    assert all(s.st_size > 0 for s in logs.values())


def test_same_seed_same_curve(tiny_pipeline: Path, tmp_path: Path):
    again = make_project(tmp_path, TINY)
    _train_both(again)
    for controller in ("baseline", "quality"):
        assert (again / f"reports/curves/{controller}.csv").read_bytes() == \
            (tiny_pipeline / f"reports/curves/{controller}.csv").read_bytes()


def test_interrupted_training_resumes_from_its_checkpoint(tmp_path: Path):
    longer = {**TINY, "train": {"total_steps": 1000, "eval_freq": 200, "eval_episodes": 3, "parallel": False}}
    project = make_project(tmp_path, longer)
    dvc(project, "repro", "geometry")
    workdir = project / "data/train_runs/baseline"
    stage = subprocess.Popen(
        [sys.executable, "pipeline/train.py", "--controller", "baseline", "--params", "params.yaml",
         "--arch", "data/geometry/arch.json", "--model-dir", "data/models/baseline",
         "--curve", "reports/curves/baseline.csv", "--metrics", "reports/metrics/train_baseline.json"],
        cwd=project, env=pipeline_env(), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    state = workdir / "checkpoint/state.json"
    deadline = time.time() + 300
    while time.time() < deadline:
        if state.exists() and json.loads(state.read_text())["step"] >= 400:
            break
        time.sleep(0.2)
    worker_pid = json.loads((workdir / "worker.json").read_text())["pid"]
    os.kill(worker_pid, signal.SIGKILL)  # a killed process, mid-run
    stage.wait(timeout=60)
    assert stage.returncode != 0
    assert not (workdir / "done.json").exists()
    checkpointed = json.loads(state.read_text())  # read after the kill: the last checkpoint it wrote
    assert 400 <= checkpointed["step"] < 1000

    dvc(project, "repro", "train@baseline")
    rows = _curve(project, "baseline")
    assert [int(r["step"]) for r in rows] == [200, 400, 600, 800, 1000]
    # The rows from before the interruption are kept exactly: the run continued, it did not start over.
    for before, after in zip(checkpointed["rows"], rows):
        assert float(after["success_rate"]) == pytest.approx(before["success_rate"])
        assert float(after["mean_reward"]) == pytest.approx(before["mean_reward"], abs=1e-6)
    # The resumed process started at the checkpoint's step and ran only the remaining steps: a run that
    # started over would show a second bar from 0 (and, being seeded alike, the same curve rows as above).
    segments = _bar_segments((workdir / "worker.log").read_text(), 1000)
    assert len(segments) == 2, segments
    (fresh_start, killed_at), (resumed_start, resumed_end) = segments
    assert fresh_start == 0 and killed_at < 1000  # (the bar refreshes every 2 s: it may lag the checkpoint)
    assert resumed_start == checkpointed["step"] and resumed_end == 1000
    assert resumed_end - resumed_start < 1000 - fresh_start
    assert json.loads(state.read_text())["step"] == 1000
