"""The final evaluation on the test arches: every controller on the same episodes, one MCAP log per arch.

Episode ``j`` of test arch number ``a`` (seed order) uses the reset seed ``seed + test.seed_offset +
1000 a + j`` for every controller (paired comparisons). Each arch's episodes go to
``<out>/<arch seed>.mcap`` (the arch in the file's metadata, so every log opens in Foxglove with its own
walls and scores with the ordinary criteria code); the first ``test.rerun_arches`` arches also go to
``<out>/<arch seed>.rrd``.

The targets are drawn only from the branches the stage ``reachability`` proved reachable
(:func:`proven_target_arch`): a test miss is then the controller's, not the wire's. The draw is the same one
uniform number as on the whole target region, so an arch with every branch proven gets the same targets.

The controllers:

- a generalist (a key of ``generalists.controllers``): its best checkpoint on the tracking observation;
- ``baseline``, ``quality`` (a ``params.yaml`` controller): the fixed-arch controller of training seed
  ``test.fixed_arch_seed`` on the paper's observation, normalised over each test arch's own walls
  exactly as on the arch it was trained on;
- ``heuristic``: the scripted controller with privileged centerline knowledge.
"""

from __future__ import annotations

from collections.abc import Set
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.wrappers import TimeLimit

from guidewire.config import ConfigError, Params, load_params
from guidewire.control.evaluate import HEURISTIC
from guidewire.env import AorticArchEnv
from guidewire.env.aortic_arch import OBS_SIZE
from guidewire.family.config import StudyConfig, load_study
from guidewire.family.env import ArchSetEnv
from guidewire.family.proofs import proven_branches
from guidewire.geometry import Arch, load_arch
from guidewire.recording import McapRolloutWriter, RerunRolloutWriter
from guidewire.recording.rollout import EpisodeRecord, Policy

EPISODES_PER_ARCH_MAX = 1000
"""Seeds of neighbouring test arches are this far apart, so ``test.episodes_per_arch`` stays below it."""


def episode_seeds(params: Params, study: StudyConfig) -> list[tuple[int, int]]:
    """(arch index, reset seed) of every test episode, arch after arch."""
    base = params.seed + study.test.seed_offset
    return [(a, base + EPISODES_PER_ARCH_MAX * a + j)
            for a in range(study.sets.test.count) for j in range(study.test.episodes_per_arch)]


class HeldOutArchEnv(ArchSetEnv):
    """:class:`ArchSetEnv` over the test arches whose reset seed names the arch (:func:`episode_seeds`).

    :param paper_observation: the paper's 8-value observation (tip, last tip, action, target) normalised
        over the current arch's walls, for the fixed-arch controllers; else the tracking observation.
    """

    def __init__(self, params: Params, controller: str, arches: list[Arch], study: StudyConfig,
                 arch_of_seed: dict[int, int], *, paper_observation: bool) -> None:
        self.paper_observation = paper_observation
        self.arch_of_seed = arch_of_seed
        super().__init__(params, controller, arches, study.observation)
        if paper_observation:
            self.observation_space = spaces.Box(-1.0, 1.0, shape=(OBS_SIZE,), dtype=np.float32)

    def _use_arch(self, index: int) -> None:
        super()._use_arch(index)
        if self.paper_observation:  # the box AorticArchEnv builds from an arch's walls
            low = np.min([w.min(axis=0) for w in self.arch.walls], axis=0)
            high = np.max([w.max(axis=0) for w in self.arch.walls], axis=0)
            margin = self.params.env.observation_margin_mm
            self._obs_low, self._obs_high = low - margin, high + margin

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        if seed not in self.arch_of_seed:
            raise ValueError(f"seed {seed} is not a test episode seed")
        gym.Env.reset(self, seed=seed)
        self._use_arch(self.arch_of_seed[seed])
        observation, info = AorticArchEnv.reset(self, seed=None, options=options)
        info["arch_index"] = self.arch_index
        return observation, info

    def _observation(self, tip: np.ndarray, last_tip: np.ndarray | None = None,
                     action: np.ndarray | None = None) -> np.ndarray:
        if self.paper_observation:
            return AorticArchEnv._observation(self, tip, last_tip, action)
        return super()._observation(tip, last_tip, action)


def proven_target_arch(arch: Arch, seed: int, reachable: Set[tuple[int, str]]) -> Arch:
    """``arch`` with its target regions cut to the branches with a replayed proof (``(seed, branch)`` in
    ``reachable``, :func:`guidewire.family.proofs.proven_branches`); ConfigError if none has one."""
    regions = [r for r in arch.target_regions if (seed, r.vessel) in reachable]
    if not regions:
        raise ConfigError(f"test arch {seed}: no branch with a reachability proof (run the stage reachability)")
    return replace(arch, target_regions=regions)


def load_test_arches(files: list[Path], reachability_csv: Path) -> list[Arch]:
    """The test arches of ``files`` (``<seed>.json``), each with targets on its proven branches only."""
    reachable = proven_branches(Path(reachability_csv))
    return [proven_target_arch(load_arch(f), int(f.stem), reachable) for f in files]


def held_out_arch_files(arches_root: Path, study: StudyConfig) -> list[Path]:
    files = [Path(arches_root) / "test" / f"{seed}.json" for seed in study.sets.seeds("test")]
    missing = [f for f in files if not f.exists()]
    if missing:
        raise ConfigError(f"{missing[0]}: arch file not found (run the stage arch_sets)")
    return files


def model_path(controller: str, study: StudyConfig, generalist_models: Path, fixed_models: Path) -> Path | None:
    """The policy file a controller is evaluated with (None for the heuristic); ConfigError if unknown."""
    if controller == HEURISTIC:
        return None
    if controller in study.generalists.controllers:
        return Path(generalist_models) / controller / "best.zip"
    return Path(fixed_models) / f"{controller}-seed{study.test.fixed_arch_seed}" / "best.zip"


def reward_of(controller: str, params: Params, study: StudyConfig) -> str:
    """The params.yaml controller whose reward the env reports for ``controller``."""
    if controller == HEURISTIC:
        return next(iter(params.controllers))
    name = study.generalists.controllers.get(controller, controller)
    params.controller(name)
    return name


@dataclass(frozen=True)
class HeldOutSetup:
    """Builds the test env and the controller's policy in a worker process; picklable."""

    params_path: str
    study_path: str
    arches_root: str
    reachability_csv: str
    controller: str
    model_path: str | None

    def __call__(self) -> tuple[gym.Env, Policy]:
        params, study = load_params(self.params_path), load_study(self.study_path)
        arches = load_test_arches(held_out_arch_files(Path(self.arches_root), study), Path(self.reachability_csv))
        arch_of_seed = {seed: a for a, seed in episode_seeds(params, study)}
        generalist = self.controller in study.generalists.controllers
        env = HeldOutArchEnv(params, reward_of(self.controller, params, study), arches, study, arch_of_seed,
                          paper_observation=not generalist)
        env = TimeLimit(env, max_episode_steps=params.env.max_episode_steps)
        return env, self._policy(env, params)

    def _policy(self, env: gym.Env, params: Params) -> Policy:
        if self.model_path is None:
            from guidewire.env.heuristic import heuristic_policy

            return heuristic_policy(env)
        from guidewire.control.training import load_policy, mean_action

        return mean_action(load_policy(self.model_path, params.sac.algorithm))


@dataclass(frozen=True)
class FixedArchSetup:
    """A generalist on the fixed arch of ``params.yaml`` (tracking observation), for the final evaluation
    seeds of the main pipeline (so its episodes pair with the fixed-arch controllers'); picklable."""

    params_path: str
    study_path: str
    arch_path: str
    controller: str
    model_path: str

    def __call__(self) -> tuple[gym.Env, Policy]:
        params, study = load_params(self.params_path), load_study(self.study_path)
        env = ArchSetEnv(params, reward_of(self.controller, params, study), [load_arch(self.arch_path)],
                         study.observation)
        env = TimeLimit(env, max_episode_steps=params.env.max_episode_steps)
        from guidewire.control.training import load_policy, mean_action

        return env, mean_action(load_policy(self.model_path, params.sac.algorithm))


class PerArchWriter:
    """Routes each episode to the MCAP log (and rerun recording) of its arch; episodes arrive arch after arch.

    :param out: folder of ``<arch seed>.mcap`` / ``.rrd``.
    :param arch_seeds: the test arches' seeds, by arch index.
    :param arch_of_seed: reset seed -> arch index.
    """

    def __init__(self, out: Path, arches: list[Arch], arch_seeds: list[int], arch_of_seed: dict[int, int],
                 rerun_arches: int, **metadata: Any) -> None:
        self.out, self.arches, self.arch_seeds, self.arch_of_seed = Path(out), arches, arch_seeds, arch_of_seed
        self.rerun_arches, self.metadata = rerun_arches, metadata
        self.current: int | None = None
        self.writers: list[Any] = []
        self.first_episode = 0

    def write_episode(self, record: EpisodeRecord) -> None:
        index = self.arch_of_seed[int(record.episode["seed"])]
        if index != self.current:
            self._open(index, int(record.episode["episode"]))
        local = int(record.episode["episode"]) - self.first_episode
        record = replace(record, episode={**record.episode, "episode": local},
                         steps=[{**row, "episode": local} for row in record.steps])
        for writer in self.writers:
            writer.write_episode(record)

    def _open(self, index: int, first_episode: int) -> None:
        self.close()
        self.current, self.first_episode = index, first_episode
        arch, stem = self.arches[index], str(self.arch_seeds[index])
        self.writers = [McapRolloutWriter(self.out / f"{stem}.mcap", arch=arch, **self.metadata)]
        if index < self.rerun_arches:
            self.writers.append(RerunRolloutWriter(self.out / f"{stem}.rrd", arch=arch, params=self.metadata["params"],
                                                   controller=self.metadata["controller"], max_episodes=1000))

    def close(self) -> None:
        for writer in self.writers:
            writer.close()
        self.writers = []

    def abort(self) -> None:
        for writer in self.writers:
            writer.abort()
        self.writers = []
