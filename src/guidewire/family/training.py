"""Generalist controllers: SAC on the training arches, checkpoints chosen on the selection arches.

A generalist run is a :class:`~guidewire.control.training.TrainingRun` (same work directory, checkpoints,
resume, best-checkpoint rule, SAC settings of ``params.yaml``) whose training env is an
:class:`~guidewire.family.env.ArchSetEnv` over the training arches (one drawn per reset) and whose
checkpoint-selection episodes cycle over the selection arches. Test arches never reach this module: it is
handed the training and selection sets only, and :func:`check_no_test_arch` refuses a run whose arches
include one.

The runs are Ray tasks (one core each), like the fixed-arch runs (:mod:`guidewire.control.runs`), keyed by
:func:`generalist_key`: a finished run with the same key is not redone, an interrupted one resumes.
"""

from __future__ import annotations

import contextlib
import fcntl
import hashlib
import json
import time
import traceback
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
from gymnasium.wrappers import TimeLimit
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm

from guidewire.config import ConfigError, Params, RewardWeights, load_params
from guidewire.control.evaluation import curve_row, run_episodes
from guidewire.control.runs import code_digest, connect_engine, run_key
from guidewire.control.training import EvalCheckpointCallback, TrainingRun, is_better, make_sac
from guidewire.family.config import StudyConfig, load_study
from guidewire.family.env import ArchSetEnv, arches_outside_box
from guidewire.geometry import Arch, load_arch

FAMILY_CODE = ("family/env.py", "family/training.py")
"""Package files a generalist's result depends on besides the fixed-arch training code (the arches and
the study's values enter the key as files and values)."""


def family_code_digest() -> str:
    """sha256 over the fixed-arch training code's digest and :data:`FAMILY_CODE`."""
    root = Path(__file__).resolve().parents[1]
    digest = hashlib.sha256(code_digest().encode())
    for name in FAMILY_CODE:
        digest.update(name.encode())
        digest.update((root / name).read_bytes())
    return digest.hexdigest()


def arch_files(arches_root: Path, set_name: str, study: StudyConfig) -> list[Path]:
    """The arch.json files of one set, in seed order; ConfigError naming the first missing one."""
    files = [Path(arches_root) / set_name / f"{seed}.json" for seed in study.sets.seeds(set_name)]
    missing = [f for f in files if not f.exists()]
    if missing:
        raise ConfigError(f"{missing[0]}: arch file not found (run the stage arch_sets)")
    return files


def check_no_test_arch(files: list[Path], study: StudyConfig) -> None:
    """ConfigError if any of ``files`` is an arch of the test set (by its seed)."""
    test = set(study.sets.seeds("test"))
    leaked = [f for f in files if f.parent.name == "test" or (f.stem.isdigit() and int(f.stem) in test)]
    if leaked:
        raise ConfigError(f"{leaked[0]}: a test arch may not reach training or checkpoint selection")


def generalist_params(params: Params, study: StudyConfig) -> Params:
    """``params`` as a generalist run sees them: its training seed, budget and selection episodes."""
    cfg = study.generalists
    train = params.train.model_copy(update={"total_steps": cfg.total_steps, "eval_freq": cfg.eval_freq,
                                            "eval_episodes": cfg.eval_episodes})
    return params.for_training_seed(cfg.train_seed).model_copy(update={"train": train})


def generalist_key(params: Params, study: StudyConfig, name: str, fixed_arch: Path,
                   training: list[Path], selection: list[Path]) -> str:
    """The identity of a generalist run: its reward, params, observation, budget, arches and code."""
    cfg = study.generalists
    arches = hashlib.sha256()
    for file in training + selection:
        arches.update(file.name.encode())
        arches.update(file.read_bytes())
    content = {
        "name": name,
        "fixed_arch_run": run_key(generalist_params(params, study), cfg.controllers[name], cfg.train_seed,
                                  fixed_arch),
        "observation": study.observation.model_dump(mode="json"),
        "generalists": {k: v for k, v in cfg.model_dump(mode="json").items() if k != "controllers"},
        "arches_sha256": arches.hexdigest(),
        "code_sha256": family_code_digest(),
    }
    return hashlib.sha256(json.dumps(content, sort_keys=True).encode()).hexdigest()[:16]


class GeneralistRun(TrainingRun):
    """A :class:`TrainingRun` on a set of training arches, selected on a set of selection arches."""

    def __init__(self, params: Params, controller: str, study: StudyConfig, training: list[Arch],
                 selection: list[Arch], workdir: Path, key: str) -> None:
        super().__init__(params, controller, training[0], workdir, key)
        self.study, self.training, self.selection = study, training, selection
        curriculum = study.generalists.force_curriculum
        self.curriculum: tuple[int, float] | None = None if curriculum is None else (
            curriculum.from_step, params.controller(controller).force_per_uN * curriculum.force_scale)
        """(step, force weight [1/µN]): the force weight of every transition after ``step``."""
        self.switched = False

    def switched_weights(self) -> RewardWeights:
        """The reward weights after the curriculum's step."""
        assert self.curriculum is not None
        return self.params.controller(self.controller).model_copy(update={"force_per_uN": self.curriculum[1]})

    def env(self, arches: list[Arch], *, cycle: bool = False) -> ArchSetEnv:
        env = ArchSetEnv(self.params, self.controller, arches, self.study.observation, cycle_arches=cycle)
        if self.switched:
            env.weights = self.switched_weights()
        return env

    def switch_force_weight(self, model: OffPolicyAlgorithm) -> None:
        """The curriculum's force weight for every later training transition and selection evaluation."""
        self.switched = True
        for env in model.get_env().envs:
            env.unwrapped.weights = self.switched_weights()

    def _resume(self, env: Monitor) -> OffPolicyAlgorithm:
        """A resumed run; one resumed at or past the curriculum's step trains with its weight."""
        model = super()._resume(env)
        if self.curriculum is not None and model.num_timesteps >= self.curriculum[0]:
            self.switch_force_weight(model)
        return model

    def evaluate(self, model: OffPolicyAlgorithm, step: int) -> dict[str, Any]:
        """Evaluate deterministically on the selection arches, append the curve row, keep the best model;
        at the force curriculum's step, switch the force weight (after this evaluation, before its checkpoint)."""
        def policy(obs: np.ndarray) -> np.ndarray:
            return model.predict(obs, deterministic=True)[0]

        episodes = run_episodes(lambda: self.env(self.selection, cycle=True), policy, self.eval_seeds,
                                self.params.env.max_episode_steps)
        row = curve_row(step, episodes)
        self.rows.append(row)
        if is_better(row, self.best_success, self.best_reward):
            self.best_success, self.best_reward, self.best_step = row["success_rate"], row["mean_reward"], step
            model.policy.save(self.workdir / "best.zip")
        if self.curriculum is not None and step == self.curriculum[0] and not self.switched:
            self.switch_force_weight(model)
        return row

    def train(self) -> dict[str, Any]:
        """Run (or resume) to ``total_steps`` on the training arches; return the training metrics."""
        torch.set_num_threads(self.params.train.torch_threads)
        resumable = self._prepare_workdir()
        env = Monitor(TimeLimit(self.env(self.training), max_episode_steps=self.params.env.max_episode_steps))
        model = self._resume(env) if resumable else make_sac(env, self.params, self.params.seed)
        self._segment_start, self._resumed_step = time.perf_counter(), model.num_timesteps
        remaining = self.params.train.total_steps - model.num_timesteps
        if remaining > 0:
            model.learn(total_timesteps=remaining, callback=EvalCheckpointCallback(self),
                        reset_num_timesteps=False, progress_bar=False)
        if not self.rows or self.rows[-1]["step"] != model.num_timesteps:
            self.evaluate(model, model.num_timesteps)
            self.checkpoint(model)
        return self.finish()


@dataclass(frozen=True)
class GeneralistSpec:
    """What a (Ray) worker needs to train one generalist; picklable."""

    name: str
    params_path: str
    study_path: str
    arches_root: str
    workdir: str
    key: str


def train_generalist(spec: GeneralistSpec) -> dict[str, Any]:
    """Train (or resume, or just report) one generalist in its work directory, under an exclusive lock."""
    workdir = Path(spec.workdir)
    workdir.parent.mkdir(parents=True, exist_ok=True)
    with open(workdir.with_name(workdir.name + ".lock"), "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        done = _done(workdir)
        if done is not None and done.get("key") == spec.key:
            return done["metrics"]
        workdir.mkdir(parents=True, exist_ok=True)
        with open(workdir / "worker.log", "a") as log, contextlib.redirect_stdout(log), \
                contextlib.redirect_stderr(log):
            try:
                study = load_study(spec.study_path)
                params = generalist_params(load_params(spec.params_path), study)
                training, selection = (arch_files(Path(spec.arches_root), s, study) for s in ("training", "selection"))
                check_no_test_arch(training + selection, study)
                train_arches = [load_arch(f) for f in training]
                outside = arches_outside_box(train_arches, study.observation)
                if outside:
                    raise ConfigError(f"observation.box_low_mm/box_high_mm: training arch {training[outside[0]]} "
                                      f"leaves the box ({len(outside)} arches do)")
                run = GeneralistRun(params, study.generalists.controllers[spec.name], study, train_arches,
                                    [load_arch(f) for f in selection], workdir, spec.key)
                return run.train()
            except Exception as exc:
                (workdir / "failed.json").write_text(json.dumps({"error": f"{type(exc).__name__}: {exc}"}))
                traceback.print_exc()
                raise


def _done(workdir: Path) -> dict[str, Any] | None:
    try:
        return json.loads((workdir / "done.json").read_text())
    except (FileNotFoundError, json.JSONDecodeError):
        return None


def train_all(specs: list[GeneralistSpec], cpus_per_run: int) -> None:
    """Every spec whose run is not done, as one Ray task each; return when all ended (RuntimeError on failures)."""
    todo = [s for s in specs if (_done(Path(s.workdir)) or {}).get("key") != s.key]
    if not todo:
        return
    import ray

    connect_engine()
    task = ray.remote(max_calls=1, max_retries=0)(train_generalist)
    refs = {task.options(num_cpus=cpus_per_run, name=f"train {s.name}").remote(s): s for s in todo}
    failures = []
    for ref, spec in refs.items():
        try:
            ray.get(ref)
            print(f"{spec.name}: done", flush=True)
        except Exception as exc:  # noqa: BLE001 - reported with the run's log
            failures.append(f"training of {spec.name} failed: {type(exc).__name__} "
                            f"(see {Path(spec.workdir) / 'worker.log'}); run the stage again to resume")
    if failures:
        raise RuntimeError("; ".join(failures))
