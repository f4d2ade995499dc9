"""One training run in its work directory, wherever it runs: a Ray task of :mod:`guidewire.control.runs`,
or by hand: ``python -m guidewire.control.worker --controller NAME --seed S --params ... --arch ...
--workdir ... --key ...``.

The run holds an exclusive lock (``<workdir>.lock`` beside the work directory) while it trains, so two
processes never train the same run: a second one waits, then finds it done. The lock goes with the
process that holds it (a kill, a stopped node), and the next attempt resumes from the last checkpoint.
Output goes to ``worker.log`` in the work directory; a failure is recorded in ``failed.json``.
"""

from __future__ import annotations

import argparse
import contextlib
import fcntl
import json
import os
import shutil
import socket
import traceback
from pathlib import Path
from typing import Any

from guidewire.config import load_params
from guidewire.control.training import TrainingRun
from guidewire.geometry import load_arch


def _done_metrics(workdir: Path, key: str) -> dict[str, Any] | None:
    try:
        done = json.loads((workdir / "done.json").read_text())
    except (FileNotFoundError, json.JSONDecodeError):
        return None
    return done["metrics"] if done.get("key") == key else None


def train_in_workdir(params_path: str | Path, controller: str, seed: int, arch_path: str | Path,
                     workdir: str | Path, key: str) -> dict[str, Any]:
    """Train (or resume, or just report) the run ``controller`` / ``seed`` of ``key``; its metrics."""
    workdir = Path(workdir)
    workdir.parent.mkdir(parents=True, exist_ok=True)
    with open(workdir.with_name(workdir.name + ".lock"), "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        done = _done_metrics(workdir, key)
        if done is not None:
            return done
        key_file = workdir / "key.txt"
        if key_file.exists() and key_file.read_text().strip() != key:
            shutil.rmtree(workdir)  # another key's run: start over (before the log opens inside it)
        workdir.mkdir(parents=True, exist_ok=True)
        (workdir / "worker.json").write_text(json.dumps({"pid": os.getpid(), "host": socket.gethostname(),
                                                         "key": key}))
        with open(workdir / "worker.log", "a") as log, contextlib.redirect_stdout(log), \
                contextlib.redirect_stderr(log):
            try:
                params = load_params(params_path).for_training_seed(seed)
                params.controller(controller)
                run = TrainingRun(params, controller, load_arch(arch_path), workdir, key)
                return run.train()
            except Exception as exc:  # recorded for the waiting stage, then re-raised
                (workdir / "failed.json").write_text(json.dumps({"error": f"{type(exc).__name__}: {exc}"}))
                traceback.print_exc()
                raise


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--controller", required=True)
    parser.add_argument("--seed", type=int, required=True, help="the run's training seed (one of train.seeds)")
    parser.add_argument("--params", required=True)
    parser.add_argument("--arch", required=True)
    parser.add_argument("--workdir", required=True)
    parser.add_argument("--key", required=True)
    args = parser.parse_args()
    metrics = train_in_workdir(args.params, args.controller, args.seed, args.arch, args.workdir, args.key)
    print(json.dumps(metrics), flush=True)


if __name__ == "__main__":
    main()
