"""Training runs as background worker processes, so that ``dvc repro`` trains controllers side by side.

DVC runs stages one after another. With ``train.parallel: true`` the first ``train@<controller>`` stage
to run starts a worker process for *every* controller whose training is out of date (one core each,
``torch_threads: 1``), then waits for its own; the next ``train@...`` stage finds its worker already
running (or finished) and only waits and exports. Each stage keeps its own outputs and its own params
dependency: a controller counts as out of date when the run key stored beside its exported model
differs from the key of the current params, arch and code.

Workers write into ``<runs_root>/<controller>/`` (see :mod:`guidewire.control.training`); their output
goes to ``worker.log`` there, never to the stage's terminal, so DVC does not wait on them. A worker
that died (Ctrl-C, kill, a stopped machine) is restarted by the next stage run and resumes from its
last checkpoint.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

from tqdm import tqdm

from guidewire.config import ConfigError, Params, to_plain

KEY_SECTIONS = ("seed", "sim", "env", "sac", "train")
"""params sections a training run depends on, besides its own controller's weights."""
CODE_DIRS = ("control", "env", "sim", "geometry")
"""Source folders whose code a training run depends on."""
POLL_S = 2.0
"""How often a waiting stage reads the worker's progress [s]."""
WORKER_MODULE = "guidewire.control.worker"


def code_digest() -> str:
    """sha256 over the training-relevant source files of the installed package."""
    root = Path(__file__).resolve().parents[1]
    digest = hashlib.sha256()
    files = [root / "__init__.py", root / "config.py", root / "rewards.py"]
    for folder in CODE_DIRS:
        files += sorted((root / folder).rglob("*.py"))
    for path in files:
        digest.update(path.relative_to(root).as_posix().encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()


def run_key(params: Params, controller: str, arch_path: Path) -> str:
    """The identity of a training run: relevant params, the controller's weights, the arch, the code."""
    plain = to_plain(params)
    content = {
        "controller": controller,
        "weights": plain["controllers"][controller],
        "sections": {k: plain[k] for k in KEY_SECTIONS},
        "arch_sha256": hashlib.sha256(Path(arch_path).read_bytes()).hexdigest(),
        "code_sha256": code_digest(),
    }
    return hashlib.sha256(json.dumps(content, sort_keys=True).encode()).hexdigest()[:16]


def _read_json(path: Path) -> dict[str, Any] | None:
    try:
        return json.loads(path.read_text())
    except (FileNotFoundError, json.JSONDecodeError):
        return None


def _alive(pid: int) -> bool:
    """True when ``pid`` is a running training worker (not a recycled pid of something else)."""
    try:
        cmdline = Path(f"/proc/{pid}/cmdline").read_bytes()
    except OSError:
        return False
    return WORKER_MODULE.encode() in cmdline


class RunManager:
    """Starts, finds and waits for the training workers of one pipeline.

    :param runs_root: folder of the per-controller work directories (not a DVC output).
    :param params_path: the params file the workers read.
    :param arch_path: the arch file the workers read.
    """

    def __init__(self, runs_root: Path, params_path: Path, arch_path: Path, params: Params) -> None:
        self.root, self.params_path, self.arch_path, self.params = Path(runs_root), params_path, arch_path, params

    def workdir(self, controller: str) -> Path:
        return self.root / controller

    def key(self, controller: str) -> str:
        return run_key(self.params, controller, self.arch_path)

    def is_done(self, controller: str) -> bool:
        done = _read_json(self.workdir(controller) / "done.json")
        return done is not None and done.get("key") == self.key(controller)

    def running_pid(self, controller: str) -> int | None:
        worker = _read_json(self.workdir(controller) / "worker.json")
        if worker and worker.get("key") == self.key(controller) and _alive(int(worker["pid"])):
            return int(worker["pid"])
        return None

    def ensure_started(self, controller: str) -> None:
        """Start the controller's worker unless its run is done or already running."""
        if self.is_done(controller) or self.running_pid(controller) is not None:
            return
        workdir = self.workdir(controller)
        workdir.mkdir(parents=True, exist_ok=True)
        (workdir / "failed.json").unlink(missing_ok=True)
        cmd = [sys.executable, "-m", WORKER_MODULE, "--controller", controller, "--params", str(self.params_path),
               "--arch", str(self.arch_path), "--workdir", str(workdir), "--key", self.key(controller)]
        with open(workdir / "worker.log", "ab") as log:
            process = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=log, stderr=subprocess.STDOUT)
        (workdir / "worker.json").write_text(json.dumps({"pid": process.pid, "key": self.key(controller)}))

    def wait(self, controller: str) -> dict[str, Any]:
        """Show the worker's progress until it is done; ConfigError-free RuntimeError if it fails."""
        workdir = self.workdir(controller)
        total = self.params.train.total_steps
        with tqdm(total=total, desc=f"train {controller}", unit="step", dynamic_ncols=True) as bar:
            while True:
                if self.is_done(controller):
                    bar.update(total - bar.n)
                    return json.loads((workdir / "done.json").read_text())
                failed = _read_json(workdir / "failed.json")
                if failed is not None:
                    raise RuntimeError(f"training of {controller} failed: {failed.get('error')} "
                                       f"(see {workdir / 'worker.log'})")
                if self.running_pid(controller) is None and not self.is_done(controller):
                    raise RuntimeError(f"training worker of {controller} stopped without finishing "
                                       f"(see {workdir / 'worker.log'}); run the stage again to resume")
                progress = _read_json(workdir / "progress.json") or {}
                bar.update(max(int(progress.get("step", 0)) - bar.n, 0))
                if progress.get("last_success_rate") is not None:
                    bar.set_postfix(success=f"{progress['last_success_rate']:.2f}",
                                    sps=f"{progress.get('steps_per_s', 0):.0f}")
                time.sleep(POLL_S)


def exported_key(model_dir: Path) -> str | None:
    """The run key stored beside an exported model, if any."""
    path = Path(model_dir) / "run_key.txt"
    return path.read_text().strip() if path.exists() else None


TIMING_KEYS = ("wall_time_s", "env_steps_per_s")
"""Training metrics that measure the machine, not the controller: kept out of the DVC metrics file so that
``dvc metrics diff`` compares results only; they go to a separate timing file."""


def export_run(workdir: Path, model_dir: Path, curve_csv: Path, metrics_json: Path, key: str,
               timing_json: Path | None = None) -> dict[str, Any]:
    """Copy a finished run into the stage's declared outputs (model dir, curve CSV, metrics and timing JSON)."""
    done = _read_json(Path(workdir) / "done.json")
    if done is None or done.get("key") != key:
        raise ConfigError(f"{workdir}: no finished training run for key {key}")
    model_dir = Path(model_dir)
    tmp = model_dir.with_name(model_dir.name + ".tmp")
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir(parents=True)
    shutil.copy2(Path(workdir) / "best.zip", tmp / "best.zip")
    shutil.copy2(Path(workdir) / "config.yml", tmp / "config.yml")
    (tmp / "run_key.txt").write_text(key + "\n")
    shutil.rmtree(model_dir, ignore_errors=True)
    os.replace(tmp, model_dir)
    write_curve_csv(done["rows"], curve_csv)
    metrics = {k: v for k, v in done["metrics"].items() if k not in TIMING_KEYS}
    metrics_json.parent.mkdir(parents=True, exist_ok=True)
    metrics_json.write_text(json.dumps(metrics, indent=2) + "\n")
    if timing_json is not None:
        timing = {k: done["metrics"][k] for k in TIMING_KEYS if k in done["metrics"]}
        timing_json.parent.mkdir(parents=True, exist_ok=True)
        timing_json.write_text(json.dumps(timing, indent=2) + "\n")
    return done["metrics"]


CURVE_COLUMNS = ("step", "success_rate", "mean_reward", "mean_episode_steps", "mean_contact_force_mN")


def write_curve_csv(rows: list[dict[str, Any]], path: Path) -> None:
    """The learning curve, one row per evaluation, fixed column order and float format."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    lines = [",".join(CURVE_COLUMNS)]
    for row in rows:
        lines.append(",".join(str(row[c]) if c == "step" else f"{row[c]:.6f}" for c in CURVE_COLUMNS))
    path.write_text("\n".join(lines) + "\n")
